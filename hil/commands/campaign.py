"""``hil campaign``: many seeded runs on Dask, recorded as they finish, reported for people."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from hil.run.options import output_folder, world_error, writable_file
from hivemind.command_line import CommandError, Terminated
from hivemind.exit_codes import STOPPED_BY

DESCRIPTION = """\
Run a campaign: every cell of a matrix of worlds, tasks, placements, fault plans and seeds
(the campaign file; hil.campaign.spec documents it) is one judged run, the same run 'hil run'
makes. Dask schedules them: with no --scheduler an embedded LocalCluster sized to this
machine (workers = cores / the cores one run needs, measured); with --scheduler
tcp://HOST:8786 a cluster started with 'dask scheduler' and 'dask worker' (workers need only
this package installed: each run's world travels with it). Each result lands in the
campaign database (SQLite) as it finishes; --resume runs only what is missing. A run past
its wall limit is killed with everything it started and recorded as a timeout; a run whose
worker dies is run again elsewhere.

  hil campaign worlds/campaigns/smoke.toml
  hil campaign worlds/campaigns/find-100.toml --resume
  hil campaign report runs/campaigns/find-100.sqlite --html report.html --png figures/

Exit status: 0; 2 for a bad campaign file, a database that holds another campaign, or an
unreachable scheduler; 130 after Ctrl-C, 143 after SIGTERM (what finished is kept)."""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "campaign", help="many seeded runs on Dask (embedded cluster or --scheduler), "
                         "recorded in SQLite; 'hil campaign report DB' for the report",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC.toml | report",
                   help="the campaign file, or 'report' followed by a campaign database")
    p.add_argument("database", nargs="?", metavar="DB",
                   help="with 'report': the campaign database to report on")
    p.add_argument("--db", default=None, type=writable_file,
                   help="the campaign database (default runs/campaigns/NAME.sqlite)")
    p.add_argument("--resume", action="store_true",
                   help="continue the campaign in --db: run only the cells it lacks")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="a running Dask scheduler (default: an embedded LocalCluster)")
    p.add_argument("--html", default=None, type=writable_file,
                   help="report: write the HTML page here")
    p.add_argument("--png", default=None, metavar="DIR", type=output_folder("--png"),
                   help="report: write the figures here")
    p.add_argument("--reruns", default=None, metavar="DIR", type=output_folder("--reruns"),
                   help="report: write the scenario files that rerun the failed runs with "
                        "fault plans here (default: PAGE-reruns/ beside --html, or "
                        "reruns/ in the --png folder)")
    p.add_argument("--json", action="store_true", help="print only the summary JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if args.spec == "report":
        return report(args)
    return run(args)


def run(args: argparse.Namespace) -> int:
    from hil.campaign.db import CampaignDB
    from hil.campaign.report import summarise
    from hil.campaign.runner import run_campaign, stderr_progress
    from hil.campaign.spec import load_campaign
    from hivemind.worldfile import WorldError

    try:
        spec = load_campaign(args.spec)
    except WorldError as exc:
        raise world_error(exc, args.spec) from None
    path = Path(args.db) if args.db else Path("runs") / "campaigns" / f"{spec.name}.sqlite"
    if path.exists() and not args.resume:
        raise CommandError(f"{path} exists; --resume to continue it, or --db for a new one")
    if not path.exists() and args.resume:
        raise CommandError(f"nothing to resume at {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fresh = not path.exists()
    try:
        with CampaignDB(path) as db:
            held = db.meta("spec")
            if held is not None and held != spec.text:
                raise CommandError(f"{path} holds another campaign (its file changed)")
            db.set_meta("spec", spec.text)
            db.set_meta("name", spec.name)
            progress = None if args.json else stderr_progress
            try:
                outcome = run_campaign(spec.cells, db, scheduler=args.scheduler,
                                       progress=progress)
            except KeyboardInterrupt as exc:
                how = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
                print(f"stopped ({how}): {len(db.done())} of {len(spec.cells)} runs are in "
                      f"{path}; --resume runs the rest", file=sys.stderr)
                return STOPPED_BY[how]
            summary = summarise(db.results())
    finally:
        if fresh and path.exists() and not _holds_results(path):
            path.unlink()  # nothing ran: leave no half-made database in the way
    summary["campaign"] = {"name": spec.name, "db": str(path), "cells": len(spec.cells),
                           "ran_now": outcome.ran, "already_done": outcome.skipped,
                           "workers": outcome.workers, "cores_per_run": outcome.cores_per_run,
                           "wall_s": round(outcome.wall_s, 1),
                           "runs_per_hour": round(3600 * outcome.ran / outcome.wall_s, 1)
                           if outcome.wall_s else None}
    print(json.dumps(summary, indent=None if args.json else 2))
    if not args.json:
        print(f"campaign {spec.name}: {summary['successes']}/{summary['runs']} succeeded; "
              f"'hil campaign report {path} --html report.html' for the report",
              file=sys.stderr)
    return 0


def _holds_results(path: Path) -> bool:
    from hil.campaign.db import CampaignDB

    with CampaignDB(path) as db:
        return bool(db.done())


def report(args: argparse.Namespace) -> int:
    from hil.campaign.db import open_existing
    from hil.campaign.report import figures, html_page, summarise, with_reruns

    if not args.database:
        raise CommandError("report: which database? hil campaign report DB [--html F]")
    try:
        db = open_existing(args.database)
    except (FileNotFoundError, ValueError) as exc:
        raise CommandError(f"report: {exc}") from None
    reruns = _reruns_folder(args)
    with db:
        name = db.meta("name") or Path(args.database).stem
        results = with_reruns(db.rows(), reruns) if reruns else db.results()
    with tempfile.TemporaryDirectory(prefix="hil-report-") as scratch:
        folder = Path(args.png) if args.png else Path(scratch)  # the page embeds them
        pngs = figures(results, folder) if args.png or args.html else []
        if args.html:
            Path(args.html).write_text(html_page(name, results, pngs))
            print(f"wrote {args.html}", file=sys.stderr)
        if args.png:
            print(f"wrote {', '.join(str(p) for p in pngs)}", file=sys.stderr)
    if reruns and reruns.is_dir():
        print(f"wrote the rerun scenarios in {reruns}", file=sys.stderr)
    print(json.dumps(summarise(results), indent=None if args.json else 2))
    return 0


def _reruns_folder(args: argparse.Namespace) -> Path | None:
    """Where the rerun scenarios go: --reruns, else beside the page or the figures."""
    if args.reruns:
        return Path(args.reruns)
    if args.html:
        return Path(args.html).with_name(Path(args.html).stem + "-reruns")
    return Path(args.png) / "reruns" if args.png else None

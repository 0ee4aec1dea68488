"""Running the cells a campaign still lacks, on Dask.

With no scheduler the runner starts an embedded ``LocalCluster`` sized to this machine:
workers = cores / the cores one run needs, rounded, measured -- from the runs this database already
holds, or by running the first missing cell alone first (a testbed run in lockstep keeps
its robots and its world busy; on two cores one run may need both). With ``--scheduler
tcp://HOST:8786`` it uses the cluster there (``dask scheduler``, ``dask worker``). Each
cell is one Dask task running ``hil.campaign.cell.execute`` with one thread a worker; a
task whose worker dies is run again elsewhere by the scheduler; a result is written to the
database the moment it arrives, so an interrupted campaign loses only the runs in flight.
"""

from __future__ import annotations

import hashlib
import logging
import os
import signal
import statistics
import sys
import threading
import time
import uuid
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hil.campaign.cell import Cell, execute
from hil.campaign.db import CampaignDB
from hivemind.command_line import CommandError, interrupts_deferred

Progress = Callable[[str], None]


class SchedulerUnreachable(CommandError):
    pass


@dataclass
class Outcome:
    ran: int
    skipped: int
    failed: int
    wall_s: float
    workers: int
    dashboard: str | None
    cores_per_run: float | None


def cores_per_run(db: CampaignDB) -> float | None:
    """The median cores a finished run of this campaign used (CPU s / wall s), if any."""
    used = [float(r["cores_used"]) for r in db.results() if r.get("cores_used")]
    return statistics.median(used) if used else None


def embedded_workers(cores_needed: float) -> int:
    """Workers for this machine: its cores over what one run needs, to the nearest whole
    number. (A run that needs 1.15 of 2 cores leaves 0.85 idle alone; two of them share the
    2 cores, 15 % short each, and finish 1.7 times as many runs an hour.)"""
    return max(1, round((os.cpu_count() or 1) / max(cores_needed, 0.1)))


def run_campaign(cells: list[Cell], db: CampaignDB, *, scheduler: str | None = None,
                 progress: Progress | None = None) -> Outcome:
    say = progress or (lambda line: None)
    done = db.done()
    todo = [c for c in cells if c.key not in done]
    skipped = len(cells) - len(todo)
    t0 = time.monotonic()
    tally = Tally(len(todo), say)
    if skipped:
        say(f"campaign: {skipped} of {len(cells)} runs already in {db.path}; {len(todo)} to go")
    if not todo:
        return Outcome(0, skipped, 0, 0.0, 0, None, cores_per_run(db))
    measured = cores_per_run(db)
    if scheduler is None and measured is None:  # measure one run alone first
        say("campaign: measuring what one run needs (the first run, alone) ...")
        first = todo.pop(0)
        tally.record(db, first, execute(first.as_json()))
        measured = cores_per_run(db)
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = client = None
    try:
        if scheduler is None:
            # No more workers than runs to go: an idle one only slows the start and the close.
            workers = min(embedded_workers(measured or 1.0), len(todo))
            with interrupts_deferred():  # Ctrl-C while workers spawn: once it can close
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address="127.0.0.1:0",
                                       host="127.0.0.1", preload=[__name__])
                client = Client(cluster)
        else:
            client = _connect(scheduler)
        workers = len(client.scheduler_info()["workers"])
        say(f"campaign: {len(todo)} runs on {workers} worker(s)"
            + (f" (one run needs {measured:.2f} cores of {os.cpu_count()})"
               if measured else "") + f"; Dask dashboard: {client.dashboard_link}")
        token = uuid.uuid4().hex[:8]
        by_key = {}
        for cell in todo:
            key = f"hil-cell-{hashlib.sha1(cell.key.encode()).hexdigest()[:12]}-{token}"
            by_key[key] = cell
        with interrupts_deferred():  # a stop inside submit leaves a half-made Future
            futures = [client.submit(execute, cell.as_json(), key=key, pure=False)
                       for key, cell in by_key.items()]
        try:
            for future in as_completed(futures):
                cell = by_key[future.key]
                try:
                    result = future.result()
                except Exception as exc:  # noqa: BLE001 - lost again and again: record it
                    result = {"outcome": "error", "success": False,
                              "error": f"{type(exc).__name__}: {exc}", "seed": cell.seed}
                tally.record(db, cell, result)
        except BaseException:
            client.cancel(futures)
            raise
        outcome = Outcome(tally.ran, skipped, tally.failed, time.monotonic() - t0, workers,
                          client.dashboard_link, measured)
    except BaseException:
        _quiet_dask()  # stopped: what Dask says of the tasks it closes is not news
        raise
    finally:
        with interrupts_deferred():  # a second Ctrl-C must not cut the closing in half
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
    return outcome


def dask_setup(worker: Any) -> None:
    """In each embedded worker's process, as it starts (a Dask preload): Ctrl-C at the
    terminal reaches the whole process group, but the campaign decides when its workers
    stop (it cancels their tasks and closes the cluster); a worker of its own would die
    with a traceback of Dask's."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A cell's task is cancelled only when the campaign stops, which it says itself.
    logging.getLogger("distributed.worker.state_machine").setLevel(logging.ERROR)


def _quiet_dask() -> None:
    """Silence Dask's own logging and warnings in this process from now on: a campaign
    stopped by Ctrl-C or SIGTERM says so in one line, not in Dask's words about the tasks
    and workers it cancels."""
    for name in ("distributed", "tornado", "asyncio", "bokeh"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    for name in list(logging.root.manager.loggerDict):
        if name.startswith(("distributed.", "tornado.", "bokeh.")):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    warnings.filterwarnings("ignore")
    sys.unraisablehook = _unraisable_unless_dask


def _unraisable_unless_dask(unraisable: Any) -> None:
    """What a Dask object cut off by the stop says as it is collected is not news either;
    anything else is still printed."""
    if not getattr(unraisable.object, "__module__", "").startswith("distributed"):
        sys.__unraisablehook__(unraisable)


def _connect(address: str) -> Any:
    from dask.distributed import Client

    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(f"cannot reach the Dask scheduler at {address}: {exc}") \
            from None


class Tally:
    """Counts and the progress line: runs done, failed, and the time left."""

    def __init__(self, total: int, say: Progress) -> None:
        self.total, self.say = total, say
        self.ran = self.failed = 0
        self.t0 = time.monotonic()

    def record(self, db: CampaignDB, cell: Cell, result: dict[str, Any]) -> None:
        if not db.add(cell.key, cell.as_json(), result):
            return  # a late duplicate: the first result stands
        self.ran += 1
        self.failed += not result.get("success")
        elapsed = time.monotonic() - self.t0
        left = elapsed / self.ran * (self.total - self.ran)
        width = 30
        filled = round(width * self.ran / max(self.total, 1))
        self.say(f"[{'#' * filled}{'.' * (width - filled)}] {self.ran}/{self.total} done, "
                 f"{self.failed} failed, about {left / 60:.1f} min left -- {cell.key}: "
                 f"{result.get('outcome')}")


def stderr_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def bench_results(cells: list[Cell], db: CampaignDB, *, scheduler: str | None,
                  quiet: bool) -> list[dict[str, Any]]:
    """A bench's runs through the campaign runner; their results in seed order."""
    run_campaign(cells, db, scheduler=scheduler, progress=None if quiet else stderr_progress)
    return sorted(db.results(), key=lambda r: int(r.get("seed", 0)))

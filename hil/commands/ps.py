"""``hil ps``: the live runs and where their devices are."""

from __future__ import annotations

import argparse
from typing import Any


def register(subparsers: Any) -> None:
    ps = subparsers.add_parser("ps", help="list running testbed runs and their robots",
                               description="List live runs (under --runs) with their devices.")
    ps.add_argument("--runs", default=None, help="folder of run directories (default runs/)")
    ps.set_defaults(func=ps_main)


def ps_main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hil.run.run_dir import live_runs, sweep_cut_off

    root = Path(args.runs) if args.runs else None
    for cut in sweep_cut_off(root):
        print(f"{cut.path}  cut off: its testbed was killed before the run ended (tidied)")
    runs = live_runs(root)
    if not runs:
        print("no live runs")
        return 0
    for run in runs:
        devices = run.devices()
        print(f"{run.path}  (testbed pid {devices.get('testbed_pid')}, world {devices['world']}, "
              f"speed {devices['speed'] or 'max'})")
        for rid, dev in devices["robots"].items():
            print(f"  robot {rid}: base {dev['base']}  camera {dev['camera_http']}")
    return 0

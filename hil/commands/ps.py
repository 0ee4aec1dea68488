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

    from hil.run.options import speed_text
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
        kind = devices.get("kind", "testbed")
        print(f"{run.path}  ({kind} pid {devices.get('testbed_pid')}, world {devices['world']}, "
              f"speed {speed_text(devices['speed'])})")
        counters = run.counters() or {}
        for rid, dev in devices["robots"].items():
            print(f"  robot {rid}: base {dev['base']}  camera {dev['camera_http']}")
            if rid in counters.get("robots", {}):
                print(f"    counters: {_counters_line(counters['robots'][rid])}")
        if "serve" in counters:
            serve = counters["serve"]
            print(f"  served {serve['wall_s']:.1f} s, sim time {serve['sim_s']:.1f} s, lost to "
                  f"load {serve['lost_s']:.2f} s ({serve['resyncs']} jumps, "
                  f"{serve['late_steps']} late steps)")
    return 0


def _counters_line(counters: dict[str, int]) -> str:
    """The counters a driver's author looks at first, then any other that is not zero."""
    first = ("frames_ok", "bad_checksum", "resyncs", "watchdog_stops")
    shown = [f"{k} {counters[k]}" for k in first if k in counters]
    shown += [f"{k} {v}" for k, v in counters.items() if k not in first and v]
    return ", ".join(shown)

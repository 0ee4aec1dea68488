"""``hivemind bench``: micro-benchmarks of robot-side components.

Each benchmark lives with the code it measures, in a module that exposes
``register(bench_subparsers)``; list it in ``BENCH_MODULES`` to add it. A
benchmark prints a human summary, or with ``--json`` one JSON object that
includes the conditions it ran under (``conditions()``), so numbers can be
compared honestly.
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
from typing import Any

BENCH_MODULES: list[str] = [
    "hivemind.roles.bench",
]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "bench",
        help="micro-benchmarks (rule networks, ...)",
        description="Micro-benchmarks of robot-side components; --json for machine output.",
    )
    bench_sub = p.add_subparsers(dest="bench", metavar="BENCHMARK")
    for name in BENCH_MODULES:
        importlib.import_module(name).register(bench_sub)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def conditions() -> dict[str, object]:
    """Where a number was measured: interpreter, machine, load."""
    try:
        load1, load5, _ = os.getloadavg()
    except OSError:
        load1 = load5 = -1.0
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "machine": platform.machine(),
        "processor": _cpu_model(),
        "cpus": os.cpu_count(),
        "loadavg_1m": round(load1, 2),
        "loadavg_5m": round(load5, 2),
        "platform": sys.platform,
    }


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"

"""Benchmarks, for ``hivemind bench`` and ``hil bench`` alike: one registry, the conditions a
figure was measured under, and one way to summarise a distribution.

Each benchmark lives with the code it measures, in a module that exposes
``register(bench_subparsers)``; a program lists its modules (``BENCH_MODULES`` here for the
robot side, ``hil.commands.bench`` for the testbed). A benchmark prints a human summary, or
with ``--json`` one JSON object that includes ``conditions()``, so numbers can be compared
honestly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import sys
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from hivemind.exit_codes import ExitCode

BENCH_MODULES: list[str] = [
    "hivemind.roles.bench",
]


def add_bench_command(subparsers: Any, modules: Sequence[str], *, help: str,
                      description: str) -> argparse.ArgumentParser:
    """The ``bench`` subcommand with one sub-subcommand per benchmark module."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "bench", help=help, description=description)
    benches = parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    for name in modules:
        importlib.import_module(name).register(benches)
    parser.set_defaults(func=lambda args: _no_bench(parser))
    return parser


def _no_bench(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return ExitCode.BAD_INPUT


def register(subparsers: Any) -> None:
    add_bench_command(subparsers, BENCH_MODULES, help="micro-benchmarks (rule networks, ...)",
                      description="Micro-benchmarks of robot-side components; --json for "
                                  "machine output.")


def conditions(**what: Any) -> dict[str, Any]:
    """Where a number was measured: ``what`` the benchmark ran (its own settings), then the
    interpreter, the machine and its load."""
    try:
        load1, load5, _ = os.getloadavg()
    except OSError:
        load1 = load5 = -1.0
    return {
        **what,
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "machine": platform.machine(),
        "processor": _cpu_model(),
        "cpus": os.cpu_count(),
        "loadavg_1m": round(load1, 2),
        "loadavg_5m": round(load5, 2),
        "platform": sys.platform,
        "host": platform.node(),
    }


def percentiles(values: Iterable[float], quantiles: Sequence[int] = (50, 90), *,
                digits: int = 3) -> dict[str, float]:
    """``median`` (for 50), ``pQ`` for each other quantile (numpy's linear interpolation) and
    ``max`` of ``values``, which must not be empty."""
    data = np.asarray(list(values), dtype=np.float64)
    if data.size == 0:
        raise ValueError("percentiles of no values")
    out = {("median" if q == 50 else f"p{q}"): round(float(np.percentile(data, q)), digits)
           for q in quantiles}
    out["max"] = round(float(data.max()), digits)
    return out


def distribution(values: Iterable[float], *, digits: int = 3,
                 quantiles: Sequence[int] = (50, 90)) -> dict[str, float | None]:
    """``n`` and ``percentiles`` of ``values``, each figure None when there are none (a
    benchmark whose runs all failed still reports)."""
    data = list(values)
    if not data:
        keys = ["median" if q == 50 else f"p{q}" for q in quantiles]
        return {"n": 0, **dict.fromkeys([*keys, "max"])}
    return {"n": len(data), **percentiles(data, quantiles, digits=digits)}


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"

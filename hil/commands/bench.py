"""``hil bench``: benchmarks that print JSON (figures and the conditions they ran under).

Each benchmark lives in its own module listed in ``BENCH_MODULES`` and exposes
``register(subparsers)``.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

BENCH_MODULES = [
    "hil.bench.sim",
    "hil.bench.team",
    "hil.bench.faults",
    "hil.bench.broadcast",
    "hil.bench.peer",
    "hil.bench.base_latency",
    "hil.bench.perception",
    "hil.bench.tasks",
]


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="run a benchmark and print its JSON",
        description="Benchmarks. Each prints one JSON object with its conditions and results.",
    )
    benches = parser.add_subparsers(dest="bench", metavar="BENCH")
    for name in BENCH_MODULES:
        importlib.import_module(name).register(benches)
    parser.set_defaults(func=lambda args: _no_bench(parser))


def _no_bench(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2

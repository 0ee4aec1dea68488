"""``hil bench``: benchmarks that print JSON (figures and the conditions they ran under).

Each benchmark is a module of ``hil.bench`` listed here, exposing ``register(subparsers)``;
the registry itself is ``hivemind.benchmarks`` (the robot side's benchmarks use it too).
"""

from __future__ import annotations

from typing import Any

from hivemind.benchmarks import add_bench_command

BENCH_MODULES = [
    "hil.bench.sim",
    "hil.bench.team",
    "hil.bench.faults",
    "hil.bench.broadcast",
    "hil.bench.peer",
    "hil.bench.base_latency",
    "hil.bench.perception",
    "hil.bench.tasks",
    "hil.bench.crier_plan",
]


def register(subparsers: Any) -> None:
    add_bench_command(subparsers, BENCH_MODULES, help="run a benchmark and print its JSON",
                      description="Benchmarks. Each prints one JSON object with its conditions "
                                  "and results.")

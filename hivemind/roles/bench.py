"""``hivemind bench rules``: the cost of one full update of a rule network.

Seed 4.3.2: "1000 Horn clauses of 5 conjuncts each can be completely updated
at 100Hz using less than 1% of a current CPU", i.e. at most 100 us per update.
The benchmark compiles a random (seeded) rule set of that shape
(``hivemind.roles.testing.random_program``), feeds it random input rolesets,
and times ``CompiledRules.step`` over many updates, several repeats, on
hivemind's wall clock. It reports the median repeat as ``us_per_update``
(and the best, and all of them), the share of one core that rate takes at
100 Hz, and the conditions: machine, load, rule-set parameters.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
from typing import Any

from ..command_line import count, for_people, number
from ..drivers.clock import WallClock
from ._compiler import compile_rules
from .testing import RandomRules, random_inputs, random_program


def measure(
    spec: RandomRules,
    *,
    density: float = 0.5,
    updates: int = 2000,
    repeats: int = 7,
    factor: bool = True,
) -> dict[str, Any]:
    clock = WallClock()
    t0 = clock.now()
    program = random_program(spec)
    net = compile_rules(program, factor=factor)
    compile_s = clock.now() - t0
    rng = random.Random(spec.seed + 1)
    n_vectors = 64
    vectors = [tuple(random_inputs(len(net.input_names), rng, density)) for _ in range(n_vectors)]
    step = net.step
    for v in vectors:  # warm up
        step(v)
    runs: list[float] = []
    for _ in range(repeats):
        start = clock.now()
        for k in range(updates):
            step(vectors[k % n_vectors])
        runs.append((clock.now() - start) / updates * 1e6)
    median = statistics.median(runs)
    return {
        "clauses": spec.clauses,
        "conjuncts": spec.conjuncts,
        "us_per_update": round(median, 2),
        "us_per_update_best": round(min(runs), 2),
        "us_per_update_runs": [round(r, 2) for r in runs],
        "cpu_share_at_100hz": round(median * 100 / 1e6, 5),
        "target_us": 100.0,
        "stretch_us": 25.0,
        "updates_per_repeat": updates,
        "repeats": repeats,
        "input_density": density,
        "inputs": len(net.input_names),
        "derived_predicates": len(net.ruleset.derived),
        "delayed_references": len(net.ruleset.delayed),
        "emitted_operations": net.code.operations,  # in the code; short-circuits skip most
        "ops_saved_by_factoring": net.saved_by_factoring,
        "compile_seconds": round(compile_s, 4),
        "rule_set": spec.as_dict(),
        "timer": "hivemind.drivers.clock.WallClock (monotonic)",
        "measures": "CompiledRules.step(tuple of input rolesets), outputs kept for unit delays",
    }


def run(args: argparse.Namespace) -> int:
    from ..benchmarks import conditions

    spec = RandomRules(
        clauses=args.clauses,
        conjuncts=args.conjuncts,
        inputs=args.inputs,
        clauses_per_head=args.clauses_per_head,
        negation=args.negation,
        recursion=args.recursion,
        seed=args.seed,
    )
    result = measure(
        spec,
        density=args.density,
        updates=args.updates,
        repeats=args.repeats,
        factor=not args.no_factor,
    )
    result["conditions"] = conditions()
    if args.json:
        print(json.dumps(result))
    else:
        verdict = "meets" if result["us_per_update"] <= 100 else "misses"
        print(
            f"{spec.clauses} clauses x {spec.conjuncts} conjuncts: "
            f"{result['us_per_update']} us/update median "
            f"(best {result['us_per_update_best']}), "
            f"{result['cpu_share_at_100hz'] * 100:.2f}% of a core at 100 Hz; "
            f"{verdict} the 100 us target"
        )
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "rules",
        help="full-update cost of a random compiled rule network",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--clauses", type=count(1, 10_000_000, "--clauses"), default=1000,
                   help="clauses (default 1000)")
    p.add_argument("--conjuncts", type=count(1, 1000, "--conjuncts"), default=5,
                   help="literals per clause (default 5)")
    p.add_argument("--inputs", type=count(1, 10_000_000, "--inputs"), default=100,
                   help="input predicates (default 100)")
    p.add_argument(
        "--clauses-per-head", type=count(1, 1000, "--clauses-per-head"), default=2,
        help="clauses per derived predicate (default 2)"
    )
    p.add_argument("--negation", type=number("--negation", lo=0, hi=1), default=0.2,
                   help="P(literal negated) (0.2)")
    p.add_argument("--recursion", type=number("--recursion", lo=0, hi=1), default=0.01,
                   help="P(literal closes a cycle) (0.01)")
    p.add_argument("--density", type=number("--density", lo=0, hi=1), default=0.5,
                   help="P(input bit set) (0.5)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--updates", type=count(1, 100_000_000, "--updates"), default=2000,
                   help="updates per repeat (2000)")
    p.add_argument("--repeats", type=count(1, 1000, "--repeats"), default=7,
                   help="repeats; the median is reported (7)")
    p.add_argument("--no-factor", action="store_true", help="skip shared-conjunction factoring")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)

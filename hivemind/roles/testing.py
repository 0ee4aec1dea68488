"""Random rule programs and inputs, for the benchmark and for tests.

``random_program`` builds the benchmark's rule sets: ``clauses`` clauses of
``conjuncts`` literals each over the lane variable ``X``, defining
``clauses // clauses_per_head`` derived predicates from ``inputs`` sensor
predicates. A body literal names an input or an earlier derived predicate
(so most of the network is feed-forward), is negated with probability
``negation``, and with probability ``recursion`` names a derived predicate
that is not earlier (a cycle, cut by a unit delay). Everything is drawn from
``random.Random(seed)``.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from ._roles import FULL
from ._syntax import And, Atom, Clause, Declaration, Formula, Head, Not, Program, Var


@dataclass(frozen=True)
class RandomRules:
    clauses: int = 1000
    conjuncts: int = 5
    inputs: int = 100
    clauses_per_head: int = 2
    negation: float = 0.2
    recursion: float = 0.01
    seed: int = 1

    def as_dict(self) -> dict[str, object]:
        return {
            "inputs": self.inputs,
            "clauses_per_head": self.clauses_per_head,
            "negation": self.negation,
            "recursion": self.recursion,
            "seed": self.seed,
        }


def random_program(spec: RandomRules) -> Program:
    rng = random.Random(spec.seed)
    x = Var("X")
    n_derived = max(1, spec.clauses // max(1, spec.clauses_per_head))
    input_names = [f"in{k}" for k in range(spec.inputs)]
    derived = [f"d{k}" for k in range(n_derived)]
    heads = [k % n_derived for k in range(spec.clauses)]
    heads.sort()
    stmts: list[Declaration | Clause] = [Declaration("input", n, 1) for n in input_names]
    for h in heads:
        earlier = input_names + derived[:h]
        later = derived[h:]
        k = min(spec.conjuncts, len(earlier) + len(later))
        chosen: list[str] = []
        while len(chosen) < k:
            if later and rng.random() < spec.recursion:
                name = rng.choice(later)
            else:
                name = rng.choice(earlier)
            if name not in chosen:
                chosen.append(name)
        parts: list[Formula] = []
        for name in chosen:
            atom = Atom(name, x)
            parts.append(Not(atom) if rng.random() < spec.negation else atom)
        body: Formula = parts[0] if len(parts) == 1 else And(tuple(parts))
        stmts.append(Clause((Head(derived[h], (x,)),), body))
    return Program(tuple(stmts), f"random-{spec.seed}")


def random_inputs(n: int, rng: random.Random, density: float = 0.5) -> list[int]:
    """``n`` rolesets, each role's bit set with probability ``density``."""
    if density == 0.5:
        return [rng.getrandbits(32) for _ in range(n)]
    out = []
    for _ in range(n):
        v = 0
        for b in range(32):
            if rng.random() < density:
                v |= 1 << b
        out.append(v & FULL)
    return out

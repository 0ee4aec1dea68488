"""The reference semantics: a slow, obvious interpreter of a ``RuleSet``.

It evaluates rules one role at a time with Python booleans, enumerates the
values of existential variables over all 32 roles, and finds a predicate's
value by asking for it (memoized recursion), not by the compiler's schedule.
It shares with the compiler only ``RuleSet``: which references are delayed.
Tests check the compiled networks against it.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

from ._analysis import NormRule, RuleSet, formula_vars
from ._roles import FULL, ROLE_COUNT
from ._syntax import And, Atom, Formula, Not, Or, Truth, Var


class Interpreter:
    """Evaluates a rule set cycle by cycle, keeping the previous outputs."""

    def __init__(self, ruleset: RuleSet) -> None:
        self.ruleset = ruleset
        self.prev: dict[str, int] = {name: 0 for name in ruleset.outputs}

    def reset(self) -> None:
        self.prev = {name: 0 for name in self.ruleset.outputs}

    def update(self, inputs: Mapping[str, int]) -> dict[str, int]:
        rs = self.ruleset
        unknown = set(inputs) - set(rs.inputs)
        if unknown:
            raise KeyError(f"not inputs of this rule set: {sorted(unknown)}")
        memo: dict[str, int] = {}

        def value(reader: str | None, name: str) -> int:
            if name not in rs.rules:  # an input
                return inputs.get(name, 0) & FULL
            if reader is not None and rs.is_delayed(reader, name):
                return self.prev[name]
            if name not in memo:
                memo[name] = evaluate(name)
            return memo[name]

        def holds(reader: str, f: Formula, env: dict[str, int]) -> bool:
            if isinstance(f, Truth):
                return f.value
            if isinstance(f, Not):
                return not holds(reader, f.body, env)
            if isinstance(f, And):
                return all(holds(reader, p, env) for p in f.parts)
            if isinstance(f, Or):
                return any(holds(reader, p, env) for p in f.parts)
            assert isinstance(f, Atom)
            v = value(reader, f.pred)
            if f.arg is None:
                return v != 0
            r = env[f.arg.name] if isinstance(f.arg, Var) else f.arg.role.value
            return bool(v >> r & 1)

        def body_holds(rule: NormRule, env: dict[str, int]) -> bool:
            extra = sorted(formula_vars(rule.body) - set(env))
            for values in itertools.product(range(ROLE_COUNT), repeat=len(extra)):
                full_env = dict(env)
                full_env.update(zip(extra, values, strict=True))
                if holds(rule.target, rule.body, full_env):
                    return True
            return False

        def evaluate(target: str) -> int:
            mask = 0
            for rule in rs.rules[target]:
                if rule.lane is not None:
                    for r in range(ROLE_COUNT):
                        if body_holds(rule, {rule.lane: r}):
                            mask |= 1 << r
                elif rule.role is not None:
                    if body_holds(rule, {}):
                        mask |= 1 << rule.role.value
                elif body_holds(rule, {}):
                    mask = FULL
            return mask

        out = {name: value(None, name) for name in rs.derived}
        for action in rs.actions:
            out[action.key] = evaluate(action.key)
        self.prev = out
        return dict(out)


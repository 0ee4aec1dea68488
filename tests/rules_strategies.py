"""Hypothesis strategies for rule programs (shared by the rules tests)."""

from __future__ import annotations

from hypothesis import strategies as st

from hivemind.roles import (
    FULL,
    And,
    Atom,
    Clause,
    Declaration,
    Formula,
    Head,
    Not,
    Or,
    Program,
    Role,
    RoleConst,
    Truth,
    Var,
)

UNARY_INPUTS = ["a", "b", "c"]
PROP_INPUTS = ["flag"]
UNARY_DERIVED = ["p", "q", "r"]
PROP_DERIVED = ["alarm"]
ROLES = [Role.AGENT, Role.OBJECT, Role.OTHER, Role.INTRUDER]
X, Y = Var("X"), Var("Y")


@st.composite
def formulas(draw: st.DrawFn, depth: int = 3) -> Formula:
    if depth == 0 or draw(st.integers(0, 2)) == 0:
        kind = draw(st.sampled_from(["unary", "unary", "prop", "truth"]))
        if kind == "truth":
            return Truth(draw(st.booleans()))
        if kind == "prop":
            return Atom(draw(st.sampled_from(PROP_INPUTS + PROP_DERIVED)))
        name = draw(st.sampled_from(UNARY_INPUTS + UNARY_DERIVED))
        arg = draw(st.sampled_from([X, X, Y, *(RoleConst(r) for r in ROLES)]))
        return Atom(name, arg)
    op = draw(st.sampled_from(["and", "or", "not"]))
    if op == "not":
        return Not(draw(formulas(depth - 1)))
    parts = tuple(draw(st.lists(formulas(depth - 1), min_size=2, max_size=3)))
    return And(parts) if op == "and" else Or(parts)


def _vars(f: Formula) -> set[str]:
    if isinstance(f, Atom):
        return {f.arg.name} if isinstance(f.arg, Var) else set()
    if isinstance(f, Not):
        return _vars(f.body)
    if isinstance(f, And | Or):
        return set().union(*(_vars(p) for p in f.parts))
    return set()


@st.composite
def programs(draw: st.DrawFn) -> Program:
    stmts: list[Clause | Declaration] = [
        Declaration("action", "goto", 1),
        Declaration("action", "speak", 0),
    ]
    for _ in range(draw(st.integers(1, 7))):
        body = draw(formulas())
        lane_vars = sorted(_vars(body))
        heads: list[Head] = []
        for _ in range(draw(st.integers(1, 2))):
            kind = draw(st.sampled_from(["unary", "role", "prop", "goto", "speak", "bind"]))
            var = draw(st.sampled_from(lane_vars)) if lane_vars else None
            role_arg = RoleConst(draw(st.sampled_from(ROLES)))
            if kind == "unary":
                arg = Var(var) if var is not None else role_arg
                heads.append(Head(draw(st.sampled_from(UNARY_DERIVED)), (arg,)))
            elif kind == "role":
                heads.append(Head(draw(st.sampled_from(UNARY_DERIVED)), (role_arg,)))
            elif kind == "prop":
                heads.append(Head(draw(st.sampled_from(PROP_DERIVED))))
            elif kind == "goto":
                heads.append(Head("goto", (Var(var) if var is not None else role_arg,)))
            elif kind == "speak":
                heads.append(Head("speak"))
            else:
                heads.append(Head("bind", (role_arg, Var(var) if var is not None else role_arg)))
        stmts.append(Clause(tuple(heads), body))
    return Program(tuple(stmts), "<hypothesis>")


def _inputs(draw: st.DrawFn) -> dict[str, int]:
    values = {n: draw(st.integers(0, FULL)) for n in UNARY_INPUTS}
    for n in PROP_INPUTS:
        values[n] = FULL if draw(st.booleans()) else 0
    return values


@st.composite
def input_sequences(draw: st.DrawFn) -> list[dict[str, int]]:
    return [_inputs(draw) for _ in range(draw(st.integers(1, 4)))]

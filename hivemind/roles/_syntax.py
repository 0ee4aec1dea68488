"""The syntax tree of rule programs, and the Python API that builds it.

The text parser (``_parser``) and Python code produce the same trees::

    X = Var("X")
    see, near, can_grab = Pred("see"), Pred("near"), Pred("can_grab")
    goto = Action("goto")
    program = Program.of(
        rule(can_grab(X), see(X) & near(X)),
        rule(goto(X), can_grab(X) & ~near(Role.SELF)),
    )

Formulas combine with ``&`` (and), ``|`` (or) and ``~`` (not). Positions are
kept for error messages but take no part in equality, so a tree printed with
``format_program`` and parsed again compares equal to the original.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

from ._roles import Role, RoleLike, role


@dataclass(frozen=True)
class SourcePosition:
    """1-based line and column in a source text."""

    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.line}:{self.col}"


# -- terms ------------------------------------------------------------------
@dataclass(frozen=True)
class Var:
    """A variable: ranges over the 32 roles."""

    name: str
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class RoleConst:
    """A role named in a rule (``near(self)``)."""

    role: Role
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Call:
    """A function call in an action's arguments (``bind(destination, f())``).

    The rule network does not evaluate it; it is part of the action's identity
    and the runtime calls it when the action fires.
    """

    name: str
    args: tuple[Term, ...] = ()
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


Term = Union[Var, RoleConst, Call]  # noqa: UP007 - runtime alias used in isinstance-free code
AtomArg = Union[Var, RoleConst, None]  # noqa: UP007


def _as_term(x: Term | RoleLike) -> Term:
    if isinstance(x, Var | RoleConst | Call):
        return x
    return RoleConst(role(x))


def _as_atom_arg(x: Var | RoleConst | RoleLike | None) -> AtomArg:
    if x is None or isinstance(x, Var | RoleConst):
        return x
    return RoleConst(role(x))


# -- formulas ---------------------------------------------------------------
class _Ops:
    """``&``, ``|`` and ``~`` on formulas."""

    def __and__(self, other: Formula) -> And:
        return And((self, other))  # type: ignore[arg-type]

    def __or__(self, other: Formula) -> Or:
        return Or((self, other))  # type: ignore[arg-type]

    def __invert__(self) -> Not:
        return Not(self)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Atom(_Ops):
    """``pred(X)``, ``pred(role)`` or the proposition ``pred()``."""

    pred: str
    arg: AtomArg = None
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Not(_Ops):
    body: Formula
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class And(_Ops):
    parts: tuple[Formula, ...]
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Or(_Ops):
    parts: tuple[Formula, ...]
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Truth(_Ops):
    """``true`` or ``false``."""

    value: bool
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


Formula = Union[Atom, Not, And, Or, Truth]  # noqa: UP007
TRUE = Truth(True)
FALSE = Truth(False)


# -- clauses and programs ---------------------------------------------------
@dataclass(frozen=True)
class Head:
    """A clause head: a predicate (``can_grab(X)``) or an action (``goto(X)``).

    Which one is decided by the program's ``action`` declarations (``bind`` is
    always an action).
    """

    name: str
    args: tuple[Term, ...] = ()
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Clause:
    """``head, head, ... :- body.``: each head holds wherever the body does."""

    heads: tuple[Head, ...]
    body: Formula = TRUE
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


DeclKind = Literal["input", "action"]


@dataclass(frozen=True)
class Declaration:
    """``input see/1.`` or ``action goto/1.``"""

    kind: DeclKind
    name: str
    arity: int
    pos: SourcePosition | None = field(default=None, compare=False, repr=False)


Statement = Union[Clause, Declaration]  # noqa: UP007


@dataclass(frozen=True)
class Program:
    statements: tuple[Statement, ...]
    source: str = field(default="<rules>", compare=False)

    @classmethod
    def of(cls, *statements: Statement, source: str = "<python>") -> Program:
        return cls(tuple(statements), source)

    @property
    def clauses(self) -> tuple[Clause, ...]:
        return tuple(s for s in self.statements if isinstance(s, Clause))

    @property
    def declarations(self) -> tuple[Declaration, ...]:
        return tuple(s for s in self.statements if isinstance(s, Declaration))


# -- Python API ---------------------------------------------------------------
@dataclass(frozen=True)
class Pred:
    """A predicate name; calling it makes an atom or a head: ``see(X)``."""

    name: str

    def __call__(self, arg: Var | RoleConst | RoleLike | None = None) -> Atom:
        return Atom(self.name, _as_atom_arg(arg))

    def head(self, arg: Var | RoleConst | RoleLike | None = None) -> Head:
        a = _as_atom_arg(arg)
        return Head(self.name, () if a is None else (a,))


@dataclass(frozen=True)
class Action:
    """An action name; calling it makes a head: ``goto(X)``, ``speak()``."""

    name: str

    def __call__(self, *args: Term | RoleLike) -> Head:
        return Head(self.name, tuple(_as_term(a) for a in args))

    def declaration(self, arity: int) -> Declaration:
        return Declaration("action", self.name, arity)


def call(name: str, *args: Term | RoleLike) -> Call:
    return Call(name, tuple(_as_term(a) for a in args))


def rule(heads: Head | Atom | tuple[Head | Atom, ...], body: Formula = TRUE) -> Clause:
    """A clause; a head may be written as an atom (``can_grab(X)``)."""
    hs = heads if isinstance(heads, tuple) else (heads,)
    out: list[Head] = []
    for h in hs:
        if isinstance(h, Atom):
            out.append(Head(h.pred, () if h.arg is None else (h.arg,)))
        else:
            out.append(h)
    return Clause(tuple(out), body)


def declare(kind: DeclKind, name: str, arity: int) -> Declaration:
    return Declaration(kind, name, arity)


# -- printing -------------------------------------------------------------------
def format_term(t: Term) -> str:
    if isinstance(t, Var):
        return t.name
    if isinstance(t, RoleConst):
        return t.role.label
    return f"{t.name}({', '.join(format_term(a) for a in t.args)})"


def format_formula(f: Formula, _prec: int = 0) -> str:
    """Text that parses back to ``f`` (precedence: or < and < not)."""
    if isinstance(f, Atom):
        return f"{f.pred}({'' if f.arg is None else format_term(f.arg)})"
    if isinstance(f, Truth):
        return "true" if f.value else "false"
    if isinstance(f, Not):
        return "not " + format_formula(f.body, 3)
    if isinstance(f, And):
        if not f.parts:
            return "true"
        text = ", ".join(format_formula(p, 2) for p in f.parts)
        return f"({text})" if _prec > 1 or len(f.parts) == 1 else text
    if not f.parts:
        return "false"
    text = "; ".join(format_formula(p, 1) for p in f.parts)
    return f"({text})" if _prec > 0 or len(f.parts) == 1 else text


def format_head(h: Head) -> str:
    return f"{h.name}({', '.join(format_term(a) for a in h.args)})"


def format_statement(s: Statement) -> str:
    if isinstance(s, Declaration):
        return f"{s.kind} {s.name}/{s.arity}."
    heads = ", ".join(format_head(h) for h in s.heads)
    if s.body == TRUE:
        return f"{heads}."
    return f"{heads} :- {format_formula(s.body)}."


def format_program(p: Program) -> str:
    return "".join(format_statement(s) + "\n" for s in p.statements)

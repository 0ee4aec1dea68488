"""From a parsed program to a checked rule set with an evaluation order.

Both the compiler and the naive interpreter start from a ``RuleSet``; it is
where the meaning of a program is fixed:

* Every clause is split into one ``NormRule`` per head. A head defines either a
  derived predicate or an *activation signal* of an action.
* A head's *lane*: the variable of the head if it has one (the rule holds of
  each role the variable can take), else the first role named among its
  arguments (it holds of that role only), else none (a proposition, or an
  action without a role argument: it holds of all roles or of none).
* Variables of the body other than the head's are existential over the 32
  roles: ``speak() :- at_landmark(X), unvisited(X).``
* Predicates with no clauses are inputs. If the program declares any input,
  every input must be declared (this catches misspelt names).
* Cycles among derived predicates are broken by a unit delay, as the GRL
  compiler does: within a strongly connected component, predicates are ordered
  by their first defining clause, and a reference from ``h`` to ``q`` in the
  same component with ``q`` not defined before ``h`` reads ``q``'s value from
  the previous cycle (0 before the first). A predicate that refers to itself
  therefore reads its previous value: ``seen(X) :- see(X) ; seen(X).`` latches.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from ._errors import RuleError, RuleErrors, RuleSemanticError
from ._roles import Role
from ._syntax import (
    And,
    Atom,
    Call,
    Clause,
    Formula,
    Head,
    Not,
    Or,
    Program,
    RoleConst,
    SourcePosition,
    Term,
    Var,
    format_head,
)

BUILTIN_ACTIONS: dict[str, int] = {"bind": 2}
SLOT = Var("_")
"""Stands for the role an activation is for in an action signal's template."""


@dataclass(frozen=True)
class ActionSignal:
    """One activation signal: an action with its arguments, the role slot abstracted.

    ``goto(X) :- see(X).`` and ``goto(destination) :- lost().`` feed the same
    signal ``goto(_)``; its value is the roleset of roles goto is activated for.
    An action with no role argument (``speak()``) is active when its value is
    all roles (it is a proposition).
    """

    key: str
    name: str
    template: tuple[Term, ...]
    has_slot: bool

    def args_for(self, r: Role) -> tuple[Term, ...]:
        """The arguments with the slot filled by role ``r``."""
        return tuple(_substitute(a, RoleConst(r)) for a in self.template)


def _substitute(t: Term, value: Term) -> Term:
    if t == SLOT:
        return value
    if isinstance(t, Call):
        return Call(t.name, tuple(_substitute(a, value) for a in t.args))
    return t


@dataclass(frozen=True)
class NormRule:
    """One head of one clause: ``target`` holds (in ``lane``) wherever ``body`` does."""

    target: str  # derived predicate name or ActionSignal.key
    lane: str | None  # the head's variable
    role: Role | None  # or the role it is about
    body: Formula
    pos: SourcePosition | None = field(default=None, compare=False)


@dataclass
class RuleSet:
    program: Program
    arity: dict[str, int]
    inputs: tuple[str, ...]
    derived: tuple[str, ...]  # evaluation order
    actions: tuple[ActionSignal, ...]
    rules: dict[str, list[NormRule]]  # by target
    delayed: frozenset[tuple[str, str]]  # (reader, read): read's previous value

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the values an update produces: derived predicates, then actions."""
        return self.derived + tuple(a.key for a in self.actions)

    def is_delayed(self, reader: str, read: str) -> bool:
        return (reader, read) in self.delayed

    @property
    def clause_count(self) -> int:
        return len(self.program.clauses)


# -- walking formulas ----------------------------------------------------------
def atoms(f: Formula) -> Iterator[Atom]:
    if isinstance(f, Atom):
        yield f
    elif isinstance(f, Not):
        yield from atoms(f.body)
    elif isinstance(f, And | Or):
        for p in f.parts:
            yield from atoms(p)


def formula_vars(f: Formula) -> set[str]:
    return {a.arg.name for a in atoms(f) if isinstance(a.arg, Var)}


def term_vars(t: Term) -> Iterator[Var]:
    if isinstance(t, Var):
        yield t
    elif isinstance(t, Call):
        for a in t.args:
            yield from term_vars(a)


def _abstract(t: Term, lane: str | None, slot_role: Role | None, used: list[bool]) -> Term:
    if isinstance(t, Var) and lane is not None and t.name == lane:
        return SLOT
    if isinstance(t, RoleConst) and slot_role is not None and not used[0] and t.role == slot_role:
        used[0] = True
        return SLOT
    if isinstance(t, Call):
        return Call(t.name, tuple(_abstract(a, lane, None, used) for a in t.args))
    return t


# -- analysis --------------------------------------------------------------------
class _Checker:
    """The semantic errors found so far, and each predicate's arity as first used."""

    def __init__(self, program: Program) -> None:
        self.src = program.source
        self.errors: list[RuleError] = []
        self.arity: dict[str, int] = {}
        self._arity_pos: dict[str, SourcePosition | None] = {}

    def err(self, msg: str, pos: SourcePosition | None) -> None:
        self.errors.append(RuleSemanticError(msg, pos, self.src))

    def note_arity(self, name: str, n: int, pos: SourcePosition | None) -> None:
        if name in self.arity and self.arity[name] != n:
            where = self._arity_pos.get(name)
            first = f" (at {where})" if where else ""
            self.err(f"{name} is used with {n} argument(s) here and {self.arity[name]} "
                     f"before{first}", pos)
        else:
            self.arity.setdefault(name, n)
            self._arity_pos.setdefault(name, pos)

    def raise_any(self) -> None:
        if self.errors:
            raise self.errors[0] if len(self.errors) == 1 else RuleErrors(self.errors)


def _declarations(program: Program, check: _Checker) -> tuple[dict[str, int], dict[str, int]]:
    """The declared inputs and the actions (built in and declared), name -> arity."""
    declared_inputs: dict[str, int] = {}
    actions: dict[str, int] = dict(BUILTIN_ACTIONS)
    for d in program.declarations:
        table = declared_inputs if d.kind == "input" else actions
        if d.name in table and table[d.name] != d.arity:
            check.err(f"{d.name} declared with arities {table[d.name]} and {d.arity}", d.pos)
        if d.kind == "input" and d.arity > 1:
            check.err(f"input {d.name}/{d.arity}: predicates are unary or propositions "
                      "(0 or 1)", d.pos)
        table[d.name] = d.arity
    for name in declared_inputs:
        if name in actions:
            check.err(f"{name} is declared both an input and an action", None)
    return declared_inputs, actions


@dataclass
class _Clauses:
    """The program's clauses, normalized: rules by target and the action signals, with the
    derived predicates in order of definition and the body predicates in order of use."""

    rules: dict[str, list[NormRule]] = field(default_factory=dict)
    action_signals: dict[str, ActionSignal] = field(default_factory=dict)
    defined_order: list[str] = field(default_factory=list)
    first_use: list[str] = field(default_factory=list)


def _note_body(body: Formula, actions: dict[str, int], check: _Checker, out: _Clauses) -> None:
    for a in atoms(body):
        if a.pred in actions:
            check.err(f"{a.pred} is an action; actions may only appear in heads", a.pos)
            continue
        check.note_arity(a.pred, 0 if a.arg is None else 1, a.pos)
        if a.pred not in out.first_use:
            out.first_use.append(a.pred)


def _clauses(program: Program, check: _Checker, declared_inputs: dict[str, int],
             actions: dict[str, int]) -> _Clauses:
    out = _Clauses()
    for clause in program.clauses:
        body = clause.body
        body_vars = formula_vars(body)
        _note_body(body, actions, check, out)
        for head in clause.heads:
            norm = _normalize_head(head, clause, body, body_vars, actions, check.err)
            if norm is None:
                continue
            rule, signal = norm
            if signal is None:
                if head.name in declared_inputs:
                    check.err(f"{head.name} is declared an input but has a clause here",
                              head.pos)
                    continue
                check.note_arity(head.name, len(head.args), head.pos)
                if head.name not in out.defined_order:
                    out.defined_order.append(head.name)
            else:
                out.action_signals.setdefault(signal.key, signal)
            out.rules.setdefault(rule.target, []).append(rule)
    return out


def _inputs(program: Program, check: _Checker, declared_inputs: dict[str, int],
            actions: dict[str, int], clauses: _Clauses) -> list[str]:
    """The declared inputs, then the predicates used with no clauses; with declarations,
    each of those is an error."""
    derived_set = set(clauses.defined_order)
    inputs = [n for n in declared_inputs]
    inputs += [n for n in clauses.first_use if n not in derived_set and n not in declared_inputs]
    if declared_inputs:
        for clause in program.clauses:
            for a in atoms(clause.body):
                known = derived_set.union(declared_inputs, actions)
                if a.pred not in known:
                    check.err(f"{a.pred} has no clauses and is not declared an input", a.pos)
    return inputs


def _dependencies(clauses: _Clauses) -> dict[str, list[str]]:
    """Each derived predicate's derived body predicates, in order of first appearance."""
    derived_set = set(clauses.defined_order)
    deps: dict[str, list[str]] = {}
    for name in clauses.defined_order:
        seen: list[str] = []
        for r in clauses.rules[name]:
            for a in atoms(r.body):
                if a.pred in derived_set and a.pred not in seen:
                    seen.append(a.pred)
        deps[name] = seen
    return deps


def analyze(program: Program) -> RuleSet:
    """Check ``program`` and fix its evaluation order; raises ``RuleError``."""
    check = _Checker(program)
    declared_inputs, actions = _declarations(program, check)
    check.arity.update(declared_inputs)
    clauses = _clauses(program, check, declared_inputs, actions)
    inputs = _inputs(program, check, declared_inputs, actions, clauses)
    check.raise_any()
    order, delayed = _schedule(clauses.defined_order, _dependencies(clauses))
    return RuleSet(
        program=program,
        arity=check.arity,
        inputs=tuple(inputs),
        derived=tuple(order),
        actions=tuple(clauses.action_signals.values()),
        rules=clauses.rules,
        delayed=frozenset(delayed),
    )


def _normalize_head(
    head: Head,
    clause: Clause,
    body: Formula,
    body_vars: set[str],
    actions: dict[str, int],
    report: Callable[[str, SourcePosition | None], None],
) -> tuple[NormRule, ActionSignal | None] | None:
    is_action = head.name in actions
    head_vars = {v.name for a in head.args for v in term_vars(a)}
    if len(head_vars) > 1:
        report(
            f"a head may use one variable, {format_head(head)} uses {sorted(head_vars)}", head.pos
        )
        return None
    lane = next(iter(head_vars)) if head_vars else None
    if lane is not None and lane not in body_vars:
        report(
            f"head variable {lane} does not occur in the body; name a role instead "
            f"(e.g. destination) or add a condition on {lane}",
            head.pos,
        )
        return None
    if is_action:
        want = actions[head.name]
        if len(head.args) != want:
            report(f"action {head.name} takes {want} argument(s), got {len(head.args)}", head.pos)
            return None
        slot_role: Role | None = None
        if lane is None:
            slot_role = next((a.role for a in head.args if isinstance(a, RoleConst)), None)
        used = [False]
        template = tuple(_abstract(a, lane, slot_role, used) for a in head.args)
        has_slot = lane is not None or slot_role is not None
        key = format_head(Head(head.name, template))
        signal = ActionSignal(key, head.name, template, has_slot)
        return NormRule(key, lane, slot_role, body, head.pos), signal
    if len(head.args) > 1:
        report(
            f"predicate heads are unary: {format_head(head)} has {len(head.args)} arguments "
            f"(declare 'action {head.name}/{len(head.args)}.' if it is an action)",
            head.pos,
        )
        return None
    arg = head.args[0] if head.args else None
    if isinstance(arg, Call):
        report(
            f"a predicate's argument is a variable or a role, not a call: {format_head(head)}",
            head.pos,
        )
        return None
    r = arg.role if isinstance(arg, RoleConst) else None
    return NormRule(head.name, lane, r, body, head.pos), None


def _schedule(
    names: list[str], deps: dict[str, list[str]]
) -> tuple[list[str], set[tuple[str, str]]]:
    """Evaluation order (dependencies first) and the delayed references."""
    index = {n: i for i, n in enumerate(names)}
    # Tarjan's algorithm, iterative (rule sets can be deep chains).
    counter = 0
    num: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    comps: list[list[str]] = []
    for root in names:
        if root in num:
            continue
        work: list[tuple[str, int]] = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                num[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            succ = deps[v]
            if i < len(succ):
                work.append((v, i + 1))
                w = succ[i]
                if w not in num:
                    work.append((w, 0))
                elif w in on_stack:
                    low[v] = min(low[v], num[w])
                continue
            # all successors done
            for w in succ:
                if w in on_stack and num[w] > num[v]:
                    low[v] = min(low[v], low[w])
            if low[v] == num[v]:
                comp: list[str] = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                comps.append(sorted(comp, key=index.__getitem__))
    order: list[str] = []
    delayed: set[tuple[str, str]] = set()
    for comp in comps:  # Tarjan emits dependencies first
        members = set(comp)
        for h in comp:
            for q in deps[h]:
                if q in members and index[q] >= index[h]:
                    delayed.add((h, q))
        order.extend(comp)
    return order, delayed

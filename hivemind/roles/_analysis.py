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
    Position,
    Program,
    RoleConst,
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
    pos: Position | None = field(default=None, compare=False)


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
def analyze(program: Program) -> RuleSet:
    """Check ``program`` and fix its evaluation order; raises ``RuleError``."""
    src = program.source
    errors: list[RuleError] = []

    def err(msg: str, pos: Position | None) -> None:
        errors.append(RuleSemanticError(msg, pos, src))

    declared_inputs: dict[str, int] = {}
    actions: dict[str, int] = dict(BUILTIN_ACTIONS)
    for d in program.declarations:
        table = declared_inputs if d.kind == "input" else actions
        if d.name in table and table[d.name] != d.arity:
            err(f"{d.name} declared with arities {table[d.name]} and {d.arity}", d.pos)
        if d.kind == "input" and d.arity > 1:
            err(f"input {d.name}/{d.arity}: predicates are unary or propositions (0 or 1)", d.pos)
        table[d.name] = d.arity
    for name in declared_inputs:
        if name in actions:
            err(f"{name} is declared both an input and an action", None)

    arity: dict[str, int] = dict(declared_inputs)
    arity_pos: dict[str, Position | None] = {}

    def note_arity(name: str, n: int, pos: Position | None) -> None:
        if name in arity and arity[name] != n:
            where = arity_pos.get(name)
            first = f" (at {where})" if where else ""
            err(f"{name} is used with {n} argument(s) here and {arity[name]} before{first}", pos)
        else:
            arity.setdefault(name, n)
            arity_pos.setdefault(name, pos)

    rules: dict[str, list[NormRule]] = {}
    action_signals: dict[str, ActionSignal] = {}
    defined_order: list[str] = []
    first_use: list[str] = []

    for clause in program.clauses:
        body = clause.body
        body_vars = formula_vars(body)
        for a in atoms(body):
            if a.pred in actions:
                err(f"{a.pred} is an action; actions may only appear in heads", a.pos)
                continue
            note_arity(a.pred, 0 if a.arg is None else 1, a.pos)
            if a.pred not in first_use:
                first_use.append(a.pred)
        for head in clause.heads:
            norm = _normalize_head(head, clause, body, body_vars, actions, err)
            if norm is None:
                continue
            rule, signal = norm
            if signal is None:
                if head.name in declared_inputs:
                    err(f"{head.name} is declared an input but has a clause here", head.pos)
                    continue
                note_arity(head.name, len(head.args), head.pos)
                if head.name not in defined_order:
                    defined_order.append(head.name)
            else:
                action_signals.setdefault(signal.key, signal)
            rules.setdefault(rule.target, []).append(rule)

    derived_set = set(defined_order)
    inputs = [n for n in declared_inputs]
    inputs += [n for n in first_use if n not in derived_set and n not in declared_inputs]
    if declared_inputs:
        for clause in program.clauses:
            for a in atoms(clause.body):
                known = derived_set.union(declared_inputs, actions)
                if a.pred not in known:
                    err(f"{a.pred} has no clauses and is not declared an input", a.pos)
    if errors:
        raise errors[0] if len(errors) == 1 else RuleErrors(errors)

    deps: dict[str, list[str]] = {}
    for name in defined_order:
        seen: list[str] = []
        for r in rules[name]:
            for a in atoms(r.body):
                if a.pred in derived_set and a.pred not in seen:
                    seen.append(a.pred)
        deps[name] = seen
    order, delayed = _schedule(defined_order, deps)
    return RuleSet(
        program=program,
        arity=arity,
        inputs=tuple(inputs),
        derived=tuple(order),
        actions=tuple(action_signals.values()),
        rules=rules,
        delayed=frozenset(delayed),
    )


def _normalize_head(
    head: Head,
    clause: Clause,
    body: Formula,
    body_vars: set[str],
    actions: dict[str, int],
    report: Callable[[str, Position | None], None],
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

"""The rule compiler: a ``RuleSet`` becomes one straight-line Python function.

Theory of operation
-------------------
A unary predicate's value is a roleset, a 32-bit int with one bit per role, so
``can_grab(X) :- see(X), near(X).`` is, for all 32 roles at once,
``can_grab = see & near`` (seed 4.3.2). The compiler turns every rule into
such bitwise expressions and emits them, in the evaluation order fixed by
``analyze`` (dependencies first, cycles cut by unit delays), as the body of a
single generated function that is ``exec``'d once. For::

    action goto/1.
    grab(X) :- see(X), near(X), not held(X).
    carry(X) :- grab(X), light(X) ; carry(X), held(X).
    goto(X) :- carry(X), near(self).

it generates::

    def update(inputs, prev):
        i0, i1, i2, i3, = inputs               # see near held light
        p1 = prev[1]                           # carry, one cycle ago (a unit delay)
        v0 = (w := i0 & i1) ^ (w & i2)         # grab: see & near & ~held
        v1 = (v0 and (v0 & i3)) | (p1 & i2)    # carry
        a0 = v1 & (0xFFFFFFFF if i1 & 2048 else 0)   # goto(_): near(self) broadcast
        return (v0, v1, a0, )

1. *Bodies to negation normal form.* Negations are pushed down to atoms.
2. *Lanes and quantifiers.* A body is compiled relative to its head's lane
   variable: an atom over the lane is the predicate's roleset; over a named
   role, the role's bit broadcast to all lanes (``FULL if v & BIT else 0``);
   a proposition is already 0 or FULL. Other variables are existential over
   the body; ``exists Y`` distributes over ``or`` and over ``and`` once the
   conjuncts are grouped by variable, so each group compiles on its own lane
   and is reduced with a nonzero test (``FULL if g else 0``). A conjunct that
   mixes the lane and another variable inside an ``or`` is first distributed
   over that ``or``.
3. *Heads.* A lane head contributes the body's value; a head about a named
   role contributes the broadcast body masked to that role's bit; a
   proposition contributes the broadcast itself. All contributions to one
   predicate or action signal are or-ed.
4. *Expression graph.* Nodes are hash-consed, so equal subexpressions (the
   same negation, the same conjunction in two rules) exist once. Builders fold
   constants and flatten nested ``&``/``|``; ``x & ~x`` is 0, ``x | ~x`` FULL.
5. *Factoring.* ``factor_pairs`` greedily pulls pairs of operands that occur
   in several conjunctions into shared temporaries (only in conjunctions that
   step 7 cannot cut short: a shared temporary is computed unconditionally).
6. *Emission.* Nodes used more than once become locals; others are inlined.
   Every value stays within 32 bits: negation is ``FULL ^ x``, never ``~x``,
   so no negative ints and no final masking. Long ``|``/``&`` chains are cut
   into temporaries to keep the generated expressions shallow.
7. *Cost model.* A Python bitwise operation costs ~20 ns whatever it does, so
   what matters is how many run. Each node carries an estimated density (the
   fraction of roles it is true of: inputs 0.5, ``and`` multiplies, ``or``
   combines) and a conjunction is emitted sparsest operand first and cut
   short on its sparse operands: ``d1 and d2 and (u := d1 & d2) and (u & i3
   & i4)`` is 0 after one test when ``d1`` is 0, as derived predicates mostly
   are; past the sparse prefix the running value is tested after each
   further operand. Negated operands go last, as ``p ^ (p & n)``, so the dense
   complement of a sparse value never enters the chain. Python's ``and``
   returns its first false operand, which is the int 0, so the value is the
   same as the plain ``&`` chain; tests check it against the interpreter.

The fast path is ``CompiledRules.step(values)``: a sequence of input values in
``input_names`` order (0 <= v < 2**32; a proposition is 0 or ``FULL``) gives
the tuple of outputs in ``output_names`` order. ``update(mapping)`` is the
convenient, checked, slower form.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

from ._analysis import ActionSignal, NormRule, RuleSet, analyze, formula_vars
from ._errors import RuleSemanticError
from ._roles import FULL, Role, iter_bits
from ._syntax import And, Atom, Formula, Not, Or, Program, RoleConst, Term, Truth, Var

_CHUNK = 48
_DISTRIBUTION_BUDGET = 4096  # or-branches multiplied out per rule, at most
GUARD = True  # short-circuit a conjunction on its sparsest operand
_GUARD_DENSITY = 0.25
STEPWISE = True  # after the sparse prefix, test the running value after each operand
ANDNOT = True  # emit p & ~n as p ^ (p & n); measured ~3% faster on random rule sets
_FULL_TEXT = "0xFFFFFFFF"

Key = tuple[Any, ...]
UpdateFn = Callable[[Sequence[int], tuple[int, ...]], tuple[int, ...]]


# -- negation normal form ----------------------------------------------------------
def nnf(f: Formula, negate: bool = False) -> Formula:
    """``f`` (or its negation) with ``Not`` only directly above atoms."""
    if isinstance(f, Atom):
        return Not(f) if negate else f
    if isinstance(f, Truth):
        return Truth(f.value != negate)
    if isinstance(f, Not):
        return nnf(f.body, not negate)
    parts = tuple(nnf(p, negate) for p in f.parts)
    if isinstance(f, And):
        return Or(parts) if negate else And(parts)
    return And(parts) if negate else Or(parts)


def _flatten_and(parts: Sequence[Formula]) -> list[Formula]:
    out: list[Formula] = []
    for p in parts:
        if isinstance(p, And):
            out.extend(_flatten_and(p.parts))
        else:
            out.append(p)
    return out


# -- the expression graph ------------------------------------------------------------
_BROADCAST_KINDS = frozenset({"any", "bit", "nbit", "nfull"})


class _Graph:
    """Hash-consed expression nodes with constant folding."""

    def __init__(self) -> None:
        self.nodes: list[Key] = []
        self.index: dict[Key, int] = {}
        self.broadcast: list[bool] = []  # node is always 0 or FULL
        self.density: list[float] = []  # estimated fraction of bits set
        self.leaf_density: dict[Key, float] = {}
        self.rewritten: dict[int, tuple[int, ...]] = {}  # and-nodes after pair factoring
        self.zero = self._node(("const", 0), True)
        self.full = self._node(("const", FULL), True)

    def _node(self, key: Key, broadcast: bool) -> int:
        found = self.index.get(key)
        if found is not None:
            return found
        self.nodes.append(key)
        self.broadcast.append(broadcast)
        self.density.append(self._estimate(key))
        self.index[key] = len(self.nodes) - 1
        return len(self.nodes) - 1

    def _estimate(self, key: Key) -> float:
        kind = key[0]
        if kind == "const":
            return 1.0 if key[1] == FULL else bin(int(key[1])).count("1") / 32
        if kind in ("in", "prev", "cur"):
            return self.leaf_density.get(key, 0.5)
        if kind == "not":
            return 1.0 - self.density[int(key[1])]
        if kind == "and":
            p = 1.0
            for c in key[1]:
                p *= self.density[c]
            return p
        if kind == "or":
            q = 1.0
            for c in key[1]:
                q *= 1.0 - self.density[c]
            return 1.0 - q
        return 0.5

    def kind(self, n: int) -> str:
        return str(self.nodes[n][0])

    def leaf(self, kind: str, k: int, proposition: bool) -> int:
        return self._node((kind, k), proposition)

    def not_(self, x: int) -> int:
        if x == self.zero:
            return self.full
        if x == self.full:
            return self.zero
        key = self.nodes[x]
        if key[0] == "not":
            return int(key[1])
        return self._node(("not", x), self.broadcast[x])

    def _nary(self, kind: str, xs: Sequence[int]) -> int:
        absorbing, neutral = (self.zero, self.full) if kind == "and" else (self.full, self.zero)
        flat: set[int] = set()
        for x in xs:
            if self.nodes[x][0] == kind:
                flat.update(self.nodes[x][1])
            else:
                flat.add(x)
        flat.discard(neutral)
        if absorbing in flat:
            return absorbing
        for x in flat:
            if self.nodes[x][0] == "not" and self.nodes[x][1] in flat:
                return absorbing  # x & ~x, x | ~x
        if not flat:
            return neutral
        if len(flat) == 1:
            return next(iter(flat))
        children = tuple(sorted(flat))
        return self._node((kind, children), all(self.broadcast[c] for c in children))

    def and_(self, xs: Sequence[int]) -> int:
        return self._nary("and", xs)

    def or_(self, xs: Sequence[int]) -> int:
        return self._nary("or", xs)

    def any_(self, x: int) -> int:
        """FULL if x has any bit set, else 0."""
        if self.broadcast[x]:
            return x
        if self.nodes[x][0] == "not":
            return self._node(("nfull", self.nodes[x][1]), True)
        return self._node(("any", x), True)

    def bit(self, x: int, r: int) -> int:
        """FULL if bit r of x is set, else 0."""
        if self.broadcast[x]:
            return x
        if self.nodes[x][0] == "not":
            return self._node(("nbit", self.nodes[x][1], r), True)
        return self._node(("bit", x, r), True)

    def mask(self, x: int, bits: int) -> int:
        return self.and_([x, self._node(("const", bits), False)])

    def children(self, n: int) -> tuple[int, ...]:
        key = self.nodes[n]
        kind = key[0]
        if kind in ("and", "or"):
            return self.rewritten.get(n) or key[1]
        if kind in ("not", "any", "nfull", "bit", "nbit"):
            return (int(key[1]),)
        return ()


def _reachable(g: _Graph, roots: Sequence[int]) -> list[int]:
    seen: set[int] = set()
    order: list[int] = []
    stack = list(roots)
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        order.append(n)
        stack.extend(g.children(n))
    return order


def factor_pairs(g: _Graph, roots: Sequence[int]) -> int:
    """Greedy common-subexpression extraction over conjunctions; returns ops saved.

    Repeatedly takes the pair of operands that occurs in the most ``&`` nodes
    (at least two) and replaces it by one shared node ``a & b``. Each
    replacement saves one operation per extra occurrence. Only conjunctions
    that cannot be short-circuited (no operand is expected to be sparse) take
    part: a shared temporary is computed unconditionally, which would waste
    the work a short-circuit saves.
    """
    members: dict[int, set[int]] = {}
    index: dict[tuple[int, int], set[int]] = {}
    for n in _reachable(g, roots):
        if g.kind(n) == "and":
            kids = set(g.children(n))
            if GUARD and min(g.density[c] for c in kids) <= _GUARD_DENSITY:
                continue
            members[n] = kids
            for pair in itertools.combinations(sorted(kids), 2):
                index.setdefault(pair, set()).add(n)
    heap = [(-len(ns), pair) for pair, ns in index.items() if len(ns) >= 2]
    heapq.heapify(heap)
    saved = 0
    while heap:
        neg, pair = heapq.heappop(heap)
        holders = index.get(pair, set())
        if len(holders) != -neg:
            if len(holders) >= 2:
                heapq.heappush(heap, (-len(holders), pair))
            continue
        new = g._node(("and", pair), g.broadcast[pair[0]] and g.broadcast[pair[1]])
        if new not in members:
            members[new] = set(pair)
            index.setdefault(pair, set()).add(new)
        for n in list(holders):
            if n == new:
                continue
            kids = members[n]
            for old in itertools.combinations(sorted(kids), 2):
                index[old].discard(n)
            kids.difference_update(pair)
            kids.add(new)
            g.rewritten[n] = tuple(sorted(kids))
            saved += 1
            for fresh in itertools.combinations(sorted(kids), 2):
                holders2 = index.setdefault(fresh, set())
                holders2.add(n)
                if len(holders2) >= 2:
                    heapq.heappush(heap, (-len(holders2), fresh))
    return saved


# -- rules to graph --------------------------------------------------------------------
class _Lowering:
    def __init__(self, rs: RuleSet) -> None:
        self.rs = rs
        self.g = _Graph()
        self.input_index = {n: i for i, n in enumerate(rs.inputs)}
        self.output_index = {n: i for i, n in enumerate(rs.outputs)}
        self.reader = ""
        self.budget = _DISTRIBUTION_BUDGET
        self.rule: NormRule | None = None

    def leaf(self, pred: str) -> int:
        prop = self.rs.arity.get(pred, 1) == 0
        if pred in self.input_index:
            return self.g.leaf("in", self.input_index[pred], prop)
        k = self.output_index[pred]
        if self.rs.is_delayed(self.reader, pred):
            return self.g.leaf("prev", k, prop)
        return self.g.leaf("cur", k, prop)

    def literal(self, atom: Atom, negated: bool, lane: str | None) -> int:
        arg = atom.arg
        if isinstance(arg, Var) and arg.name != lane:
            # exists Y: p(Y) -- compile on Y's lane, then test for any bit
            return self.g.any_(self.literal(atom, negated, arg.name))
        v = self.leaf(atom.pred)
        if negated:
            v = self.g.not_(v)
        if isinstance(arg, RoleConst):
            return self.g.bit(v, arg.role.value)
        return v

    def formula(self, f: Formula, lane: str | None) -> int:
        g = self.g
        if isinstance(f, Truth):
            return g.full if f.value else g.zero
        if isinstance(f, Atom):
            return self.literal(f, False, lane)
        if isinstance(f, Not):
            assert isinstance(f.body, Atom), "formula not in negation normal form"
            return self.literal(f.body, True, lane)
        if isinstance(f, Or):
            return g.or_([self.formula(p, lane) for p in f.parts])
        parts = _flatten_and(f.parts)
        local: list[int] = []
        groups: dict[str, list[Formula]] = {}
        for i, p in enumerate(parts):
            vs = formula_vars(p)
            others = vs - {lane} if lane is not None else vs
            if not others:
                local.append(self.formula(p, lane))
            elif len(others) == 1 and (lane is None or lane not in vs):
                groups.setdefault(next(iter(others)), []).append(p)
            else:
                # p mixes variables; it is an Or (atoms have one variable and
                # nested Ands are flattened): distribute the conjunction over it.
                assert isinstance(p, Or)
                self.budget -= len(p.parts)
                if self.budget < 0:
                    pos = self.rule.pos if self.rule else None
                    raise RuleSemanticError(
                        "body too complex to compile: 'or's mixing the head's variable with "
                        "others multiply out; move the other variables into helper predicates",
                        pos,
                        self.rs.program.source,
                    )
                rest = parts[:i] + parts[i + 1 :]
                return self.formula(Or(tuple(And((*rest, d)) for d in p.parts)), lane)
        for var, group in groups.items():
            body = group[0] if len(group) == 1 else And(tuple(group))
            local.append(g.any_(self.formula(body, var)))
        return g.and_(local)

    def contribution(self, rule: NormRule) -> int:
        self.reader = rule.target
        self.rule = rule
        self.budget = _DISTRIBUTION_BUDGET
        body = self.formula(nnf(rule.body), rule.lane)
        if rule.lane is None and rule.role is not None:
            return self.g.mask(body, rule.role.bit)
        return body

    def target(self, name: str) -> int:
        return self.g.or_([self.contribution(r) for r in self.rs.rules.get(name, [])])


# -- emission ----------------------------------------------------------------------------
@dataclass(frozen=True)
class GeneratedCode:
    source: str
    operations: int  # bitwise operations and tests per update
    temporaries: int


def _emit(low: _Lowering, roots: list[int], out_names: list[str]) -> GeneratedCode:
    g = low.g
    rs = low.rs
    refs = [0] * len(g.nodes)
    for r in roots:
        refs[r] += 1  # a root used inside another expression is shared
    seen: set[int] = set()
    stack = list(roots)
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        for c in g.children(n):
            refs[c] += 1
            stack.append(c)

    lines: list[str] = []
    names: dict[int, str] = {}
    ops = 0
    temps = 0

    def leaf_text(n: int) -> str | None:
        key = g.nodes[n]
        kind = key[0]
        if kind == "const":
            v = int(key[1])
            return _FULL_TEXT if v == FULL else str(v)
        if kind == "in":
            return f"i{key[1]}"
        if kind == "prev":
            return f"p{key[1]}"
        if kind == "cur":
            return out_names[int(key[1])]
        return None

    def atomic(n: int) -> str:
        nonlocal temps
        if n in names:
            return names[n]
        leaf = leaf_text(n)
        if leaf is not None:
            return leaf
        text = expr(n)
        if refs[n] >= 2:
            name = f"t{n}"
            lines.append(f"    {name} = {text}")
            names[n] = name
            temps += 1
            return name
        return f"({text})"

    def chain(op: str, children: tuple[int, ...]) -> str:
        nonlocal ops, temps
        # Sparsest operand first: intermediate values then shrink early.
        ordered = sorted(children, key=lambda c: g.density[c]) if op == "&" else children
        parts = [atomic(c) for c in ordered]
        while len(parts) > _CHUNK:
            grouped: list[str] = []
            for i in range(0, len(parts), _CHUNK):
                chunk = parts[i : i + _CHUNK]
                if len(chunk) == 1:
                    grouped.append(chunk[0])
                    continue
                temps += 1
                name = f"c{temps}"
                lines.append(f"    {name} = {f' {op} '.join(chunk)}")
                ops += len(chunk) - 1
                grouped.append(name)
            parts = grouped
        ops += len(parts) - 1
        return f" {op} ".join(parts)

    def conjunction(kids: tuple[int, ...]) -> str:
        """``a & b & ...``, sparsest first, short-circuited on sparse operands.

        Sparse operands that are names are tested first (``a and b and ...``):
        if one is 0 the conjunction is 0 and nothing else is computed. Their
        product is tested again before the dense rest. Negated operands
        ``~n`` are applied last as ``p ^ (p & n)``, keeping the dense
        complement of a sparse value out of the computation.
        """
        nonlocal ops
        if len(kids) > _CHUNK:
            return chain("&", kids)
        negs = [c for c in kids if g.kind(c) == "not"] if ANDNOT else []
        pos = sorted((c for c in kids if c not in negs), key=lambda c: g.density[c])
        if not pos:  # all negated: ~(n1 | n2 | ...)
            pos, negs = sorted(kids, key=lambda c: g.density[c]), []
        guards: list[str] = []
        while GUARD and len(guards) < len(pos) - (0 if negs else 1):
            c = pos[len(guards)]
            if g.density[c] > _GUARD_DENSITY:
                break
            text = atomic(c)
            if text.startswith("("):
                break
            guards.append(text)
        rest = [atomic(c) for c in pos[len(guards) :]]
        if len(guards) >= 2:
            acc = "u"
            head = " and ".join(guards) + f" and (u := {' & '.join(guards)}) and "
            ops += len(guards) - 1
        elif guards:
            acc, head = guards[0], f"{guards[0]} and "
        else:
            acc, head = "", ""
        if acc and STEPWISE and len(rest) >= 2:
            # once sparse, test after every operand: a running 0 ends it
            for r in rest[:-1]:
                head += f"(u := {acc} & {r}) and "
                acc = "u"
                ops += 1
            rest = rest[-1:]
        terms = ([acc] if acc else []) + rest
        ops += len(terms) - 1
        value = " & ".join(terms)
        if negs:
            inner = [atomic(g.children(c)[0]) for c in negs]
            ops += len(inner) + 1
            mask = inner[0] if len(inner) == 1 else f"({' | '.join(inner)})"
            if len(terms) == 1 and not terms[0].startswith("("):
                value = f"{value} ^ ({value} & {mask})"
            else:
                value = f"(w := {value}) ^ (w & {mask})"
        return f"{head}({value})" if head else value

    def expr(n: int) -> str:
        nonlocal ops
        leaf = names.get(n) or leaf_text(n)
        if leaf is not None:
            return leaf
        key = g.nodes[n]
        kind = key[0]
        if kind == "and":
            return conjunction(g.children(n))
        if kind == "or":
            return chain("|", g.children(n))
        x = atomic(g.children(n)[0])
        ops += 1
        if kind == "not":
            return f"{_FULL_TEXT} ^ {x}"
        if kind == "any":
            return f"{_FULL_TEXT} if {x} else 0"
        if kind == "nfull":
            return f"{_FULL_TEXT} if {x} != {_FULL_TEXT} else 0"
        bit = 1 << int(key[2])
        if kind == "bit":
            return f"{_FULL_TEXT} if {x} & {bit} else 0"
        assert kind == "nbit"
        return f"0 if {x} & {bit} else {_FULL_TEXT}"

    head = ["def update(inputs, prev):"]
    if rs.inputs:
        head.append("    " + ", ".join(f"i{k}" for k in range(len(rs.inputs))) + ", = inputs")
    for k in sorted({int(key[1]) for key in g.nodes if key[0] == "prev"}):
        head.append(f"    p{k} = prev[{k}]")
    for n, name in zip(roots, out_names, strict=True):
        text = expr(n)
        lines.append(f"    {name} = {text}")
        names.setdefault(n, name)
    tail = "    return (" + "".join(f"{name}, " for name in out_names) + ")"
    source = "\n".join([*head, *lines, tail]) + "\n"
    return GeneratedCode(source, ops, temps)


# -- the compiled network ------------------------------------------------------------------
@dataclass(frozen=True)
class Activation:
    """An action signal that is active: ``signal`` for each role in ``roles``."""

    signal: ActionSignal
    roles: int

    @property
    def name(self) -> str:
        return self.signal.name

    def role_list(self) -> list[Role]:
        return [Role(b) for b in iter_bits(self.roles)]

    def calls(self) -> list[tuple[Term, ...]]:
        """The argument tuples the action is called with (one per role, or one)."""
        if not self.signal.has_slot:
            return [self.signal.template]
        return [self.signal.args_for(r) for r in self.role_list()]


class CompiledRules:
    """A rule network compiled to Python; holds the previous cycle's outputs."""

    def __init__(self, ruleset: RuleSet, *, factor: bool = True) -> None:
        self.ruleset = ruleset
        self.input_names: tuple[str, ...] = ruleset.inputs
        self.output_names: tuple[str, ...] = ruleset.outputs
        low = _Lowering(ruleset)
        roots: list[int] = []
        for k, name in enumerate(ruleset.derived):
            root = low.target(name)
            low.g.leaf_density[("cur", k)] = low.g.density[root]
            roots.append(root)
        for k, root in enumerate(roots):  # delayed reads: now that values are estimated
            prev = low.g.index.get(("prev", k))
            if prev is not None:
                low.g.density[prev] = low.g.density[root]
        roots += [low.target(a.key) for a in ruleset.actions]
        locals_ = [f"v{k}" for k in range(len(ruleset.derived))]
        locals_ += [f"a{k}" for k in range(len(ruleset.actions))]
        self.saved_by_factoring = factor_pairs(low.g, roots) if factor else 0
        self.code = _emit(low, roots, locals_)
        namespace: dict[str, object] = {}
        exec(compile(self.code.source, f"<rules {ruleset.program.source}>", "exec"), namespace)
        self._fn = cast(UpdateFn, namespace["update"])
        self._zero: tuple[int, ...] = (0,) * len(self.output_names)
        self._prev: tuple[int, ...] = self._zero
        self._input_index = {n: i for i, n in enumerate(self.input_names)}
        self._arity = ruleset.arity

    @property
    def source(self) -> str:
        """The generated Python source."""
        return self.code.source

    def reset(self) -> None:
        self._prev = self._zero

    def step(self, inputs: Sequence[int]) -> tuple[int, ...]:
        """One cycle, fast: input values in ``input_names`` order, outputs in order."""
        out: tuple[int, ...] = self._fn(inputs, self._prev)
        self._prev = out
        return out

    def update(self, inputs: Mapping[str, int | bool]) -> dict[str, int]:
        """One cycle from named inputs (missing ones are false); named outputs."""
        values = [0] * len(self.input_names)
        for name, v in inputs.items():
            k = self._input_index.get(name)
            if k is None:
                raise KeyError(f"{name!r} is not an input of this rule set")
            if isinstance(v, bool) or self._arity.get(name, 1) == 0:
                values[k] = FULL if v else 0
            else:
                values[k] = v & FULL
        return dict(zip(self.output_names, self.step(values), strict=True))

    @property
    def values(self) -> dict[str, int]:
        """The outputs of the last cycle, by name."""
        return dict(zip(self.output_names, self._prev, strict=True))

    def activations(self) -> list[Activation]:
        """The action signals active after the last cycle."""
        base = len(self.ruleset.derived)
        out: list[Activation] = []
        for k, signal in enumerate(self.ruleset.actions):
            v = self._prev[base + k]
            if v and (signal.has_slot or v == FULL):
                out.append(Activation(signal, v))
        return out


def compile_rules(program: Program | RuleSet, *, factor: bool = True) -> CompiledRules:
    """Check and compile a program (or an analyzed rule set).

    ``factor`` extracts conjunctions shared by several rules (``factor_pairs``).
    """
    rs = program if isinstance(program, RuleSet) else analyze(program)
    return CompiledRules(rs, factor=factor)

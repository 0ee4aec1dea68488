"""From a rule network's activation signals to running actions.

Each cycle the dispatcher reads the active action signals of a compiled rule
network (``CompiledRules.activations()``) and:

* for a generic action (``goto``), keeps one invocation per (signal, role)
  running while the role stays in the signal's roleset, starting it when the
  role appears and dropping it when the role leaves; a finished invocation
  stays finished until its role leaves the signal;
* for ``bind(role, f(...))``, calls ``f`` from the function table (role
  arguments passed as ``Role``) and binds the role in the pool it names to
  the items it returns, only when that changes the binding (so a rule that
  always fires does not count as a change of bindings every cycle);
* for any other action, calls its primitive with the argument terms, every
  cycle it is active.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from ..roles import Activation, Call, PoolRegistry, Role, RoleConst, Var
from ..roles._syntax import Term
from ._behaviors import Behavior
from ._generic import GenericAction, Invocation

C = TypeVar("C")


@dataclass(frozen=True)
class BindTo:
    """What a bind function returns: items of one pool (several for a corridor)."""

    pool: str
    items: tuple[Any, ...]


@dataclass(frozen=True)
class Running:
    key: str
    role: Role
    behavior: Behavior
    done: bool


class ActionDispatcher(Generic[C]):
    def __init__(
        self,
        ctx: C,
        *,
        generic: Sequence[GenericAction[C]] = (),
        functions: Mapping[str, Callable[..., BindTo | None]] | None = None,
        primitives: Mapping[str, Callable[..., None]] | None = None,
        pools: PoolRegistry | None = None,
    ) -> None:
        self.ctx = ctx
        self.generic = {g.name: g for g in generic}
        self.functions = dict(functions or {})
        self.primitives = dict(primitives or {})
        self.pools = pools
        self.invocations: dict[tuple[str, Role], Invocation[C]] = {}

    def _value(self, t: Term) -> Any:
        if isinstance(t, RoleConst):
            return t.role
        if isinstance(t, Call):
            fn = self.functions.get(t.name)
            if fn is None:
                raise KeyError(f"no function {t.name!r} for rule actions")
            return fn(*(self._value(a) for a in t.args))
        if isinstance(t, Var):
            raise ValueError(f"unfilled variable {t.name} in an action")
        raise TypeError(t)

    def _bind(self, args: tuple[Term, ...]) -> None:
        target, what = args
        if not isinstance(target, RoleConst):
            raise ValueError("bind's first argument must be a role")
        result = self._value(what)
        if result is None:
            return
        if not isinstance(result, BindTo):
            raise TypeError(f"a bind function returns BindTo, got {result!r}")
        if self.pools is None:
            raise ValueError("bind needs the dispatcher's pools")
        pool = self.pools[result.pool]
        if pool.lookup_all(target.role) != result.items:
            pool.bind_items(result.items, target.role.bit)

    def update(self, activations: Sequence[Activation], now: float) -> list[Running]:
        live: set[tuple[str, Role]] = set()
        for act in activations:
            name = act.signal.name
            if name in self.generic:
                for r in act.role_list():
                    key = (act.signal.key, r)
                    live.add(key)
                    if key not in self.invocations:
                        self.invocations[key] = self.generic[name].invoke(r, self.ctx)
            elif name == "bind":
                for args in act.calls():
                    self._bind(args)
            elif name in self.primitives:
                for args in act.calls():
                    self.primitives[name](*(self._value(a) for a in args))
            else:
                raise KeyError(f"no implementation for action {name!r}")
        for key in [k for k in self.invocations if k not in live]:
            del self.invocations[key]
        out: list[Running] = []
        for (signal_key, r), inv in self.invocations.items():
            st = inv.step(now)
            out.append(Running(signal_key, r, st.behavior, st.done))
        return out

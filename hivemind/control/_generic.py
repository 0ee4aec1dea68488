"""Generic actions: methods chosen by what their role argument is bound to (seed 7.4.4).

A generic action (GRL's data-directed dispatch, like a Common Lisp generic
function) takes a role. Each of its methods has a ``matches(role, ctx)`` test,
usually on the role's bindings in the pools, and a ``start(role, ctx)`` that
returns a run. When the action is invoked, every matching method runs in
parallel until one of them finishes; matching is re-checked every cycle, so a
method whose test stops holding is dropped and one that starts matching is
started (the role was re-bound). A run's ``step(now)`` returns a
``MethodStep``: the behavior it wants and whether it is done. The
invocation's behavior is that of the first running method in method order.

An action may also give a ``binding(role, ctx)`` function: when its value
changes, the invocation starts afresh (all runs restarted, a finished
invocation running again), because the role now denotes something else:
``goto(destination)`` with ``destination`` re-bound is a new trip.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

from ..roles import Role
from ._behaviors import INACTIVE, Behavior

C = TypeVar("C")


@dataclass(frozen=True)
class MethodStep:
    behavior: Behavior = INACTIVE
    done: bool = False


class MethodRun(Protocol):
    def step(self, now: float) -> MethodStep: ...


@dataclass(frozen=True)
class Method(Generic[C]):
    name: str
    matches: Callable[[Role, C], bool]
    start: Callable[[Role, C], MethodRun]


@dataclass(frozen=True)
class InvocationStep:
    behavior: Behavior
    running: tuple[str, ...]  # methods that ran this cycle
    done: bool
    finished_by: str | None = None


class Invocation(Generic[C]):
    """One call of a generic action on one role."""

    def __init__(self, action: GenericAction[C], role: Role, ctx: C) -> None:
        self.action = action
        self.role = role
        self.ctx = ctx
        self.runs: dict[str, MethodRun] = {}
        self.done = False
        self.finished_by: str | None = None
        self._binding: object = action.binding_of(role, ctx)

    def step(self, now: float) -> InvocationStep:
        binding = self.action.binding_of(self.role, self.ctx)
        if binding != self._binding:
            self._binding = binding
            self.runs.clear()
            self.done = False
            self.finished_by = None
        if self.done:
            return InvocationStep(INACTIVE, (), True, self.finished_by)
        matching = self.action.applicable(self.role, self.ctx)
        names = [m.name for m in matching]
        for stale in [n for n in self.runs if n not in names]:
            del self.runs[stale]
        for m in matching:
            if m.name not in self.runs:
                self.runs[m.name] = m.start(self.role, self.ctx)
        chosen = INACTIVE
        for m in matching:
            result = self.runs[m.name].step(now)
            if result.done and not self.done:
                self.done = True
                self.finished_by = m.name
            if chosen is INACTIVE and result.behavior.active:
                chosen = result.behavior
        if self.done:
            self.runs.clear()
        return InvocationStep(chosen, tuple(names), self.done, self.finished_by)


class GenericAction(Generic[C]):
    def __init__(
        self,
        name: str,
        methods: Sequence[Method[C]] = (),
        binding: Callable[[Role, C], object] | None = None,
    ) -> None:
        self.name = name
        self.methods: list[Method[C]] = list(methods)
        self.binding = binding

    def binding_of(self, role: Role, ctx: C) -> object:
        """What ``role`` denotes now, for noticing re-binding (None without ``binding``)."""
        return None if self.binding is None else self.binding(role, ctx)

    def add_method(
        self,
        name: str,
        matches: Callable[[Role, C], bool],
        start: Callable[[Role, C], MethodRun],
    ) -> Method[C]:
        if any(m.name == name for m in self.methods):
            raise ValueError(f"{self.name} already has a method {name!r}")
        m = Method(name, matches, start)
        self.methods.append(m)
        return m

    def applicable(self, role: Role, ctx: C) -> list[Method[C]]:
        """The methods whose test holds for ``role`` now, in method order."""
        return [m for m in self.methods if m.matches(role, ctx)]

    def invoke(self, role: Role, ctx: C) -> Invocation[C]:
        return Invocation(self, role, ctx)

    def __repr__(self) -> str:
        return f"GenericAction({self.name!r}, methods={[m.name for m in self.methods]})"

"""``goto(role)``, the generic action of seed 7.4.4, with its three methods.

* ``goto-visual``: the role is bound to a tracker of the tracker pool and that
  tracker sees its object; runs the approach behavior on the role.
* ``goto-place``: the role is bound to one landmark of the place pool; runs
  the navigation system's goto-landmark to it.
* ``goto-locations``: the role is bound to several landmarks (a corridor);
  goes to each in turn, in binding order.

The methods are exclusive by construction (one landmark vs several), except
that a role may be both seen and placed; the visual method comes first and
wins arbitration. Motion itself is injected: ``approach(role, now)`` and
``goto_landmark(landmark)`` come from the behaviors and the navigation system.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..roles import Pool, Role
from ._generic import GenericAction, MethodRun, MethodStep


@dataclass
class GotoContext:
    trackers: Pool[Any]
    places: Pool[Any]
    see_object: Callable[[], int]  # the tracker pool's see-object predicate (a roleset)
    approach: Callable[[Role, float], MethodStep]
    goto_landmark: Callable[[Any], MethodRun]  # a run that is done on arrival


class _Approach:
    def __init__(self, role: Role, ctx: GotoContext) -> None:
        self.role, self.ctx = role, ctx

    def step(self, now: float) -> MethodStep:
        return self.ctx.approach(self.role, now)


class _Sequence:
    """goto-landmark on each landmark bound to the role, in order."""

    def __init__(self, landmarks: tuple[Any, ...], ctx: GotoContext) -> None:
        self.landmarks = landmarks
        self.ctx = ctx
        self.index = 0
        self.run = ctx.goto_landmark(landmarks[0])

    @property
    def current(self) -> Any:
        return self.landmarks[self.index]

    def step(self, now: float) -> MethodStep:
        result = self.run.step(now)
        if not result.done:
            return result
        self.index += 1
        if self.index >= len(self.landmarks):
            return MethodStep(result.behavior, done=True)
        self.run = self.ctx.goto_landmark(self.landmarks[self.index])
        return MethodStep(result.behavior, done=False)


def _visual_matches(role: Role, ctx: GotoContext) -> bool:
    return bool(ctx.trackers.slots_of(role)) and bool(ctx.see_object() & role.bit)


def _place_matches(role: Role, ctx: GotoContext) -> bool:
    return len(ctx.places.slots_of(role)) == 1


def _locations_match(role: Role, ctx: GotoContext) -> bool:
    return len(ctx.places.slots_of(role)) > 1


def _start_place(role: Role, ctx: GotoContext) -> MethodRun:
    return ctx.goto_landmark(ctx.places.lookup(role))


def _start_locations(role: Role, ctx: GotoContext) -> MethodRun:
    return _Sequence(ctx.places.lookup_all(role), ctx)


def _binding(role: Role, ctx: GotoContext) -> object:
    return (ctx.trackers.slots_of(role), ctx.places.lookup_all(role))


def make_goto() -> GenericAction[GotoContext]:
    """goto(role); re-binding the role starts a new trip."""
    goto: GenericAction[GotoContext] = GenericAction("goto", binding=_binding)
    goto.add_method("goto-visual", _visual_matches, _Approach)
    goto.add_method("goto-place", _place_matches, _start_place)
    goto.add_method("goto-locations", _locations_match, _start_locations)
    return goto

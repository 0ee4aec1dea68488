"""Plans: sequential control compiled to stackless sequencers (seed 6.3.4).

A plan is written as a list of steps::

    straight_and_left = Plan("straight-and-left", [
        Start(follow_corridor),
        Wait(wall_in_front),
        Stop(follow_corridor),
        CallPlan(ballistic_left_turn),
    ])

and compiled, when made, into a flat list of instructions run by a program
counter: the plan's only state is the counter and one scratch value for the
instruction it is blocked on (a deadline, an edge detector). ``If`` and
``While`` become conditional jumps; ``CallPlan`` of another plan inlines its
steps, so there is no stack and a plan cannot call itself. Plans are updated
once per cycle (they are transducers): ``update(now)`` runs instructions
until one blocks, the plan ends, or a loop jumps back (a loop body runs at
most once per cycle, so a plan never hangs a cycle).

Steps: ``Start``/``Stop`` a behavior switch or another plan; ``Do`` call a
function; ``Wait`` until a condition holds; ``TriggerWhen`` wait for a
condition to *become* true; ``Sleep`` for a time; ``If``; ``While``;
``CallPlan``. A plan made with ``loop=True`` starts over when it ends (the main
plan of seed 7.4). Stopping a plan also stops what it started and has not
stopped itself.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, Union, cast


class Startable(Protocol):
    def start(self) -> None: ...

    def stop(self) -> None: ...

    @property
    def running(self) -> bool: ...


Condition = Callable[[], object]
"""Anything callable for a truth value: a ``Signal`` or a function."""


@dataclass(frozen=True)
class Start:
    target: Startable


@dataclass(frozen=True)
class Stop:
    target: Startable


@dataclass(frozen=True)
class Do:
    action: Callable[[], object]


@dataclass(frozen=True)
class Wait:
    condition: Condition


@dataclass(frozen=True)
class TriggerWhen:
    """Wait for the condition to turn true while waiting (an edge, not a level)."""

    condition: Condition


@dataclass(frozen=True)
class Sleep:
    seconds: float


@dataclass(frozen=True)
class If:
    condition: Condition
    then: Sequence[Step]
    otherwise: Sequence[Step] = ()


@dataclass(frozen=True)
class While:
    condition: Condition
    body: Sequence[Step]


@dataclass(frozen=True)
class CallPlan:
    """Inline another plan's steps here (compile time; no stack)."""

    plan: Plan


Step = Union[Start, Stop, Do, Wait, TriggerWhen, Sleep, If, While, CallPlan]  # noqa: UP007


# -- instructions ---------------------------------------------------------------
@dataclass(frozen=True)
class _Ins:
    op: str  # start stop do wait trigger sleep jump_if_not jump
    arg: object = None
    target: int = -1  # jump destination


class PlanError(Exception):
    pass


def _flatten(steps: Sequence[Step], out: list[_Ins], calling: tuple[str, ...]) -> None:
    for s in steps:
        if isinstance(s, Start):
            out.append(_Ins("start", s.target))
        elif isinstance(s, Stop):
            out.append(_Ins("stop", s.target))
        elif isinstance(s, Do):
            out.append(_Ins("do", s.action))
        elif isinstance(s, Wait):
            out.append(_Ins("wait", s.condition))
        elif isinstance(s, TriggerWhen):
            out.append(_Ins("trigger", s.condition))
        elif isinstance(s, Sleep):
            out.append(_Ins("sleep", s.seconds))
        elif isinstance(s, If):
            branch = len(out)
            out.append(_Ins("jump_if_not", s.condition))
            _flatten(s.then, out, calling)
            if s.otherwise:
                skip = len(out)
                out.append(_Ins("jump"))
                out[branch] = _Ins("jump_if_not", s.condition, len(out))
                _flatten(s.otherwise, out, calling)
                out[skip] = _Ins("jump", None, len(out))
            else:
                out[branch] = _Ins("jump_if_not", s.condition, len(out))
        elif isinstance(s, While):
            top = len(out)
            out.append(_Ins("jump_if_not", s.condition))
            _flatten(s.body, out, calling)
            out.append(_Ins("jump", None, top))
            out[top] = _Ins("jump_if_not", s.condition, len(out))
        elif isinstance(s, CallPlan):
            if s.plan.name in calling:
                chain = " -> ".join((*calling, s.plan.name))
                raise PlanError(f"plans are stackless and cannot recurse: {chain}")
            _flatten(s.plan.steps, out, (*calling, s.plan.name))
        else:
            raise PlanError(f"not a plan step: {s!r}")


@dataclass(eq=False)
class Plan:
    """A stackless sequencer; also a ``Startable`` that other plans start and stop."""

    name: str
    steps: Sequence[Step]
    loop: bool = False
    program: list[_Ins] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.program = []
        _flatten(self.steps, self.program, (self.name,))
        self.pc = 0
        self.running = False
        self.finished = False
        self._scratch: object = None
        self._entered = False
        self._started: list[Startable] = []

    # -- Startable ------------------------------------------------------------
    def start(self) -> None:
        """(Re)start from the first step."""
        self.running = True
        self.finished = False
        self.pc = 0
        self._entered = False

    def stop(self) -> None:
        """Stop, and stop what this plan started and has not stopped."""
        for t in reversed(self._started):
            t.stop()
        self._started.clear()
        self.running = False
        self.pc = 0
        self._entered = False

    @property
    def blocked_on(self) -> str | None:
        """The instruction a running plan waits at (for status displays)."""
        if not self.running or self.pc >= len(self.program):
            return None
        return self.program[self.pc].op

    # -- running -------------------------------------------------------------
    def update(self, now: float) -> bool:
        """Run until blocked; returns whether the plan is still running."""
        if not self.running:
            return False
        prog = self.program
        while True:
            if self.pc >= len(prog):
                self._started.clear()
                if self.loop:
                    self._goto(0)
                    return True  # starting over is a jump back: next cycle
                self.running = False
                self.finished = True
                return False
            ins = prog[self.pc]
            op = ins.op
            if op == "start":
                t = cast(Startable, ins.arg)
                t.start()
                if t not in self._started:
                    self._started.append(t)
            elif op == "stop":
                t = cast(Startable, ins.arg)
                t.stop()
                if t in self._started:
                    self._started.remove(t)
            elif op == "do":
                assert callable(ins.arg)
                ins.arg()
            elif op == "wait":
                assert callable(ins.arg)
                if not ins.arg():
                    return True
            elif op == "trigger":
                assert callable(ins.arg)
                value = bool(ins.arg())
                if not self._entered:
                    self._entered = True
                    self._scratch = False  # armed once seen false
                if not value:
                    self._scratch = True
                    return True
                if not self._scratch:
                    return True
            elif op == "sleep":
                if not self._entered:
                    self._entered = True
                    self._scratch = now + float(ins.arg)  # type: ignore[arg-type]
                assert isinstance(self._scratch, float)
                if now < self._scratch:
                    return True
            elif op == "jump_if_not":
                assert callable(ins.arg)
                if not ins.arg():
                    self._goto(ins.target)  # always forward: out of an If or While
                    continue
            elif op == "jump":
                back = ins.target <= self.pc
                self._goto(ins.target)
                if back:
                    return True  # one loop iteration per cycle
                continue
            self.pc += 1
            self._entered = False

    def _goto(self, target: int) -> None:
        self.pc = target
        self._entered = False

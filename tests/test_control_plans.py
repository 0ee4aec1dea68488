"""Plans as stackless sequencers (seed 6.3.4, 7.4)."""

from __future__ import annotations

import pytest

from hivemind.control import (
    CallPlan,
    Do,
    If,
    Network,
    Plan,
    PlanError,
    Sleep,
    Start,
    Stop,
    TriggerWhen,
    Wait,
    While,
)
from hivemind.drivers.clock import ManualClock


def test_straight_and_left() -> None:
    net = Network()
    follow = net.switch("follow-corridor")
    turn = net.switch("left-turn")
    wall = {"v": False}
    turned = {"n": 0}
    ballistic_left_turn = Plan(
        "ballistic-left-turn", [Start(turn), Do(lambda: turned.update(n=turned["n"] + 1))]
    )
    plan = Plan(
        "straight-and-left",
        [
            Start(follow),
            Wait(lambda: wall["v"]),
            Stop(follow),
            CallPlan(ballistic_left_turn),
        ],
    )
    plan.start()
    assert plan.update(0.0) and follow.running and plan.blocked_on == "wait"
    assert plan.update(0.1) and follow.running
    wall["v"] = True
    assert not plan.update(0.2)
    assert plan.finished and not follow.running and turn.running and turned["n"] == 1


def test_if_and_while_and_one_loop_iteration_per_cycle() -> None:
    log: list[str] = []
    state = {"n": 0, "big": False}

    def tick() -> None:
        state["n"] += 1
        log.append(f"tick{state['n']}")

    plan = Plan(
        "p",
        [
            If(
                lambda: state["big"],
                [Do(lambda: log.append("big"))],
                [Do(lambda: log.append("small"))],
            ),
            While(lambda: state["n"] < 3, [Do(tick)]),
            If(lambda: True, [Do(lambda: log.append("end"))]),
        ],
    )
    plan.start()
    cycles = 0
    while plan.update(float(cycles)):
        cycles += 1
    assert log == ["small", "tick1", "tick2", "tick3", "end"]
    assert cycles == 3  # each jump back yields to the next cycle


def test_sleep_uses_the_cycle_time() -> None:
    clock = ManualClock(5.0)
    done: list[float] = []
    plan = Plan("p", [Sleep(0.5), Do(lambda: done.append(clock.now()))])
    plan.start()
    while plan.update(clock.now()):
        clock.advance(0.125)  # exact in binary: no rounding at the deadline
    assert done == [5.5]


def test_trigger_when_waits_for_a_fresh_edge_and_loops() -> None:
    changed = {"v": True}  # already true when the plan starts: not a trigger
    runs: list[int] = []
    main = Plan("main", [TriggerWhen(lambda: changed["v"]), Do(lambda: runs.append(1))], loop=True)
    main.start()
    main.update(0)
    assert runs == []
    changed["v"] = False
    main.update(1)
    changed["v"] = True
    main.update(2)
    assert runs == [1]
    main.update(3)  # back at the trigger, condition still true: waits
    main.update(4)
    assert runs == [1] and main.running


def test_stopping_a_plan_stops_what_it_started() -> None:
    net = Network()
    approach = net.switch("approach")
    inner = Plan("inner", [Start(approach), Wait(lambda: False)])
    outer = Plan("outer", [Start(inner), Wait(lambda: False)])
    outer.start()
    outer.update(0)
    inner.update(0)
    assert inner.running and approach.running
    outer.stop()
    assert not inner.running and not approach.running


def test_plans_cannot_recurse() -> None:
    a = Plan("a", [])
    b = Plan("b", [CallPlan(a)])
    with pytest.raises(PlanError, match="stackless"):
        Plan("b", [CallPlan(b)])
    assert b.program == []

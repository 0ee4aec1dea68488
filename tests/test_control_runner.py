"""The fixed-rate cycle runner on a manual clock."""

from __future__ import annotations

import pytest

from hivemind.control import CycleRunner, Network
from hivemind.drivers.clock import ManualClock


def test_cycles_start_on_their_slots() -> None:
    clock = ManualClock(10.0)
    starts: list[float] = []
    runner = CycleRunner(clock, 10.0, starts.append)
    stats = runner.run(cycles=5)
    assert starts == pytest.approx([10.0, 10.1, 10.2, 10.3, 10.4])
    assert stats.cycles == 5 and stats.overruns == 0 and stats.skipped == 0


def test_overruns_are_counted_and_missed_slots_skipped() -> None:
    clock = ManualClock(0.0)
    work = iter([0.02, 0.25, 0.05, 0.1, 0.0])  # seconds each step "takes"
    starts: list[float] = []

    def step(now: float) -> None:
        starts.append(now)
        clock.advance(next(work))

    runner = CycleRunner(clock, 10.0, step)
    stats = runner.run(cycles=5)
    # 0.0 ok; 0.1 runs to 0.35 (slots 0.2, 0.3 skipped); 0.4 ok; 0.5 runs to exactly 0.6: ok
    assert starts == pytest.approx([0.0, 0.1, 0.4, 0.5, 0.6])
    assert stats.overruns == 1 and stats.skipped == 2
    assert stats.busy_max == pytest.approx(0.25)
    assert stats.load(runner.period) == pytest.approx(0.42 / 5 / 0.1)


def test_run_until_and_stop() -> None:
    clock = ManualClock(0.0)
    runner = CycleRunner(clock, 100.0, lambda now: None)
    stats = runner.run(until=0.5)
    assert stats.cycles == 50

    count = {"n": 0}

    def step(now: float) -> None:
        count["n"] += 1
        if count["n"] == 3:
            stopper.stop()

    stopper = CycleRunner(clock, 100.0, step)
    assert stopper.run().cycles == 3


def test_runner_drives_a_network() -> None:
    clock = ManualClock(0.0)
    net = Network()
    ticks = net.source("t", clock.now)
    CycleRunner(clock, 10.0, net.step).run(cycles=3)
    assert net.cycles == 3 and ticks.value == pytest.approx(0.2)

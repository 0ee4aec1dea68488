"""The testbed clock: sim time in shared memory, lockstep with real robot processes."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.devices.sim_clock import SimClockServer
from hivemind.drivers.clock import ClockStopped, ManualClock, WallClock, open_clock

# A robot-like process: a 10 Hz loop that burns a random 20-80 ms of CPU per tick
# (several 1/60 s world steps), and records the sim time at which each tick woke.
ROBOT = r"""
import json, random, sys, time
from hivemind.drivers.clock import open_clock
clock = open_clock("sim://" + sys.argv[1], robot_id=int(sys.argv[2]))
ticks, woke = int(sys.argv[3]), []
rng = random.Random(int(sys.argv[2]))
t = 0.0
for k in range(ticks):
    t = (k + 1) * 0.1
    clock.sleep_until(t)
    woke.append(clock.now())
    end = time.perf_counter() + rng.uniform(0.02, 0.08)
    while time.perf_counter() < end:
        pass
print(json.dumps(woke))
clock.close()
"""


def run_lockstep(tmp_path: Path, robots: int, ticks: int, *, grace: float = 5.0,
                 hang_after: int | None = None) -> tuple[list[list[float]], float]:
    dt = 1.0 / 60
    with SimClockServer(tmp_path / "clock.sock", speed=0, lockstep=True, grace=grace) as clock:
        procs = [subprocess.Popen([sys.executable, "-c", ROBOT, clock.name, str(i + 1),
                                   str(ticks)], stdout=subprocess.PIPE, text=True)
                 for i in range(robots)]
        try:
            deadline = time.monotonic() + 60  # hang guard
            while len(clock.participants) < robots or clock.next_wake() is None or any(
                    p.wake_at is None for p in clock.participants):
                clock.poll(0.05)
                assert time.monotonic() < deadline, "robots never connected"
            step = 0
            while any(p.poll() is None for p in procs):
                if hang_after is not None and step == hang_after:
                    procs[0].send_signal(19)  # SIGSTOP: robot 1 hangs mid-run
                if clock.may_advance_to((step + 1) * dt):
                    step += 1
                    clock.publish(step * dt)
                    clock.poll(0)
                else:
                    clock.poll(0.01)
                assert time.monotonic() < deadline, "lockstep run hung"
                if hang_after is not None and procs[1].poll() is not None:
                    break
            outputs = []
            for p in procs:
                if p.poll() is None:
                    p.kill()
                out, _ = p.communicate(timeout=10)
                outputs.append(json.loads(out) if out.strip() else [])
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                    p.wait()
        return outputs, clock.time


def test_lockstep_every_tick_at_its_sim_time_under_cpu_load(tmp_path: Path) -> None:
    outputs, _ = run_lockstep(tmp_path, robots=2, ticks=15)
    for woke in outputs:
        assert woke == pytest.approx([(k + 1) * 0.1 for k in range(15)], abs=1e-9)


def test_a_hung_robot_does_not_stop_the_world(tmp_path: Path) -> None:
    outputs, reached = run_lockstep(tmp_path, robots=2, ticks=10, grace=0.5, hang_after=12)
    # robot 2 finished all its ticks on time although robot 1 hung at 0.2 s
    assert outputs[1] == pytest.approx([(k + 1) * 0.1 for k in range(10)], abs=1e-9)
    assert reached >= 1.0


def wait_for_hello(clock: SimClockServer, robot_id: int) -> None:
    """Serve the clock until the robot's hello is in (a hang guard, not a timing)."""
    deadline = time.monotonic() + 10
    while [p.robot_id for p in clock.participants] != [robot_id]:
        clock.poll(0.1)
        assert time.monotonic() < deadline, "hello never arrived"


def test_real_time_mode_does_not_wait(tmp_path: Path) -> None:
    with SimClockServer(tmp_path / "c.sock", speed=1.0, lockstep=False) as clock:
        assert clock.may_advance_to(10.0)
        robot = open_clock(clock.url, robot_id=3)
        try:
            clock.publish(1.25)
            assert robot.now() == 1.25
            wait_for_hello(clock, 3)
        finally:
            robot.close()  # type: ignore[attr-defined]


def test_a_clock_deep_in_the_file_system_binds_and_robots_reach_it(tmp_path: Path) -> None:
    """A run directory whose clock.sock is longer than a socket address holds (pytest's own
    tmp_path with a long test name and a run's name was, once): the testbed's clock binds it
    and a robot says hello all the same (before, OSError: AF_UNIX path too long)."""
    deep = tmp_path / ("run-" + "x" * 60) / ("y" * 60)
    deep.mkdir(parents=True)
    assert len(str(deep / "clock.sock")) > 108
    with SimClockServer(deep / "clock.sock", speed=1.0, lockstep=False) as clock:
        assert (deep / "clock.sock").exists()
        robot = open_clock(clock.url, robot_id=4)
        try:
            wait_for_hello(clock, 4)
        finally:
            robot.close()  # type: ignore[attr-defined]


def test_sleeping_robot_is_told_when_the_testbed_goes_away(tmp_path: Path) -> None:
    clock = SimClockServer(tmp_path / "c.sock")
    robot = open_clock(clock.url)
    clock.close()
    try:
        with pytest.raises(ClockStopped):
            robot.sleep_until(5.0)
    finally:
        robot.close()  # type: ignore[attr-defined]


def test_clock_urls() -> None:
    assert isinstance(open_clock("wall"), WallClock)
    with pytest.raises(ValueError, match="accepted forms: wall, sim://NAME"):
        open_clock("ntp://pool")


def test_manual_clock_jumps_when_the_driver_sleeps() -> None:
    clock = ManualClock()
    clock.sleep_until(2.5)
    assert clock.now() == 2.5
    clock.advance(0.5)
    assert clock.now() == 3.0
    with pytest.raises(ValueError):
        clock.advance(-1)


def test_asking_for_now_again_and_again_cannot_stall_lockstep(tmp_path: Path) -> None:
    """A timer one rounding error short of firing asks to sleep until a time already
    reached; it wakes at the next step, so the world keeps moving."""
    import threading

    with SimClockServer(tmp_path / "c.sock", speed=0, lockstep=True, grace=30) as clock:
        robot = open_clock(clock.url, robot_id=1)
        seen: list[float] = []

        def busy_timer() -> None:
            for _ in range(20):
                robot.sleep_until(robot.now())  # "now", again and again
                seen.append(robot.now())

        thread = threading.Thread(target=busy_timer)
        thread.start()
        step, deadline = 0, time.monotonic() + 30
        while thread.is_alive():
            clock.poll(0.01)
            if clock.participants and clock.may_advance_to((step + 1) / 60):
                step += 1
                clock.publish(step / 60)
            assert time.monotonic() < deadline, "lockstep stalled"
        thread.join()
        robot.close()  # type: ignore[attr-defined]
    assert len(seen) == 20
    assert all(b > a for a, b in zip(seen, seen[1:], strict=False))  # time moved every time

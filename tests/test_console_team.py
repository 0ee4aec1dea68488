"""The console in one process on a manual clock and the in-process bus: what it draws,
learns, tells, stores and reloads. Robots here are plain peer cores with the robots'
aggregation functions; the multi-process tests are in test_console_processes.py."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from hivemind.console.history import connect, timeline
from hivemind.console.picture import place, target_look, travelled_m
from hivemind.console.service import Console, ConsoleOptions
from hivemind.drivers.clock import ManualClock
from hivemind.drivers.net import Transport, open_transport
from hivemind.peer.catalog import landmark_pair, peer_comm_77
from hivemind.peer.core import PeerConfig, PeerCore
from hivemind.places import TopoMap
from hivemind.roles import Role
from hivemind.worldfile import WorldError

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"
NU = TopoMap.from_file(WORLD)
IDX = NU.index
PERIOD, TIMEOUT = 0.5, 2.0
OBJECT = Role.OBJECT.bit
_bus = itertools.count()


def test_the_map_is_read_from_the_world_file() -> None:
    assert len(NU.landmarks) == 13 and len(NU.corridors) == 14
    assert NU.landmarks[0].name == "gauntlet" and NU.exit == "gauntlet"
    assert NU.has_corridor(IDX["reader"], IDX["ming"])
    assert not NU.has_corridor(IDX["reader"], IDX["rob"])
    # The console reads the world file with the one reader of the format: errors name the line.
    with pytest.raises(WorldError, match=r"<map>:7: corridor\[0\]\.to: unknown landmark"):
        TopoMap.from_text('[[landmark]]\nname = "a"\nx = 0\ny = 0\n'
                          '[[corridor]]\nfrom = "a"\nto = "nowhere"\n')
    with pytest.raises(WorldError, match="cannot read"):
        TopoMap.from_file("/nonexistent/world.toml")


def test_robots_are_placed_from_source_destination_and_odometry() -> None:
    g, lynn, rob = IDX["gauntlet"], IDX["lynn"], IDX["rob"]
    assert travelled_m((100, 200), (1600, 2200)) == 2.5
    at = place(NU, g, lynn, 0.0)  # gauntlet (0, 3) heading for lynn (0, 0): north
    assert at is not None and (at.x, at.y, at.heading, at.how) == (0.0, 3.0, 270.0, "corridor")
    half = place(NU, g, lynn, 1.5)
    assert half is not None and (half.x, half.y) == (0.0, 1.5)
    past = place(NU, g, rob, 9.0)  # clamped at the destination; south is 90 degrees
    assert past is not None and (past.x, past.y, past.heading) == (0.0, 6.0, 90.0)
    still = place(NU, g, g, 3.0)
    assert still is not None and (still.x, still.y, still.heading, still.how) == (
        0.0, 3.0, None, "node")
    assert place(NU, 99, g, 0.0) is None


def test_the_target_corridor_colours() -> None:
    assert target_look("find", [], {1, 2}).colour == "green"  # type: ignore[union-attr]
    assert target_look("sentry", [1], {1, 2}).colour == "blue"  # type: ignore[union-attr]
    assert target_look("sentry", [1, 2], {1, 2}).colour == "red"  # type: ignore[union-attr]
    assert target_look("sentry", [3], {1, 2}).colour == "grey"  # type: ignore[union-attr]
    assert target_look("announce", [1], {1}) is None


class Robot:
    """A robot's peer layer only, on the in-process bus."""

    def __init__(self, robot_id: int, bus: str, clock: ManualClock) -> None:
        self.clock = clock
        self.core = PeerCore(peer_comm_77(robot_id, 13).schema,
                             PeerConfig(robot_id=robot_id, period=PERIOD, timeout=TIMEOUT),
                             incarnation=1000 + robot_id, now=clock.now())
        self.net: Transport = open_transport(f"mem://{bus}")

    def pump(self) -> None:
        while (data := self.net.recv(0.0)) is not None:
            self.core.receive(data, self.clock.now())
        for datagram in self.core.tick(self.clock.now()):
            self.net.send(datagram)


@pytest.fixture
def bus() -> str:
    return f"console-test-{next(_bus)}"


@pytest.fixture
def make_console(tmp_path: Path, bus: str) -> Iterator[Any]:
    opened: list[Console] = []

    def make(clock: ManualClock, db: str = "memory.db") -> Console:
        c = Console(ConsoleOptions(net=f"mem://{bus}", db=str(tmp_path / db), map=NU,
                                   period=PERIOD, timeout=TIMEOUT), clock=clock)
        c.open()
        opened.append(c)
        return c

    yield make
    for c in opened:
        c.close()


def run_for(seconds: float, clock: ManualClock, console: Console, *robots: Robot) -> None:
    """Step everyone until the clock has moved ``seconds`` (the console's steps move it)."""
    end = clock.now() + seconds
    while clock.now() < end:
        for r in robots:
            r.pump()
        console.step()


def test_rejected_commands_change_nothing_and_accepted_ones_reach_the_team(
        make_console: Any, bus: str) -> None:
    clock = ManualClock(100.0)
    console = make_console(clock)
    robot = Robot(1, bus, clock)
    try:
        reply = console.handle("find green", "test", clock.now())
        assert reply.lines[:3] == ("ok.", "Cerebus find green.", "OK. Activating team.....")
        sent = console.core.local_value("role_bindings")
        assert sent == (("find", Role.ACTIVITY.bit), ("green", OBJECT))
        for bad in ("find purple", "fnd green", "stop please", "status", "help"):
            console.handle(bad, "test", clock.now())
            assert console.core.local_value("role_bindings") == sent
        run_for(2 * PERIOD, clock, console, robot)
        assert robot.core.joint("role_bindings") == sent
        status = console.handle("status", "test", clock.now()).lines
        assert status[0].startswith("Cerebus: find green for ")
        assert status[1].startswith("robot 1: alive, heard ")
    finally:
        robot.net.close()


def test_the_console_learns_tells_and_forgets_on_a_new_command(make_console: Any,
                                                                 bus: str) -> None:
    clock = ManualClock(100.0)
    console = make_console(clock)
    r1, r2 = Robot(1, bus, clock), Robot(2, bus, clock)
    ming_reader = landmark_pair(IDX["ming"], IDX["reader"])
    rows = [0] * 13
    rows[IDX["gauntlet"]] = 1 << IDX["lynn"]
    try:
        console.handle("find green", "test", clock.now())
        run_for(console.view.settle, clock, console, r1, r2)
        r1.core.set_values({"searched": tuple(rows), "self_know_location": OBJECT,
                            "role_locations": {2: ming_reader}, "source_node": IDX["gauntlet"],
                            "dest_node": IDX["lynn"], "base_x": 5000, "base_y": 0})
        run_for(2 * PERIOD, clock, console, r1, r2)
        state = console._state(clock.now())
        assert state["searched"] == [[IDX["gauntlet"], IDX["lynn"]]]
        assert state["target"]["colour"] == "green" and state["target"]["seen_by"] == [1]
        assert state["target"]["names"] == ["ming", "reader"]
        one = next(r for r in state["robots"] if r["id"] == 1)
        assert one["pos"] == [0.0, 3.0] and one["heading"] == 270.0  # anchored at first hearing
        r1.core.set_value("base_x", 6500)  # 1.5 m further along
        run_for(2 * PERIOD, clock, console, r1, r2)
        one = next(r for r in console._state(clock.now())["robots"] if r["id"] == 1)
        assert one["pos"] == [0.0, 1.5]
        # robot 1 knows the object: the console tells the searched corridors but not the location
        told = console.view.console_values(console.core)
        assert told["searched"] == tuple(rows) and told["self_know_location"] is None
        # robot 1 dies: the console now tells the team where the object is (robot 2 learns it)
        r1.net.close()
        run_for(TIMEOUT + 2 * PERIOD, clock, console, r2)
        assert 1 not in console.core.alive()
        assert next(r for r in console._state(clock.now())["robots"] if r["id"] == 1)["pos"] is None
        assert r2.core.joint("role_locations")[2] == ming_reader
        assert r2.core.joint("self_know_location") & OBJECT
        assert r2.core.joint("searched") == tuple(rows)
        # a new command is a new search: the memory restarts, old records are ignored a while
        r2.core.set_value("searched", tuple(rows))  # not yet cleared by robot 2
        console.handle("find red", "test", clock.now())
        run_for(PERIOD, clock, console, r2)
        assert console.view.knowledge.is_empty()
        assert console.view.console_values(console.core)["searched"] is None
    finally:
        r1.net.close()
        r2.net.close()


def test_memory_survives_a_restart_and_history_tells_the_run(make_console: Any, bus: str,
                                                              tmp_path: Path) -> None:
    clock = ManualClock(100.0)
    first = make_console(clock, "team.db")
    robot = Robot(1, bus, clock)
    ming_reader = landmark_pair(IDX["ming"], IDX["reader"])
    try:
        first.handle("sentry green", "test", clock.now())
        run_for(first.view.settle, clock, first, robot)
        robot.core.set_values({"self_know_location": OBJECT, "role_locations": {2: ming_reader}})
        run_for(2 * PERIOD, clock, first, robot)
        first.handle("fnd", "test", clock.now())
        first.close()
        robot.net.close()

        second = make_console(clock, "team.db")
        assert second.view.command is not None and second.view.command.text == "sentry green"
        assert second.reloaded == "sentry green; object near ming-reader"
        joiner = Robot(2, bus, clock)
        try:
            run_for(PERIOD, clock, second, joiner)  # one period: the joiner knows it all
            assert joiner.core.joint("role_bindings") == (
                ("sentry", Role.ACTIVITY.bit), ("green", OBJECT))
            assert joiner.core.joint("role_locations")[2] == ming_reader
        finally:
            joiner.net.close()
        second.close()
    finally:
        robot.net.close()
    with connect(tmp_path / "team.db") as db:
        run1 = list(timeline(db, 1))
        run2 = list(timeline(db, 2))
    text1 = "\n".join(run1)
    assert "console   > sentry green   [test]  -> sent ((sentry . 32) (green . 4))" in text1
    assert "Sentries online.." in text1
    assert "robot 1   joined (incarnation 000003e9)" in text1
    assert "knows object near ming-reader" in text1
    assert "console   > fnd   [test]\n" in text1 + "\n"
    assert run1[-1].startswith(" ") and "console   stop (" in run1[-1]
    assert "reloaded from memory: sentry green; object near ming-reader" in run2
    assert any("robot 2   joined" in line for line in run2)

"""Landmark-to-landmark lookup tables and the trapping path around a blocked landmark
(seed 7.3.3-7.3.4)."""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path

import pytest
from scenes import WORLDS, floor

from hivemind.places import LookupTable, TopoMap, lookup_vector, trapping_path

WORLD_FILES = sorted(WORLDS.glob("*.toml"))


def hops(tmap: TopoMap, root: int, blocked: frozenset[int] = frozenset()) -> dict[int, int]:
    dist = {root: 0}
    queue = deque([root])
    while queue:
        n = queue.popleft()
        for nb in tmap.neighbours(n):
            if nb not in dist and nb not in blocked:
                dist[nb] = dist[n] + 1
                queue.append(nb)
    return dist


@pytest.mark.parametrize("path", WORLD_FILES, ids=lambda p: p.stem)
def test_following_the_table_reaches_every_landmark_by_a_shortest_route(path: Path) -> None:
    tmap = TopoMap.from_file(path)
    table = LookupTable.build(tmap)
    n = len(tmap)
    for root in range(n):
        dist = hops(tmap, root)
        for dest in range(n):
            if dest == root:
                assert table.direction(root, dest) is None
                continue
            # Walk it the way a robot does: face the table's heading, drive to the next
            # landmark in that direction, look the table up again there.
            at, steps = root, 0
            while at != dest:
                heading = table.direction(at, dest)
                assert heading is not None
                nxt = tmap.neighbour_towards(at, heading)
                assert nxt is not None
                at, steps = nxt, steps + 1
            assert steps == dist[dest]
            assert table.path(root, dest)[-1] == dest


def test_entries_are_inherited_from_the_parent_except_at_the_root() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    table = LookupTable.build(tmap)
    i = tmap.index
    lynn = i["lynn"]
    # From lynn every landmark is reached either through gauntlet (south, 90) or brian (west).
    assert table.direction(lynn, i["gauntlet"]) == 90.0
    assert table.direction(lynn, i["rob"]) == 90.0
    assert table.direction(lynn, i["aaron"]) == 90.0  # via rob: 3 hops, the lounge way is 4
    assert table.direction(lynn, i["lounge"]) == 0.0
    assert table.direction(lynn, i["reader"]) == 0.0
    assert {table.direction(lynn, d) for d in range(len(tmap)) if d != lynn} == {0.0, 90.0}


def test_the_trapping_path_goes_around_the_teammates_landmark() -> None:
    """Seed 7.3.4: robot 2 at lynn; robot 1 saw the intruder going from rob to aaron and is
    at rob. The ordinary route to aaron passes rob; the lookup vector avoids it."""
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    table = LookupTable.build(tmap)
    assert table.path(i["lynn"], i["aaron"]) == [i["lynn"], i["gauntlet"], i["rob"], i["aaron"]]
    blocked = frozenset({i["rob"]})
    path = trapping_path(tmap, i["lynn"], i["aaron"], blocked)
    assert [tmap.names[p] for p in path] == ["lynn", "brian", "pinku", "lounge", "aaron"]
    vector = lookup_vector(tmap, i["lynn"], i["aaron"], blocked)
    for a, b in zip(path, path[1:], strict=False):
        assert vector[a] == b
    assert vector[i["aaron"]] == i["aaron"]
    off_path = set(range(len(tmap))) - set(path)
    assert all(vector[n] == n for n in off_path)  # "replan from here"
    # The direction at each step comes from the ordinary table.
    assert table.direction(i["lynn"], vector[i["lynn"]]) == 0.0


def test_no_way_around_leaves_every_entry_pointing_to_itself() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    # reader is only reachable through ming.
    vector = lookup_vector(tmap, i["lynn"], i["reader"], frozenset({i["ming"]}))
    assert vector == tuple(range(len(tmap)))
    assert trapping_path(tmap, i["lynn"], i["reader"], frozenset({i["ming"]})) == []


def drive(pilot: object, robot: object, cycles: int) -> list[str]:
    """Run the robot's cycle until its pilot arrives (``cycles`` at most): its arrivals."""
    for _ in range(cycles):
        robot.cycle()  # type: ignore[attr-defined]
        if pilot.arrived:  # type: ignore[attr-defined]
            break
    return [pilot.map.names[a.landmark] for a in pilot.arrivals]  # type: ignore[attr-defined]


def test_a_robot_takes_the_trapping_path_on_the_testbed() -> None:
    import dataclasses

    from scenes import nearest_landmark, pilot_in

    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.worldfile import load_world

    path = WORLDS / "nu-3west.toml"
    spec = dataclasses.replace(load_world(path), objects=[])
    with World(spec, 1, camera=CameraConfig(width=80, height=60)) as world:
        pilot, robot = pilot_in(world, path, "lynn", 0.0, (80, 60))
        pilot.goto("aaron", avoid=["rob"])  # type: ignore[attr-defined]
        assert drive(pilot, robot, 900) == ["brian", "pinku", "lounge", "aaron"]
        truth, off = nearest_landmark(world, pilot)
        assert pilot.map.names[truth] == "aaron" and off < 0.4  # type: ignore[attr-defined]


def test_a_robot_keeps_clear_of_a_teammates_post_and_turns_on_the_spot_to_look() -> None:
    """``keep_clear`` (the exit's guard stands there) routes like the trapping path, but not
    away from a destination that is itself kept clear; ``face`` turns without moving."""
    import dataclasses

    from scenes import nearest_landmark, pilot_in

    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.places import angle_diff
    from hivemind.worldfile import load_world

    path = WORLDS / "nu-3west.toml"
    spec = dataclasses.replace(load_world(path), objects=[])
    with World(spec, 1, camera=CameraConfig(width=80, height=60)) as world:
        pilot, robot = pilot_in(world, path, "lynn", 0.0, (80, 60))
        pilot.keep_clear([pilot.map.index["rob"]])  # type: ignore[attr-defined]
        pilot.goto("aaron")  # type: ignore[attr-defined]
        assert drive(pilot, robot, 900) == ["brian", "pinku", "lounge", "aaron"]
        pilot.goto("rob")  # type: ignore[attr-defined]  # the kept-clear landmark itself
        assert drive(pilot, robot, 600)[4:] == ["rob"]
        x0, y0, _ = world.robot(1).pose()
        heading = math.degrees(pilot.reckoner.heading)  # type: ignore[attr-defined]
        pilot.face(heading + 90.0)  # type: ignore[attr-defined]
        assert pilot.phase == "facing"  # type: ignore[attr-defined]
        for _ in range(100):
            robot.cycle()  # type: ignore[attr-defined]
            if pilot.phase != "facing":  # type: ignore[attr-defined]
                break
        assert pilot.phase == "arrived"  # type: ignore[attr-defined]
        _, _, yaw = world.robot(1).pose()
        assert abs(angle_diff(math.degrees(yaw), heading + 90.0)) < 10.0
        x1, y1, _ = world.robot(1).pose()
        assert math.dist((x0, y0), (x1, y1)) < 0.15
        truth, off = nearest_landmark(world, pilot)
        assert pilot.map.names[truth] == "rob" and off < 0.5  # type: ignore[attr-defined]


TEE = floor("tee", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (24.0, 0.0), "d": (12.0, -10.0)},
            [("a", "b"), ("b", "c"), ("b", "d")])


def test_two_robots_nose_to_nose_at_a_junction_give_way_and_pass(tmp_path: Path) -> None:
    """Two robots at one junction, each wanting the corridor behind the other, with no way
    round (a comb's spine): each gives way (backs off), then they pass and both arrive.
    Before, each stood blocked by the other for the rest of the run."""
    from hil.run.in_process import InProcessRobot
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.behaviors import Pilot
    from hivemind.perception import CameraGeometry
    from hivemind.worldfile import RobotStart, load_world

    path = tmp_path / "tee.toml"
    path.write_text(TEE)
    starts = [RobotStart(1, "", 0.0, 11.7, 0.0), RobotStart(2, "", 180.0, 12.3, 0.0)]
    with World(load_world(path), starts, camera=CameraConfig(width=80, height=60)) as world:
        tmap = TopoMap.from_file(path)
        bots = []
        for start, offset, goal in ((starts[0], (-0.3, 0.0), "c"), (starts[1], (0.3, 0.0), "a")):
            pilot = Pilot(tmap, CameraGeometry(80, 60), "b", start.heading_deg, offset=offset)
            pilot.goto(goal)
            bots.append(InProcessRobot(world, start.robot_id, pilot))
        for _ in range(1200):  # lockstep: both sense, both command, the world steps once
            for bot in bots:
                bot.body.set_velocity_targets(*bot.pilot.cycle(bot.sense()))
            for _ in range(bots[0].steps_per_cycle):
                world.step()
            if all(bot.pilot.arrived for bot in bots):
                break
        for bot, goal in zip(bots, ("c", "a"), strict=True):
            x, y, _ = bot.body.pose()
            assert bot.pilot.arrived, (bot.robot_id, bot.pilot.phase, (x, y))
            assert math.dist((x, y), tmap.xy[tmap.index[goal]]) < 1.0, (bot.robot_id, x, y)


def test_a_robot_beside_a_guard_with_a_wall_behind_steps_aside_and_passes(tmp_path: Path
                                                                           ) -> None:
    """The bench's random-21-s24000737 (seed 257): the stalker centred on the junction the
    guard stands at, beside it, and then wanted the corridor beyond the guard, with the wall
    a hand's breadth behind it: no way round, no room to give way. It stood there blocked
    for the last 240 s of the run. Now it steps aside along the junction's other corridor
    and passes the guard."""
    from hil.run.in_process import InProcessRobot
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.behaviors import Pilot
    from hivemind.perception import CameraGeometry
    from hivemind.worldfile import RobotStart, load_world

    path = tmp_path / "tee.toml"
    path.write_text(TEE)
    # The guard (robot 1, no program: it stands) at b's centre; robot 2 between it and the
    # wall of the a-c corridor, facing d, whose corridor the guard stands in the mouth of.
    starts = [RobotStart(1, "", 270.0, 12.0, 0.0), RobotStart(2, "", 270.0, 12.0, 0.45)]
    with World(load_world(path), starts, camera=CameraConfig(width=80, height=60)) as world:
        tmap = TopoMap.from_file(path)
        pilot = Pilot(tmap, CameraGeometry(80, 60), "b", 270.0, offset=(0.0, 0.45))
        pilot.goto("d")
        bot = InProcessRobot(world, 2, pilot)
        for _ in range(900):
            bot.body.set_velocity_targets(*pilot.cycle(bot.sense()))
            for _ in range(bot.steps_per_cycle):
                world.step()
            if pilot.arrived and pilot.current == tmap.index["d"]:
                break
        x, y, _ = bot.body.pose()
    assert pilot.arrived and tmap.names[pilot.current] == "d", (pilot.phase, (x, y))
    assert math.dist((x, y), tmap.xy[tmap.index["d"]]) < 1.0, (x, y)


def test_a_robot_brakes_steadily_for_a_dead_end_landmark(tmp_path: Path) -> None:
    """Down a 10 m dead end at full speed, the robot brakes for the landmark at the wall at
    a steady rate: from 0.5 m/s to the committed arrival in under 2 s of its clock, and
    stopped short of the wall. With speed in proportion to the room left (follow-corridor's
    law, and the centring's) the last half metre took 3.3 s, at every dead end and T."""
    from hil.run.in_process import InProcessRobot
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.behaviors import FollowConfig, Pilot, PilotConfig
    from hivemind.perception import CameraGeometry
    from hivemind.worldfile import RobotStart, load_world

    path = tmp_path / "tee.toml"
    path.write_text(TEE)
    start = RobotStart(1, "", 270.0, 12.0, 0.0)
    cruise = PilotConfig(follow=FollowConfig(max_speed=1.0))  # the robots' (--cruise)
    with World(load_world(path), [start], camera=CameraConfig(width=80, height=60)) as world:
        tmap = TopoMap.from_file(path)
        pilot = Pilot(tmap, CameraGeometry(80, 60), "b", 270.0, cruise)
        pilot.goto("d")
        bot = InProcessRobot(world, 1, pilot)
        top = 0.0
        braking = None
        cycles = 0
        while not (pilot.arrived and pilot.current == tmap.index["d"]) and cycles < 600:
            v, w = pilot.cycle(bot.sense())
            bot.body.set_velocity_targets(v, w)
            for _ in range(bot.steps_per_cycle):
                world.step()
            cycles += 1
            top = max(top, v)
            if braking is None and top > 0.9 and v < 0.5:
                braking = cycles
        x, y, _ = bot.body.pose()
    assert pilot.arrived and tmap.names[pilot.current] == "d", (pilot.phase, (x, y))
    assert braking is not None and (cycles - braking) * bot.dt < 2.0, (braking, cycles)
    assert math.dist((x, y), tmap.xy[tmap.index["d"]]) < 0.5, (x, y)


def test_a_robot_whose_dead_reckoning_is_metres_off_is_centred_by_its_side_sonars(
        tmp_path: Path) -> None:
    """The bench's capture failure office-12-s20000684 (seed 284): an arrival taken 2.4 m off
    (a stop behind the intruder read as a wall) left every later arrival 2.4 m short, and
    the robot turned into walls at each. Here the pilot believes it stands at office10 while
    it is 2 m further east; driving west, the side sonar finds office9's opening to the
    south, and it stops at office9's centre (before: 2 m short of it). The commit there is
    2 m from where its dead reckoning puts office9, after a 7.7 m leg: past what the doubt
    allows (``hivemind.places._doubt``), so it is doubted, the robot drives on to office8,
    believes that (the leg's second commit), and comes back: every commit true."""
    import dataclasses

    from scenes import nearest_landmark, pilot_in

    from hil.world.generate import floor_toml, grow
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.worldfile import load_world

    path = tmp_path / "office.toml"
    path.write_text(floor_toml(grow("office", 12, 20000684)))
    spec = dataclasses.replace(load_world(path), objects=[])
    with World(spec, 1, camera=CameraConfig(width=80, height=60)) as world:
        pilot, robot = pilot_in(world, path, "office10", 180.0, (80, 60))
        x, y = pilot.map.xy[pilot.map.index["office10"]]  # type: ignore[attr-defined]
        world.teleport(1, float(x) + 2.0, float(y), math.radians(180.0))
        world.step()
        pilot.goto("office9")  # type: ignore[attr-defined]
        names = pilot.map.names  # type: ignore[attr-defined]
        committed: list[str] = []
        truths: list[tuple[str, float]] = []
        for _ in range(1800):
            robot.cycle()  # type: ignore[attr-defined]
            if len(pilot.arrivals) > len(committed):  # type: ignore[attr-defined]
                committed.append(names[pilot.arrivals[-1].landmark])  # type: ignore[attr-defined]
                truth, off = nearest_landmark(world, pilot)
                truths.append((names[truth], off))
            if pilot.arrived:  # type: ignore[attr-defined]
                break
    assert committed == ["office8", "office9"]
    assert all(name == c and off < 0.5 for (name, off), c in zip(truths, committed, strict=True))


def test_side_sonar_readings_are_placed_where_the_robot_took_them(tmp_path: Path) -> None:
    """Office capture failures: the base sweeps its sonar ring at 2 Hz, one sonar every
    30 ms (the rFLEX driver's echo delay), so a side reading is up to half a second old.
    Placed where the robot was when it was read, not when it was measured, a junction's
    opening came out 0.5 m late at cruise speed; robots centred that far past junctions,
    turned into walls and went round. Here the sonars come round the ring on that schedule,
    with their times, and the pilot (0.75 m out, ahead of where it believes) stops within
    0.35 m of office9's centre (before: 0.74 m past it)."""
    import dataclasses

    from scenes import nearest_landmark, pilot_in

    from hil.run.in_process import InProcessRobot
    from hil.world.generate import floor_toml, grow
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.behaviors import Sensed
    from hivemind.drivers.rflex_base import BaseParams
    from hivemind.worldfile import load_world

    slot = BaseParams().sonar_delays_us[0] / 1e6

    class SweptSonar(InProcessRobot):
        """The ring's readings as the base gives them: each sonar's latest, with its time."""

        held: list[float] = []
        stamps: list[float] = []
        next_t = 0.0
        k = 0

        def sense(self) -> Sensed:
            s = super().sense()
            if not self.held:
                self.held, self.stamps, self.next_t = list(s.sonar), [s.t] * 16, s.t
            while self.next_t <= s.t:
                self.held[self.k], self.stamps[self.k] = s.sonar[self.k], self.next_t
                self.k, self.next_t = (self.k + 1) % 16, self.next_t + slot
            return dataclasses.replace(s, sonar=tuple(self.held), sonar_t=tuple(self.stamps))

    path = tmp_path / "office.toml"
    path.write_text(floor_toml(grow("office", 12, 20000684)))
    spec = dataclasses.replace(load_world(path), objects=[])
    with World(spec, 1, camera=CameraConfig(width=80, height=60)) as world:
        pilot, _ = pilot_in(world, path, "office10", 180.0, (80, 60))
        robot = SweptSonar(world, 1, pilot)  # type: ignore[arg-type]
        x, y = pilot.map.xy[pilot.map.index["office10"]]  # type: ignore[attr-defined]
        world.teleport(1, float(x) - 0.75, float(y), math.radians(180.0))
        world.step()
        pilot.goto("office9")  # type: ignore[attr-defined]
        assert drive(pilot, robot, 900) == ["office9"]
        truth, off = nearest_landmark(world, pilot)
    assert pilot.map.names[truth] == "office9" and off < 0.35  # type: ignore[attr-defined]

"""The corridor search (seed 7.3.5): on the map alone, and by a robot on the testbed."""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path

import pytest
from scenes import WORLDS, nearest_landmark, pilot_in

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.places import CorridorSearch, LookupTable, TopoMap
from hivemind.worldfile import load_world

WORLD_FILES = sorted(WORLDS.glob("*.toml"))


def search_on_the_map(tmap: TopoMap, start: int) -> tuple[CorridorSearch, int]:
    """The three steps with a perfect robot: one corridor per trip (a trip ends at the first
    landmark reached). Returns the search and the number of corridors driven."""
    search = CorridorSearch(tmap)
    table = LookupTable.build(tmap)
    at, driven = start, 0
    while (goal := search.next_location(at)) is not None:
        nxt = table.next_hop[at][goal]
        search.record(at, nxt)
        at, driven = nxt, driven + 1
        assert driven < 10 * len(tmap.corridors)
    return search, driven


@pytest.mark.parametrize("path", WORLD_FILES, ids=lambda p: p.stem)
def test_the_search_marks_every_corridor_exactly_once(path: Path) -> None:
    tmap = TopoMap.from_file(path)
    for start in range(len(tmap)):
        search, driven = search_on_the_map(tmap, start)
        assert search.done
        marked = Counter(frozenset(pair) for pair in search.log)
        assert set(marked) == {c.key for c in tmap.corridors}
        assert max(marked.values()) == 1
        # Re-driving searched corridors to reach unsearched ones is bounded.
        assert driven <= 2 * len(tmap.corridors)


def test_the_search_prefers_a_corridor_at_hand_then_the_nearest() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    search = CorridorSearch(tmap)
    assert search.next_location(i["reader"]) == i["ming"]  # its only corridor
    search.record(i["reader"], i["ming"])
    search.record(i["ming"], i["pinku"])
    # At reader again, nothing unsearched at hand: the nearest landmark that anchors one.
    assert search.next_location(i["reader"]) == i["pinku"]


def test_a_missed_landmark_marks_both_corridors() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    search = CorridorSearch(tmap)
    # The robot left pinku for aaron, passed the (invisible) lounge and localized at aaron.
    marked = search.record(i["pinku"], i["aaron"])
    assert {frozenset(m) for m in marked} == {frozenset((i["pinku"], i["lounge"])),
                                              frozenset((i["lounge"], i["aaron"]))}
    assert search.record(i["lynn"], i["reader"]) == []  # neither case: nothing
    assert search.record(i["lynn"], i["lynn"]) == []


def test_a_robot_searches_every_corridor_of_a_world_once() -> None:
    """On the testbed: the robot's own localization decides where each trip ended."""
    path = WORLDS / "nu-3west-nolounge.toml"
    spec = dataclasses.replace(load_world(path), objects=[])
    size = (80, 60)
    with World(spec, 1, camera=CameraConfig(width=size[0], height=size[1])) as world:
        pilot, robot = pilot_in(world, path, "gauntlet", 270.0, size)
        tmap = pilot.map  # type: ignore[attr-defined]
        search = CorridorSearch(tmap)
        at = pilot.current  # type: ignore[attr-defined]
        trips = 0
        while (goal := search.next_location(at)) is not None:
            pilot.goto(goal)  # type: ignore[attr-defined]
            n = len(pilot.arrivals)  # type: ignore[attr-defined]
            for _ in range(600):  # step 2 ends at the first landmark reached
                robot.cycle()  # type: ignore[attr-defined]
                if len(pilot.arrivals) > n:  # type: ignore[attr-defined]
                    break
            arrival = pilot.arrivals[n]  # type: ignore[attr-defined]
            truth, off = nearest_landmark(world, pilot)
            assert arrival.landmark == truth and off < 0.5
            search.record(at, arrival.landmark)
            at = arrival.landmark
            trips += 1
            assert trips <= 2 * len(tmap.corridors)
        marked = Counter(frozenset(pair) for pair in search.log)
        assert set(marked) == {c.key for c in tmap.corridors}
        assert max(marked.values()) == 1
        assert robot.log.bumps == 0  # type: ignore[attr-defined]

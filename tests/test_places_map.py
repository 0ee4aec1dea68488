"""The robot's topological map, read from the world files the testbed builds."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from scenes import WORLDS

from hivemind.places import TopoMap, Walls, heading_between, place_pool
from hivemind.worldfile import load_world

WORLD_FILES = sorted(WORLDS.glob("*.toml"))


@pytest.mark.parametrize("path", WORLD_FILES, ids=lambda p: p.stem)
def test_the_robot_reads_the_same_map_as_the_testbed(path: Path) -> None:
    spec = load_world(path)
    tmap = TopoMap.from_file(path)
    assert tmap.names == tuple(spec.landmarks)
    for name, lm in spec.landmarks.items():
        i = tmap.index[name]
        assert tuple(tmap.xy[i]) == (lm.x, lm.y)
        assert tmap.alcoves[i] == lm.alcoves
    assert [(tmap.names[c.a], tmap.names[c.b], c.width) for c in tmap.corridors] == [
        (c.a, c.b, c.width) for c in spec.corridors]
    for name in spec.landmarks:
        assert sorted(tmap.names[j] for j in tmap.neighbours(tmap.index[name])) == sorted(
            spec.neighbours(name))


def test_headings_follow_the_seeds_convention() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    assert tmap.heading(i["lynn"], i["brian"]) == 0.0  # x grows westward
    assert tmap.heading(i["lynn"], i["gauntlet"]) == 90.0  # y grows southward
    assert tmap.heading(i["brian"], i["lynn"]) == 180.0
    assert tmap.heading(i["pinku"], i["lounge"]) == 135.0  # southeast
    assert tmap.neighbour_towards(i["pinku"], 90.0) == i["hammond"]
    assert tmap.neighbour_towards(i["reader"], 0.0) is None
    assert heading_between((0, 0), (1, -1.02)) == 315.0  # snapped to the eight directions
    assert math.isclose(tmap.distance(i["pinku"], i["lounge"]), math.hypot(3, 3))


def test_expected_walls_at_corners_junctions_alcoves_and_dead_ends() -> None:
    tmap = TopoMap.from_file(WORLDS / "nu-3west.toml")
    i = tmap.index
    # gauntlet -> lynn heading north: the corridor turns west (left); wall ahead and right.
    assert tmap.expected_walls(i["lynn"], 270.0) == Walls(ahead=True, left=False, right=True)
    # lynn -> brian heading west: brian's alcove opens the north (right) wall.
    assert tmap.expected_walls(i["brian"], 0.0) == Walls(ahead=False, left=True, right=False)
    # ... and from the other side it is on the left.
    assert tmap.expected_walls(i["brian"], 180.0) == Walls(ahead=False, left=False, right=True)
    # A dead end has all three.
    assert tmap.expected_walls(i["reader"], 0.0) == Walls(True, True, True)
    # The diagonal corridor at pinku opens pinku's south wall for a robot heading west.
    assert tmap.expected_walls(i["pinku"], 0.0) == Walls(ahead=False, left=False, right=True)
    assert not tmap.visible(i["lounge"], 135.0)
    assert tmap.visible(i["aaron"], 135.0)


def test_the_place_pool_holds_the_landmarks_by_index() -> None:
    tmap = TopoMap.from_file(WORLDS / "office-3x4.toml")
    pool = place_pool(tmap)
    assert pool.items == tmap.names
    assert pool.slot_of("r1c2") == tmap.index["r1c2"]

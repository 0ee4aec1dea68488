"""Markov localization over landmarks (seed 7.3.2): the update's parts, the two places where the
seed's printed formulas cannot be meant, the heading filter, and a full tour on the testbed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scenes import WORLDS, nearest_landmark, pilot_in

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.behaviors._heading import correct_heading
from hivemind.perception import CameraGeometry, Depth
from hivemind.perception._depth import NO_FIT, LineFit
from hivemind.places import DeadReckoner, HeadingFilter, MarkovLocalizer, TopoMap, Walls
from hivemind.worldfile import load_world

NU = WORLDS / "nu-3west.toml"
OFFICE = WORLDS / "office-3x4.toml"


def test_the_transition_weights_landmarks_by_the_distance_travelled() -> None:
    tmap = TopoMap.from_file(NU)
    loc = MarkovLocalizer(tmap)
    i = tmap.index
    loc.start_at(i["lynn"])
    k = tmap.xy[i["brian"]] - tmap.xy[i["lynn"]] + np.array([0.2, -0.1])  # 5 m west, noisy
    prior = loc.predict(k)
    assert int(np.argmax(prior)) == i["brian"]
    assert prior[i["brian"]] > 0.99
    m = loc.transition(k)
    assert m.shape == (len(tmap), len(tmap))
    assert math.isclose(m[i["lynn"], i["lynn"]], math.exp(-float(k @ k) / loc.sigma(k) ** 2))


def test_the_seeds_printed_transition_would_pick_the_farthest_landmark() -> None:
    """Printed: m' = exp(-((k - m) / sigma^2)). Without the square, the weight grows with m."""
    tmap = TopoMap.from_file(NU)
    i = tmap.index
    lynn = i["lynn"]
    dist = np.array([tmap.distance(lynn, j) for j in range(len(tmap))])
    k, sigma = 5.0, 0.6
    printed = np.exp(-((k - dist) / sigma ** 2))
    assert int(np.argmax(printed)) == int(np.argmax(dist))  # the farthest: nonsense
    gaussian = np.exp(-((k - dist) ** 2) / sigma ** 2)
    assert tmap.names[int(np.argmax(gaussian))] == "brian"  # 5 m from lynn


def test_the_evidence_vector_uses_the_false_negative_and_positive_rates() -> None:
    tmap = TopoMap.from_file(NU)
    loc = MarkovLocalizer(tmap)
    x, y = loc.config.false_negative, loc.config.false_positive
    i = tmap.index
    seen = Walls(ahead=True, left=False, right=True)  # what lynn looks like from the south
    v = loc.evidence(seen, 270.0)

    def weight(f: bool, r: bool, printed: bool = False) -> float:
        if r:
            return 1 - x if f else x
        if printed:  # the seed's table as printed: "f and not r -> 1-y", "not f, not r -> y"
            return 1 - y if f else y
        return y if f else 1 - y

    for j in range(len(tmap)):
        r = tmap.expected_walls(j, 270.0).as_tuple()
        want = math.prod(weight(f, e) for f, e in zip(seen.as_tuple(), r, strict=True))
        assert math.isclose(v[j], want)
    assert math.isclose(v[i["lynn"]], (1 - x) * (1 - y) * (1 - x))
    assert int(np.argmax(v)) == i["lynn"] or v[i["lynn"]] == v.max()
    assert v[i["reader"]] < v[i["lynn"]] / 4  # a dead end does not look like lynn
    # As printed, each weight depends on what was seen and not on what the map expects
    # (with x = y): the evidence vector would say nothing about where the robot is.
    printed = [math.prod(weight(f, e, printed=True) for f, e in
                         zip(seen.as_tuple(), tmap.expected_walls(j, 270.0).as_tuple(),
                             strict=True)) for j in range(len(tmap))]
    assert x == y and len({round(p, 12) for p in printed}) == 1


def test_arrival_commits_to_the_most_probable_landmark_and_keeps_the_belief() -> None:
    tmap = TopoMap.from_file(NU)
    i = tmap.index
    loc = MarkovLocalizer(tmap)
    loc.start_at(i["gauntlet"])
    k = tmap.xy[i["lynn"]] - tmap.xy[i["gauntlet"]]
    result = loc.arrive(k, 270.0, Walls(ahead=True, left=False, right=True))
    assert result.landmark == i["lynn"] and result.probability > 0.99
    assert math.isclose(result.belief.sum(), 1.0)
    # Features that contradict the map lower the certainty; motion still decides.
    loc.start_at(i["gauntlet"])
    wrong = loc.arrive(k, 270.0, Walls(ahead=False, left=True, right=True))
    assert wrong.landmark == i["lynn"] and wrong.probability < result.probability


def test_vector_displacements_tell_apart_equally_distant_landmarks() -> None:
    """In the office grid every corridor is 5 m: the direction travelled decides."""
    tmap = TopoMap.from_file(OFFICE)
    i = tmap.index
    loc = MarkovLocalizer(tmap)
    for dest in ("r0c1", "r1c0", "r1c2", "r2c1"):
        loc.start_at(i["r1c1"])
        k = tmap.xy[i[dest]] - tmap.xy[i["r1c1"]]
        heading = tmap.heading(i["r1c1"], i[dest])
        walls = tmap.expected_walls(i[dest], heading)
        assert loc.arrive(k, heading, walls).landmark == i[dest]


def test_an_arrival_with_no_landmark_ahead_is_implausible() -> None:
    tmap = TopoMap.from_file(NU)
    i = tmap.index
    loc = MarkovLocalizer(tmap)
    loc.start_at(i["aaron"])
    # 2.5 m along the 6 m aaron-donna corridor: donna is 3.5 m ahead, beyond the window.
    assert loc.ahead(np.array([2.5, 0.0]), 0.0) is None
    assert loc.ahead(np.array([4.5, 0.0]), 0.0) == i["donna"]
    assert loc.ahead(np.array([6.3, 0.0]), 0.0) == i["donna"]  # a little past it


def test_the_heading_filter_follows_odometry_and_takes_corrections() -> None:
    f = HeadingFilter(0.0)
    for _ in range(10):
        f.predict(math.radians(9.0), 0.0)
    assert math.isclose(f.heading, math.radians(90.0))
    before = f.sigma
    assert f.correct(math.radians(92.0) + 2 * math.pi)  # any winding
    assert f.sigma < before and math.radians(90.0) < f.heading < math.radians(92.0)
    assert not f.correct(math.radians(130.0))  # outside the gate: not the corridor


def test_localization_stays_right_over_a_full_tour_of_nu_3west() -> None:
    """Every landmark, default odometry noise, vision and sonar from the testbed."""
    spec = dataclasses.replace(load_world(NU), objects=[])
    size = (160, 120)
    with World(spec, 1, camera=CameraConfig(width=size[0], height=size[1]), seed=3) as world:
        pilot, robot = pilot_in(world, NU, "gauntlet", 270.0, size)
        checked = 0
        visited = set()
        for dest in ("reader", "deadend", "encyclopedia", "lounge", "rob", "gauntlet"):
            pilot.goto(dest)  # type: ignore[attr-defined]
            for _ in range(1500):
                robot.cycle()  # type: ignore[attr-defined]
                arrivals = pilot.arrivals  # type: ignore[attr-defined]
                while checked < len(arrivals):
                    truth, off = nearest_landmark(world, pilot)
                    assert arrivals[checked].landmark == truth, (dest, checked)
                    assert off < 0.5
                    visited.add(truth)
                    checked += 1
                if pilot.arrived:  # type: ignore[attr-defined]
                    break
            assert pilot.arrived  # type: ignore[attr-defined]
        assert visited == set(range(len(spec.landmarks)))
        assert robot.log.bumps == 0  # type: ignore[attr-defined]
        true_heading = world.robot(1).pose()[2]
        est = pilot.reckoner.heading  # type: ignore[attr-defined]
        assert abs(math.remainder(est - true_heading, 2 * math.pi)) < math.radians(3.0)


def _one_wall_view(vp_col: float, both: bool) -> Depth:
    """A depth map whose wall rule found the left wall (and the right one, ``both``) with
    the vanishing point at column ``vp_col``; the rest of it does not matter here."""
    n = 160
    wall = LineFit(-1.0, 120.0, 0.5, 40, True)
    empty = np.full(n, np.nan)
    return Depth(np.zeros(n, dtype=np.intp), empty, empty, np.full(n, 30.0),
                 np.zeros(n, dtype=bool), 3.0, 3.0, 3.0, wall, wall if both else NO_FIT, vp_col)


def test_one_walls_vanishing_point_corrects_the_heading_at_half_the_weight() -> None:
    """Pressed to one wall, the far one out of the wall rule (comb-14-s1190035708, seed
    11908: 10 degrees off for 45 s, creeping along the wall), the robot's filter believes it
    faces down the corridor while the one wall's vanishing point says 10 degrees off: it is
    corrected, less per frame than by two walls; switched off (``one_wall``) it is not."""
    geometry = CameraGeometry(160, 120)
    vp = geometry.cx + geometry.f * math.tan(math.radians(10.0))  # 10 deg left of the axis

    def after(frames: int, both: bool, one_wall: bool = True) -> float:
        reckoner = DeadReckoner(0.0)
        for _ in range(frames):
            correct_heading(reckoner, _one_wall_view(vp, both), geometry, 0.0,
                            one_wall=one_wall)
        return math.degrees(reckoner.heading)

    assert 0.0 < after(1, both=False) < after(1, both=True) < 10.0
    assert after(30, both=False) == pytest.approx(10.0, abs=1.0)
    assert after(30, both=False, one_wall=False) == 0.0
    assert after(30, both=True, one_wall=False) == pytest.approx(10.0, abs=0.5)

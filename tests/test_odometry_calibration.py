"""The encoders' scale, learnt on the way (``hivemind.places._calibration``): the filter on
its own, and a robot on a slipping floor whose commits stay true once a sonar fix has
taught it the floor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scenes import floor

from hivemind.places import CalibrationConfig, OdometryCalibration

EAST = np.array([1.0, 0.0])


def test_a_fix_after_legs_of_slip_learns_the_over_count() -> None:
    """Three 8 m legs on a floor whose encoders count 4 % over, each committed where dead
    reckoning put the landmark (no snap), then a fix 0.96 m behind: most of the over-count
    is learnt from that one fix (the filter weighs it against its prior), and the gain
    undoes it. A fix too close to the last, or
    one no floor could give (a false opening), teaches nothing."""
    cal = OdometryCalibration()
    cal.known_start()
    leg = 8.0 * 1.04 * EAST  # what the encoders said of each leg
    for _ in range(2):
        cal.committed(leg, np.zeros(2), EAST)
    assert cal.fixed(leg, 0.96, EAST, -0.96 * EAST)
    assert 0.034 < cal.over <= 0.04
    assert cal.gain == pytest.approx(1 / (1 + cal.over))
    before = cal.over
    assert not cal.fixed(2.0 * EAST, 0.3, EAST, -0.3 * EAST)  # a 2 m baseline
    assert not cal.fixed(8.0 * EAST, 2.0, EAST, -2.0 * EAST)  # 25 %: no floor's
    assert cal.over == before


def test_what_the_localizer_moved_is_not_slip() -> None:
    """A commit that moved the reckoning 0.5 m along the leg (the localizer's doing) and a
    fix that then reads 0.5 m: all of it is the snap, none of it slip. Across the leg a
    snap is the heading's drift put right, not counted. A robot that does not know where
    it started (lost) learns nothing from its first fix."""
    cal = OdometryCalibration()
    cal.known_start()
    cal.committed(8.0 * EAST, 0.5 * EAST + np.array([0.0, 0.4]), EAST)
    assert cal.fixed(8.0 * EAST, 0.5, EAST, -0.5 * EAST)
    assert cal.over == pytest.approx(0.0, abs=1e-9)
    cal = OdometryCalibration()
    cal.lost()
    assert not cal.fixed(16.0 * EAST, 0.6, EAST, -0.6 * EAST)
    assert cal.over == 0.0


# A 24 m corridor west from a dead end (a) through two plain landmarks to an L corner (d)
# whose arm turns south: the arm's opening is the one fix on the way.
STRAIGHT = floor("straight", {"a": (0.0, 0.0), "b": (8.0, 0.0), "c": (16.0, 0.0),
                              "d": (24.0, 0.0), "e": (24.0, 8.0)},
                 [("a", "b"), ("b", "c"), ("c", "d"), ("d", "e")])


@pytest.mark.parametrize("calibrate", [True, False])
def test_a_robot_on_carpet_commits_true_once_a_fix_taught_it(tmp_path: Path,
                                                              calibrate: bool) -> None:
    """Encoders 5 % over (harsh's carpet, docs/realism.md): out to the corner the robot's
    commits at b and c fall short by the slip, and the arm's opening (the side sonar) puts
    the corner right. Back from it, calibrated by that fix, it commits at c and b within
    0.3 m of them. Off (the encoders taken at their word), it falls short again, b 0.6 m
    or more off: the error a straight corridor of plain landmarks carried on until every
    commit was false (L-21-s1190035733)."""
    from scenes import nearest_landmark, pilot_in

    from hil.world.magellan import OdometryNoise
    from hil.world.pybullet_world import World
    from hil.world.sensors import CameraConfig
    from hivemind.worldfile import load_world

    path = tmp_path / "straight.toml"
    path.write_text(STRAIGHT)
    slip = OdometryNoise(trans_slip=0.05, rot_slip=0.05)
    with World(load_world(path), 1, camera=CameraConfig(width=80, height=60),
               odometry=slip) as world:
        pilot, robot = pilot_in(world, path, "a", 0.0, (80, 60))
        pilot.config.calibration.enabled = calibrate  # type: ignore[attr-defined]
        names = pilot.map.names  # type: ignore[attr-defined]
        offs: dict[str, list[float]] = {}
        for goal in ("d", "a"):
            pilot.goto(goal)  # type: ignore[attr-defined]
            for _ in range(1500):
                seen = len(pilot.arrivals)  # type: ignore[attr-defined]
                robot.cycle()  # type: ignore[attr-defined]
                if len(pilot.arrivals) > seen:  # type: ignore[attr-defined]
                    at = names[pilot.arrivals[-1].landmark]  # type: ignore[attr-defined]
                    truth, off = nearest_landmark(world, pilot)
                    assert names[truth] == at
                    offs.setdefault(at, []).append(off)
                if pilot.arrived and names[pilot.current] == goal:  # type: ignore[attr-defined]
                    break
            assert names[pilot.current] == goal  # type: ignore[attr-defined]
    back = [offs["c"][-1], offs["b"][-1]]
    if calibrate:
        assert pilot.position.calibration.samples >= 1  # type: ignore[attr-defined]
        assert max(back) < 0.3, offs
    else:
        assert offs["b"][-1] > 0.6, offs


def test_the_calibration_can_be_switched_off() -> None:
    cal = OdometryCalibration(CalibrationConfig(enabled=False))
    cal.over = 0.05
    assert cal.gain == 1.0

"""The sonar and base reality models (hil.reality.sonar, hil.reality.base): each knob's
effect is there at its seed setting and gone at ideal; the draws are seeded."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scenes import floor

from hil.reality import base, sonar
from hil.reality.spec import BaseRealism, Realism, SonarRealism, realism_of
from hil.world import magellan
from hil.world.bullet import pb
from hil.world.magellan import OdometryNoise
from hil.world.pybullet_world import World
from hil.world.sensors import SonarConfig
from hivemind.worldfile import parse_world

SEED = realism_of("seed")
# A 10 m corridor, its floor named, the robot a metre along it.
CORRIDOR = floor("corridor", {"east": (0.0, 0.0), "west": (10.0, 0.0)}, [("east", "west")]) \
    + '\n[materials]\nfloor = "FLOOR"\n\n[[robot]]\nid = 1\nat = "east"\noffset = [1.0, 0.0]\n'
QUIET = SonarConfig(noise_sigma=0.0)


def corridor(realism: Realism, floor: str = "carpet", **kwargs: object) -> World:
    spec = parse_world(CORRIDOR.replace("FLOOR", floor), "corridor.toml")
    return World(spec, realism=realism, **kwargs)  # type: ignore[arg-type]


def with_sonar(**settings: object) -> Realism:
    return Realism(sonar=SonarRealism(**settings))  # type: ignore[arg-type]


def with_base(**settings: object) -> Realism:
    return Realism(base=BaseRealism(**settings))  # type: ignore[arg-type]


# -- sonar: pure models --------------------------------------------------------------------

def test_a_ray_past_the_critical_angle_echoes_at_ideal_and_not_at_seed() -> None:
    dirs = np.array([[math.cos(math.radians(60)), math.sin(math.radians(60)), 0.0],
                     [1.0, 0.0, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # 60 deg and 0 deg incidence
    fractions, floor = np.array([0.5, 0.5]), np.zeros(2, dtype=bool)
    ideal, lost_ideal = sonar.direct_echoes(fractions, normals, dirs, floor, 4.0,
                                            SonarRealism().critical_angle_deg)
    seed, lost_seed = sonar.direct_echoes(fractions, normals, dirs, floor, 4.0,
                                          SEED.sonar.critical_angle_deg)
    assert list(ideal) == [2.0, 2.0] and not lost_ideal.any()
    assert math.isinf(seed[0]) and seed[1] == 2.0 and list(lost_seed) == [True, False]


def test_a_specular_ray_bounced_onto_a_facing_wall_reads_the_whole_path() -> None:
    # 45 deg onto a wall facing -x, reflected away from it
    d = np.array([[math.sqrt(0.5), math.sqrt(0.5), 0.0]])
    n1 = np.array([[-1.0, 0.0, 0.0]])
    first = np.array([math.sqrt(2.0)])
    starts, out, left = sonar.bounce_rays(np.zeros((1, 3)), d, first, n1, 5.1)
    assert out[0] == pytest.approx([-math.sqrt(0.5), math.sqrt(0.5), 0.0])
    # the second wall is met square on (its normal is the ray reversed): the echo retraces
    n2 = -out
    reading = sonar.bounce_echoes(first, d, out, np.array([0.2]), n2, np.zeros(1, dtype=bool),
                                  left, SEED.sonar.critical_angle_deg)
    assert reading[0] == pytest.approx(first[0] + 0.2 * left[0])
    assert reading[0] > first[0]  # a phantom: longer than the true range
    def second(normal: list[float]) -> float:
        return float(sonar.bounce_echoes(first, d, out, np.array([0.2]), np.array([normal]),
                                         np.zeros(1, dtype=bool), left,
                                         SEED.sonar.critical_angle_deg)[0])
    assert math.isinf(second([1.0, 0.0, 0.0]))  # the corridor's far wall, 45 deg again: lost
    assert math.isfinite(second([0.0, -1.0, 0.0]))  # a corner: the double bounce comes back


def test_blanking_hides_a_near_echo_and_the_next_is_heard() -> None:
    rays = np.array([[0.10, 0.50, np.inf]])
    assert sonar.first_echo(rays, QUIET.min_range)[0] == pytest.approx(0.10)
    assert sonar.first_echo(rays, SEED.sonar.min_range_m)[0] == pytest.approx(0.50)


def test_crosstalk_takes_a_neighbours_nearer_echo() -> None:
    own, other = np.array([2.0, 2.0, 0.5]), np.array([0.8, 0.8, 0.8])
    heard = np.array([True, False, True])
    assert list(sonar.crosstalk(own, other, heard)) == [0.8, 2.0, 0.5]
    assert list(sonar.neighbours(np.array([0, 15]))[0]) == [15, 14]


def test_ping_draws_are_seeded_and_drop_at_their_rate() -> None:
    assert np.array_equal(sonar.ping_draws(7, 1, 30), sonar.ping_draws(7, 1, 30))
    assert not np.array_equal(sonar.ping_draws(7, 1, 30), sonar.ping_draws(7, 2, 30))
    u = np.stack([sonar.ping_draws(7, 1, p)[0] for p in range(400)])
    lost = sonar.dropouts(np.ones_like(u), u < 0.3)
    assert 0.25 < np.isinf(lost).mean() < 0.35
    assert not np.isinf(sonar.dropouts(np.ones_like(u), u < SonarRealism().dropout)).any()


def test_the_seed_beam_is_a_cone_in_azimuth_and_elevation() -> None:
    ideal = sonar.beam_for(SonarRealism(), QUIET.cone_half_angle_deg, QUIET.rays_per_cone)
    seed = sonar.beam_for(SEED.sonar, QUIET.cone_half_angle_deg, QUIET.rays_per_cone)
    assert ideal.size == 3 and not ideal.elevation.any()
    assert seed.size == 5  # a cross: three across, one above and one below the axis
    assert math.degrees(seed.elevation.min()) == pytest.approx(-7.5)
    assert math.degrees(seed.azimuth.max()) == pytest.approx(7.5)


# -- sonar: in the world -------------------------------------------------------------------

def test_ideal_sonar_takes_the_old_path_bit_for_bit() -> None:
    with corridor(Realism(), sonar=SonarConfig(), seed=4) as a, \
            corridor(SEED.only("camera.noise"), sonar=SonarConfig(), seed=4) as b:
        assert np.array_equal(a.sonar(1), b.sonar(1), equal_nan=True)


def test_a_low_obstacle_is_heard_by_the_beam_alone() -> None:
    """A box 8 cm high, under the transducers' plane: the ray misses it, the beam's lower
    row does not."""
    with corridor(Realism(), sonar=QUIET) as w:
        half = [0.1, 0.3, 0.04]
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=w.client)
        pb.createMultiBody(0, box, -1, [1.0 + 0.2 + 0.6 + 0.1, 0.0, 0.04],
                           physicsClientId=w.client)
        assert math.isnan(w.sonar(1, [11])[0])
        w.realism = SEED.only("sonar.beam")
        assert w.sonar(1, [11])[0] == pytest.approx(0.6, abs=0.03)


def test_the_range_knob_sets_the_listening_window() -> None:
    with corridor(Realism(), sonar=QUIET) as w:
        behind = w.sonar(1, [3])[0]  # the dead end's cap, 1.65 m back
        w.realism = with_sonar(max_range_m=1.0)
        assert behind == pytest.approx(1.65, abs=0.03) and math.isnan(w.sonar(1, [3])[0])


def test_crosstalk_in_the_world_gives_a_short_reading_ahead() -> None:
    with corridor(Realism(), sonar=QUIET) as w:
        assert math.isnan(w.sonar(1, [11])[0])  # 9 m of corridor ahead
        w.realism = with_sonar(crosstalk=1.0)
        assert math.isnan(w.sonar(1, [11])[0])  # no neighbour has pinged yet
        w.sonar(1, [10, 12])
        assert w.sonar(1, [11])[0] < 3.0  # a neighbour's side wall, heard as its own


def test_seed_sonar_is_deterministic_per_run_seed() -> None:
    def readings(seed: int) -> np.ndarray:
        with corridor(SEED, seed=seed) as w:
            out = []
            for _ in range(20):
                w.robot(1).set_velocity_targets(0.3, 0.4)
                w.step()
                out.append(w.sonar(1))
            return np.array(out)
    a, b = readings(5), readings(5)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, readings(6), equal_nan=True)


# -- base ----------------------------------------------------------------------------------

def drive(world: World, v: float, seconds: float) -> None:
    world.robot(1).set_velocity_targets(v, 0.0)
    world.step_for(seconds)
    world.robot(1).stop()
    world.step_for(0.5)


@pytest.mark.parametrize("floor", ["carpet", "tile"])
def test_the_encoders_count_the_floors_slip(floor: str) -> None:
    def counted(realism: Realism) -> tuple[float, float]:
        with corridor(realism, floor, odometry=OdometryNoise.none()) as w:
            x0 = w.robot(1).pose()[0]
            drive(w, 0.5, 2.0)
            return w.robot(1).odometry()[0], w.robot(1).pose()[0] - x0
    odo, true = counted(Realism())
    assert odo == pytest.approx(true, rel=1e-6)
    slip = dataclasses.replace(SEED.only("base.slip").base, slip_spread=0.0)
    odo, true = counted(Realism(base=slip))
    assert odo / true - 1 == pytest.approx(base.floor_slip(slip, floor), rel=1e-3)
    assert base.floor_slip(slip, "carpet") > base.floor_slip(slip, "tile") > 0


def test_slip_varies_by_second_with_its_spread() -> None:
    a = [base.slip_at(1, 1, s, 0.02, 0.01) for s in range(50)]
    assert a == [base.slip_at(1, 1, s, 0.02, 0.01) for s in range(50)]
    assert 0.005 < float(np.std(a)) < 0.02 and base.slip_at(1, 1, 3, 0.02, 0.0) == 0.02


def test_a_threshold_strip_lies_across_each_chosen_mouth() -> None:
    mouths = [((0.0, 0.0), (10.0, 0.0), 1.8)]
    strips = base.thresholds(mouths, 1.0, seed=0)
    assert strips.shape == (1, 2, 2) and strips[0, :, 0] == pytest.approx([0.9, 0.9])
    crossed = base.crossings(np.array([[1.0, 0.0], [1.0, 0.0]]),
                             np.array([[0.8, 0.1], [1.2, 0.0]]), strips)
    assert list(crossed) == [True, False]
    assert not base.thresholds(mouths, BaseRealism().threshold_share, seed=0).size


def test_crossing_a_threshold_jolts_the_heading_not_the_encoders() -> None:
    def after(realism: Realism) -> tuple[float, float]:
        with corridor(realism, odometry=OdometryNoise.none(), seed=2) as w:
            drive(w, -0.4, 1.0)  # backwards from x = 1.0 over the strip at 0.9
            return w.robot(1).pose()[2], w.robot(1).odometry()[1]
    yaw, turned = after(Realism())
    assert yaw == pytest.approx(0.0, abs=1e-6) and turned == pytest.approx(0.0, abs=1e-6)
    yaw, turned = after(with_base(threshold_share=1.0, threshold_jolt_deg=5.0))
    assert abs(yaw) > 1e-3 and turned == pytest.approx(0.0, abs=1e-6)


def test_a_drained_battery_lowers_the_top_speed_it_reports() -> None:
    assert base.top_speed(2.5, 22.0, 26.0) == pytest.approx(2.5 * 22 / 26)
    charges = [base.start_charge(3, r, 0.5) for r in range(1, 20)]
    assert min(charges) >= 0.5 and max(charges) <= 1.0 and len(set(charges)) == len(charges)
    with corridor(Realism(), robots=3, seed=3) as w:
        assert {r.battery_voltage() for r in w.robots} == {magellan.BATTERY_FULL}
        assert {r.top_speed() for r in w.robots} == {magellan.TOP_SPEED}
    with corridor(SEED.only("base.battery"), robots=3, seed=3) as w:
        for r in w.robots:
            volts = r.battery_voltage()
            assert magellan.BATTERY_EMPTY <= volts < magellan.BATTERY_FULL
            assert r.top_speed() == pytest.approx(magellan.TOP_SPEED * volts
                                                  / magellan.BATTERY_FULL)
            r.set_velocity_targets(magellan.TOP_SPEED, 0.0)
            assert r.drive.target_v == pytest.approx(r.top_speed())



def test_the_box_check_of_a_step_gives_the_full_crossing_test_s_answer() -> None:
    """A step is settled by boxes only where they miss every strip: random steps, short and
    long, and ties on axis-aligned strips, agree with the exact segment test."""
    rng = np.random.default_rng(7000)

    def exact(p0: np.ndarray, p1: np.ndarray, strips: np.ndarray) -> np.ndarray:
        a, b, p, q = strips[None, :, 0], strips[None, :, 1], p0[:, None], p1[:, None]

        def side(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
            return np.asarray(np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
                                      - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])))

        return np.asarray(((side(a, b, p) * side(a, b, q) < 0)
                           & (side(p, q, a) * side(p, q, b) < 0)).any(axis=1))

    strips = rng.uniform(0, 10, (6, 2, 2))
    ties = np.array([[[1.0, 0.0], [1.0, 2.0]], [[0.0, 1.0], [2.0, 1.0]]])
    crossed = 0
    for i in range(600):
        s = strips if i % 2 else ties
        p0 = np.round(rng.uniform(0, 10 if i % 2 else 2, (4, 2)), 1)
        p1 = np.round(p0 + rng.normal(0, 0.05 if i % 4 < 2 else 1.0, (4, 2)), 1)
        want = exact(p0, p1, s)
        crossed += int(want.sum())
        assert (base.crossings(p0, p1, s) == want).all()
        assert (base.crossings(p0, p1, s, base.strip_boxes(s)) == want).all()
    assert crossed > 20  # the steps did cross strips, not only miss them

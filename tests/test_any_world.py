"""Any world hosts the team: generated floors, random placements, the floor learnt, tables sized
from the world, tasks a world cannot host refused before anything starts."""

from __future__ import annotations

import collections
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.run.in_process import InProcessTeam
from hil.run.placement import BALL_CLEAR_M, SEED_BALL_M, place
from hil.run.scenario import load_scenario, task_scenario
from hil.world.generate import FAMILIES, MAX_LANDMARKS, floor_toml, generated, grow
from hil.world.geometry import corridor_distances, distance_along_corridors, wall_segments
from hil.world.pybullet_world import World
from hivemind.peer.catalog import landmark_slots
from hivemind.perception import DEFAULT_FLOOR, floor_fits, learn_floor
from hivemind.worldfile import WorldError, parse_world, point_segment_distance

REPO = Path(__file__).resolve().parent.parent


# -- generated floors ----------------------------------------------------------------------------
@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_grows_valid_connected_worlds_of_the_size_asked(family: str) -> None:
    sizes = []
    for seed in range(12):
        for n in (2, 5, 13, 40):
            spec = parse_world(floor_toml(grow(family, n, seed)), f"{family}-{n}-{seed}")
            assert wall_segments(spec)  # walls stand; parse_world checked connectivity
            assert spec.exit in spec.landmarks and spec.objects and len(spec.robots) == 2
            sizes.append((n, len(spec.landmarks)))
    assert all(2 <= got <= MAX_LANDMARKS + 6 for _, got in sizes)
    assert sum(abs(got - n) <= max(2, n // 3) for n, got in sizes) >= 0.8 * len(sizes)


def test_generated_worlds_vary_and_rerun_exactly() -> None:
    first = list(generated(12, seed=4))
    assert [g.text for g in first] == [g.text for g in generated(12, seed=4)]
    assert collections.Counter(g.family for g in first) == {f: 2 for f in FAMILIES}
    floors = {g.text.split("floor_rgb = ")[1].split("\n")[0] for g in first}
    assert len(floors) > 2  # surfaces differ from world to world
    remade = floor_toml(grow(first[3].family, first[3].landmarks, first[3].seed))
    assert remade == first[3].text  # its command remakes it


def test_hil_world_generate_writes_a_world_that_checks(tmp_path: Path) -> None:
    out = tmp_path / "u.toml"
    cmd = [sys.executable, "-m", "hil.cli", "world", "generate", "U", "--landmarks", "9",
           "--seed", "3", "-o", str(out)]
    assert subprocess.run(cmd, capture_output=True, timeout=120).returncode == 0
    check = subprocess.run([sys.executable, "-m", "hil.cli", "world", "check", str(out)],
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0 and ": ok" in check.stdout


# -- placements ----------------------------------------------------------------------------------
def _world(tmp_path: Path, family: str = "random", n: int = 12, seed: int = 5) -> str:
    path = tmp_path / f"{family}.toml"
    path.write_text(floor_toml(grow(family, n, seed)))
    return str(path)


def test_random_placement_is_seeded_and_puts_the_ball_away_from_the_robots(
        tmp_path: Path) -> None:
    world = _world(tmp_path)
    spec = parse_world(Path(world).read_text(), world)
    seen = set()
    for seed in range(20):
        scenario = task_scenario("find red", world, 2, seed, placement="random")
        _, placed = place(scenario, spec)
        assert place(scenario, spec)[1] == placed  # the same seed, the same placement
        (ball,), robots = placed.objects, placed.robots
        assert ball.colour == "red"
        assert all(np.hypot(ball.x - r.x, ball.y - r.y) >= BALL_CLEAR_M for r in robots)
        assert robots[0].landmark in spec.landmarks and len(robots) == 2
        seen.add((robots[0].landmark, round(ball.x, 1), round(ball.y, 1)))
    assert len(seen) >= 15  # placements differ from seed to seed


def test_random_placement_puts_the_robots_at_the_exit_and_the_intruder_elsewhere(
        tmp_path: Path) -> None:
    world = _world(tmp_path, "comb", 10, 2)
    spec = parse_world(Path(world).read_text(), world)
    for seed in range(10):
        scenario, placed = place(task_scenario("sentry blue", world, 2, seed,
                                               placement="random"), spec)
        assert scenario.intruder is not None and scenario.intruder.start is not None
        assert placed.robots[0].landmark == spec.exit != scenario.intruder.start


def test_seed_placement_puts_the_ball_15_to_20_m_away_off_the_start_corridors(
        tmp_path: Path) -> None:
    for family in FAMILIES:
        world = _world(tmp_path, family, 14, 7)
        spec = parse_world(Path(world).read_text(), world)
        for seed in range(6):
            _, placed = place(task_scenario("find red", world, 2, seed, placement="seed"), spec)
            (ball,), start = placed.objects, placed.robots[0].landmark
            driving = distance_along_corridors(placed, start, (ball.x, ball.y))
            assert SEED_BALL_M[0] <= driving <= SEED_BALL_M[1], (family, seed, driving)
            ends = {c for c in spec.corridors
                    if point_segment_distance((ball.x, ball.y), spec.landmarks[c.a].xy,
                                              spec.landmarks[c.b].xy) < 0.01}
            assert ends and all(start not in (c.a, c.b) for c in ends)  # two corridors away


def test_seed_placement_on_a_world_too_small_puts_the_ball_as_far_as_it_goes(
        tmp_path: Path) -> None:
    world = _world(tmp_path, "office", 3, 1)  # 12.8 m of corridor
    spec = parse_world(Path(world).read_text(), world)
    for seed in range(4):
        _, placed = place(task_scenario("find red", world, 2, seed, placement="seed"), spec)
        (ball,), start = placed.objects, placed.robots[0].landmark
        driving = distance_along_corridors(placed, start, (ball.x, ball.y))
        farthest = max(corridor_distances(spec, start).values())  # a landmark; the ball
        assert 0.8 * farthest <= driving < SEED_BALL_M[0]  # lies 10-90 % along a corridor


# -- tasks a world cannot host -------------------------------------------------------------------
def test_a_task_the_world_cannot_host_is_refused_with_file_and_line(tmp_path: Path) -> None:
    text = floor_toml(grow("L", 6, 1), ball="green")
    no_exit = tmp_path / "no-exit.toml"
    no_exit.write_text("\n".join(line for line in text.splitlines()
                                 if not line.startswith("exit = ")))
    with pytest.raises(WorldError, match=r"no-exit\.toml:4: world: no exit"):
        task_scenario("sentry green", str(no_exit))
    green = tmp_path / "green.toml"
    green.write_text(text)
    with pytest.raises(WorldError, match=r"green\.toml:\d+: object: no red object"):
        task_scenario("find red", str(green))
    task_scenario("find red", str(green), placement="random")  # a placed ball is its own


def test_a_scenario_whose_intruder_walks_nowhere_is_refused_at_load(tmp_path: Path) -> None:
    (tmp_path / "w.toml").write_text(floor_toml(grow("loop", 8, 1)))
    scenario = tmp_path / "s.toml"
    scenario.write_text('[scenario]\nworld = "w.toml"\n\n[intruder]\ncolour = "green"\n'
                        'start = "deadend"\nroute = ["loop1", "hammond"]\n\n'
                        '[success]\ntask = "capture"\n')
    with pytest.raises(WorldError) as refused:
        load_scenario(scenario)
    assert [p.split(": ", 1)[0] for p in refused.value.problems] == [f"{scenario}:6",
                                                                     f"{scenario}:7"]
    assert "'deadend'" in refused.value.problems[0] and "'hammond'" in refused.value.problems[1]


# -- the team's tables ----------------------------------------------------------------------------
def test_the_teams_tables_are_sized_from_the_world() -> None:
    assert [landmark_slots(n) for n in (2, 4, 13, 64)] == [2, 4, 13, 64]
    assert landmark_slots(None) == 11  # no map: the seed's signal set
    with pytest.raises(ValueError, match="1 to 64"):
        landmark_slots(65)


def test_a_world_of_four_landmarks_hosts_the_team(tmp_path: Path) -> None:
    """It killed every robot at start-up when the tables were max(11, landmarks) rows."""
    (tmp_path / "w.toml").write_text(floor_toml(grow("random", 4, 3), ball="green"))
    scenario = tmp_path / "s.toml"
    scenario.write_text('[scenario]\nworld = "w.toml"\nrobots = 2\nduration = 6\n\n'
                        '[[command]]\nat = 1.0\ntext = "find green"\n\n'
                        '[success]\ntask = "find"\ncolour = "green"\n')
    team = InProcessTeam(load_scenario(scenario), camera=(80, 60))
    try:
        team.run(6.0)
        rows = [len(m.link.core.local_value("searched")) for m in team.minds.values()
                if m.link is not None]
        modes = {m.mode for m in team.minds.values()}
    finally:
        team.close()
    assert rows == [4, 4] and modes & {"search", "approach", "converge"}


def test_a_robot_steered_into_the_next_corridor_follows_the_one_it_took(tmp_path: Path
                                                                        ) -> None:
    """A generated L floor (the bench's failure L-16-s100072, seed 70): where the robots start,
    a corridor leaves 45 degrees off another. Robot 2, started 0.5 m off the centre line,
    means the diagonal and the corridors steer it east, into the other. It notices from its
    track after 3 m and arrives where that corridor leads; before, it refused every arrival
    for the rest of the run (none in 300 s) and stood at the far end."""
    (tmp_path / "l.toml").write_text(floor_toml(grow("L", 16, 100072)))
    team = InProcessTeam(task_scenario("find green", str(tmp_path / "l.toml"), 2, 70, 60.0,
                                       placement="random"))
    try:
        pilot = team.minds[2].pilot
        while team.world.time < 25.0 and not pilot.arrivals:
            team.cycle()
        arrived = [team.map.names[a.landmark] for a in pilot.arrivals]
        x, _, _ = team.world.robot(2).pose()
    finally:
        team.close()
    assert arrived == ["l3"] and abs(x - float(team.map.xy[team.map.index["l3"]][0])) < 1.0


def test_a_guard_beside_its_teammate_arrives_at_its_post_up_a_short_diagonal(tmp_path: Path
                                                                             ) -> None:
    """A generated U floor (the bench's escape U-15-s24000730, seed 250), run on the testbed:
    both robots start at the exit, a dead end 7 m up a diagonal from the junction u3 that
    is the guard's post. Beside its teammate the guard's landmark? rose 2.3 s out, was
    refused as too early, and stayed up into u3, so no arrival armed: it drove through its
    post to the floor's far end (u0, at 44 s) and the intruder walked out past u3."""
    from hil.run.testbed import RunConfig, Testbed
    from hil.world.sensors import CameraConfig
    from hivemind.events import parse_line

    (tmp_path / "u.toml").write_text(floor_toml(grow("U", 15, 24000730)))
    scenario = task_scenario("sentry green", str(tmp_path / "u.toml"), 2, 250, 300.0,
                             placement="random")
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path / "runs", duration=20.0,
                                     camera=CameraConfig(width=160, height=120))
    with Testbed(config) as tb:
        tb.start()
        summary = tb.run()
    log = Path(summary.run_dir) / "logs" / "robot1.log"
    events = [e for e in map(parse_line, log.read_text().splitlines()) if e is not None]
    modes = [e["mode"] for e in events if e["event"] == "mode"]
    arrivals = [e["at"] for e in events if e["event"] == "arrived"]
    assert modes[:1] == ["guard"]
    assert arrivals == ["u3"]


# -- the floor ------------------------------------------------------------------------------------
def _with_floor(text: str, rgb: tuple[float, float, float]) -> str:
    return re.sub(r"^floor_rgb = .*$", f"floor_rgb = [{rgb[0]}, {rgb[1]}, {rgb[2]}]", text,
                  count=1, flags=re.M)


def _floor_frame(rgb: tuple[float, float, float]) -> np.ndarray:
    """Looking straight down at the floor, in the middle of a corridor."""
    spec = parse_world(_with_floor(floor_toml(grow("office", 4, 1)), rgb), "floor.toml")
    with World(spec, 0) as world:
        x, y = spec.landmarks["office0"].xy
        return world.render_view((x + 2.5, y, 0.6), (x + 2.5, y, 0.0), (1.0, 0.0, 0.0))


def test_a_floor_nobody_calibrated_is_learnt_and_the_carpet_kept() -> None:
    grey = _floor_frame((0.45, 0.45, 0.47))
    assert not floor_fits(grey, DEFAULT_FLOOR)
    learnt = learn_floor(grey, DEFAULT_FLOOR)
    assert learnt is not None and floor_fits(grey, learnt)
    carpet = _floor_frame((0.42, 0.33, 0.22))  # the default carpet: nothing to learn
    assert floor_fits(carpet, DEFAULT_FLOOR) and learn_floor(carpet, DEFAULT_FLOOR) is None


def test_an_uneven_patch_is_not_taken_for_the_floor() -> None:
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 255, size=(60, 80, 3), dtype=np.uint8)
    assert learn_floor(noise, DEFAULT_FLOOR) is None


@pytest.mark.parametrize(("rgb", "derived"), [((0.45, 0.45, 0.47), True),
                                               ((0.42, 0.33, 0.22), False)])
def test_a_run_on_another_floor_derives_the_robots_floor(
        tmp_path: Path, rgb: tuple[float, float, float], derived: bool) -> None:
    """Every robot gets the camera's calibration; the floor only where it is not the carpet
    robots are configured for."""
    world = tmp_path / "w.toml"
    world.write_text(_with_floor(floor_toml(grow("office", 4, 1), ball="green"), rgb))
    out = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--world", str(world),
                          "--robots", "1", "--duration", "2", "--speed", "max", "--runs",
                          str(tmp_path / "runs")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    config = Path(json.loads(out.stdout)["run_dir"]) / "robot.toml"
    text = config.read_text()
    assert "[camera]" in text and "hfov_deg = 60.0" in text
    assert ("[floor]" in text) == derived

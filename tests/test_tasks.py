"""The team's three tasks end to end, task allocation over shared beliefs, and role switching.

End-to-end runs are whole testbed runs with real robot processes (bases on ptys, camera
streams, the radio relay, the console as peer 0), in lockstep at full speed; the judges
decide from ground truth. Role switching is checked on the in-process team (the same
``Mind`` the robot program runs), where every cycle's mode can be read.
"""

from __future__ import annotations

import dataclasses
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from scenes import BEND, floor

from hil.run.broadcasts import TeamListener
from hil.run.in_process import InProcessTeam
from hil.run.scenario import load_scenario, reseeded, task_scenario
from hil.run.testbed import RunConfig, Testbed
from hil.world.geometry import start_pose
from hivemind.behaviors import FollowConfig, Pilot, PilotConfig
from hivemind.console.lexicon import parse
from hivemind.peer.catalog import landmark_pair, landmark_slots
from hivemind.perception import CameraGeometry
from hivemind.places import TopoMap
from hivemind.tasks.context import TARGET_ROLE
from hivemind.tasks.find import HOLD_S as HOLD_S_FIND
from hivemind.tasks.find import TEAM_HOLD_S, FindObject, NearestSighting, StandingAt
from hivemind.tasks.program import TeamProgram
from hivemind.tasks.sentry import HOLD_S, Sentry
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import TeamView
from hivemind.worldfile import load_world, point_segment_distance

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "worlds" / "scenarios"
ARRIVAL_OFF_M = 0.4  # how far from a landmark's centre the pilot's tests let it arrive
NU3WEST = REPO / "worlds" / "nu-3west.toml"


def run_scenario(scenario_path: Path | None, tmp_path: Path, **task: object) -> dict[str, object]:
    scenario = load_scenario(scenario_path) if scenario_path else task_scenario(**task)  # type: ignore[arg-type]
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path)
    config.speed = None
    with Testbed(config) as tb:
        tb.start()
        return tb.run()


def test_find_green_both_robots_converge_on_the_ball(tmp_path: Path) -> None:
    summary = run_scenario(SCENARIOS / "find-green.toml", tmp_path)
    verdict = summary.verdict
    assert verdict is not None and verdict.outcome == "converged", verdict
    times = verdict.times
    assert 0 < times["first_sighting"] < times["converge"]  # type: ignore[operator]
    assert verdict.details["seen_by"] == [1, 2]
    assert summary.deaths == ()


def test_sentry_green_traps_the_intruder_between_two_robots(tmp_path: Path) -> None:
    """The seed's capture: robot 1 (the lowest id) holds the exit, robot 2 hunts, taunts when
    it sees the intruder, and shuts it in against the guard; the exit is never left open."""
    summary = run_scenario(SCENARIOS / "capture.toml", tmp_path)
    verdict = summary.verdict
    assert verdict is not None and verdict.outcome == "trapped", verdict
    assert verdict.times["first_sighting"] < verdict.times["trap"]  # type: ignore[operator]
    run_dir = Path(summary.run_dir)
    said = (run_dir / "logs" / "robot2.log").read_text()
    assert "SAY robot 2: Do not attempt to run, human intruder!" in said
    gauntlet = load_world(NU3WEST).landmarks["gauntlet"].xy
    with sqlite3.connect(run_dir / "record.sqlite") as db:
        guard = db.execute("SELECT t, x, y FROM poses WHERE body = 1 AND t > 5").fetchall()
    assert guard and max(math.dist((x, y), gauntlet) for _, x, y in guard) < 1.0


def test_town_crier_announces_the_console_text_at_every_landmark(tmp_path: Path) -> None:
    summary = run_scenario(SCENARIOS / "town-crier.toml", tmp_path)
    verdict = summary.verdict
    assert verdict is not None and verdict.outcome == "complete", verdict
    announced = verdict.details["announced"]
    assert set(announced) == set(TopoMap.from_file(NU3WEST).names)
    assert {a["robot"] for a in announced.values()} == {1, 2}  # the work was shared
    assert verdict.details["misplaced"] == []
    logs = "".join((Path(summary.run_dir) / "logs" / f"robot{rid}.log").read_text()
                   for rid in (1, 2))
    says = [line for line in logs.splitlines() if "SAY robot" in line]
    assert len(says) == len(announced)  # once at each landmark, never twice
    assert all(line.endswith("The seminar starts at noon in the lounge.") for line in says)


def test_find_on_the_generated_office_world(tmp_path: Path) -> None:
    summary = run_scenario(None, tmp_path, text="find green",
                           world=str(REPO / "worlds" / "office-3x4.toml"), robots=2, seed=0)
    assert summary.verdict is not None and summary.verdict.outcome == "converged", summary.verdict


def test_a_task_the_console_would_not_accept_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="colour"):
        task_scenario("find purple", str(NU3WEST))
    with pytest.raises(ValueError, match="not a task"):
        task_scenario("status", str(NU3WEST))
    with pytest.raises(ValueError, match="no red object|has no"):
        task_scenario("find red", str(REPO / "worlds" / "office-3x4.toml"))


def test_the_guard_holds_the_exit_while_its_teammate_hunts() -> None:
    """Seed 7.4.3 with the exit guard: robot 1 (the lowest id) only guards (and closes in
    for the trap); robot 2 searches, sees the intruder (sentry), loses it and follows its
    trail (stalker); the intruder never reaches the exit and is shut in."""
    scenario = reseeded(load_scenario(SCENARIOS / "capture.toml"), 1)
    team = InProcessTeam(scenario, pilot=PilotConfig(follow=FollowConfig(max_speed=1.0)))
    modes: dict[int, list[str]] = {rid: [] for rid in team.minds}
    try:
        while team.world.time < 200 and not team.judge.done:
            team.cycle()
            for rid, mind in team.minds.items():
                if mind.mode and (not modes[rid] or modes[rid][-1] != mind.mode):
                    modes[rid].append(mind.mode)
        verdict = team.judge.verdict()
    finally:
        team.close()
    assert verdict.outcome == "trapped", verdict
    assert set(modes[1]) <= {"guard", "trap"} and modes[1][0] == "guard", modes
    hunt = modes[2]
    assert hunt[0] == "search" and "guard" not in hunt, modes
    assert hunt[hunt.index("sentry"):][:2] == ["sentry", "stalker"], modes


def test_a_robot_closing_in_on_the_ball_shares_the_corridor_it_is_in() -> None:
    """Off its landmark but not driving a leg (approaching the ball), a robot's source and
    destination nodes are still the corridor it is in: the console draws it there, and
    teammates do not send a second robot down it."""
    team = InProcessTeam(load_scenario(SCENARIOS / "find-green.toml"))
    try:
        verdict = team.run()
        assert verdict.outcome == "converged"
        for rid, mind in team.minds.items():
            shared = mind.program.shared_values()
            src, dst = (tuple(team.map.xy[shared[k]]) for k in ("source_node", "dest_node"))
            x, y, _ = team.world.robot(rid).pose()
            # Within leave_distance (1 m) of where it committed its arrival, by its own
            # reckoning, a robot is at its landmark; the commitment itself may lie up to
            # ARRIVAL_OFF_M from the landmark's centre.
            assert point_segment_distance((x, y), src, dst) < 1.0 + ARRIVAL_OFF_M, \
                (rid, shared, (x, y))
    finally:
        team.close()


@pytest.mark.parametrize(("offset", "corridor"), [
    ((0.5, 0.0), ("brian", "brian")),  # within a metre: at its landmark
    ((3.0, 0.0), ("brian", "pinku")),
    ((-3.0, 0.0), ("brian", "lynn")),
    ((9.2, 0.0), ("ming", "ming")),  # past pinku, at ming
    ((10.5, 0.3), ("ming", "reader")),
])
def test_whereabouts_walk_the_displacement_along_the_map(
        offset: tuple[float, float], corridor: tuple[str, str]) -> None:
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=offset)
    assert tuple(tmap.names[i] for i in pilot.whereabouts()) == corridor


def test_whereabouts_after_a_chase_round_a_loop_is_the_corridor_it_stands_in(
        tmp_path: Path) -> None:
    """office-23-s50001590: a sentry chased the intruder round a loop from c and stopped in
    the corridor a-b; walked along the map from c by its displacement's bearing, it was put
    at c, drove south into a wall and was lost for 30 s. The nearest corridor is a-b, the
    end farther from c second."""
    path = tmp_path / "loop.toml"
    path.write_text(grid(8.0))
    tmap = TopoMap.from_file(path)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "c", 0.0, offset=(-5.4, -8.0))
    assert tuple(tmap.names[i] for i in pilot.whereabouts()) == ("b", "a")
    pilot = Pilot(tmap, CameraGeometry(160, 120), "c", 0.0, offset=(-7.6, -0.3))
    assert tuple(tmap.names[i] for i in pilot.whereabouts()) == ("d", "d")  # within 1 m


CORNER = TopoMap.from_text(floor("corner", {"exit": (0.0, 0.0), "corner": (30.0, 0.0),
                                            "up": (30.0, 10.0), "spur": (36.0, -6.0)},
                                 [("exit", "corner"), ("corner", "up"), ("corner", "spur")]))


@pytest.mark.parametrize("on", [True, False], ids=["unsure_after_m", "off"])
def test_near_a_landmark_only_by_a_long_reckoning_the_robot_drives_into_it(on: bool) -> None:
    """L-21-s1100033003 at seed: a sentry that followed the intruder 88 m without a landmark
    was 0.8 m from the corner by its reckoning, 2 m short of it truly; taking itself for
    at the corner it turned for the side corridor and drove into the corner's wall for
    80 s. It is in the corridor it faces the corner down: a leg into the corner, whose
    arrival finds the centre. Off, it turns for the side corridor where it stands."""
    pilot = Pilot(CORNER, CameraGeometry(160, 120), "exit", 0.0, offset=(29.3, 0.1))
    if not on:
        pilot.route.unsure_after_m = math.inf
    pilot.route.set(CORNER.index["up"], frozenset())
    heading = pilot.route.next_leg(pilot.position, True, 0.0, 1.0)
    here = CORNER.names[pilot.position.current]
    assert (heading, here) == ((0.0, "exit") if on else (90.0, "corner"))
    fresh = Pilot(CORNER, CameraGeometry(160, 120), "exit", 0.0, offset=(29.3, 0.1))
    fresh.reckoner.since_anchor = 10.0  # a short reckoning (a reboot's told offset): at it
    fresh.route.set(CORNER.index["up"], frozenset())
    assert fresh.route.next_leg(fresh.position, True, 0.0, 1.0) == 90.0


@pytest.mark.parametrize(("offset", "reported", "ends"), [
    ((3.0, 0.0), ("brian", "pinku"), ("pinku", "brian")),  # inside it: the end ahead first
    ((3.0, 0.0), ("pinku", "brian"), ("pinku", "brian")),  # whichever side reported it
    ((-3.0, 0.0), ("ming", "pinku"), ("pinku", "ming")),  # elsewhere: the nearer end first
    ((-3.0, 0.0), ("pinku", "ming"), ("pinku", "ming")),
])
def test_a_robot_converging_on_the_balls_corridor_drives_it_from_the_right_end(
        offset: tuple[float, float], reported: tuple[str, str], ends: tuple[str, str]) -> None:
    """A robot that lost the ball behind a teammate at it went back for the end of the
    corridor it had just passed (the reporter's side), then round a dead end."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=offset)
    program = TeamProgram(2, tmap, pilot, lambda text: None)
    find = FindObject(program.ctx)
    program.ctx.locations[int(TARGET_ROLE)] = landmark_pair(*(tmap.index[n] for n in reported))
    bound = find.location(TARGET_ROLE)
    assert bound is not None and bound.items == ends


def test_a_find_robot_that_loses_the_ball_close_in_front_stands_there() -> None:
    """At seed realism a robot stopped 0.6 m from the ball lost it from sight (the camera,
    not the ball: both stood still), converged on the ball's corridor, drove round the ball
    to the corridor's far end and stood there; the team never converged. Standing where it
    had the ball near, it holds, until it moves off or the hold outlasts a teammate's way in."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=(3.0, 0.0))
    program = TeamProgram(2, tmap, pilot, lambda text: None)
    ctx = program.ctx
    find = FindObject(ctx)
    find.standing.update(True, None, ctx.position(), pilot.reckoner.heading, 10.0)  # near
    ctx.now = 12.0
    find.step(ctx.now)
    assert pilot.destination is None and ctx.mode == "approach"  # standing at the ball
    ctx.now = 10.0 + HOLD_S_FIND + 0.1  # nobody came, the ball unseen: off to look for it
    find.step(ctx.now)
    assert pilot.destination is not None and ctx.mode != "approach"


@pytest.mark.parametrize("teammate_sees", [False, True], ids=["on-its-way", "sees-it"])
def test_a_find_robot_at_the_ball_waits_for_a_teammate_on_its_way(teammate_sees: bool
                                                                  ) -> None:
    """comb-14-s1160034856 at seed: a robot left the ball after the 30 s stand, 18 s before
    its teammate came round from 11 m off; the two never stood at it together. While a live
    teammate does not see the ball the stand lasts ``TEAM_HOLD_S``; once every teammate
    sees it, the usual 30 s."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=(3.0, 0.0))
    ctx = TeamProgram(2, tmap, pilot, lambda text: None).ctx
    ctx.view = TeamView(me=2, alive=frozenset({1, 2}),
                        sees={1: TARGET_ROLE.bit if teammate_sees else 0})
    find = FindObject(ctx)
    find.standing.update(True, None, ctx.position(), pilot.reckoner.heading, 10.0)  # near
    ctx.now = 10.0 + HOLD_S_FIND + 0.1
    find.step(ctx.now)
    assert (ctx.mode == "approach") is not teammate_sees
    ctx.now = 10.0 + TEAM_HOLD_S + 0.1  # the teammate never came: off to look for it
    find.step(ctx.now)
    assert ctx.mode != "approach"


def test_the_stand_at_the_ball_ends_when_the_robot_moves_off() -> None:
    """Its own stop after near-object? (0.3 m on towards the ball, at seed) keeps it there;
    driving on past the ball ends it. A ball estimated within near_distance counts as near
    (at seed a robot lost the ball 0.65 m ahead with near-object? never true, drove on
    round it and never came back)."""
    standing = StandingAt(near_distance=1.0)
    here = np.array([5.0, 1.0])
    assert not standing.update(True, None, here, 0.0, 1.0)  # near: approaching, not standing
    assert standing.update(False, None, here + np.array([0.3, 0.05]), 0.0, 2.0)  # braked on
    assert standing.update(False, None, here + np.array([1.5, 0.0]), 0.0, 2.5)  # round it
    assert not standing.update(False, None, here + np.array([2.1, 0.0]), 0.0, 3.0)  # past it
    assert not standing.update(False, None, here, 0.0, 4.0)  # off the place: gone for good
    ball = here + np.array([0.8, 0.3])
    assert not standing.update(False, ball, here, 0.0, 5.0)  # seen this near: not standing
    assert standing.update(False, None, here + np.array([0.2, 0.0]), 0.0, 5.5)  # lost there
    far = StandingAt(near_distance=1.0)
    assert not far.update(False, here + np.array([3.0, 0.0]), here, 0.0, 1.0)
    assert not far.update(False, None, here, 0.0, 1.5)  # lost 3 m out: no stand


def test_a_static_object_is_where_its_nearest_sighting_put_it() -> None:
    """comb-14-s1160034826 at seed: 0.6 m from the ball, one frame's estimate put it 6 m
    out, in the main corridor behind the spur it lay in; taken as the latest, it sent both
    robots there for the last 70 s. Nearer estimates replace farther ones; one much farther
    out than the nearest is refused."""
    nearest = NearestSighting()
    here = np.array([0.0, 0.0])
    assert nearest.better(np.array([6.0, 0.0]), here)  # the first sighting
    assert nearest.better(np.array([3.0, 0.2]), here)  # closer
    assert nearest.better(np.array([0.6, 0.0]), here)  # close in front
    assert nearest.better(np.array([1.4, 0.1]), here)  # within the range's noise
    assert not nearest.better(np.array([6.0, 0.3]), here)  # one bad frame
    assert nearest.better(np.array([6.3, 0.0]), np.array([5.8, 0.0]))  # near again, elsewhere


# -- the search divided by optimal assignment -----------------------------------------------
def view(me: int, places: dict[int, tuple[int, int]], searched: tuple[int, ...] = ()) -> TeamView:
    return TeamView(me=me, alive=frozenset(places), places=places, searched=searched)


def test_two_robots_at_one_landmark_take_different_corridors() -> None:
    tmap = TopoMap.from_file(NU3WEST)
    g = tmap.index["gauntlet"]
    both = {1: (g, g), 2: (g, g)}
    goals = {rid: TeamSearch(tmap, rid).next_location(view(rid, both), g) for rid in (1, 2)}
    assert {tmap.names[goals[1]], tmap.names[goals[2]]} == {"lynn", "rob"}
    assert tmap.names[goals[1]] == "lynn"  # equal costs: the lowest id takes the first corridor


def test_a_robot_says_where_it_stands_from_its_first_broadcast(tmp_path: Path) -> None:
    """Robots tasked at once divide the map by where their teammates stand: that must be in
    the very first broadcast (it goes out before a camera frame starts the mind)."""
    scenario = task_scenario("find green", str(NU3WEST), 2, 0)
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path)
    # A robot broadcasts once a second (its second broadcast at about 1.1 s); a loaded machine
    # may start one a few tenths late on the sim clock, so the run is 0.9 s, not 0.5.
    config.speed, config.duration = None, 0.9
    first: dict[int, object] = {}
    with Testbed(config) as tb:
        tb.start()
        listener = TeamListener(landmark_slots(len(tb.spec.landmarks)), 3)

        def heard(t: float, sender: int, data: bytes) -> None:
            listener.heard(t, sender, data)
            first.setdefault(sender, listener.core.storage("source_node")[sender])

        assert tb.rig.relay is not None
        tb.rig.relay.listeners.append(heard)
        tb.run()
        starts = {r.robot_id: r.landmark for r in tb.spec.robots}
    tmap = TopoMap.from_file(NU3WEST)
    assert {rid: first.get(rid) for rid in starts} == {
        rid: tmap.index[name] for rid, name in starts.items()}


def test_a_corridor_a_teammate_is_driving_is_not_assigned_again() -> None:
    tmap = TopoMap.from_file(NU3WEST)
    i = tmap.index
    # robot 2 drives brian -> pinku; robot 1 at lynn (lynn-brian searched) goes elsewhere
    search = TeamSearch(tmap, 1)
    search.record(i["gauntlet"], i["lynn"])
    search.record(i["lynn"], i["brian"])
    goal = search.next_location(view(1, {1: (i["lynn"], i["lynn"]),
                                         2: (i["brian"], i["pinku"])}), i["lynn"])
    assert goal is not None and goal != i["pinku"]
    assert tmap.names[goal] == "gauntlet"  # on its way to the unsearched gauntlet-rob


def test_what_a_teammate_searched_is_shared_and_kept() -> None:
    tmap = TopoMap.from_file(NU3WEST)
    i = tmap.index
    teammate = TeamSearch(tmap, 2)
    teammate.record(i["gauntlet"], i["rob"])
    me = TeamSearch(tmap, 1)
    me.hear(view(1, {1: (0, 0)}, teammate.shared_matrix()))
    assert frozenset((i["gauntlet"], i["rob"])) not in me.unsearched()
    # re-broadcast: what the teammate searched is in my matrix too (it survives its crash)
    assert me.shared_matrix()[i["gauntlet"]] >> i["rob"] & 1


def test_a_robot_is_told_where_it_stands_even_down_a_corridor() -> None:
    spec = load_world(NU3WEST)
    assert start_pose(spec, (0.0, 3.5, 0.0)) == ("gauntlet", 0.0, (0.0, 0.0))
    # between rob (0, 6) and aaron (4, 6), 1.9 m from rob: facing aaron, rob is behind it
    assert start_pose(spec, (1.9, 6.0, 0.0)) == ("rob", 0.0, (1.9, 0.0))
    name, heading, (dx, dy) = start_pose(spec, (1.9, 6.0, math.pi))
    assert (name, heading) == ("aaron", 180.0) and (round(dx, 3), dy) == (-2.1, 0.0)


def test_a_stalker_trails_an_intruder_round_a_bend_into_the_pocket(tmp_path: Path) -> None:
    """Last seen at the far end of this robot's corridor, with no way to the exit but back
    past the robot: the intruder went on into the pocket round the bend, and the trail leads
    to its deepest landmark. (It used to lead back towards the exit, and the stalker drove
    away from an intruder standing round the corner.)"""

    path = tmp_path / "bend.toml"
    path.write_text(BEND)
    tmap = TopoMap.from_file(path)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "mid", 0.0)
    ctx = TeamProgram(2, tmap, pilot, lambda text: None).ctx
    ctx.view = TeamView(me=2, alive=frozenset({1, 2}), places={1: (0, 0), 2: (1, 1)})
    sentry = Sentry(ctx)
    sentry.start()
    trail = sentry._trail_landmarks(tmap.index["mid"], tmap.index["corner"])
    assert [tmap.names[i] for i in trail] == ["corner", "arm", "back"]


# A loop of six landmarks, the exit at its corner: door a b along y = 0, e d c along y = 12.
RING = floor("ring", {"door": (0.0, 0.0), "a": (12.0, 0.0), "b": (24.0, 0.0),
                      "c": (24.0, 12.0), "d": (12.0, 12.0), "e": (0.0, 12.0)},
             [("door", "a"), ("a", "b"), ("b", "c"), ("c", "d"), ("d", "e"), ("e", "door")],
             exit_="door")


def test_a_stalker_follows_a_trail_round_a_loop_past_its_last_landmark(tmp_path: Path) -> None:
    """Last seen in door-a, next to the exit, by the guard: the stalker at e goes the long
    way round to a, then on into the pocket to its deepest landmark, d, which is also its
    first leg. The trail is followed arrival by arrival to its end; it used to go cold at
    the first arrival at d (loop-14-s1220036619 at seed: cold 35 m short of the far end,
    with the intruder standing there)."""
    path = tmp_path / "ring.toml"
    path.write_text(RING)
    tmap = TopoMap.from_file(path)
    i = tmap.index
    pilot = Pilot(tmap, CameraGeometry(160, 120), "e", 0.0)
    ctx = TeamProgram(2, tmap, pilot, lambda text: None).ctx
    ctx.view = TeamView(me=2, alive=frozenset({1, 2}), places={1: (0, 0), 2: (i["e"], i["e"])})
    sentry = Sentry(ctx)
    sentry.start()
    ctx.mode = "stalker"
    where = (i["door"], i["a"])
    trail = ["d", "c", "b", "a", "b", "c", "d"]
    for k, arrived in enumerate([None, *trail]):
        if arrived is not None:
            pilot.position.current, ctx.new_arrival = i[arrived], True
        bound = sentry._follow_trail(where)
        ahead = trail[k:]
        assert (bound.items if bound is not None else ()) == tuple(ahead), arrived
        assert ctx.mode == ("stalker" if ahead else "search")


@pytest.mark.parametrize("on", [True, False])
def test_a_stalker_that_never_placed_the_intruder_searches_again(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, on: bool) -> None:
    """A sentry glimpsed the intruder while turning (no place for it: ``target_location`` is
    None on the spot) and lost it: a stalker with no trail, and nobody else has seen it. It
    searches again. Off (``placeless_searches``), it stood where its last leg ended for the
    rest of the run (L-15-s1100033015 at seed: 224 s at a dead end)."""
    monkeypatch.setattr(Sentry, "placeless_searches", on)
    path = tmp_path / "bend.toml"
    path.write_text(BEND)
    tmap = TopoMap.from_file(path)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "back", 0.0)
    program = TeamProgram(2, tmap, pilot, lambda text: None)
    bindings = parse("sentry green").bindings  # type: ignore[union-attr]
    here = tmap.index["back"]
    seen = TeamView(me=2, alive=frozenset({1, 2}), bindings=bindings,
                    places={1: (0, 0), 2: (here, here)})
    program.cycle(0.0, seen)
    sentry, ctx = program.activity, program.ctx
    assert isinstance(sentry, Sentry)
    pilot.face(90.0)  # turning on the spot: what it sees now has no place
    ctx.sees = TARGET_ROLE.bit  # (what the program's perception says, cycle by cycle)
    sentry.step(0.1)
    assert ctx.mode == "sentry"
    pilot.goto(None)  # its leg ends where it is
    for t in (0.2, 0.3, 0.4):
        ctx.sees = 0  # lost: a stalker, with no trail
        sentry.step(t)
    assert ctx.mode == ("search" if on else "stalker")
    assert (pilot.destination is not None) is on


def test_no_target_location_is_estimated_from_a_held_sighting(tmp_path: Path) -> None:
    """``sees`` holds a lost object for a second over tracker flicker; with no column the
    estimate was 1.5 m straight ahead, and a robot that had turned away since named the
    corridor behind it: a find team converged there and stood at its end to the end of the
    run. Without the object in this frame (or turning on the spot) there is no estimate."""

    path = tmp_path / "bend.toml"
    path.write_text(BEND)
    tmap = TopoMap.from_file(path)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "mid", 0.0)
    ctx = TeamProgram(2, tmap, pilot, lambda text: None).ctx
    ctx.sees = TARGET_ROLE.bit  # held: the tracker has lost it
    assert ctx.target_location(TARGET_ROLE) is None
    pilot.face(90.0)
    assert pilot.phase == "facing"
    assert ctx.target_location(TARGET_ROLE) is None


def test_the_guard_holds_the_junction_a_dead_end_exit_hangs_off(tmp_path: Path) -> None:
    """Standing at the junction shuts a dead-end exit as well, and splits the floor behind
    it: with the guard at the exit of a small office floor, its 21.6 m loop was longer than
    any trap's pocket. An exit that is not a dead end (the bend's door joins one corridor
    only, but to a plain corridor landmark) is held itself."""

    for text, post in ((floor("tee", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (24.0, 0.0),
                                      "x": (12.0, -10.0)},
                              [("a", "b"), ("b", "c"), ("b", "x")], exit_="x"), "b"),
                       (BEND, "door")):
        path = tmp_path / "floor.toml"
        path.write_text(text)
        tmap = TopoMap.from_file(path)
        ctx = TeamProgram(1, tmap, Pilot(tmap, CameraGeometry(160, 120), post, 0.0),
                          lambda said: None).ctx
        ctx.view = TeamView(me=1, alive=frozenset({1, 2}))
        sentry = Sentry(ctx)
        sentry.start()
        bound = sentry.exit_post()
        assert bound is not None and bound.items == (post,), (text, bound)


def sentry_at(tmp_path: Path, text: str, me: int, at: str, places: dict[int, str],
              seen_in: tuple[str, str] | None, heading: float = 0.0) -> tuple[object, TopoMap]:
    """A started ``Sentry`` for robot ``me`` at landmark ``at`` of floor ``text`` facing
    ``heading`` (deg), robots 1 and 2 alive at ``places``, the other robot seeing the
    intruder in corridor ``seen_in`` (this robot's side first)."""

    path = tmp_path / "floor.toml"
    path.write_text(text)
    tmap = TopoMap.from_file(path)
    ctx = TeamProgram(me, tmap, Pilot(tmap, CameraGeometry(160, 120), at, heading),
                      lambda said: None).ctx
    other = 3 - me
    ctx.view = TeamView(me=me, alive=frozenset({1, 2}),
                        places={r: (tmap.index[p], tmap.index[p]) for r, p in places.items()},
                        sees={other: TARGET_ROLE.bit if seen_in else 0})
    if seen_in is not None:
        ctx.locations[int(TARGET_ROLE)] = landmark_pair(*(tmap.index[n] for n in seen_in))
    sentry = Sentry(ctx)
    sentry.start()
    return sentry, tmap


def _driving_to_pinku(tmap: TopoMap, on_m: float, turn_back: bool = True) -> Pilot:
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0)
    pilot.turn_back = turn_back
    pilot.goto("pinku")
    pilot.reckoner.displacement = np.array([on_m, 0.0])
    return pilot


def test_a_find_robot_down_a_corridor_turns_round_for_a_destination_behind_it() -> None:
    """Told where the ball is, a find robot drove on 11 m to the end of its corridor and
    back; a destination on ahead, or only a little nearer back, keeps the leg."""
    tmap = TopoMap.from_file(NU3WEST)
    program = TeamProgram(1, tmap, Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0),
                          lambda text: None)
    find = FindObject(program.ctx)
    find.start()
    assert program.ctx.pilot.turn_back
    find.stop()
    assert not program.ctx.pilot.turn_back  # a sentry's goals move with every sighting
    pilot = _driving_to_pinku(tmap, 3.0)  # 3 m on from brian, 2 m short of pinku
    assert pilot.phase == "driving"
    pilot.goto("ming")  # on through pinku
    assert pilot.phase == "driving" and tmap.names[pilot.leg_start] == "brian"
    pilot.goto("lynn")  # back through brian
    assert pilot.phase == "turning"
    assert tmap.names[pilot.leg_start] == "pinku" and round(pilot.leg_heading) == 180
    assert float(np.hypot(*(tmap.xy[pilot.current] + pilot.reckoner.displacement
                            - tmap.xy[tmap.index["brian"]]))) == pytest.approx(3.0)
    # In the mouth of the corridor it drives on: turned on the spot there, it took itself
    # for at the landmark and drove into the wall of a diagonal corridor.
    leaving = _driving_to_pinku(tmap, 1.5)
    leaving.goto("lynn")
    assert leaving.phase == "driving" and tmap.names[leaving.leg_start] == "brian"
    # Without turn_back (a sentry, the town crier) a robot drives on to the landmark ahead.
    sentry = _driving_to_pinku(tmap, 3.0, turn_back=False)
    sentry.goto("lynn")
    assert sentry.phase == "driving" and tmap.names[sentry.leg_start] == "brian"


def test_a_robot_off_its_landmark_sent_back_to_it_drives_back() -> None:
    """A guard that closed in 4 m down a corridor and was sent back to its post took itself
    for there already (the landmark it last arrived at), and the intruder walked out."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=(3.0, 0.0))
    pilot.goto("brian")
    assert pilot.phase in ("turning", "driving") and tmap.names[pilot.leg_start] == "pinku"
    assert round(pilot.leg_heading) == 180
    at_post = Pilot(tmap, CameraGeometry(160, 120), "brian", 0.0, offset=(0.5, 0.0))
    at_post.goto("brian")
    assert at_post.phase == "arrived"  # within a metre: there


def test_a_robot_off_its_landmark_sent_back_to_it_in_mid_turn_drives_back() -> None:
    """office-13-s1130033954 at seed: a sentry closing in rejoined its corridor 3.6 m from
    the end it was anchored at and began to turn for the other end; sent back to the
    anchor while it turned, it took itself for there and stood 3.4 m from the intruder for
    280 s. Re-planned in mid-turn, it is off its landmark as much as standing."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "brian", 180.0, offset=(3.0, 0.0))
    pilot.goto("pinku")  # the far end, behind it: a leg from brian, turning round
    assert pilot.phase == "turning" and tmap.names[pilot.leg_start] == "brian"
    pilot.goto("brian")  # sent back in mid-turn (it still faces brian): drives there
    assert pilot.phase == "driving" and tmap.names[pilot.leg_start] == "pinku"
    assert round(pilot.leg_heading) == 180


@pytest.mark.parametrize("cruise", [0.7, 1.0])
def test_a_robot_closes_in_on_a_target_at_up_to_its_cruise_speed(cruise: float) -> None:
    """At 0.5 m/s an intruder backing away down a 150 m chain was pushed for longer than
    the run, and a find robot took 10 s over its last 5 m to the ball."""
    tmap = TopoMap.from_file(NU3WEST)
    pilot = Pilot(tmap, CameraGeometry(160, 120), "lynn", 0.0,
                  PilotConfig(follow=FollowConfig(max_speed=cruise)))
    assert pilot.approach_config.max_speed == cruise


TEE = floor("tee", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (24.0, 0.0), "x": (12.0, -10.0)},
            [("a", "b"), ("b", "c"), ("b", "x")], exit_="x")
SQUARE_TEE = floor("square", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (12.0, 12.0),
                              "d": (0.0, 12.0), "x": (12.0, -10.0)},
                   [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a"), ("b", "x")], exit_="x")


def test_a_chaser_behind_the_guard_with_no_way_round_closes_in(tmp_path: Path) -> None:
    """U-15-s20000682: both robots at the guard's junction, the intruder down the one corridor
    that leads on. Sent to the corridor's far end 'past the intruder', robot 2 stood behind
    the guard for 270 s; with no way round it closes in, pushing the intruder into its
    pocket. Where the corridors lead round, it takes the far end that way."""
    sentry, _ = sentry_at(tmp_path, TEE, 2, "b", {1: "b", 2: "b"}, ("b", "a"))
    assert not sentry.posted()  # type: ignore[attr-defined]
    sentry, _ = sentry_at(tmp_path, SQUARE_TEE, 2, "b", {1: "b", 2: "b"}, ("b", "a"))
    assert sentry.posted()  # type: ignore[attr-defined]

    bound = sentry.trap_post(TARGET_ROLE)  # type: ignore[attr-defined]
    assert bound is not None and bound.items == ("c", "d", "a")


def grid(side: float) -> str:
    """A square loop a-b-c-d, the exit x off a (so the guard's post is a)."""
    return floor("loop", {"a": (0.0, 0.0), "b": (side, 0.0), "c": (side, side),
                          "d": (0.0, side), "x": (-8.0, 0.0)},
                 [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a"), ("a", "x")], exit_="x")


TRIANGLE = floor("triangle", {"a": (0.0, 0.0), "b": (6.0, 0.0), "c": (6.0, 6.0),
                             "x": (-8.0, 0.0)},
                 [("a", "b"), ("b", "c"), ("c", "a"), ("a", "x")], exit_="x")


def test_the_guard_shuts_the_far_end_of_a_trap_on_a_loop_near_its_post(tmp_path: Path
                                                                        ) -> None:
    """Office grids: a lone chaser drove the intruder round a loop for 250 s while the guard
    stood at the exit (5 of the 13 failures at seed 200). Once the intruder has stood 3 s
    in a corridor with the chaser at one end, and the other end is near by a way round, the
    guard takes that end; not before, not when it is far, when nobody sees the intruder,
    when no chaser stands at an end, or when the post is an end (a chaser there followed
    the guard out, and the intruder walked out behind them). Seen elsewhere, the guard goes
    back to its post."""
    sentry, tmap = sentry_at(tmp_path, grid(8.0), 1, "a", {1: "a", 2: "c"}, ("c", "d"))
    ctx = sentry.ctx  # type: ignore[attr-defined]

    def goal() -> tuple[str, ...]:
        bound = sentry.exit_post()  # type: ignore[attr-defined]
        assert bound is not None
        return tuple(bound.items)

    assert goal() == ("a",)  # just seen there
    ctx.now = 3.5
    assert goal() == ("d",)

    ctx.locations[int(TARGET_ROLE)] = landmark_pair(tmap.index["c"], tmap.index["b"])
    ctx.now = 4.0
    assert goal() == ("a",)  # it moved on: back to the post
    for text, places, seen in ((grid(20.0), {1: "a", 2: "c"}, ("c", "d")),
                               (grid(8.0), {1: "a", 2: "c"}, None),
                               (grid(8.0), {1: "a", 2: "b"}, ("c", "d")),
                               (TRIANGLE, {1: "a", 2: "a"}, ("a", "b"))):
        sentry, _ = sentry_at(tmp_path, text, 1, "a", places, seen)
        sentry.ctx.now = 0.0  # type: ignore[attr-defined]
        sentry.exit_post()  # type: ignore[attr-defined]
        sentry.ctx.now = 5.0  # type: ignore[attr-defined]
        bound = sentry.exit_post()  # type: ignore[attr-defined]
        assert bound is not None and bound.items == ("a",), (places, seen)


# A loop with a straight side: the exit x off a, a-d-e straight north, round by b and c.
STRAIGHT_LOOP = floor("straight", {"a": (0.0, 0.0), "d": (0.0, 8.0), "e": (0.0, 16.0),
                                   "b": (8.0, 0.0), "c": (8.0, 16.0), "x": (-8.0, 0.0)},
                      [("a", "d"), ("d", "e"), ("a", "b"), ("b", "c"), ("c", "e"), ("a", "x")],
                      exit_="x")


@pytest.mark.parametrize(("text", "trap", "heading", "sees", "goal"), [
    (grid(8.0), ("c", "d"), 90.0, False, "d"),  # nobody in view here: the sally
    (grid(8.0), ("c", "d"), 90.0, True, "a"),  # seen down its way: it would drive at it
    (grid(8.0), ("c", "d"), 0.0, True, "d"),  # seen, but not down its way
    (STRAIGHT_LOOP, ("e", "d"), 90.0, True, "d"),  # down its way, straight into the trap
], ids=["unseen", "seen-down-the-way", "seen-elsewhere", "straight-into-the-trap"])
def test_the_guard_does_not_sally_at_an_intruder_it_sees_down_its_way(
        tmp_path: Path, text: str, trap: tuple[str, str], heading: float, sees: bool,
        goal: str) -> None:
    """office-22-s1130033900 at seed: the intruder stood at the junction 6 m in front of the
    guard, 0.6 m into the exit's corridor, and the team (the guard too) put it in the side
    corridor round the corner, the chaser at that corridor's far end. The guard sallied to
    the junction, straight at it; it ran, came round the loop, and walked out behind the
    guard. Seeing it down the way it would sally, the guard keeps its post, unless that
    way goes straight on into the trap (it runs from the guard into the chaser)."""
    sentry, _ = sentry_at(tmp_path, text, 1, "a", {1: "a", 2: trap[0]}, trap, heading)
    ctx = sentry.ctx  # type: ignore[attr-defined]
    ctx.sees = TARGET_ROLE.bit if sees else 0
    sentry.exit_post()  # type: ignore[attr-defined]
    ctx.now = 3.5  # it has stood in the corridor long enough
    bound = sentry.exit_post()  # type: ignore[attr-defined]
    assert bound is not None and bound.items[-1] == goal


def test_a_chaser_at_one_end_holds_it_while_the_guard_can_shut_the_other(tmp_path: Path
                                                                       ) -> None:
    """office-18-s50001500: robot 2 came round to the far end of the intruder's corridor and
    drove at it; the intruder backed out by the near end as the guard sallied to it. Where
    the guard can shut the other end (near its post, by a way round), the chaser holds its
    own end; where it cannot, it closes in as before."""


    sentry, tmap = sentry_at(tmp_path, grid(8.0), 2, "c", {1: "a", 2: "c"}, ("c", "d"))
    ctx = sentry.ctx  # type: ignore[attr-defined]
    ctx.now = 0.0
    assert sentry.posted()  # type: ignore[attr-defined]
    bound = sentry.trap_post(TARGET_ROLE)  # type: ignore[attr-defined]
    assert bound is not None and bound.items == ("c",)
    # office-21-s70002130: the guard, placing the intruder in another corridor of the
    # junction it stood at, never came; after HOLD_S at its post the chaser closes in ...
    ctx.now = HOLD_S + 0.1
    assert not sentry.posted()  # type: ignore[attr-defined]
    # ... but a guard on its way (off its post) is waited for.
    a, d = tmap.index["a"], tmap.index["d"]
    ctx.view = dataclasses.replace(ctx.view, places={**ctx.view.places, 1: (a, d)})
    assert sentry.posted()  # type: ignore[attr-defined]
    sentry, _ = sentry_at(tmp_path, grid(20.0), 2, "c", {1: "a", 2: "c"}, ("c", "d"))
    assert not sentry.posted()  # type: ignore[attr-defined]


def test_a_sentry_holds_its_end_where_the_guard_can_shut_the_other(tmp_path: Path) -> None:
    """office-23-s50001590: robot 2 saw the intruder and drove at it, and it kept ahead of
    robot 2 round a loop of the grid for 250 s. Seeing it alone (sentry mode) where the
    guard can shut the far end of its corridor, robot 2 makes for the near end and holds
    it; where the guard cannot, it closes in as before."""


    for side, holds in ((8.0, True), (20.0, False)):
        sentry, tmap = sentry_at(tmp_path, grid(side), 2, "b", {1: "a", 2: "b"}, ("c", "d"))
        ctx = sentry.ctx  # type: ignore[attr-defined]
        ctx.view = dataclasses.replace(ctx.view, sees={1: 0})
        ctx.sees = TARGET_ROLE.bit
        ctx.mode = "sentry"
        sentry.step(1.0)  # type: ignore[attr-defined]
        assert ctx.mode == "sentry"
        goal = ctx.pilot.destination
        assert (goal == tmap.index["c"]) == holds, (side, goal)


def test_a_searcher_leaves_the_corridors_the_guard_looks_down(tmp_path: Path) -> None:
    """nu-3west capture, seed 1: robot 2's next corridor to search was the one from the
    guard's post; it drove up to the guard, was blocked by it, went back and tried again for
    150 s while the intruder walked up and down the other side. The guard looks down the
    corridors at its post: the searcher leaves them to it."""
    sentry, _ = sentry_at(tmp_path, SQUARE_TEE, 2, "x", {1: "b", 2: "x"}, None)
    bound = sentry.next_unsearched_location()  # type: ignore[attr-defined]
    assert bound is not None and bound.items[0] in ("a", "c", "d"), bound

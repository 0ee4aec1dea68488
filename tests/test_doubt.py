"""Doubt and recovery from error (issue 34, part 2): a commit the map and odometry make
implausible is doubted and moves nothing; the team's memory of what is searched and
announced re-opens on a claim taken back; the town crier goes back to a landmark it learns
it announced at the wrong place; a lost teammate does not silence the crier."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scenes import floor

from hivemind.behaviors import Pilot, Sensed
from hivemind.behaviors._arrival import Arrival
from hivemind.behaviors._sides import SIDE_SONARS, SideSonars
from hivemind.perception import CameraGeometry
from hivemind.places import (
    DeadReckoner,
    DoubtConfig,
    GlobalLocalizer,
    LocalizerConfig,
    MarkovLocalizer,
    OdometryError,
    TopoMap,
)
from hivemind.places._doubt import assess
from hivemind.tasks.crier import TownCrier
from hivemind.tasks.program import TeamProgram
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import TeamView

# A hall, the corner where it meets a narrow corridor 10 m on, and the narrow one's end.
HALL = floor("hall", {"hall": (0.0, 0.0), "corner": (10.0, 0.0), "end": (10.0, 8.0)},
             [("hall", "corner"), ("corner", "end")], exit_="hall")


@pytest.fixture
def tmap(tmp_path: Path) -> TopoMap:
    path = tmp_path / "hall.toml"
    path.write_text(HALL)
    return TopoMap.from_file(path)


def driven(tmap: TopoMap, metres: float, slip: float = 0.0) -> np.ndarray:
    """Dead reckoning from hall towards corner: the odometer's trace, ``slip`` over-counted."""
    i = tmap.index
    reckoner = DeadReckoner(math.radians(tmap.heading(i["hall"], i["corner"])))
    for x in np.linspace(0.0, metres * (1 + slip), 60):
        reckoner.update((float(x), 0.0, 0.0))
    return reckoner.displacement.copy()


def test_a_commit_short_of_the_corner_is_doubted_and_moves_nothing(tmap: TopoMap) -> None:
    i = tmap.index
    heading = tmap.heading(i["hall"], i["corner"])
    walls = tmap.expected_walls(i["corner"], heading)
    loc = MarkovLocalizer(tmap)
    loc.start_at(i["hall"])
    short = loc.arrive(driven(tmap, 7.7), heading, walls)  # 2.3 m before the corner
    assert short.landmark == i["corner"] and short.probability > 0.9  # normalised: sure
    assert short.doubted and short.doubt is not None and short.doubt.residual_m > 2.0
    assert loc.belief[i["hall"]] == 1.0  # the place is unmoved
    # Driven on to the corner (2 % slip, the seed's carpet), the commit is believed.
    there = loc.arrive(driven(tmap, 10.0, slip=0.02), heading, walls)
    assert there.landmark == i["corner"] and not there.doubted
    assert int(np.argmax(loc.belief)) == i["corner"]
    # Off: the early commit is believed, and the robot thinks it stands at the corner.
    trusting = MarkovLocalizer(tmap, LocalizerConfig(doubt=DoubtConfig(enabled=False)))
    trusting.start_at(i["hall"])
    assert not trusting.arrive(driven(tmap, 7.7), heading, walls).doubted
    assert int(np.argmax(trusting.belief)) == i["corner"]


def test_walls_at_odds_with_the_map_doubt_a_commit_only_a_little_off(tmap: TopoMap) -> None:
    i = tmap.index
    heading = tmap.heading(i["hall"], i["corner"])
    walls = tmap.expected_walls(i["corner"], heading)
    k = driven(tmap, 8.8)  # 1.2 m short: within what centring and odometry explain
    loc = MarkovLocalizer(tmap)
    loc.start_at(i["hall"])
    assert not loc.arrive(k, heading, walls).doubted
    loc.start_at(i["hall"])
    wrong = type(walls)(ahead=not walls.ahead, left=not walls.left, right=walls.right)
    doubted = loc.arrive(k, heading, wrong)
    assert doubted.doubted and doubted.doubt is not None and doubted.doubt.mismatches == 2
    loc.start_at(i["hall"])
    assert not loc.arrive(k, heading, wrong, may_doubt=False).doubted  # the leg's second


@pytest.mark.parametrize("enabled", [True, False])
def test_a_lost_robot_does_not_localize_on_an_implausible_arrival(tmap: TopoMap,
                                                                  enabled: bool) -> None:
    """Told the hall, it arrives at the corner, then at the end only 5 of the 8 m on:
    normalised, the end holds all the mass; the doubt holds the commit back."""
    i = tmap.index
    config = LocalizerConfig(doubt=DoubtConfig(enabled=enabled))
    lost = GlobalLocalizer(tmap, told=i["hall"], localizer=config)
    east, north = tmap.heading(i["hall"], i["corner"]), tmap.heading(i["corner"], i["end"])
    lost.arrive(np.array([10.0, 0.0]), east, tmap.expected_walls(i["corner"], east))
    best = lost.arrive(np.array([0.0, 5.0]), north, tmap.expected_walls(i["end"], north))
    assert best.landmark == i["end"] and best.probability > 0.99
    assert lost.converged is not enabled


def claims(me: int, mates: dict[int, TeamSearch]) -> TeamView:
    alive = frozenset(mates) | {me}
    return TeamView(me=me, alive=alive, searched_by={r: s.shared_matrix() for r, s in
                                                     mates.items()})


@pytest.mark.parametrize("reopen", [True, False])
def test_a_claim_taken_back_re_opens_the_corridor_and_the_landmark(tmap: TopoMap,
                                                                   reopen: bool) -> None:
    i = tmap.index
    corridor = frozenset((i["hall"], i["corner"]))
    mate, me = TeamSearch(tmap, 2, reopen=reopen), TeamSearch(tmap, 1, reopen=reopen)
    mate.record(i["hall"], i["corner"])
    mate.visited.add(i["corner"])  # announced there
    view = claims(1, {2: mate})
    me.hear(TeamView(me=1, alive=view.alive, searched=mate.shared_matrix(),
                     searched_by=view.searched_by))
    assert corridor not in me.unsearched() and me.is_visited(i["corner"])
    mate.retract(i["corner"])  # it learns the commit to the corner was wrong
    me.hear(TeamView(me=1, alive=view.alive, searched=mate.shared_matrix() if reopen
                     else me.shared_matrix(), searched_by=claims(1, {2: mate}).searched_by))
    assert (corridor in me.unsearched()) is reopen
    assert me.is_visited(i["corner"]) is not reopen


def test_a_dead_or_rebooted_teammates_work_is_kept(tmap: TopoMap) -> None:
    i = tmap.index
    mate, me = TeamSearch(tmap, 2), TeamSearch(tmap, 1)
    mate.record(i["hall"], i["corner"])
    mate.record(i["corner"], i["end"])
    me.hear(TeamView(me=1, alive=frozenset({1, 2}), lives={2: 1},
                     searched_by=claims(1, {2: mate}).searched_by))
    reborn = claims(1, {2: TeamSearch(tmap, 2)})  # rebooted: it remembers nothing
    me.hear(TeamView(me=1, alive=reborn.alive, searched_by=reborn.searched_by, lives={2: 2}))
    assert me.unsearched() == []
    me.hear(TeamView(me=1, alive=frozenset({1})))  # then it dies
    assert me.unsearched() == [] and me.shared_matrix()[i["hall"]] >> i["corner"] & 1


def crier_at(tmap: TopoMap, robot: int, said: list[str]) -> tuple[TeamProgram, TownCrier]:
    pilot = Pilot(tmap, CameraGeometry(160, 120), "hall", 0.0)
    program = TeamProgram(robot, tmap, pilot, said.append)
    program.ctx.text = "Lunch is served"
    return program, TownCrier(program.ctx)


def arrive(program: TeamProgram, tmap: TopoMap, came_from: str, at: str,
           contradicts: bool = False) -> None:
    i = tmap.index
    pilot = program.ctx.pilot
    pilot.arrivals.append(Arrival(1.0, i[at], 0.99, i[came_from], 0.0,
                                  tmap.expected_walls(i[at], 0.0), (0.0, 0.0), "landmark?",
                                  contradicts))
    pilot.position.current = i[at]
    program._record_arrivals()


@pytest.mark.parametrize("reopen", [True, False])
def test_the_crier_goes_back_where_it_learns_it_was_wrong(tmap: TopoMap, reopen: bool) -> None:
    i = tmap.index
    said: list[str] = []
    program, crier = crier_at(tmap, 1, said)
    program.ctx.search.reopen = reopen
    program.ctx.view = TeamView(me=1, alive=frozenset({1}))
    arrive(program, tmap, "hall", "corner")
    crier.speak_string()
    assert said == ["corner: Lunch is served"]
    # Back at the hall, the leg from the corner never fitted the map: the corner was wrong.
    arrive(program, tmap, "corner", "hall", contradicts=True)
    assert crier._unvisited(i["corner"]) is reopen
    crier.speak_string()  # at the hall
    goal = program.ctx.search.assign_landmark(program.ctx.view, i["hall"])
    assert (goal == i["corner"]) is reopen  # back to the corner to announce it again


def test_a_lost_teammate_does_not_silence_the_crier(tmap: TopoMap) -> None:
    i = tmap.index
    program, crier = crier_at(tmap, 2, [])
    program.ctx.view = TeamView(me=2, alive=frozenset({1, 2}), places={1: (None, None)})
    assert not crier._unvisited(i["hall"])  # start-up: robot 1 may be here too
    arrive(program, tmap, "hall", "corner")
    assert crier._unvisited(i["corner"])  # later: robot 1 is lost, not at the corner


def on_the_leg(tmap: TopoMap, x: float, front_m: float, independent: bool = True
               ) -> tuple[Pilot, Sensed]:
    """A pilot at the hall making for the corner, dead-reckoned ``x`` m down the leg (as far
    on the odometer), the front sonar ``front_m`` from what is ahead."""
    pilot = Pilot(tmap, CameraGeometry(160, 120), "hall", 0.0)
    pilot.goto("corner")
    pilot.phase = "centring"
    pilot.arrival.independent = independent
    sonar = [math.nan] * 16
    sonar[11] = front_m
    s = Sensed(10.0, None, (0.0, 0.0, 0.0), (0.0, 0.0), sonar)
    move_to(pilot, s, x)
    return pilot, s


def move_to(pilot: Pilot, s: Sensed, x: float) -> None:
    pilot.reckoner.displacement = np.array([x, 0.0])
    pilot.reckoner.since_anchor = x
    pilot.features = pilot.signals.update(s.t, x, None, 0.9, 0.0, s.sonar)


def test_the_same_stops_second_commit_is_no_independent_evidence(tmap: TopoMap) -> None:
    """Doubted 2.3 m short of the corner, the robot drives on; its next commit, 0.2 m on
    (the opening still in view), is the same look again and is doubted too (the robot
    drives on; seed office-13: two false commits so re-admitted). Doubted again where it
    stands with a wall ahead, it goes back to the hall, the one place it knows. Off (the
    old rule: the leg's second commit is believed), both second commits are believed."""
    i = tmap.index
    for independent in (True, False):
        pilot, s = on_the_leg(tmap, 7.7, 4.0, independent)
        pilot._commit(s)
        assert pilot.phase == "driving" and pilot.position.current == i["hall"]
        move_to(pilot, s, 7.9)
        pilot.phase = "centring"
        pilot._commit(s)
        assert (pilot.position.current == i["hall"]) == independent  # not at the corner
        assert (pilot.phase == "driving") == independent
    for independent in (True, False):
        pilot, s = on_the_leg(tmap, 7.7, 0.58, independent)  # a wall right ahead
        pilot._commit(s)
        assert pilot.phase == "driving" and not pilot.arrival.stuck_doubting
        pilot.phase = "centring"
        pilot._commit(s)
        assert (pilot.position.current == i["hall"]) == independent
        if independent:  # home: turned back west, to the hall, 7.7 m
            assert pilot.phase == "turning-aside" and pilot.turn.goal is not None
            assert abs(abs(math.degrees(pilot.turn.goal)) % 360.0 - 180.0) < 5.0


def test_the_allowance_grows_with_the_odometers_path_and_the_heading_sigma(
        tmap: TopoMap) -> None:
    """A true commit at the corner, dead-reckoned 1.6 m past it, after 24 m of wheel travel
    (the 10 m leg, and a doubt driven past and a back-off: the encoders over-count every
    metre rolled, not the straight displacement): believed with the odometry's own error
    growth, doubted on the straight displacement alone. Across, the heading filter's sigma
    swept over the leg widens the allowance; along, it does not."""
    i = tmap.index
    walls = tmap.expected_walls(i["corner"], 0.0)
    error = OdometryError(path_m=24.0, heading_sigma=math.radians(2.0))
    for odometry, doubted in ((error, False), (None, True)):
        loc = MarkovLocalizer(tmap)
        loc.start_at(i["hall"])
        got = loc.arrive(np.array([11.6, 0.3]), 0.0, walls, odometry=odometry)
        assert got.landmark == i["corner"] and got.doubted == doubted
    across = assess(tmap, np.eye(3)[i["hall"]], np.array([10.0, 1.6]), 0.0, walls, i["corner"],
                    DoubtConfig(), OdometryError(10.0, math.radians(2.0)))
    along = assess(tmap, np.eye(3)[i["hall"]], np.array([11.6, 0.0]), 0.0, walls, i["corner"],
                   DoubtConfig(), OdometryError(10.0, math.radians(2.0)))
    assert not across.doubted and along.doubted  # the same 1.6 m off, across and along


def side_openings_found(ranges: list[float], confirm: bool = True,
                        yaw_deg: list[float] | None = None,
                        specular: bool = True) -> list[tuple[int, float]]:
    """The openings the side sonars find driving a leg at 1 m/s (``yaw_deg`` off its
    heading at each reading, else on it), the left one reading ``ranges`` one each half
    second (the ring's sweep), the right a wall throughout."""
    yaws = yaw_deg if yaw_deg is not None else [0.0] * len(ranges)
    sides = SideSonars()
    sides.confirm = confirm
    if not specular:
        sides.specular_yaw = math.inf
    for n, (r, yaw) in enumerate(zip(ranges, yaws, strict=True)):
        sonar = [math.nan] * 16
        sonar[SIDE_SONARS[0]], sonar[SIDE_SONARS[1]] = r, 0.7
        sides.watch(Sensed(0.5 * n, None, (0.0, 0.0, 0.0), (1.0, 0.0), sonar), 0.5 * n, 0.9,
                    math.radians(yaw), lambda: None)
    return sides.openings


def test_a_missed_echo_is_no_side_opening() -> None:
    """One side reading with no echo among the wall's (a dropout) is no opening; two in a
    row past the wall (a side corridor) is one, its edge between the last wall reading and
    the first past it. Off (one reading enough: what recentred every false commit of a seed
    crier bench 2 m short), the missed echo is an opening."""
    wall = 0.7
    dropout = [wall] * 6 + [math.nan] + [wall] * 6
    corridor = [wall] * 6 + [math.nan, math.nan, 4.0] + [wall] * 4
    assert side_openings_found(dropout, confirm=True) == []
    assert side_openings_found(corridor, confirm=True) == [(0, 2.75)]
    assert side_openings_found(dropout, confirm=False) == [(0, 2.75)]


def test_a_side_sonar_glancing_off_the_wall_finds_no_opening() -> None:
    """Yawed 19 deg off the leg (steering for a centre), the side sonar hears nothing from
    a smooth wall for a second (specular): no opening. Straight again, the real opening
    after it is found where it is. Off (any silence an opening), the glance is taken for
    an opening a metre early, as it put a seed crier's centre there."""
    glance = [0.7] * 4 + [math.nan] * 3 + [0.7] * 2 + [math.nan, math.nan, 4.0] + [0.7] * 3
    yawed = [0.0] * 4 + [19.0] * 3 + [0.0] * 8
    found = {specular: side_openings_found(glance, yaw_deg=yawed, specular=specular)
             for specular in (True, False)}
    assert found[True] == [(0, 4.25)]
    assert found[False] == [(0, 1.75), (0, 4.25)]


@pytest.mark.parametrize("home_once", [True, False])
def test_home_is_the_answer_once_a_corridor(tmap: TopoMap, home_once: bool) -> None:
    """Doubted twice at the same wall, the robot goes home to the hall; driven down the
    same corridor again, from there, and stopped at the same wall where the commit is
    doubted again, it believes it (the fresh dead reckoning is independent evidence).
    Off: it goes home again, and would for ever."""
    i = tmap.index
    pilot, s = on_the_leg(tmap, 7.7, 0.58)  # a wall right ahead
    pilot.arrival.home_once = home_once
    for _ in range(2):
        pilot.phase = "centring"
        pilot._commit(s)
    assert pilot.phase == "turning-aside"  # home
    pilot.phase = "arrived"  # back at the hall, down the same corridor again
    pilot.reckoner.anchor()
    pilot._next_leg()
    move_to(pilot, s, 7.7)
    for _ in range(2):
        if pilot.position.current == i["hall"]:
            pilot.phase = "centring"
            pilot._commit(s)
    assert (pilot.position.current == i["corner"]) == home_once
    assert (pilot.phase == "turning-aside") != home_once

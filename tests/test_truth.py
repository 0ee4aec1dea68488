"""Perception against the truth (``hil.run.truth``): the judge refuses what it should, on
synthetic poses and events (pure functions, no world), and the robot side reports its
sightings as transitions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hil.campaign.cell import perception_of
from hil.run.record import read_record
from hil.run.scenario import load_scenario
from hil.run.summary import describe
from hil.run.testbed import RunConfig, Testbed
from hil.run.truth import (
    FALSE,
    FALSE_POSITIVE,
    MISSED,
    TRUE,
    WRONG,
    InView,
    Landmarks,
    PerceptionJudge,
    judge_commit,
    judge_sighting,
)
from hil.world.sensors import CameraConfig
from hivemind.perception import (
    DEFAULT_COLOURS,
    CameraGeometry,
    Cluster,
    Sightings,
    TrackerConfig,
    TrackerPool,
)
from hivemind.perception import colour_pool as make_colour_pool
from hivemind.roles import PoolRegistry, Role, roleset

SCENARIO = Path(__file__).resolve().parent.parent / "worlds" / "scenarios" / "find-green.toml"
DURATION_S = 16.0
# Two landmarks 10 m apart on a corridor along x.
MARKS = Landmarks(("a", "b"), np.array([[0.0, 0.0], [10.0, 0.0]]))


def drive(judge: PerceptionJudge, robot: int, xs: list[float], t0: float = 0.0,
          dt: float = 0.1) -> float:
    """The robot truly driven along y = 0 through ``xs``; returns the last time."""
    t = t0
    for x in xs:
        judge.observe(t, {robot: (x, 0.0)})
        t += dt
    return t - dt


def test_a_commit_far_from_any_landmark_is_a_false_positive() -> None:
    assert judge_commit(1.0, 1, "b", 5.0, 0.0, MARKS).verdict == FALSE_POSITIVE
    wrong = judge_commit(1.0, 1, "b", 0.3, 0.0, MARKS)
    assert (wrong.verdict, wrong.truth, wrong.error) == (WRONG, "a", 9.7)
    assert judge_commit(1.0, 1, "a", 0.3, 0.2, MARKS).verdict == "correct"


def test_a_pass_through_a_landmark_without_a_commit_is_a_miss() -> None:
    judge = PerceptionJudge(MARKS)
    xs = list(np.arange(0.0, 12.0, 0.1))  # from a (its start: no pass) through b and out
    drive(judge, 1, xs)
    assert judge.summary().passes == 1 and judge.summary().missed == 1  # pending, judged now
    missed = judge.settle()
    assert [(m.kind, m.verdict, m.truth) for m in missed] == [("pass", MISSED, "b")]
    assert judge.summary().landmark_miss_rate == 1.0
    assert math.isclose(judge.summary().driven_m, 11.9, abs_tol=0.05)

    judged = PerceptionJudge(MARKS)
    drive(judged, 1, xs)
    judged.take({"event": "arrived", "t": 10.0, "robot": 1, "at": "b"})  # at b's centre
    assert judged.settle() == [] and judged.summary().missed == 0
    assert judged.summary().correct == 1


def test_a_pass_while_approaching_a_target_is_no_pass() -> None:
    judge = PerceptionJudge(MARKS)
    judge.take({"event": "approach", "t": 8.0, "robot": 1, "state": "begins"})
    drive(judge, 1, list(np.arange(0.0, 12.0, 0.1)))  # drives at a ball through b
    assert judge.settle() == [] and judge.summary().passes == 0


def test_a_pass_is_judged_only_once_its_commit_could_have_been_read() -> None:
    judge = PerceptionJudge(MARKS)
    end = drive(judge, 1, list(np.arange(0.0, 12.0, 0.1)))
    assert judge.settle(until=end) == []  # it just ended: the commit's event may be late
    assert len(judge.settle(until=end + 5.0)) == 1


def test_a_sighting_with_nothing_in_view_is_false() -> None:
    ball = InView(4.9, 1, "green", "green ball", bearing=0.2, half_width=0.02)
    assert judge_sighting(5.0, 1, "green", 0.2, 0.0, 0.0, [ball]).verdict == TRUE
    assert judge_sighting(5.0, 1, "green", 0.2, 0.0, 0.0, []).verdict == FALSE
    assert judge_sighting(5.0, 1, "orange", 0.2, 0.0, 0.0, [ball]).verdict == FALSE
    assert judge_sighting(5.0, 2, "green", 0.2, 0.0, 0.0, [ball]).verdict == FALSE  # not its
    off = judge_sighting(5.0, 1, "green", -0.4, 0.0, 0.0, [ball])  # a green shirt elsewhere
    assert off.verdict == FALSE and off.truth == "green ball" and off.error is not None
    assert judge_sighting(9.0, 1, "green", 0.2, 0.0, 0.0, [ball]).verdict == FALSE  # gone


def test_the_summary_lists_the_first_errors_and_the_rates() -> None:
    rows: list[tuple[float, str]] = []
    judge = PerceptionJudge(MARKS, sink=lambda r: rows.append((r.t, r.verdict)))
    drive(judge, 1, [12.0 + 0.1 * k for k in range(600)])  # 60 m in a minute, no landmark
    judge.take({"event": "arrived", "t": 3.0, "robot": 1, "at": "a"})
    judge.take({"event": "sighting", "t": 4.0, "robot": 1, "state": "begins",
                "colour": "green", "bearing": 0.1, "range_m": 2.0})
    judge.take({"event": "sighting", "t": 5.0, "robot": 1, "state": "ends", "colour": "green"})
    s = judge.summary()
    assert (s.commits, s.false_positives, s.sightings, s.false_sightings) == (1, 1, 1, 1)
    assert s.landmark_false_positives_per_100m is not None
    assert math.isclose(s.landmark_false_positives_per_100m, 100 / 59.9, rel_tol=0.01)
    assert s.false_sightings_per_min is not None and 0.9 < s.false_sightings_per_min < 1.1
    assert [(e.kind, e.verdict) for e in s.first_errors] == [("commit", FALSE_POSITIVE),
                                                            ("sighting", FALSE)]
    assert rows == [(3.0, FALSE_POSITIVE), (4.0, FALSE)]  # the record hears each as judged


def test_sightings_are_transitions_held_over_flicker() -> None:
    g = CameraGeometry(32, 24)
    registry = PoolRegistry()
    colours = make_colour_pool(DEFAULT_COLOURS, registry=registry)
    pool = TrackerPool(g, colours, config=TrackerConfig(confirm=(1, 1)),  # a cluster is seen
                       registry=registry)
    green = next(m for m in colours.items if m.name == "green")
    colours.bind_item(green, roleset(Role.TARGET))
    pool.track(Role.TARGET)
    tracker = pool.pool.lookup(Role.TARGET)
    assert tracker is not None
    sightings = Sightings(hold_s=1.0)
    assert sightings.update(0.0, pool) == []
    tracker.cluster = _cluster(g.cx)  # the tracker has it, straight ahead
    begins = sightings.update(0.1, pool)
    assert [(b["state"], b["colour"], b["bearing"]) for b in begins] == [("begins", "green",
                                                                         0.0)]
    assert sightings.update(0.2, pool) == []  # still seen: no new event
    tracker.cluster = None
    assert sightings.update(0.5, pool) == []  # lost for less than the hold: flicker
    assert sightings.update(1.3, pool) == [{"state": "ends", "colour": "green"}]


def _cluster(column: float) -> Cluster:
    return Cluster((column, 18.0, 0.0, 0.0), (2.0, 2.0, 0.01, 0.01), 20)


def test_a_real_run_judges_its_robots_reports(tmp_path: Path) -> None:
    """The one end-to-end run: a find at 64x48; its robots' commits and sightings (their
    events) are judged into the record's perception table and the summary, said for people."""
    config = RunConfig.from_scenario(load_scenario(SCENARIO), runs_root=tmp_path,
                                     duration=DURATION_S, render_workers=0,
                                     camera=CameraConfig(width=64, height=48))
    with Testbed(config) as tb:
        tb.start()
        summary = tb.run()
    p = summary.perception
    assert summary.realism.name == "ideal" and p is not None
    assert p.commits >= 1 and p.driven_m > 1.0 and p.false_positives == 0
    rows = read_record(Path(summary.run_dir) / "record.sqlite")["perception"]
    assert sum(r["kind"] == "commit" for r in rows) == p.commits
    assert sum(r["kind"] == "sighting" for r in rows) == p.sightings
    assert sum(r["verdict"] == MISSED for r in rows) == p.missed
    words = describe(summary)
    assert "realism: ideal" in words and f"perception: {p.commits} landmark commits" in words
    row = perception_of(summary)  # what a bench's or campaign's result keeps of it
    assert row["landmark_false_positives_per_100m"] == 0.0 and row["perception"]["commits"]

"""Where things start: the world file's placement, or one drawn from a seed.

A task measured from one placement measures repeatability, not whether the team copes with
the situations a user brings. ``random`` placement draws, from the scenario's seed:

* the robots' start: any landmark, facing down one of its corridors, two abreast 0.5 m
  apart, rows 0.6 m behind; for a capture, the exit they guard (the seed's set-up: a
  random start would often put the intruder nearer the exit than the robots, a race no
  team can win);
* the target ball (find): one ball of the task's colour anywhere along any corridor (a
  corridor chosen in proportion to its length, 10 to 90 % of the way along); the world's own
  balls are taken away;
* the intruder (capture): any landmark but the exit, from where it takes the shortest way
  out.

``seed`` placement is ``random`` set up as the seed's find runs were (8.2): the ball "out of
view, about 15-20 meters from the starting point ... at least two corridors and three
landmarks away": 15-20 m of driving from the robots' start, on a corridor that does not
touch the start landmark. A world too small for that gets the ball nearest to it (the
bench's ``seed_conditions`` counts only the runs that had 15-20 m).

The draw depends only on the world and the seed, so ``hil run --world W --task T
--placement random --seed S`` reruns one exactly.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Sequence
from typing import TYPE_CHECKING

from hil.world.geometry import corridor_distances
from hivemind.worldfile import BallObject, Corridor, RobotStart, WorldSpec

if TYPE_CHECKING:  # the scenario module takes PLACEMENTS from here
    from hil.run.scenario import Scenario

PLACEMENTS = ("world", "random", "seed")

BALL_CLEAR_M = 4.0
SEED_BALL_M = (15.0, 20.0)  # the seed's find runs: the ball this far from the start (8.2)


def place(scenario: Scenario, spec: WorldSpec) -> tuple[Scenario, WorldSpec]:
    """The scenario and world as they start, after the scenario's placement."""
    if scenario.placement == "world":
        return scenario, spec
    rng = random.Random(f"placement-{spec.name}-{scenario.seed}")
    guarding = scenario.intruder is not None and spec.exit is not None
    start = spec.exit if guarding and spec.exit else rng.choice(sorted(spec.landmarks))
    avoid = {spec.exit} if guarding else set()
    robots = start_robots(spec, start, scenario.robots, rng)
    objects = spec.objects
    if scenario.task == "find" and scenario.colour is not None:
        objects = [seed_ball(spec, scenario.colour, rng, start) if scenario.placement == "seed"
                   else ball_on_a_corridor(spec, scenario.colour, rng, away_from=robots)]
    intruder = scenario.intruder
    if intruder is not None:
        spots = sorted(set(spec.landmarks) - avoid - {start}) or sorted(spec.landmarks)
        intruder = dataclasses.replace(intruder, start=rng.choice(spots), route=())
    spec = dataclasses.replace(spec, robots=robots, objects=objects)
    return dataclasses.replace(scenario, intruder=intruder), spec


def start_robots(spec: WorldSpec, landmark: str, count: int, rng: random.Random
                 ) -> list[RobotStart]:
    """``count`` robots at ``landmark``, facing down one of its corridors."""
    here = spec.landmarks[landmark]
    there = spec.landmarks[rng.choice(sorted(spec.neighbours(landmark)))]
    heading = math.degrees(math.atan2(there.y - here.y, there.x - here.x)) % 360.0
    across, along = math.radians(heading + 90.0), math.radians(heading)
    robots = []
    for r in range(count):
        side, back = 0.5 * (r % 2), -0.6 * (r // 2)
        x = here.x + side * math.cos(across) + back * math.cos(along)
        y = here.y + side * math.sin(across) + back * math.sin(along)
        robots.append(RobotStart(r + 1, landmark, round(heading, 1), round(x, 3), round(y, 3)))
    return robots


def ball_on_a_corridor(spec: WorldSpec, colour: str, rng: random.Random,
                       away_from: Sequence[RobotStart] = ()) -> BallObject:
    """A ball somewhere along a corridor, at least ``BALL_CLEAR_M`` from every robot (a ball
    at the robots' feet is no search)."""
    corridors = sorted(spec.corridors, key=lambda c: (c.a, c.b))
    lengths = [spec.corridor_length(c) for c in corridors]
    ball = BallObject(colour, 0.0, 0.0, 0.1)
    for _ in range(100):
        c = rng.choices(corridors, weights=lengths)[0]
        f = rng.uniform(0.1, 0.9)
        ball = _ball_along(spec, c, f, colour)
        if all(math.dist((ball.x, ball.y), (r.x, r.y)) >= BALL_CLEAR_M for r in away_from):
            break
    return ball


def seed_ball(spec: WorldSpec, colour: str, rng: random.Random, start: str) -> BallObject:
    """A ball as the seed placed it for its find runs: ``SEED_BALL_M`` of driving from
    ``start``, on a corridor that does not end there (a draw of points along the corridors;
    the one nearest that when no point is)."""
    far = corridor_distances(spec, start)
    lo, hi = SEED_BALL_M
    every = sorted(spec.corridors, key=lambda c: (c.a, c.b))
    corridors = [c for c in every if start not in (c.a, c.b)] or every
    lengths = [spec.corridor_length(c) for c in corridors]
    best: tuple[float, BallObject] | None = None
    for _ in range(400):
        i = rng.choices(range(len(corridors)), weights=lengths)[0]
        c, length, f = corridors[i], lengths[i], rng.uniform(0.1, 0.9)
        driving = min(far.get(c.a, math.inf) + f * length,
                      far.get(c.b, math.inf) + (1 - f) * length)
        miss = max(lo - driving, driving - hi, 0.0)
        ball = _ball_along(spec, c, f, colour)
        if best is None or miss < best[0]:
            best = (miss, ball)
        if miss == 0.0:
            break
    assert best is not None  # a world has a corridor
    return best[1]


def _ball_along(spec: WorldSpec, corridor: Corridor, f: float, colour: str) -> BallObject:
    """A ball on ``corridor``'s centre line, fraction ``f`` of the way from its end a."""
    a, b = spec.landmarks[corridor.a], spec.landmarks[corridor.b]
    return BallObject(colour, round(a.x + f * (b.x - a.x), 3), round(a.y + f * (b.y - a.y), 3),
                      0.1)

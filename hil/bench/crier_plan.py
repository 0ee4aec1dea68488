"""``hil bench crier-plan``: the town crier's choice of landmarks alone, on generated floors.

A plan-level model, no physics: each robot drives the corridor graph at ``--speed`` and
stops ``--stop`` seconds at every landmark it reaches; a landmark counts as announced the
moment a robot reaches it (the team's visited set, shared at once). Each time a robot
reaches a landmark it asks its own ``TeamSearch.assign_landmark`` -- the code the robots
run -- for its goal, with its teammates' current legs as their places, and drives the first
corridor of the way there. The figure is the makespan: when the last landmark is reached.

It shows in seconds, on hundreds of floors, how much of the task's time the order of
landmarks alone takes, where a testbed sample takes an hour: a floor the plan cannot
cover within the limit at the robots' speed fails however well they drive. What it
leaves out -- arrivals refused, robots giving way, the 1 s broadcast -- is what ``hil
bench tasks`` measures.
"""

from __future__ import annotations

import argparse
import json
import random
from dataclasses import dataclass
from typing import Any

from hil.run.options import MAX_ROBOTS, positive
from hivemind.benchmarks import conditions, distribution
from hivemind.command_line import count, for_people, number
from hivemind.places import LookupTable, TopoMap
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import TeamView

ORDERS = ("split", "nearest")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "crier-plan", help="the town crier's landmark order on generated floors (no physics)",
        description=for_people(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--worlds", type=count(1, 100_000, "--worlds"), default=200,
                        help="generated floors (200)")
    parser.add_argument("--seed", type=int, default=300,
                        help="draws the floors and each start landmark (300)")
    parser.add_argument("--robots", type=count(1, MAX_ROBOTS, "--robots"), default=2,
                        help="robots, all at one start (2)")
    # A driving speed (m/s), not a run's --speed: no 'max' here.
    parser.add_argument("--speed", type=positive("--speed"), nargs="+", default=[0.8],
                        help="driving speeds to compare, m/s (0.8: what the testbed's runs "
                             "average, stops apart)")
    parser.add_argument("--order", nargs="+", choices=ORDERS, default=list(ORDERS),
                        help="landmark orders to compare: 'split' (the robots': one tour cut "
                             "in two, hivemind.tasks.crier_route), 'nearest' (the team's "
                             "assignment of the nearest alone); both by default")
    parser.add_argument("--stop", type=number("--stop", lo=0), default=2.0,
                        help="seconds a robot spends at each landmark it reaches (2)")
    parser.add_argument("--limit", type=number("--limit", above=0), default=300.0,
                        help="the task's time limit, s, for the share done in time (300)")
    parser.add_argument("--json", action="store_true", help="print the JSON object only")
    parser.set_defaults(func=main)


@dataclass
class LegUnderway:
    """A robot on its way: from landmark ``src`` to its neighbour ``dst``, there at ``t``."""

    src: int
    dst: int
    t: float


def makespan(tmap: TopoMap, start: int, robots: int, speed: float, stop: float,
             order: str = "split") -> float:
    """Seconds until every landmark was reached, the robots starting together at ``start``."""
    nav = LookupTable.build(tmap)
    searches = {r: TeamSearch(tmap, r, crier_split=order == "split") for r in range(1, robots + 1)}
    visited = {start}
    legs = {r: LegUnderway(start, start, 0.0) for r in searches}
    while len(visited) < len(tmap):
        robot = min(legs, key=lambda r: (legs[r].t, r))  # the next to reach its landmark
        leg = legs[robot]
        visited.add(leg.dst)
        if len(visited) == len(tmap):
            return leg.t
        search = searches[robot]
        search.team_visited = set(visited)
        view = TeamView(me=robot, alive=frozenset(searches),
                        places={r: (g.src, g.dst) for r, g in legs.items()})
        goal = search.assign_landmark(view, leg.dst)
        hop = nav.path(leg.dst, goal)[1] if goal != leg.dst else leg.dst
        drive = float(search.dist[leg.dst, hop]) / speed
        arrive = leg.t + drive + stop if hop != leg.dst else leg.t + 1.0
        legs[robot] = LegUnderway(leg.dst, hop, arrive)
    return 0.0


def main(args: argparse.Namespace) -> int:
    from hil.world.generate import generated
    from hivemind.worldfile import parse_world

    rng = random.Random(args.seed)
    floors = []
    for g in generated(args.worlds, seed=args.seed):
        tmap = TopoMap.from_world(parse_world(g.text, g.name))
        floors.append((g.family, tmap, rng.randrange(len(tmap))))
    out: dict[str, Any] = {"bench": "crier-plan", "conditions": conditions(
        worlds=args.worlds, seed=args.seed, robots=args.robots,
        stop_s=args.stop, limit_s=args.limit), "by_order": {}}
    for order in args.order:
        by_speed: dict[str, Any] = {}
        out["by_order"][order] = by_speed
        for speed in args.speed:
            by_speed[f"{speed:g}"] = _figures(
                floors, [makespan(tmap, start, args.robots, speed, args.stop, order)
                         for _, tmap, start in floors], args.limit)
    print(json.dumps(out, indent=None if args.json else 2))
    return 0


def _figures(floors: list[tuple[str, TopoMap, int]], times: list[float], limit: float
             ) -> dict[str, Any]:
    """Makespans and the share in time, over all floors and by family."""
    by_family: dict[str, list[float]] = {}
    for (family, _, _), t in zip(floors, times, strict=True):
        by_family.setdefault(family, []).append(t)

    def summary(ts: list[float]) -> dict[str, Any]:
        return {"makespan_s": distribution(ts),
                "in_time": round(sum(t <= limit for t in ts) / len(ts), 3)}

    return {**summary(times), "by_family": {f: summary(ts) for f, ts in
                                            sorted(by_family.items())}}

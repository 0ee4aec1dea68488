"""The town crier's split tour (``hivemind.tasks.crier_route``): shares that cover what is
left once, both robots cutting alike, and, on the comb the testbed's crier ran out of time
on, a plan that fits where nearest-first does not."""

from __future__ import annotations

from pathlib import Path

from scenes import floor

from hil.bench.crier_plan import makespan
from hil.world.generate import floor_toml, grow
from hivemind.places import TopoMap
from hivemind.tasks.crier_route import depth_first_tour, split_tour
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import TeamView
from hivemind.worldfile import parse_world

TEE = floor("tee", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (24.0, 0.0), "d": (12.0, -10.0),
                    "e": (36.0, 0.0)},
            [("a", "b"), ("b", "c"), ("b", "d"), ("c", "e")])


def _tee(tmp_path: Path) -> TopoMap:
    path = tmp_path / "tee.toml"
    path.write_text(TEE)
    return TopoMap.from_file(path)


def _comb() -> TopoMap:
    """The bench's comb-22-s30000908 (seed 308 started both robots at comb7)."""
    return TopoMap.from_world(parse_world(floor_toml(grow("comb", 22, 30000908)), "comb"))


def test_the_tour_takes_the_shallower_branch_first(tmp_path: Path) -> None:
    tmap = _tee(tmp_path)
    search = TeamSearch(tmap, 1)
    nb = [tmap.neighbours(i) for i in range(len(tmap))]
    left = set(range(len(tmap))) - {tmap.index["b"]}
    tour = depth_first_tour(search.dist, nb, tmap.index["b"], left)
    assert [tmap.names[i] for i in tour] == ["d", "a", "c", "e"]  # 10 m, 12 m, then 24 m


def test_two_robots_together_part_with_shares_that_cover_every_landmark_once() -> None:
    tmap = _comb()
    search = TeamSearch(tmap, 1)
    nb = [tmap.neighbours(i) for i in range(len(tmap))]
    start = tmap.index["comb7"]
    left = set(range(len(tmap))) - {start}
    shares = split_tour(search.dist, nb, {1: start, 2: start}, left)
    assert sorted(shares[1] + shares[2]) == sorted(left)
    assert shares[1] and shares[2] and shares[1][0] != shares[2][0]


def test_both_robots_cut_alike_though_the_first_has_set_out() -> None:
    """Robot 1 decides first and is on its way when robot 2 decides: robot 2 must cut
    from where robot 1 set out, not where it heads (it made its own share of robot 1's)."""
    # An L of 17 landmarks from a stub off its spine (bench seed 7): robot 1's first leg,
    # to the spine, changes the cut when taken for where robot 1 is.
    tmap = TopoMap.from_world(parse_world(floor_toml(grow("L", 17, 700060)), "L"))
    start = tmap.index["l13"]
    one, two = TeamSearch(tmap, 1), TeamSearch(tmap, 2)
    for s in (one, two):
        s.team_visited = {start}
    alive = frozenset({1, 2})
    goal_1 = one.assign_landmark(TeamView(me=1, alive=alive, places={2: (start, start)}), start)
    heading = tmap.neighbours(start)[0] if goal_1 == start else \
        next(n for n in tmap.neighbours(start)
             if one.dist[n, goal_1] < one.dist[start, goal_1])
    goal_2 = two.assign_landmark(TeamView(me=2, alive=alive, places={1: (start, heading)}),
                                 start)
    assert one.shares == two.shares and goal_1 != goal_2


def test_on_the_comb_the_split_fits_in_time_where_nearest_first_does_not() -> None:
    tmap = _comb()
    start = tmap.index["comb7"]
    split = makespan(tmap, start, 2, 0.8, 2.0, "split")
    nearest = makespan(tmap, start, 2, 0.8, 2.0, "nearest")
    assert split < 300.0 < nearest, (split, nearest)

"""Task allocation: optimal against brute force, lowest id wins ties, hysteresis (seed 5.5)."""

from __future__ import annotations

import itertools
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from hivemind.tasks.allocation import Allocator, best_assignment, total


def brute_force(rewards: dict[int, list[float]]) -> float:
    robots = sorted(rewards)
    m = len(next(iter(rewards.values())))
    best = float("-inf")
    k = min(len(robots), m)
    for chosen in itertools.combinations(robots, k):
        for goals in itertools.permutations(range(m), k):
            best = max(best, sum(rewards[r][g] for r, g in zip(chosen, goals, strict=True)))
    return best


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 5), st.integers(1, 5), st.integers(0, 2**32 - 1))
def test_optimal_like_brute_force(n: int, m: int, seed: int) -> None:
    rng = random.Random(seed)
    rewards = {rid: [rng.choice([rng.uniform(-5, 5), float(rng.randint(0, 2))]) for _ in range(m)]
               for rid in rng.sample(range(1, 10), n)}
    assignment = best_assignment(rewards)
    assert len(assignment) == min(n, m)
    assert len(set(assignment.values())) == len(assignment)  # one robot per goal
    assert abs(total(rewards, assignment) - brute_force(rewards)) < 1e-6


def test_lowest_id_wins_a_tie() -> None:
    assert best_assignment({3: [1.0], 1: [1.0], 2: [1.0]}) == {1: 0}
    # two equal robots, two equal goals: robot 1 takes the first goal
    assert best_assignment({2: [5.0, 5.0], 1: [5.0, 5.0]}) == {1: 0, 2: 1}


def test_hysteresis_stops_thrashing() -> None:
    """Seed 5.5: two robots 2 cm apart in distance to the garbage, sensors +/- 5 cm."""
    rng = random.Random(0)
    naive, damped = Allocator(margin=0.0), Allocator(margin=0.2)
    naive_owner, damped_owner = [], []
    for _ in range(200):
        d1 = 3.00 + rng.uniform(-0.05, 0.05)
        d2 = 3.02 + rng.uniform(-0.05, 0.05)
        rewards = {1: [-d1], 2: [-d2]}  # reward: the nearer, the better
        naive_owner.append(next(r for r, g in naive.update(["garbage"], rewards).items()))
        damped_owner.append(next(r for r, g in damped.update(["garbage"], rewards).items()))
    assert naive.switches > 20  # without hysteresis the robots trade the goal all the time
    assert damped.switches == 0 and set(damped_owner) == {damped_owner[0]}


def test_a_significant_change_or_a_dead_robot_moves_the_goal() -> None:
    alloc = Allocator(margin=0.2)
    assert alloc.update(["x"], {1: [-3.0], 2: [-3.1]}) == {1: "x"}
    assert alloc.update(["x"], {1: [-3.1], 2: [-3.0]}) == {1: "x"}  # within the margin
    assert alloc.update(["x"], {1: [-5.0], 2: [-3.0]}) == {2: "x"}  # robot 2 is far closer
    assert alloc.update(["x"], {1: [-5.0]}) == {1: "x"}  # robot 2 died

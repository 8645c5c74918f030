"""Exact retrieval as properties on random FOONs built from random non-expert demonstrations.

Each example merges goal-directed sloppy demonstrations of a random goal (the paper's
non-experts), demonstrations of other random goals, and random-walk demonstrations (noise),
then checks the exact optimum against the paper's Algorithm 2, every demonstration's own
process and exhaustive searches.
"""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from foon_drake.errors import SearchLimitError
from foon_drake.foon.demo import demonstrated_process, subgraph
from foon_drake.foon.graph import merge
from foon_drake.foon.process import replay_process
from foon_drake.foon.retrieval import retrieve, retrieve_exact, retrieve_paper
from foon_drake.foon.synthetic import random_demonstration, random_goal

from .oracle import brute_force, uniform_cost
from .strategies import demonstrations


@st.composite
def problems(draw, max_parts=4, max_goal_demos=4, max_other=3, max_noise=2):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = random.Random(seed)
    goal = random_goal(rng, max_parts=max_parts)
    own = [
        random_demonstration(rng, goal, f"own_{i}", rng.random())
        for i in range(draw(st.integers(1, max_goal_demos)))
    ]
    others = [
        random_demonstration(rng, random_goal(rng, max_parts=max_parts), f"other_{i}", rng.random())
        for i in range(draw(st.integers(0, max_other)))
    ]
    noise = draw(st.lists(demonstrations(max_steps=6), max_size=max_noise))
    foon = merge(*(subgraph(d) for d in (*own, *others, *noise)))
    return foon, goal, own


PROPS = settings(max_examples=220, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROPS
@given(problems())
def test_exact_is_never_worse_than_paper_or_any_demonstration(weights, problem):
    foon, goal, own = problem
    exact = retrieve_exact(foon, goal, weights)
    assert exact.plan is not None  # a demonstration of the goal is always a feasible process
    best = exact.plan.integrated_weight
    for demo in own:
        mine = replay_process(demonstrated_process(demo), goal, weights).integrated_weight
        assert best >= mine * (1 - 1e-9)
    try:
        paper = retrieve_paper(foon, goal, weights, max_trees=3000)
    except SearchLimitError:
        return
    if paper.plan is not None:
        assert best >= paper.plan.integrated_weight * (1 - 1e-9)


@PROPS
@given(problems())
def test_returned_plan_replays_and_its_weight_recomputes(weights, problem):
    foon, goal, _ = problem
    plan = retrieve_exact(foon, goal, weights).plan
    replayed = replay_process(plan.units, goal, weights)  # raises unless it reaches the goal
    assert replayed.steps == plan.steps
    assert plan.integrated_weight == pytest.approx(
        math.prod(weights.of(u).success_rate * weights.of(u).efficiency for u in plan.units)
    )
    assert plan.steps[-1].after == goal
    assert all(u in foon for u in plan.units)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(max_parts=3, max_goal_demos=3, max_other=2, max_noise=2))
def test_exact_equals_exhaustive_search(weights, problem):
    foon, goal, _ = problem
    exact = retrieve_exact(foon, goal, weights).plan
    oracle = uniform_cost(foon, goal, weights)
    assert oracle is not None
    assert exact.integrated_weight == pytest.approx(oracle, rel=1e-9)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(max_parts=2, max_goal_demos=2, max_other=1, max_noise=1))
def test_exact_equals_brute_force_on_tiny_foons(weights, problem):
    foon, goal, _ = problem
    exact = retrieve_exact(foon, goal, weights).plan
    brute = brute_force(foon, goal, weights, max_length=len(exact) + 2)
    assert exact.integrated_weight == pytest.approx(brute, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(problems(), st.randoms(use_true_random=False))
def test_result_does_not_depend_on_merge_order(weights, problem, rng):
    foon, goal, _ = problem
    units = list(foon.items())
    rng.shuffle(units)
    from foon_drake.foon.graph import Foon

    shuffled = Foon(dict(units))
    a = retrieve(foon, goal, weights).plan
    b = retrieve(shuffled, goal, weights).plan
    assert a.units == b.units


@settings(max_examples=60, deadline=None)
@given(problems())
def test_ties_prefer_fewer_executions(weights, problem):
    """With every weight 1 all processes tie on weight: the shortest one must be returned."""
    from foon_drake.foon.weights import UnitWeight

    foon, goal, _ = problem
    flat = weights.with_unit_weights({u: UnitWeight(1.0, 1.0, "flat") for u in foon})
    plan = retrieve_exact(foon, goal, flat).plan
    shortest = _shortest_length(foon, goal)
    assert len(plan) == shortest


def _shortest_length(foon, goal) -> int:
    from foon_drake.foon.world import apply_unit

    budget = goal.part_counts()
    target = dict(goal.cells)
    frontier = [{}]
    seen = {()}
    depth = 0
    while frontier:
        if any(g == target for g in frontier):
            return depth
        nxt = []
        for grid in frontier:
            for unit in foon:
                after = apply_unit(grid, unit)
                if after is None:
                    continue
                counts = {}
                for comp in after.values():
                    for p in comp:
                        counts[p] = counts.get(p, 0) + 1
                if any(n > budget.get(p, 0) for p, n in counts.items()):
                    continue
                key = tuple(sorted(after.items()))
                if key not in seen:
                    seen.add(key)
                    nxt.append(after)
        frontier = nxt
        depth += 1
    raise AssertionError("unreachable")

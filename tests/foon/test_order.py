"""The partial order of a process: every order it allows builds the same grid as the plan."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest
from hypothesis import given, settings

from foon_drake.foon.demo import demonstrated_process, load_demonstration, load_goal
from foon_drake.foon.io import load_and_merge
from foon_drake.foon.order import independent_groups, precedence
from foon_drake.foon.retrieval import retrieve
from foon_drake.foon.weights import paper_weights
from foon_drake.foon.world import apply_unit

from .strategies import demonstrations

PLANS = Path(__file__).resolve().parents[2] / "plans"
DEMOS = sorted((PLANS / "demos").glob("*.yaml"))


def _replay(units) -> dict:
    grid: dict = {}
    for unit in units:
        grid = apply_unit(grid, unit)
        assert grid is not None
    return grid


def _optimum(task: str, demos) -> list:
    goal = load_goal(PLANS / "tasks" / f"{task}.yaml")
    plan = retrieve(load_and_merge(demos), goal.state, paper_weights()).plan
    return [s.unit for s in plan.steps]


def test_paper_optima_orders() -> None:
    shape = _optimum("shape", DEMOS)  # O1 G5, O2 onto it, O3 G1, O3 G7
    assert [u.motion.target for u in shape] == ["G5", "G5", "G1", "G7"]
    assert set(precedence([u.motion for u in shape]).edges) == {(0, 1)}
    assert independent_groups([u.motion for u in shape]) == [[0, 1], [2], [3]]
    stacking = _optimum("stacking", DEMOS)  # one stack: a chain
    assert set(precedence([u.motion for u in stacking]).edges) == {(0, 1), (1, 2)}
    stage1 = _optimum("stacking", [PLANS / "demos" / "stacking_1.yaml"])  # the component move
    assert set(precedence([u.motion for u in stage1]).edges) == {(0, 1), (1, 2), (2, 3)}


@pytest.mark.parametrize("path", DEMOS, ids=[p.stem for p in DEMOS])
def test_every_allowed_order_builds_the_same_grid(path: Path) -> None:
    units = demonstrated_process(load_demonstration(path))
    graph = precedence([u.motion for u in units])
    assert nx.is_directed_acyclic_graph(graph)
    want = _replay(units)
    orders = list(nx.all_topological_sorts(graph))
    assert len(orders) >= 1
    for order in orders:
        assert _replay([units[i] for i in order]) == want, order


def test_every_allowed_order_of_the_optima_builds_the_goal() -> None:
    for task in ("stacking", "shape"):
        units = _optimum(task, DEMOS)
        want = _replay(units)
        for order in nx.all_topological_sorts(precedence([u.motion for u in units])):
            assert _replay([units[i] for i in order]) == want


@settings(max_examples=150, deadline=None)
@given(demonstrations())
def test_random_processes_any_allowed_order_builds_the_same_grid(demo) -> None:
    """Random non-expert demonstrations (all four actions): up to 200 of the orders the
    partial order allows each rebuild exactly the plan's grid."""
    units = demonstrated_process(demo)
    graph = precedence([u.motion for u in units])
    want = _replay(units)
    for k, order in enumerate(nx.all_topological_sorts(graph)):
        assert _replay([units[i] for i in order]) == want, order
        if k >= 200:
            break

"""Shared fixtures for the task-level tests (no Drake here)."""

from __future__ import annotations

from pathlib import Path

import pytest

from foon_drake.foon import load_demonstration, load_goal, merge, subgraph
from foon_drake.foon.weights import paper_weights

REPO = Path(__file__).resolve().parents[2]
PLANS = REPO / "plans"
DEMO_NAMES = ("stacking_1", "stacking_2", "stacking_3", "shape_1", "shape_2", "shape_3")


@pytest.fixture(scope="session")
def weights():
    return paper_weights()


@pytest.fixture(scope="session")
def demos():
    return {n: load_demonstration(PLANS / "demos" / f"{n}.yaml") for n in DEMO_NAMES}


@pytest.fixture(scope="session")
def goals():
    return {t: load_goal(PLANS / "tasks" / f"{t}.yaml").state for t in ("stacking", "shape")}


@pytest.fixture(scope="session")
def stage_foons(demos):
    subs = {n: subgraph(d) for n, d in demos.items()}
    return {
        1: merge(*(subs[n] for n in DEMO_NAMES[:3])),
        2: merge(*(subs[n] for n in DEMO_NAMES[:4])),
        3: merge(*(subs[n] for n in DEMO_NAMES)),
    }

"""Shared fixtures for the perception tests (no Drake here)."""

from __future__ import annotations

from pathlib import Path

import pytest

from foon_drake.foon import load_demonstration
from foon_drake.perceive.recorder import Noise, record
from foon_drake.workcell.layout import load_layout

REPO = Path(__file__).resolve().parents[2]
PLANS = REPO / "plans"
DEMO_NAMES = ("stacking_1", "stacking_2", "stacking_3", "shape_1", "shape_2", "shape_3")


@pytest.fixture(scope="session")
def layout():
    return load_layout()


@pytest.fixture(scope="session")
def demos():
    return {n: load_demonstration(PLANS / "demos" / f"{n}.yaml") for n in DEMO_NAMES}


@pytest.fixture(scope="session")
def recorded(demos, layout):
    """Every paper demonstration recorded with default noise, seeds 0-9: {(name, seed): rec}."""
    return {
        (name, seed): record(demo, layout, Noise(), seed, f"{name}.csv")
        for name, demo in demos.items()
        for seed in range(10)
    }

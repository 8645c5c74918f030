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


def off_centre_stacking(demos, layout):
    """stacking_1 recorded without noise, and the same with O1 and O2 standing 31 mm off G1
    (inside the 34 mm tolerance) from their placing until they are moved on:
    ``(recording, its segmentation, the shifted recording)``."""
    from foon_drake.perceive.segment import segment
    from foon_drake.perceive.tracks import Recording, Track

    recording, _ = record(demos["stacking_1"], layout, Noise.preset("none"), 0)
    seg0 = segment(recording, layout)
    placed, moved_on = seg0.steps[0].span[1], seg0.steps[2].span[0]
    parts = dict(recording.parts)
    for name in (seg0.steps[0].parts[0], seg0.steps[1].parts[0]):
        tr = recording.parts[name]
        xyz = tr.xyz.copy()
        xyz[(tr.t >= placed - 0.05) & (tr.t <= moved_on), 1] += 0.031
        parts[name] = Track(name, tr.t, xyz, tr.quat)
    return recording, seg0, Recording(recording.source, parts, recording.hands)

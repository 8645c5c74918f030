"""Shared fixtures of the motion tests (the two-step stacking plan planned once through the
CLI is in tests/conftest.py: the execution tests check it too)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def write_big_block_layout(folder: Path) -> Path:
    """plans/workcell_36mm.yaml (36 mm blocks, jaw 50 mm open): a stacked component is then
    too tall for the fingers to reach under it, so a component move cannot be executed.
    Copied into ``folder`` to check that the variant still differs from the shipped workcell
    only there."""
    import yaml

    variant = REPO / "plans" / "workcell_36mm.yaml"
    a = yaml.safe_load(variant.read_text())
    b = yaml.safe_load((REPO / "plans" / "workcell.yaml").read_text())
    for tree in (a, b):
        tree["robot"].pop("home_finger_opening")
        for part in tree["part_types"].values():
            part.pop("size")
    assert a == b, "plans/workcell_36mm.yaml drifted from plans/workcell.yaml"
    path = folder / "workcell_36mm.yaml"
    path.write_text(variant.read_text())
    return path


@pytest.fixture(scope="session")
def big_block_layout_path(tmp_path_factory) -> Path:
    return write_big_block_layout(tmp_path_factory.mktemp("layout"))


@pytest.fixture(scope="session", autouse=True)
def _plans_from_the_store(plan_store):
    """Every plan of the motion tests through the session's plan store."""


@pytest.fixture(scope="session")
def reference_plans() -> dict:
    """The regression cases of tests/motion/reference planned once (1 worker): name ->
    TimedPlan."""
    from .reference.make_reference import cases, plan_case

    return {name: plan_case(task, goal, steps) for name, task, goal, steps in cases()}

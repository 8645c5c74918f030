"""Shared fixtures: one real two-step plan planned once through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def stacking_plan() -> dict:
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "foon_drake",
            "plan",
            str(REPO / "plans/tasks/stacking.yaml"),
            "--demos",
            *demos,
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    return json.loads(out.stdout)


@pytest.fixture(scope="session")
def two_step_plan() -> dict:
    plan = stacking_plan()
    plan["plan"]["steps"] = plan["plan"]["steps"][:2]
    return plan


@pytest.fixture(scope="session")
def timed_two_steps(two_step_plan, tmp_path_factory) -> tuple[dict, dict, int]:
    d = tmp_path_factory.mktemp("motion")
    plan_path, out = d / "plan.json", d / "timed.json"
    plan_path.write_text(json.dumps(two_step_plan))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "foon_drake",
            "motion",
            str(plan_path),
            "-o",
            str(out),
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return two_step_plan, json.loads(out.read_text()), proc.returncode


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


@pytest.fixture(scope="session")
def reference_plans() -> dict:
    """The regression cases of tests/motion/reference planned once (1 worker): name ->
    TimedPlan."""
    from .reference.make_reference import cases, plan_case

    return {name: plan_case(task, goal, steps) for name, task, goal, steps in cases()}

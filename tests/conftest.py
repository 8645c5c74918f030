"""Fixtures shared by the motion and the execution tests: one real two-step plan (the first
two steps of the stacking task) planned once per session through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def stacking_plan() -> dict:
    return task_plan("stacking")


def task_plan(task: str) -> dict:
    """PLAN.json of a paper task (plans/tasks/<task>.yaml) from the shipped demonstrations."""
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "foon_drake",
            "plan",
            str(REPO / "plans" / "tasks" / f"{task}.yaml"),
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
            "--schedule",
            "sequential",  # one step after the other: tests/execute/test_two_arms.py has dual
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return two_step_plan, json.loads(out.read_text()), proc.returncode

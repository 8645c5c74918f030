"""Fixtures shared by the motion and the execution tests: the session's plan store (each
distinct plan planned once per test run, tests/plan_store.py) and one real two-step plan
(the first two steps of the stacking task) planned through the CLI."""

from __future__ import annotations

import copy
import functools
import json
import os
from pathlib import Path

import pytest

from .cli import cli
from .plan_store import ENV_FOLDER, PlanStore, code_digest

REPO = Path(__file__).resolve().parents[1]


def stacking_plan() -> dict:
    return task_plan("stacking")


def task_plan(task: str) -> dict:
    """PLAN.json of a paper task (plans/tasks/<task>.yaml) from the shipped demonstrations
    (a fresh copy each call: callers edit it)."""
    return copy.deepcopy(_task_plan(task))


@functools.cache
def _task_plan(task: str) -> dict:
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    out = cli("plan", REPO / "plans" / "tasks" / f"{task}.yaml", "--demos", *demos, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def motion_of(task: str, folder: Path, *options) -> Path:
    """TIMED.json of a paper task planned by ``foon-drake motion`` in-process (through the
    session's plan store: the same plan in any test is planned once), on 2 workers."""
    plan_path, timed_path = folder / f"{task}.json", folder / f"{task}_timed.json"
    plan_path.write_text(json.dumps(task_plan(task)))
    proc = cli("motion", plan_path, "-o", timed_path, "--workers", "2", "--no-progress", *options)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "makespan" in proc.stderr
    return timed_path


def _session_folder(tmp_path_factory) -> Path:
    """The test run's temporary folder, shared by xdist's workers (their parent folder)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session", autouse=True)
def _cache_home(tmp_path_factory):
    """Commands run by the tests keep their caches (the trajectory store, the measurement
    cache) in the test run's folder, never in the user's ~/.cache: the run starts empty
    and its tests share what they plan."""
    patch = pytest.MonkeyPatch()
    patch.setenv("XDG_CACHE_HOME", str(_session_folder(tmp_path_factory) / "xdg-cache"))
    yield
    patch.undo()


@pytest.fixture(scope="session")
def plan_store(tmp_path_factory) -> PlanStore:
    """``plan_motions`` through the store for the rest of the session: the same call, in any
    test or xdist worker, is planned once (tests/plan_store.py). Autouse in the Drake test
    folders (tests/motion, tests/execute); other modules that plan ask for it."""
    from foon_drake.execute import replan
    from foon_drake.motion import planner

    folder = os.environ.get(ENV_FOLDER) or _session_folder(tmp_path_factory) / "plans"
    store = PlanStore(Path(folder), code_digest())
    patch = pytest.MonkeyPatch()
    stored = store.wrap(planner.plan_motions)
    patch.setattr(planner, "plan_motions", stored)
    patch.setattr(replan, "plan_motions", stored)  # imported by name at module level
    yield store
    patch.undo()


@pytest.fixture(scope="session")
def two_step_plan() -> dict:
    plan = stacking_plan()
    plan["plan"]["steps"] = plan["plan"]["steps"][:2]
    return plan


@pytest.fixture(scope="session")
def timed_two_steps(two_step_plan, tmp_path_factory, plan_store) -> tuple[dict, dict, int]:
    d = tmp_path_factory.mktemp("motion")
    plan_path, out = d / "plan.json", d / "timed.json"
    plan_path.write_text(json.dumps(two_step_plan))
    proc = cli(
        *("motion", plan_path, "-o", out, "--workers", "2", "--no-progress"),
        *("--schedule", "sequential"),  # one step after the other: test_two_arms has dual
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return two_step_plan, json.loads(out.read_text()), proc.returncode

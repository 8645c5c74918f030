"""Acceptance: `foon-drake run GOAL --demos REC...` on recordings of the stacking
demonstrations builds the goal in physics (the same plan as from plans/demos: Fig. 10)."""

from __future__ import annotations

import json

import pytest

from ..cli import cli as _cli
from .conftest import PLANS

pytestmark = [pytest.mark.drake, pytest.mark.slow]


def test_run_on_recordings_builds_the_stacking_goal_in_physics(tmp_path, plan_store):
    recordings = []
    for i, storage in ((1, None), (2, "sqlite3"), (3, "mcap")):
        name = f"stacking_{i}"
        out = tmp_path / (f"{name}.csv" if storage is None else name)
        extra = ["--storage", storage] if storage else []
        demo = str(PLANS / "demos" / f"{name}.yaml")
        proc = _cli("record", demo, "-o", str(out), "--seed", str(i), *extra)
        assert proc.returncode == 0, proc.stderr
        recordings.append(str(out))
    run_dir = tmp_path / "run"
    goal = str(PLANS / "tasks" / "stacking.yaml")
    proc = _cli("run", goal, "--demos", *recordings, "-o", str(run_dir), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stderr.count("inferred from the recording") == 3
    report = json.loads((run_dir / "report.json").read_text(encoding="utf-8"))
    (task,) = report["tasks"]
    assert task["mode"].startswith("physics") and task["goal_reached"]
    assert [s["action"] for s in task["steps"]] == [
        "pick_place",
        "pick_place",
        "move",
        "pick_place",
    ]
    placed = sorted((p["where"], p["part"]) for p in task["parts"] if p["goal_part"])
    assert placed == [("G5 level 1", "O1"), ("G5 level 2", "O2"), ("G5 level 3", "O3")]

"""The development loop's one real paper motion (``pytest -m "not slow"``, issue 22): the
first step of the optimal stacking plan (O1 from the stock to G5) planned by the motion
level through the CLI, every sample re-checked from TIMED.json (collisions against the one
clearance, joint and ABB's TCP limits), then built in physics: O1 stands at G5, held by
friction only on the way, and the rest of the stock is untouched."""

from __future__ import annotations

import json

import pytest

from ..cli import cli
from ..conftest import task_plan
from ..motion.test_planner import recheck_timed

pytestmark = pytest.mark.drake


@pytest.fixture(scope="module")
def first_step(tmp_path_factory) -> tuple[dict, object]:
    """(TIMED.json document, folder) of step 1 planned one step at a time on 2 workers."""
    d = tmp_path_factory.mktemp("paper_motion")
    plan = task_plan("stacking")
    plan["plan"]["steps"] = plan["plan"]["steps"][:1]
    plan["goal"] = plan["plan"]["steps"][0]["after"]  # {"G5": ["O1"]}: what step 1 builds
    (d / "plan.json").write_text(json.dumps(plan))
    proc = cli(
        *("motion", d / "plan.json", "-o", d / "timed.json", "--workers", "2"),
        *("--schedule", "sequential", "--no-progress"),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((d / "timed.json").read_text()), d


def test_the_planned_step_is_the_paper_step_and_valid(first_step):
    doc, _ = first_step
    (step,) = doc["steps"]
    assert (step["action"], step["part"], step["from"], step["to"]) == (
        "pick_place",
        "O1",
        "stock",
        "G5",
    )
    assert doc["ok"] and step["valid"] and step["duration"] > 0
    assert len(step["candidates"]) > 1  # a choice was made among candidates


def test_every_sample_is_clear_and_within_the_limits(first_step):
    doc, d = first_step
    assert recheck_timed(json.loads(json.dumps(doc))) > 0  # joints, TCP 1.02x, collisions
    proc = cli("clearance", d / "timed.json")
    assert proc.returncode == 0, proc.stderr


def test_the_step_is_built_in_physics(first_step):
    _, d = first_step
    proc = cli("simulate", d / "timed.json", "-o", d / "sim", "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    (result_path,) = (d / "sim").glob("*_result.json")
    result = json.loads(result_path.read_text(encoding="utf-8"))
    assert result["mode"] == "physics" and result["goal_reached"], result["reason"]
    placed = [p for p in result["parts"] if p["goal_part"]]
    assert [(p["part"], p["where"]) for p in placed] == [("O1", "G5 level 1")]
    assert placed[0]["position_error_mm"] < 5
    stock = [p for p in result["parts"] if not p["goal_part"]]
    assert len(stock) == 11 and all(p["ok"] for p in stock)
    (grasp,) = result["grasps"]
    assert grasp["held"]

"""The dual-arm switch, planned by the motion level and executed in the physics simulation:
O2 then O1 onto G5, then both arms swap them (goal O1 under O2)."""

from __future__ import annotations

import json

import pytest

from .conftest import run_cli

pytestmark = [pytest.mark.drake, pytest.mark.slow]


def test_switch_is_built_in_physics(layout, tmp_path):
    from foon_drake.foon.model import Action, AssemblyState, Motion
    from foon_drake.motion.candidates.steps import MotionStep
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.writer import timed_document

    steps = [
        MotionStep(0, Motion(Action.PICK_PLACE, ("O2",), "stock", "G5")),
        MotionStep(1, Motion(Action.PICK_PLACE, ("O1",), "stock", "G5", ("O2",))),
        MotionStep(2, Motion(Action.SWITCH, ("O2", "O1"), "G5", "G5")),
    ]
    goal = AssemblyState.from_mapping({"G5": ("O1", "O2")})
    timed = plan_motions("switch", steps, layout, goal=goal, workers=2, progress=False)
    assert timed.ok, timed.failure_line()
    path = tmp_path / "switch_timed.json"
    path.write_text(json.dumps(timed_document(timed), allow_nan=False), encoding="utf-8")
    proc = run_cli("simulate", str(path), "-o", str(tmp_path / "out"), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads((tmp_path / "out" / "switch_result.json").read_text("utf-8"))
    assert result["mode"] == "physics" and result["goal_reached"]
    assert len(result["grasps"]) == 4 and all(g["held"] for g in result["grasps"])
    placed = {p["part"]: p for p in result["parts"] if p["goal_part"]}
    assert placed["O1"]["where"] == "G5 level 1" and placed["O2"]["where"] == "G5 level 2"
    assert all(p["position_error_mm"] < 5 for p in placed.values())
    assert {g["arm"] for g in result["grasps"]} == {"r", "l"}

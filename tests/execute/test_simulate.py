"""Physics simulation of timed plans: a real paper step succeeds, a wrong grasp fails.

The timed plans come from the IK test fixture (tests/execute/fixture_plan.py), not from the
motion level; the simulation itself is the product's: free blocks held by friction only.
"""

from __future__ import annotations

import json

import pytest

from .conftest import run_cli, write_json
from .fixture_plan import Move, fixture_timed

pytestmark = [pytest.mark.drake, pytest.mark.slow]


def test_paper_step_is_built_in_physics(one_step_sim):
    proc, out = one_step_sim
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads((out / "stacking_step1_result.json").read_text(encoding="utf-8"))
    assert result["mode"] == "physics" and result["goal_reached"] and result["reason"] == ""
    placed = [p for p in result["parts"] if p["goal_part"]]
    assert [(p["part"], p["where"]) for p in placed] == [("O1", "G5 level 1")]
    assert placed[0]["position_error_mm"] < 5 and placed[0]["angle_error_deg"] < 5
    stock = [p for p in result["parts"] if not p["goal_part"]]
    assert len(stock) == 11 and all(p["ok"] and p["position_error_mm"] < 1 for p in stock)
    (grasp,) = result["grasps"]
    assert grasp["held"] and grasp["offset_mm"] < 3
    # Held by friction: both pads press on the block, together about the 20 N actuator.
    assert all(f > 3.0 for f in grasp["finger_forces_n"]), grasp
    assert 10.0 < sum(grasp["finger_forces_n"]) < 30.0
    right = next(t for t in result["tracking"] if t["arm"] == "r")
    assert right["max_joint_error_deg"] < 2.0 and right["max_tcp_error_mm"] < 10.0
    assert result["speed_sim_s_per_wall_s"] > 0
    for name in result["png"]:
        assert (out / name).stat().st_size > 10_000
    assert (out / result["html"]).stat().st_size > 100_000
    assert "goal reached" in proc.stdout


def test_wrong_grasp_height_fails_naming_part_and_step(layout, tmp_path):
    # TCP 35 mm too high: the fingertips close 16 mm above the block (grasp depth 19 mm).
    doc = fixture_timed(layout, [Move(1, "G5", 1, "r", grasp_offset=0.035)], task="bad_grasp")
    timed = write_json(tmp_path / "bad.json", doc)
    proc = run_cli("simulate", str(timed), "-o", str(tmp_path / "out"), "--no-progress")
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("foon-drake: goal not reached: step 1 (pick_place O1 stock->G5)")
    assert "O1 (block_01_O1) not held by gripper r" in last
    result = json.loads((tmp_path / "out" / "bad_grasp_result.json").read_text("utf-8"))
    assert not result["goal_reached"]
    (o1,) = [p for p in result["parts"] if p["part"] == "O1" and p["goal_part"]]
    assert not o1["ok"] and o1["position_error_mm"] > 50  # still in its slot
    assert not result["grasps"][0]["held"]


def test_kinematic_playback_is_labelled_and_serves_loopback(one_step, tmp_path):
    proc = run_cli(
        "simulate",
        str(one_step),
        "-o",
        str(tmp_path),
        "--kinematic",
        "--meshcat",
        "--no-progress",
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Meshcat (live view): http://localhost:" in proc.stdout
    assert "kinematic (playback, no physics)" in proc.stdout
    result = json.loads((tmp_path / "stacking_step1_result.json").read_text("utf-8"))
    assert result["mode"].startswith("kinematic") and result["goal_reached"]
    assert result["tracking"] == []  # no physics, nothing tracked


def test_block_put_in_the_wrong_cell_fails_the_step_check(layout, tmp_path):
    # The trajectory puts O1 in G4 while the plan says G5: the check after step 1 names it
    # (kinematic playback is enough to exercise the step check; it is fast).
    doc = fixture_timed(layout, [Move(1, "G4", 1, "r")], task="wrong_cell")
    doc["steps"][0]["to"] = "G5"
    doc["steps"][0]["grasps"][0]["to_cell"] = "G5"
    timed = write_json(tmp_path / "wrong.json", doc)
    proc = run_cli(
        "simulate", str(timed), "-o", str(tmp_path / "out"), "--kinematic", "--no-progress"
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("foon-drake: goal not reached: step 1 (pick_place O1 stock->G5): ")
    assert "O1 (block_01_O1) is 80.0 mm" in last and "away from G5 level 1" in last


def test_goal_mismatch_fails_naming_the_cell(one_step, tmp_path):
    """Every grasp goes as planned (O1 onto G5), but the task's goal, carried in TIMED.json,
    is the whole stack: exit 1 naming the cell, even though the plan itself was followed."""
    doc = json.loads(one_step.read_text(encoding="utf-8"))
    doc["goal"] = {"G5": ["O1", "O2", "O3"]}
    timed = write_json(tmp_path / "short.json", doc)
    proc = run_cli(
        "simulate", str(timed), "-o", str(tmp_path / "out"), "--kinematic", "--no-progress"
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert "the task's goal is not built at G5: it holds O1, the goal: O1,O2,O3" in last
    doc["goal"] = {"G5": ["O1"]}
    timed = write_json(tmp_path / "exact.json", doc)
    proc = run_cli(
        "simulate", str(timed), "-o", str(tmp_path / "out2"), "--kinematic", "--no-progress"
    )
    assert proc.returncode == 0, proc.stderr[-2000:]

"""A component move on the shipped workcell: the grasp straddles the loose part on top, and
TOPPRA's friction limit slows the transfer so that part does not slide."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.drake, pytest.mark.slow]


def test_stage1_component_move_is_planned_with_the_friction_limit() -> None:
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.blocks import MIN_GRIP_DEPTH, grasp_depth
    from foon_drake.workcell.layout import load_layout

    from .conftest import REPO

    layout = load_layout()
    assert grasp_depth(layout, "O1", ["O2"]) >= MIN_GRIP_DEPTH
    foon = load_and_merge([REPO / "plans" / "demos" / "stacking_1.yaml"])
    from foon_drake.foon.demo import load_goal

    task = load_goal(REPO / "plans" / "tasks" / "stacking.yaml")
    result = retrieve(foon, task.state, paper_weights())
    steps = steps_from_plan(result.plan)[:3]  # O1, O2 to G1, then the move
    # rest to rest: the transfer is its own segment (fused, continuous.py, it is checked
    # against the same friction limit)
    from dataclasses import replace

    from foon_drake.motion.config import load_motion_config

    cfg = load_motion_config()
    cfg = replace(cfg, continuous=replace(cfg.continuous, enabled=False))
    timed = plan_motions("stacking", steps, layout, workers=2, progress=False, config=cfg)
    assert timed.ok, timed.failure_line()
    move = timed_document(timed)["steps"][2]
    assert move["action"] == "move" and move["parts"] == ["O1", "O2"]
    (grasp,) = move["grasps"]
    assert grasp["part"] == "O1" and grasp["from_cell"] == "G1" and grasp["to_cell"] == "G5"
    transfer = next(s for s in move["segments"] if s["label"] == "transfer")
    # the loose O2 limits the horizontal TCP acceleration: slower than joint limits allow
    assert transfer["duration"] > 1.03 * transfer["lower_bound"]
    assert move["checks"]["collision_free"]

"""A loose part on a carried component, in physics: the finger pads hold only the grasped
block (the pads are the last 10 mm of the fingers, the component is grasped 11 mm deep), so
the part on it rides on friction alone.  On slippery blocks (friction 0.15) the TOPPRA
friction limit keeps it in place (< 1 mm); planned without that limit (a test-only setting)
the same move lets it slide more than 5 mm.  On the shipped workcell (friction 0.8) it stays
loose and put.  Everything is measured from contact results and poses of the simulation."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

pytestmark = [pytest.mark.drake, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def _stage1_move_steps():
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan

    foon = load_and_merge([REPO / "plans" / "demos" / "stacking_1.yaml"])
    goal = load_goal(REPO / "plans" / "tasks" / "stacking.yaml")
    return steps_from_plan(retrieve(foon, goal.state, paper_weights()).plan)[:3]


def _carry(layout, friction_limit: bool):
    """Plan O1, O2 to G1 and the move of O1,O2 to G5; simulate it; the rider's report."""
    from foon_drake.execute.config import load_sim_config as sim_config
    from foon_drake.execute.simulate import run_timed
    from foon_drake.motion.config import load_motion_config
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.reader import parse_timed
    from foon_drake.timed.writer import timed_document

    cfg = load_motion_config()
    cfg = replace(cfg, timing=replace(cfg.timing, carry_friction_limit=friction_limit))
    timed = plan_motions(
        "stacking", _stage1_move_steps(), layout, config=cfg, workers=2, progress=False
    )
    assert timed.ok, timed.failure_line()
    doc = parse_timed(timed_document(timed), "component_move")
    result, _ = run_timed(layout, doc, sim_config(), record=False, progress=False)
    (rider,) = result.carried
    assert rider.part == "O2" and rider.on == "block_01_O1"
    return rider, result


def _slippery(tmp_path: Path, friction: float) -> Path:
    text = (REPO / "plans" / "workcell.yaml").read_text(encoding="utf-8")
    out = text
    for k in range(1, 6):
        out = out.replace(f"pips: {k}}}", f"pips: {k}, friction: {friction}}}")
    assert out.count(f"friction: {friction}") == 5
    path = tmp_path / "slippery.yaml"
    path.write_text(out, encoding="utf-8")
    return path


def test_the_friction_limit_keeps_a_loose_part_in_place(tmp_path) -> None:
    from foon_drake.workcell.layout import load_layout

    layout = load_layout(_slippery(tmp_path, 0.15))
    held, result = _carry(layout, friction_limit=True)
    assert not held.fingers_touch and held.slip_mm < 1.0, held
    assert result.goal_reached, result.outcome.reason
    slid, _ = _carry(layout, friction_limit=False)
    assert slid.fell or slid.slip_mm > 5.0, slid


def test_shipped_component_move_carries_a_loose_part(tmp_path) -> None:
    from foon_drake.workcell.layout import load_layout

    rider, result = _carry(load_layout(), friction_limit=True)
    assert not rider.fingers_touch and rider.max_finger_force_n == 0.0
    assert rider.slip_mm < 1.0 and result.goal_reached

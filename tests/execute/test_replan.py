"""Failure is information: an unexecutable unit gets W_SR = 0.01 and retrieval runs again."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = [pytest.mark.drake, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def test_plan_executable_replans_around_a_component_move(tmp_path) -> None:
    from foon_drake.execute.replan import plan_executable
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.model import AssemblyState
    from foon_drake.foon.weights import UnitWeight, paper_weights
    from foon_drake.workcell.layout import load_layout

    from ..motion.conftest import write_big_block_layout

    foon = load_and_merge(sorted((REPO / "plans" / "demos").glob("*.yaml")))
    goal = AssemblyState.from_mapping({"G5": ("O1", "O2")})
    # Make the direct route look worse, so the task level first prefers building O1,O2
    # elsewhere and moving the component to G5 (which a top-down grasp cannot do with
    # 36 mm blocks).
    direct = next(u for u in foon.units if u.motion.label == "pick_place O2 stock->G5 onto O1")
    weights = paper_weights().with_unit_weights({direct: UnitWeight(0.5, 0.95, "test")})
    result = plan_executable(
        foon, goal, weights, load_layout(write_big_block_layout(tmp_path)), task="t"
    )
    assert result.ok, result.penalised
    # both component routes (built in G1 or in G4) fail, then the direct route is kept
    assert result.rounds == len(result.penalised) + 1 >= 2
    for label, reason in result.penalised.items():
        assert "move O1,O2" in label and reason.startswith("unreachable")
    steps = result.retrieval.plan.steps
    assert [s.unit.motion.action for s in steps] == ["pick_place", "pick_place"]
    assert all(s.ok for s in result.timed.steps)

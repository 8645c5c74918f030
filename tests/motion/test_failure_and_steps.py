"""Failure kinds decide, not message texts; steps know what they need and what they do."""

from __future__ import annotations

import numpy as np

from foon_drake.foon.model import Action, Motion
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.motion.candidates.steps import MotionStep, advance, why_not_startable
from foon_drake.motion.failure import Failure, FailureKind, explain
from foon_drake.workcell.layout import load_layout

LAYOUT = load_layout()


def test_explain_prefers_physical_failures_and_ignores_pruned() -> None:
    pruned = Failure(FailureKind.PRUNED, "pruned: lower bound 3 s >= best 2 s")
    unreachable = Failure(FailureKind.UNREACHABLE, "unreachable: no collision-free grasp")
    collision = Failure(FailureKind.COLLISION, "approach: no collision-free path (...)")
    timing = Failure(FailureKind.TIMING, "TOPPRA failed (FailUncontrollable)")
    assert explain([pruned, unreachable, collision]) is collision
    assert explain([unreachable, timing, collision]) is timing
    assert explain([pruned]).kind is FailureKind.UNREACHABLE
    # a message that merely mentions "collision-free" is still an unreachable pose
    assert explain([unreachable]) is unreachable
    assert str(collision.prefixed("transfer")).startswith("transfer: approach")


def _state() -> WorldState:
    return WorldState.initial(LAYOUT, np.zeros(14))


def test_steps_change_the_world_and_say_why_they_cannot_start() -> None:
    state = _state()
    o1 = MotionStep(0, Motion(Action.PICK_PLACE, ("O1",), "stock", "G1"))
    o2 = MotionStep(1, Motion(Action.PICK_PLACE, ("O2",), "stock", "G1", ("O1",)))
    move = MotionStep(2, Motion(Action.MOVE, ("O1", "O2"), "G1", "G5"))
    switch = MotionStep(3, Motion(Action.SWITCH, ("O1", "O2"), "G5", "G5"))
    assert why_not_startable(move, state, LAYOUT) == "G1 holds [], not O1,O2 on top"
    for step in (o1, o2, move):
        assert why_not_startable(step, state, LAYOUT) is None
        advance(state, step)
    assert state.cells == {"G5": ["O1", "O2"]}
    assert why_not_startable(switch, state, LAYOUT) is None
    advance(state, switch)
    assert state.cells == {"G5": ["O2", "O1"]}
    assert "O1" not in [state.stock.get(s.index) for s in LAYOUT.stock if s.index == 1]
    unknown = MotionStep(0, Motion(Action.PICK_PLACE, ("O9",), "stock", "G1"))
    assert why_not_startable(unknown, _state(), LAYOUT) == "unknown part 'O9'"
    assert move.label() == "step 3 (move O1,O2 G1->G5)"
    assert switch.label() == "step 4 (switch O1,O2 at G5)"

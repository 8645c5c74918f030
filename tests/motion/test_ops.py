"""The op builder: ops in order, and every carry's close/open op indices point at its grips."""

from __future__ import annotations

import numpy as np
import pytest

from foon_drake.motion.bounds import grip_duration, segment_lower_bound
from foon_drake.motion.candidates.ops import OpBuilder, OpKind, PickedFrom, WorldSpec, lower_bound
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.workcell.layout import load_layout
from foon_drake.workcell.model import Arm, finger_limits

LAYOUT = load_layout()
W = WorldSpec()


def _q(x: float) -> np.ndarray:
    return np.full(14, x)


def test_pick_then_place_records_one_carry_at_its_grips() -> None:
    b = OpBuilder(LAYOUT, finger_limits())
    b.pick(
        Arm.RIGHT,
        _q(0.1),
        _q(0.2),
        W,
        W,
        ["O1", "O2"],
        PickedFrom(cell="G1", level=1),
        frozenset({"held", "workbench"}),
    )
    b.free(Arm.RIGHT, _q(0.3), W, "transfer", carry=True)
    b.place(Arm.RIGHT, _q(0.3), _q(0.4), W, W, "G5", 1, frozenset({"held", "workbench"}))
    assert [op.label for op in b.ops] == [
        "approach",
        "descend",
        "close",
        "lift",
        "transfer",
        "put down",
        "open",
        "retreat",
    ]
    (carry,) = b.carries
    assert b.ops[carry.close_op].kind is OpKind.GRIP and b.ops[carry.close_op].label == "close"
    assert b.ops[carry.open_op].kind is OpKind.GRIP and b.ops[carry.open_op].label == "open"
    assert (carry.parts, carry.from_cell, carry.from_level, carry.to_cell) == (
        ("O1", "O2"),
        "G1",
        1,
        "G5",
    )
    # a component with a part on top: lift and put down carry the friction limit
    assert [op.carry for op in b.ops] == [False, False, False, True, True, True, False, False]
    closed = LAYOUT.part_type("O1").size[0] / 2
    assert b.ops[carry.close_op].finger_to == pytest.approx(closed)
    assert b.ops[carry.open_op].finger_to == pytest.approx(LAYOUT.robot.home_finger_opening)


def test_two_arms_interleave_and_one_arm_cannot_hold_twice() -> None:
    b = OpBuilder(LAYOUT, finger_limits())
    touch = frozenset({"a", "b"})
    b.pick(Arm.RIGHT, _q(0.1), _q(0.2), W, W, ["O1"], PickedFrom(cell="G5", level=2), touch)
    with pytest.raises(ValueError, match="already holds"):
        b.pick(Arm.RIGHT, _q(0.1), _q(0.2), W, W, ["O2"], PickedFrom(slot=2), touch)
    b.pick(Arm.LEFT, _q(0.1), _q(0.2), W, W, ["O2"], PickedFrom(cell="G5", level=1), touch)
    b.place(Arm.RIGHT, _q(0.1), _q(0.2), W, W, "G5", 1, touch)
    b.place(Arm.LEFT, _q(0.1), _q(0.2), W, W, "G5", 2, touch)
    right, left = b.carries
    assert (right.arm, right.close_op, right.open_op) == (Arm.RIGHT, 2, 9)
    assert (left.arm, left.close_op, left.open_op) == (Arm.LEFT, 6, 12)
    assert not b.holding(Arm.RIGHT) and not b.holding(Arm.LEFT)


def test_lower_bound_is_the_sum_of_bang_bang_bounds_and_grip_times() -> None:
    b = OpBuilder(LAYOUT, finger_limits())
    q0, q1, q2 = _q(0.0), _q(0.3), _q(0.5)
    b.pick(Arm.LEFT, q1, q2, W, W, ["O3"], PickedFrom(slot=9), frozenset({"a", "b"}))
    lim = arm_motion_limits(Arm.LEFT)
    f = finger_limits()
    travel = abs(b.closed_width("O3") - b.open_width)
    expected = (
        segment_lower_bound(q0[lim.indices], q1[lim.indices], lim.velocity, lim.acceleration)
        + 2 * segment_lower_bound(q1[lim.indices], q2[lim.indices], lim.velocity, lim.acceleration)
        + grip_duration(travel, f.velocity, f.acceleration)
    )
    assert b.lower_bound(q0) == pytest.approx(expected)
    assert lower_bound(b.ops, q0, f) == pytest.approx(expected)

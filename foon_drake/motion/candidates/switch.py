"""The dual-arm ``switch`` of the two top parts (lower, upper) of one stack: arm A lifts the
upper part and holds it aside (``hold_offset`` towards its own side, ``hold_height`` above
the stack), arm B lifts the lower part and holds it aside on its side, A puts its part down
where the lower one stood and goes home, B puts its part on top and goes home.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from foon_drake.motion.candidates.candidate import (
    Candidate,
    IkSolver,
    Infeasible,
    Unreachable,
    support_body,
)
from foon_drake.motion.candidates.ops import OpBuilder, PickedFrom, WorldSpec
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.workcell.blocks import cell_block_name, held_block_name
from foon_drake.workcell.grasps import cell_grasps, tcp_rotation_top_down
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, Arm, finger_limits


def _hold_pose(
    layout: Workcell, cell: str, top_z: float, arm: Arm, yaw: float, config: MotionConfig
) -> RigidTransform:
    c = layout.cell(cell)
    side = -1.0 if arm is Arm.RIGHT else 1.0
    p = [
        c.xy[0],
        c.xy[1] + side * config.candidates.hold_offset,
        top_z + config.candidates.hold_height,
    ]
    return RigidTransform(tcp_rotation_top_down(yaw), p)


def switch_candidates(
    step: MotionStep, state: WorldState, layout: Workcell, ik: IkSolver, config: MotionConfig
) -> tuple[list[Candidate], list[Infeasible]]:
    """Candidates for swapping the two top parts of the stack in ``step.target``: arm A
    takes the upper part first, for A = right and A = left."""
    cands, bad = [], []
    lower, upper = step.parts
    for a_arm in ARMS:
        name = f"{a_arm.word} arm lifts {upper}, {a_arm.other.word} arm lifts {lower}"
        try:
            cands.append(_switch(step, state, layout, ik, config, a_arm, name))
        except Unreachable as exc:
            bad.append(Infeasible(name, ARMS, Failure(FailureKind.UNREACHABLE, str(exc))))
    cands.sort(key=lambda c: c.lower_bound)
    return cands, bad


def _switch(
    step: MotionStep,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    a_arm: Arm,
    name: str,
) -> Candidate:
    """Arm A lifts the upper part aside, B the lower one; A puts its part where the lower
    one stood, B puts its part on top (each op moves one arm, the other is an obstacle)."""
    sw = _Switch.of(step, state, layout, a_arm)
    qa_hold = _lift_upper_aside(sw, ik, config)
    qb_hold = _lift_lower_aside(sw, ik, config, qa_hold)
    mid, q_a_home = _put_upper_down(sw, ik, qb_hold)
    end = _put_lower_on_top(sw, ik, mid, q_a_home)
    return Candidate(
        name=name,
        arms=ARMS,
        ops=tuple(sw.ops.ops),
        carries=tuple(sw.ops.carries),
        q_start=state.q.copy(),
        lower_bound=sw.ops.lower_bound(state.q),
        after=end,
    )


@dataclass
class _Switch:
    """A switch being built: the stack, both arms, the worlds of its ops and its ops."""

    layout: Workcell
    state: WorldState
    cell: str
    a_arm: Arm  # takes the upper part first
    b_arm: Arm
    lower: str
    upper: str
    stack: list[str]
    n: int  # the stack's height
    below: list[str]  # under the two switched parts
    top_z: float
    ops: OpBuilder
    w0: WorldSpec
    rest_n: tuple  # the blocks without the top one
    rest_n1: tuple  # without the top two

    @classmethod
    def of(cls, step: MotionStep, state: WorldState, layout: Workcell, a_arm: Arm) -> _Switch:
        cell = step.target
        stack = list(state.cells.get(cell, []))
        lower, upper = step.parts
        n = len(stack)
        return cls(
            layout=layout,
            state=state,
            cell=cell,
            a_arm=a_arm,
            b_arm=a_arm.other,
            lower=lower,
            upper=upper,
            stack=stack,
            n=n,
            below=stack[: n - 2],
            top_z=layout.bench_top + sum(layout.part_type(p).size[2] for p in stack),
            ops=OpBuilder(layout, finger_limits()),
            w0=WorldSpec(tuple(state.blocks(layout))),
            rest_n=tuple(state.blocks(layout, without_cell=(cell, n))),
            rest_n1=tuple(state.blocks(layout, without_cell=(cell, n - 1))),
        )


def _lift_upper_aside(sw: _Switch, ik: IkSolver, config: MotionConfig) -> np.ndarray:
    """A lifts the upper part and holds it aside: A's hold configuration."""
    layout, cell, a_arm, n = sw.layout, sw.cell, sw.a_arm, sw.n
    g, qa_pre, qa_g = ik.first_grasp(
        sw.w0,
        a_arm,
        cell_grasps(layout, cell, n, sw.upper, sw.stack[: n - 1]),
        sw.state.q,
        f"unreachable: {a_arm.word} arm cannot grasp {sw.upper} at {cell}",
    )
    wa = WorldSpec(sw.rest_n, {a_arm: [sw.upper]})
    qa_hold = ik.pose(
        WorldSpec(sw.rest_n),
        a_arm,
        _hold_pose(layout, cell, sw.top_z, a_arm, g.yaw, config),
        qa_pre,
        f"unreachable: no hold pose for the {a_arm.word} arm",
    )
    touch = frozenset({held_block_name(a_arm, 0, sw.upper), cell_block_name(cell, n - 1, sw.lower)})
    sw.ops.pick(a_arm, qa_pre, qa_g, sw.w0, wa, [sw.upper], PickedFrom(cell=cell, level=n), touch)
    sw.ops.free(a_arm, qa_hold, wa, "hold aside")
    return qa_hold


def _lift_lower_aside(
    sw: _Switch, ik: IkSolver, config: MotionConfig, qa_hold: np.ndarray
) -> np.ndarray:
    """B lifts the lower part and holds it aside: B's hold configuration."""
    layout, cell, a_arm, b_arm, n = sw.layout, sw.cell, sw.a_arm, sw.b_arm, sw.n
    wb_ik = WorldSpec(sw.rest_n, {a_arm: [sw.upper]})
    g2, qb_pre, qb_g = ik.first_grasp(
        wb_ik,
        b_arm,
        cell_grasps(layout, cell, n - 1, sw.lower, sw.below),
        qa_hold,
        f"unreachable: {b_arm.word} arm cannot grasp {sw.lower} at {cell}",
    )
    wab = WorldSpec(sw.rest_n1, {a_arm: [sw.upper], b_arm: [sw.lower]})
    qb_hold = ik.pose(
        WorldSpec(sw.rest_n1, {a_arm: [sw.upper]}),
        b_arm,
        _hold_pose(layout, cell, sw.top_z, b_arm, g2.yaw, config),
        qb_pre,
        f"unreachable: no hold pose for the {b_arm.word} arm",
    )
    touch = frozenset({held_block_name(b_arm, 0, sw.lower), support_body(cell, n - 1, sw.below)})
    picked = PickedFrom(cell=cell, level=n - 1)
    sw.ops.pick(b_arm, qb_pre, qb_g, wb_ik, wab, [sw.lower], picked, touch)
    sw.ops.free(b_arm, qb_hold, wab, "hold aside")
    return qb_hold


def _put_upper_down(
    sw: _Switch, ik: IkSolver, qb_hold: np.ndarray
) -> tuple[WorldState, np.ndarray]:
    """A puts the upper part where the lower one stood and goes home: (the world then, the
    configuration with A home and B holding)."""
    layout, cell, a_arm, b_arm, n = sw.layout, sw.cell, sw.a_arm, sw.b_arm, sw.n
    _, qa2_pre, qa2_p = ik.first_grasp(
        WorldSpec(sw.rest_n1, {b_arm: [sw.lower]}),
        a_arm,
        cell_grasps(layout, cell, n - 1, sw.upper, sw.below),
        qb_hold,
        f"unreachable: {a_arm.word} arm cannot put {sw.upper} at {cell} level {n - 1}",
    )
    mid = sw.state.copy()
    mid.cells[cell] = [*sw.below, sw.upper]
    w_mid = WorldSpec(tuple(mid.blocks(layout)), {b_arm: [sw.lower]})
    wab = WorldSpec(sw.rest_n1, {a_arm: [sw.upper], b_arm: [sw.lower]})
    sw.ops.free(a_arm, qa2_pre, wab, "to the stack")
    touch = frozenset({held_block_name(a_arm, 0, sw.upper), support_body(cell, n - 1, sw.below)})
    sw.ops.place(a_arm, qa2_pre, qa2_p, wab, w_mid, cell, n - 1, touch)
    b_idx = arm_motion_limits(b_arm).indices
    q_a_home = sw.state.q.copy()
    q_a_home[b_idx] = qb_hold[b_idx]
    sw.ops.free(a_arm, q_a_home, w_mid, "return")
    return mid, q_a_home


def _put_lower_on_top(
    sw: _Switch, ik: IkSolver, mid: WorldState, q_a_home: np.ndarray
) -> WorldState:
    """B puts the lower part on top and goes home: the world at the end."""
    layout, cell, b_arm, n = sw.layout, sw.cell, sw.b_arm, sw.n
    _, qb2_pre, qb2_p = ik.first_grasp(
        WorldSpec(tuple(mid.blocks(layout))),
        b_arm,
        cell_grasps(layout, cell, n, sw.lower, [*sw.below, sw.upper]),
        q_a_home,
        f"unreachable: {b_arm.word} arm cannot put {sw.lower} on top",
    )
    end = mid.copy()
    end.cells[cell] = [*sw.below, sw.upper, sw.lower]
    w_end = WorldSpec(tuple(end.blocks(layout)))
    w_mid = WorldSpec(tuple(mid.blocks(layout)), {b_arm: [sw.lower]})
    sw.ops.free(b_arm, qb2_pre, w_mid, "to the stack")
    touch = frozenset({held_block_name(b_arm, 0, sw.lower), cell_block_name(cell, n - 1, sw.upper)})
    sw.ops.place(b_arm, qb2_pre, qb2_p, w_mid, w_end, cell, n, touch)
    sw.ops.free(b_arm, sw.state.q.copy(), w_end, "return")
    return end

"""Physical lower bounds of every candidate of a step, for the makespan's lower bound
(schedule.makespan_bound; docs/motion.md, "Lower bound").

Each holds for any execution of the candidate whose arms rest where the candidate's do
(its start, its end, its gripper events; in between any path), within the limits the dense
check accepts, fused or not: joints at their rest-to-rest bang-bang times, the TCP at ABB's
Cartesian limits and, on fused paths, in the vertical corridors above grasp and place poses
(motion.schedule.tcp_bounds), grippers at their exact times.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from foon_drake.foon.order import cells_touched
from foon_drake.motion.bounds import grip_duration, rest_to_rest_time
from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.schedule.model import CellBound, Option, OptionBound
from foon_drake.motion.schedule.options import option_key
from foon_drake.motion.schedule.tcp_bounds import (
    BoundModel,
    Column,
    VerticalCorridor,
    exit_time,
    exit_time_via_rest,
    from_rest,
    run_time,
)
from foon_drake.workcell.layout import Workcell, column_top
from foon_drake.workcell.model import Arm, finger_limits, tcp_limits


def bound_model(config: MotionConfig) -> BoundModel:
    """What the bound assumes: ABB's TCP limits and the joints' limits as far as the dense
    check accepts them, and the corridor when paths are fused (continuous motion on)."""
    tcp, scale = tcp_limits(), 1.0 + config.checks.limit_tolerance
    cont = config.continuous
    corridor = (
        VerticalCorridor(cont.corridor_height, cont.corridor_tolerance) if cont.enabled else None
    )
    return BoundModel(tcp.max_speed * scale, tcp.max_acceleration * scale, scale, corridor)


def column_of(layout: Workcell, cell: str) -> Column:
    """The column above ``cell`` that one arm serves at a time (layout.in_column)."""
    c = layout.cell(cell)
    return Column((float(c.xy[0]), float(c.xy[1])), layout.grid.pitch / 2, column_top(layout))


def joint_time(arm: Arm, q0: np.ndarray, q1: np.ndarray, model: BoundModel) -> np.ndarray:
    """Rest-to-rest bang-bang time of ``arm``'s slowest joint from ``q0`` (rows: one per
    start, the arm's 7 joints) to ``q1`` (its 7 joints)."""
    lim = arm_motion_limits(arm)
    s = model.joint_scale
    per_joint = rest_to_rest_time(np.atleast_2d(q0) - q1, lim.velocity * s, lim.acceleration * s)
    return per_joint.max(axis=-1)


@dataclass(frozen=True)
class _Run:
    """One arm's moves between two configurations where it rests."""

    arm: Arm
    q0: np.ndarray
    ops: tuple[Op, ...]
    after_grip: bool  # it starts where a gripper event ended
    before_grip: bool  # it ends where a gripper event starts

    def bound(self, tcp_position, model: BoundModel) -> float:
        """Fused: the joints and the TCP (with the corridors at grasp / place ends).
        Unfused: every op from rest to rest. The larger of the joints' time and the lesser
        of the two TCP figures holds for either."""
        idx = arm_motion_limits(self.arm).indices
        q1 = self.ops[-1].q_end
        joints = float(joint_time(self.arm, self.q0[idx], q1[idx], model)[0])
        at_start = self.after_grip and self.ops[0].kind is OpKind.LINE
        at_end = self.before_grip and self.ops[-1].kind is OpKind.LINE
        p0, p1 = tcp_position(self.arm, self.q0), tcp_position(self.arm, q1)
        fused = float(run_time(p0, p1, at_start, at_end, model)[0])
        unfused, q, p = 0.0, self.q0, p0
        for op in self.ops:
            p_end = tcp_position(self.arm, op.q_end)
            line = float(rest_to_rest_time(np.linalg.norm(p_end - p), model.v, model.a))
            unfused += max(float(joint_time(self.arm, q[idx], op.q_end[idx], model)[0]), line)
            q, p = op.q_end, p_end
        return max(joints, min(fused, unfused))


def option_bound(
    cand: Candidate, layout: Workcell, tcp_position, cells, model: BoundModel
) -> OptionBound:
    """Physical lower bounds of a candidate (the module docstring): its whole time, its way
    from home and back (one-arm), and its terms at each of ``cells``."""
    fingers = finger_limits()
    rests: list[tuple[int, float, float]] = []  # (op index, bound until the op, its time)
    at_rest: list[tuple[int, np.ndarray]] = []  # (op index, configuration after it)
    runs: list[float] = []
    total = 0.0
    current: list[Op] = []  # the run being read
    q, run_q0 = cand.q_start, cand.q_start
    after_grip = run_after_grip = False

    def run_bound(before_grip: bool) -> float:
        run = _Run(current[0].arm, run_q0, tuple(current), run_after_grip, before_grip)
        return run.bound(tcp_position, model)

    for i, op in enumerate(cand.ops):
        if current and (op.kind is OpKind.GRIP or op.arm is not current[0].arm):
            runs.append(run_bound(op.kind is OpKind.GRIP))  # a run ends at rest
            total += runs[-1]
            at_rest.append((i - 1, q))
            current = []
        if op.kind is OpKind.GRIP:
            d = grip_duration(
                abs(op.finger_to - op.finger_from), fingers.velocity, fingers.acceleration
            )
            rests.append((i, total, d))
            total += d
            after_grip = True
            continue
        if not current:
            run_q0, run_after_grip = q, after_grip
        current.append(op)
        q, after_grip = op.q_end, False
    if current:
        runs.append(run_bound(False))
        total += runs[-1]
    out = {}
    for cell in cells:
        visits = sorted(
            [(c.close_op, c.arm) for c in cand.carries if c.from_cell == cell]
            + [(c.open_op, c.arm) for c in cand.carries if c.to_cell == cell]
        )
        if visits:
            column = column_of(layout, cell)
            out[cell] = _cell_bound(cand, column, visits, rests, at_rest, tcp_position, model)
    if len(cand.arms) == 1 and len(runs) >= 2:  # home -> first grip ... last grip -> home
        return OptionBound(total, out, one_arm=True, head=runs[0], tail=runs[-1])
    return OptionBound(total, out)


def _cell_bound(cand, column, visits, rests, at_rest, tcp_position, model) -> CellBound:
    """An option's bounds at one cell (docs/motion.md, "The cell terms"): before its first
    visit, inside the column (each visit's grip and its ways in and out), after the last.
    Two visits count their ways out and in only when a rest between them has both arms out
    of the column (the times are then disjoint); otherwise only their grips."""
    v, a = model.v, model.a
    inside = 0.0
    for k, (op_index, arm) in enumerate(visits):
        inside += next(d for i, _, d in rests if i == op_index)
        pose = tcp_position(arm, cand.ops[op_index].q_end)
        if k == 0 or _apart(visits[k - 1], visits[k], column, at_rest, tcp_position):
            inside += _way(cand, op_index, arm, pose, column, tcp_position, model, -1)
        if k == len(visits) - 1 or _apart(visits[k], visits[k + 1], column, at_rest, tcp_position):
            inside += _way(cand, op_index, arm, pose, column, tcp_position, model, +1)
    first_op, first_arm = visits[0]
    last_arm = visits[-1][1]
    start = tcp_position(first_arm, cand.q_start)
    end = tcp_position(last_arm, cand.ops[-1].q_end)
    head = float(from_rest(column.distance(start), v, a))
    earlier = [(i, t, d) for i, t, d in rests if i < first_op]
    if earlier:  # it grips elsewhere first: from that grip (at rest) to the column
        i, t, d = earlier[0]
        grasp = tcp_position(cand.ops[i].arm, cand.ops[i].q_end)
        head = max(head, t + d + float(from_rest(column.distance(grasp), v, a)))
    tail = float(from_rest(column.distance(end), v, a))
    return CellBound(head, inside, tail)


def _apart(first, second, column: Column, at_rest, tcp_position) -> bool:
    """Whether the candidate rests, between two visits of a cell, with both visiting arms'
    TCPs out of its column."""
    arms = {first[1], second[1]}
    return any(
        first[0] < i < second[0]
        and all(column.distance(tcp_position(arm, q)) > 0.0 for arm in arms)
        for i, q in at_rest
    )


def _way(cand, op_index, arm, pose, column, tcp_position, model, side: int) -> float:
    """Least time between the grip at ``op_index`` (TCP at ``pose``) and the TCP crossing
    the column's boundary, before the grip (``side`` -1) or after it (+1): the vertical
    line next to the grip is either a corridor of a fused path or, unfused, a move of its
    own ending at rest (the pre-grasp pose) - the lesser of the two bounds holds for either."""
    line = op_index + side
    if not 0 <= line < len(cand.ops) or cand.ops[line].kind is not OpKind.LINE:
        return exit_time(column, pose, model, corridor=False)  # no vertical line: any path
    if side > 0:
        rest_q = cand.ops[line].q_end
    else:
        rest_q = cand.ops[line - 1].q_end if line >= 1 else cand.q_start
    via_rest = exit_time_via_rest(column, pose, tcp_position(arm, rest_q), model)
    return min(exit_time(column, pose, model), via_rest)


def grip_configurations(cand: Candidate) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a one-arm candidate's gripper first closes and last opens (None otherwise)."""
    grips = [op for op in cand.ops if op.kind is OpKind.GRIP]
    if len(cand.arms) != 1 or not grips:
        return None
    return grips[0].q_end, grips[-1].q_end


def with_entries(
    options: Sequence[Sequence[tuple[Option, Candidate]]], tcp_position, model: BoundModel
) -> list[list[Option]]:
    """The options (each with its candidate) with each one-arm option's ``bound.from_steps``
    set: the least bound from any other step's last gripper opening on the same arm to its
    first gripper event - a link, one fused path with a corridor at both ends (the lower
    bound then holds for linked steps, schedule.makespan_lower_bound)."""
    ends: dict[tuple[Arm, int], list[np.ndarray]] = {}  # (arm, step) -> last openings
    for opts in options:
        for option, cand in opts:
            g = grip_configurations(cand)
            if g is not None:
                ends.setdefault((cand.arms[0], option.step), []).append(g[1])
    # per (arm, step): the openings' joints and TCP positions, to bound every entry at once
    opened = {
        key: (
            np.array([q[arm_motion_limits(key[0]).indices] for q in qs]),
            np.array([tcp_position(key[0], q) for q in qs]),
        )
        for key, qs in ends.items()
    }
    out = []
    for opts in options:
        mine = []
        for option, cand in opts:
            b, g = option.bound, grip_configurations(cand)
            if b is None or not b.one_arm or g is None:
                mine.append(option)
                continue
            arm = cand.arms[0]
            q_first = g[0][arm_motion_limits(arm).indices]
            p_first = tcp_position(arm, g[0])
            from_steps: dict[int, float] = {}
            for (a, step), (joints, points) in opened.items():
                if a is arm and step != option.step:
                    tcp = run_time(points, p_first, True, True, model)
                    t = np.maximum(joint_time(arm, joints, q_first, model), tcp)
                    from_steps[step] = float(t.min())
            mine.append(replace(option, bound=replace(b, from_steps=from_steps)))
        out.append(mine)
    return out


def bound_options(
    step: MotionStep,
    cands: Sequence[Candidate],
    layout: Workcell,
    tcp_position,
    model: BoundModel,
) -> list[tuple[Option, Candidate]]:
    """Every candidate of a step (each arm, stock slot, grasp and IK solution the planner
    built, planned or not, valid or not) as an option with its own physical bounds
    (:func:`option_bound`): the bound then holds for any execution of the step through the
    rest configurations of any of them (docs/motion.md, "Lower bound")."""
    cells = sorted(cells_touched(step.motion))
    out = []
    for cand in cands:
        bound = option_bound(cand, layout, tcp_position, cells, model)
        windows = {c: (0.0, 0.0) for c in cells}  # the cells it touches (the bound's keys)
        key = f"{option_key(cand.arms, cand.slot)}: {cand.name}"
        option = Option(step.index, key, cand.arms, cand.lower_bound, windows, cand.slot, bound)
        out.append((option, cand))
    return out

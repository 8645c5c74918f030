"""Motion primitives: a task step becomes candidate op sequences, with every IK solved.

Single-arm steps (pick_place, move, move_top): home -> above the source -> down -> close ->
up -> (taught via-points) -> above the target -> down -> open -> up -> home.  The grasped
block is the bottom of the moved parts; the parts on it ride along.

The dual-arm ``switch`` of the two top parts (lower, upper) of one stack: arm A lifts the
upper part and holds it aside (``hold_offset`` towards its own side, ``hold_height`` above
the stack), arm B lifts the lower part and holds it aside on its side, A puts its part down
where the lower one stood and goes home, B puts its part on top and goes home.  Each op
moves one arm; the other arm (with what it holds) is an obstacle where it stands.

Candidates differ by arm, stock slot, grasp yaws at both ends and taught via-points - every
combination whose poses have collision-free IK, none left out; all IK is solved here, so
the lower bound of each candidate is known before any optimisation (the search over them is
branch and bound, foon_drake.motion.evaluate).  A
candidate that cannot be built (no collision-free IK) is reported as :class:`Infeasible`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from foon_drake.foon.model import Action
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.ops import Carry, Op, OpBuilder, PickedFrom, WorldSpec
from foon_drake.motion.situation import SceneCache, WorldState
from foon_drake.motion.steps import MotionStep
from foon_drake.motion.taught import TaughtVia
from foon_drake.workcell.grasps import cell_grasps, slot_grasps, tcp_rotation_top_down
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, Arm, finger_limits
from foon_drake.workcell.reach import solve_tcp_ik
from foon_drake.workcell.scene import (
    MIN_GRIP_DEPTH,
    cell_block_name,
    grasp_depth,
    held_block_name,
)


@dataclass(frozen=True, eq=False)
class Candidate:
    """One way of executing a step: its ops (all IK solved), grasps and lower bound."""

    name: str
    arms: tuple[Arm, ...]  # the arms it moves
    ops: tuple[Op, ...]
    carries: tuple[Carry, ...]
    q_start: np.ndarray
    lower_bound: float
    after: WorldState  # the world when it is done
    slot: int | None = None  # the stock slot it takes from
    taught: str | None = None  # the taught via-points it passes through


@dataclass(frozen=True)
class Infeasible:
    """A candidate that could not be built (no collision-free IK for one of its poses)."""

    name: str
    arms: tuple[Arm, ...]
    failure: Failure


class Unreachable(Exception):
    """A pose of a candidate has no collision-free IK (the message says which)."""


def arms_label(arms: Sequence[Arm]) -> str:
    """``right`` / ``left`` for one arm, ``both`` for two (TIMED.json's ``arm``)."""
    return arms[0].word if len(arms) == 1 else "both"


class IkSolver:
    """IK on cached planning scenes, seeded from where the arm is."""

    def __init__(self, layout: Workcell, cache: SceneCache, config: MotionConfig):
        self.layout, self.cache, self.config = layout, cache, config
        self.calls = 0

    def solve(
        self, world: WorldSpec, arm: Arm, x: RigidTransform, q: np.ndarray, seeds=()
    ) -> np.ndarray | None:
        self.calls += 1
        w = self.cache.get(world.obstacles, world.held)
        idx = w.scene.arm_position_indices(arm)
        res = solve_tcp_ik(
            w.scene,
            arm,
            x,
            q_fixed=q,
            seeds=[q[idx], *seeds],
            min_distance=self.layout.clearance.ik,
            random_seeds=self.config.candidates.ik_random_seeds,
            context=w.context,
        )
        return res.q if res.success else None

    def grasp_configurations(
        self, world: WorldSpec, arm: Arm, grasps: Sequence, q: np.ndarray
    ) -> Iterator[tuple]:
        """(grasp, q_pre, q_grasp) for every grasp whose pre-grasp pose and, seeded from it,
        grasp pose have collision-free IK in ``world``, in the grasps' order."""
        for g in grasps:
            q_pre = self.solve(world, arm, g.X_WPre, q)
            if q_pre is None:
                continue
            q_grasp = self.solve(world, arm, g.X_WTcp, q_pre)
            if q_grasp is not None:
                yield g, q_pre, q_grasp

    def first_grasp(self, world: WorldSpec, arm: Arm, grasps: Sequence, q: np.ndarray, why: str):
        """The first reachable grasp, or :class:`Unreachable` with ``why``."""
        found = next(self.grasp_configurations(world, arm, grasps, q), None)
        if found is None:
            raise Unreachable(why)
        return found

    def pose(self, world: WorldSpec, arm: Arm, x: RigidTransform, q: np.ndarray, why: str):
        q_out = self.solve(world, arm, x, q)
        if q_out is None:
            raise Unreachable(why)
        return q_out


def _support(cell: str | None, level: int, below: Sequence[str]) -> str:
    """The body a block at ``level`` of ``cell`` stands on."""
    if cell is None or level <= 1:
        return "workbench"
    return cell_block_name(cell, level - 1, below[level - 2])


# --------------------------------------------------------------------------------------------
# Single-arm transfer (pick_place, move, move_top).


@dataclass(frozen=True)
class _Source:
    slot: int | None
    cell: str | None
    level: int
    below: tuple[str, ...]  # what stands under the grasped block

    @property
    def where(self) -> str:
        return f"slot {self.slot}" if self.slot is not None else f"{self.cell} level {self.level}"

    @property
    def picked_from(self) -> PickedFrom:
        if self.slot is not None:
            return PickedFrom(slot=self.slot)
        return PickedFrom(cell=self.cell, level=self.level)


def _sources(step: MotionStep, state: WorldState) -> list[_Source]:
    """Every place the moved parts can be taken from: each stock slot still holding the
    part type (by either arm: IK decides), or the cell's stack."""
    grasped = step.parts[0]
    if step.source == "stock":
        return [_Source(s, None, 1, ()) for s, p in sorted(state.stock.items()) if p == grasped]
    stack = state.cells.get(step.source, [])
    level = len(stack) - len(step.parts) + 1
    return [_Source(None, step.source, level, tuple(stack[: level - 1]))]


def transfer_candidates(
    step: MotionStep,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    taught: Sequence[TaughtVia] = (),
    arms: Sequence[Arm] = ARMS,
) -> tuple[list[Candidate], list[Infeasible]]:
    """Candidates for moving ``step.parts`` from a slot or cell onto ``step.target``."""
    cands: list[Candidate] = []
    bad: list[Infeasible] = []
    for arm in arms:
        for src in _sources(step, state):
            name = f"{arm.word} arm, {src.where}"
            try:
                cands += _transfers_from(step, state, layout, ik, taught, arm, src, name, bad)
            except Unreachable as exc:
                bad.append(Infeasible(name, (arm,), Failure(FailureKind.UNREACHABLE, str(exc))))
    cands.sort(key=lambda c: c.lower_bound)
    return cands, bad


def _transfers_from(
    step: MotionStep,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    taught: Sequence[TaughtVia],
    arm: Arm,
    src: _Source,
    name0: str,
    bad: list[Infeasible],
) -> list[Candidate]:
    """Every candidate of one arm from one source: grasp yaws x placement yaws x vias
    (a taught Cartesian path without IK for some pick is added to ``bad``)."""
    parts = list(step.parts)
    grasped, riders = parts[0], parts[1:]
    q0 = state.q
    dst_below = list(state.cells.get(step.target, []))
    dst_level = len(dst_below) + 1
    depth = grasp_depth(layout, grasped, riders)
    if depth < MIN_GRIP_DEPTH:
        above = sum(layout.part_type(r).size[2] for r in riders)
        raise Unreachable(
            f"unreachable: the fingers cannot grasp {grasped} under the {len(riders)} part(s) "
            f"on it ({above * 1000:.0f} mm high): the gripper housing would be inside them "
            f"(grip depth {depth * 1000:.0f} mm < {MIN_GRIP_DEPTH * 1000:.0f} mm)"
        )
    grasps = (
        slot_grasps(layout, src.slot)
        if src.slot is not None
        else cell_grasps(layout, src.cell, src.level, grasped, list(src.below), riders)
    )
    w0 = WorldSpec(tuple(state.blocks(layout)))
    picks = list(ik.grasp_configurations(w0, arm, grasps, q0))
    if not picks:
        raise Unreachable(f"unreachable: no collision-free grasp of {grasped} at {src.where}")
    removed = tuple(
        state.blocks(layout, without_slot=src.slot)
        if src.slot is not None
        else state.blocks(layout, without_cell=(src.cell, src.level))
    )
    w_held = WorldSpec(removed, {arm: parts})
    targets = cell_grasps(layout, step.target, dst_level, grasped, dst_below, riders)
    places = list(ik.grasp_configurations(WorldSpec(removed), arm, targets, q0))
    if not places:
        raise Unreachable(
            f"unreachable: no collision-free placement at {step.target} level {dst_level}"
        )
    after = state.copy()
    if src.slot is not None:
        after.stock.pop(src.slot)
    else:
        after.cells[src.cell] = after.cells[src.cell][: src.level - 1]
        if not after.cells[src.cell]:
            after.cells.pop(src.cell)
    after.cells.setdefault(step.target, []).extend(parts)
    w_after = WorldSpec(tuple(after.blocks(layout)))
    held = held_block_name(arm, 0, grasped)
    pick_touch = frozenset({held, _support(src.cell, src.level, src.below)})
    place_touch = frozenset({held, _support(step.target, dst_level, dst_below)})
    carry = len(parts) > 1
    lim = arm_motion_limits(arm)
    vias = [None] + [
        t
        for t in taught
        if (t.cartesian or t.arm == arm) and t.applies(step.action, grasped, step.target)
    ]
    out = []
    for gp, qa, qg in picks:
        yaw_a = round(math.degrees(gp.relative_yaw))
        via_qs = {}  # taught via -> the arm's configurations at its points, for this grasp
        for via in vias[1:]:
            if not via.cartesian:
                qv = qa.copy()
                qv[lim.indices] = via.q
                via_qs[via.name] = [qv]
                continue
            path = _taught_path_configurations(
                layout, ik, w_held, arm, gp, qa, grasped, riders, via
            )
            if path is None:
                bad.append(
                    Infeasible(
                        f"{name0}, yaw {yaw_a}, via {via.name}",
                        (arm,),
                        Failure(
                            FailureKind.UNREACHABLE,
                            f"unreachable: no collision-free IK along the taught path {via.name}",
                        ),
                    )
                )
                continue
            via_qs[via.name] = path
        for gd, qb, qp in places:
            for via in vias:
                if via is not None and via.name not in via_qs:
                    continue
                ops = OpBuilder(layout, finger_limits())
                ops.pick(arm, qa, qg, w0, w_held, parts, src.picked_from, pick_touch)
                if via is not None:
                    qs = via_qs[via.name]
                    for k, qv in enumerate(qs):
                        label = f"via {via.name}" + (f" {k + 1}/{len(qs)}" if len(qs) > 1 else "")
                        ops.free(arm, qv, w_held, label, carry=carry)
                ops.free(arm, qb, w_held, "transfer", carry=carry)
                ops.place(arm, qb, qp, w_held, w_after, step.target, dst_level, place_touch)
                ops.free(arm, q0.copy(), w_after, "return")
                yaw_b = round(math.degrees(gd.relative_yaw))
                name = f"{name0}, yaw {yaw_a}/{yaw_b}" + (f", via {via.name}" if via else "")
                out.append(
                    Candidate(
                        name=name,
                        arms=(arm,),
                        ops=tuple(ops.ops),
                        carries=tuple(ops.carries),
                        q_start=q0.copy(),
                        lower_bound=ops.lower_bound(q0),
                        after=after,
                        slot=src.slot,
                        taught=via.name if via is not None else None,
                    )
                )
    return out


def _taught_path_configurations(
    layout: Workcell,
    ik: IkSolver,
    world: WorldSpec,
    arm: Arm,
    grasp,
    q_start: np.ndarray,
    grasped: str,
    riders: Sequence[str],
    via: TaughtVia,
) -> list[np.ndarray] | None:
    """Joint configurations that carry the grasped part's centre through ``via.points``,
    the gripper top-down at the grasp's yaw (None if a point has no collision-free IK)."""
    h = layout.part_type(grasped).size[2]
    below_centre = h / 2 - grasp_depth(layout, grasped, riders)  # TCP above the centre
    rotation = tcp_rotation_top_down(grasp.yaw)
    out, q = [], q_start
    for point in via.points:
        x = RigidTransform(rotation, np.add(point, (0.0, 0.0, below_centre)))
        q = ik.solve(world, arm, x, q)
        if q is None:
            return None
        out.append(q)
    return out


# --------------------------------------------------------------------------------------------
# Dual-arm switch.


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
    cell = step.target
    b_arm = a_arm.other
    a_word, b_word = a_arm.word, b_arm.word
    stack = list(state.cells.get(cell, []))
    lower, upper = step.parts
    n = len(stack)
    below = stack[: n - 2]
    top_z = layout.bench_top + sum(layout.part_type(p).size[2] for p in stack)
    ops = OpBuilder(layout, finger_limits())
    w0 = WorldSpec(tuple(state.blocks(layout)))
    rest_n = tuple(state.blocks(layout, without_cell=(cell, n)))
    rest_n1 = tuple(state.blocks(layout, without_cell=(cell, n - 1)))
    held_a = held_block_name(a_arm, 0, upper)
    held_b = held_block_name(b_arm, 0, lower)

    # A lifts the upper part and holds it aside
    g, qa_pre, qa_g = ik.first_grasp(
        w0,
        a_arm,
        cell_grasps(layout, cell, n, upper, stack[: n - 1]),
        state.q,
        f"unreachable: {a_word} arm cannot grasp {upper} at {cell}",
    )
    wa = WorldSpec(rest_n, {a_arm: [upper]})
    qa_hold = ik.pose(
        WorldSpec(rest_n),
        a_arm,
        _hold_pose(layout, cell, top_z, a_arm, g.yaw, config),
        qa_pre,
        f"unreachable: no hold pose for the {a_word} arm",
    )
    touch = frozenset({held_a, cell_block_name(cell, n - 1, lower)})
    ops.pick(a_arm, qa_pre, qa_g, w0, wa, [upper], PickedFrom(cell=cell, level=n), touch)
    ops.free(a_arm, qa_hold, wa, "hold aside")

    # B lifts the lower part and holds it aside
    wb_ik = WorldSpec(rest_n, {a_arm: [upper]})
    g2, qb_pre, qb_g = ik.first_grasp(
        wb_ik,
        b_arm,
        cell_grasps(layout, cell, n - 1, lower, below),
        qa_hold,
        f"unreachable: {b_word} arm cannot grasp {lower} at {cell}",
    )
    wab = WorldSpec(rest_n1, {a_arm: [upper], b_arm: [lower]})
    qb_hold = ik.pose(
        WorldSpec(rest_n1, {a_arm: [upper]}),
        b_arm,
        _hold_pose(layout, cell, top_z, b_arm, g2.yaw, config),
        qb_pre,
        f"unreachable: no hold pose for the {b_word} arm",
    )
    touch = frozenset({held_b, _support(cell, n - 1, below)})
    ops.pick(b_arm, qb_pre, qb_g, wb_ik, wab, [lower], PickedFrom(cell=cell, level=n - 1), touch)
    ops.free(b_arm, qb_hold, wab, "hold aside")

    # A puts the upper part where the lower one stood, and goes home
    _, qa2_pre, qa2_p = ik.first_grasp(
        WorldSpec(rest_n1, {b_arm: [lower]}),
        a_arm,
        cell_grasps(layout, cell, n - 1, upper, below),
        qb_hold,
        f"unreachable: {a_word} arm cannot put {upper} at {cell} level {n - 1}",
    )
    mid = state.copy()
    mid.cells[cell] = [*below, upper]
    w_mid = WorldSpec(tuple(mid.blocks(layout)), {b_arm: [lower]})
    ops.free(a_arm, qa2_pre, wab, "to the stack")
    touch = frozenset({held_a, _support(cell, n - 1, below)})
    ops.place(a_arm, qa2_pre, qa2_p, wab, w_mid, cell, n - 1, touch)
    b_idx = arm_motion_limits(b_arm).indices
    q_a_home = state.q.copy()
    q_a_home[b_idx] = qb_hold[b_idx]
    ops.free(a_arm, q_a_home, w_mid, "return")

    # B puts the lower part on top, and goes home
    _, qb2_pre, qb2_p = ik.first_grasp(
        WorldSpec(tuple(mid.blocks(layout))),
        b_arm,
        cell_grasps(layout, cell, n, lower, [*below, upper]),
        q_a_home,
        f"unreachable: {b_word} arm cannot put {lower} on top",
    )
    end = mid.copy()
    end.cells[cell] = [*below, upper, lower]
    w_end = WorldSpec(tuple(end.blocks(layout)))
    ops.free(b_arm, qb2_pre, w_mid, "to the stack")
    touch = frozenset({held_b, cell_block_name(cell, n - 1, upper)})
    ops.place(b_arm, qb2_pre, qb2_p, w_mid, w_end, cell, n, touch)
    ops.free(b_arm, state.q.copy(), w_end, "return")
    return Candidate(
        name=name,
        arms=ARMS,
        ops=tuple(ops.ops),
        carries=tuple(ops.carries),
        q_start=state.q.copy(),
        lower_bound=ops.lower_bound(state.q),
        after=end,
    )


def step_candidates(
    step: MotionStep,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    taught: Sequence[TaughtVia] = (),
) -> tuple[list[Candidate], list[Infeasible]]:
    """Every candidate of ``step`` in ``state`` (sorted by lower bound) and the ones that
    could not be built."""
    if step.action is Action.SWITCH:
        return switch_candidates(step, state, layout, ik, config)
    return transfer_candidates(step, state, layout, ik, config, taught)

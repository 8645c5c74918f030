"""Single-arm transfers (pick_place, move, move_top): home -> above the source -> down ->
close -> up -> (taught via-points) -> above the target -> down -> open -> up -> home, for
every stock slot, arm, grasp yaw at both ends and taught via that has collision-free IK.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.workcell.blocks import MIN_GRIP_DEPTH, grasp_depth, held_block_name
from foon_drake.workcell.grasps import cell_grasps, slot_grasps, tcp_rotation_top_down
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, Arm, finger_limits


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
    _check_grip_depth(layout, grasped, riders)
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
    targets = cell_grasps(layout, step.target, dst_level, grasped, dst_below, riders)
    places = list(ik.grasp_configurations(WorldSpec(removed), arm, targets, q0))
    if not places:
        raise Unreachable(
            f"unreachable: no collision-free placement at {step.target} level {dst_level}"
        )
    after = _after_transfer(state, src, step.target, parts)
    held = held_block_name(arm, 0, grasped)
    move = _Transfer(
        arm=arm,
        parts=parts,
        src=src,
        target=step.target,
        level=dst_level,
        q0=q0,
        w0=w0,
        w_held=WorldSpec(removed, {arm: parts}),
        w_after=WorldSpec(tuple(after.blocks(layout))),
        after=after,
        pick_touch=frozenset({held, support_body(src.cell, src.level, src.below)}),
        place_touch=frozenset({held, support_body(step.target, dst_level, dst_below)}),
    )
    vias = [None] + [
        t
        for t in taught
        if (t.cartesian or t.arm == arm) and t.applies(step.action, grasped, step.target)
    ]
    out = []
    for gp, qa, qg in picks:
        yaw_a = round(math.degrees(gp.relative_yaw))
        via_qs = _via_configurations(
            layout, ik, move, gp, qa, vias[1:], f"{name0}, yaw {yaw_a}", bad
        )
        for gd, qb, qp in places:
            for via in vias:
                if via is not None and via.name not in via_qs:
                    continue
                yaw_b = round(math.degrees(gd.relative_yaw))
                name = f"{name0}, yaw {yaw_a}/{yaw_b}" + (f", via {via.name}" if via else "")
                qs = via_qs[via.name] if via is not None else []
                out.append(_transfer_candidate(layout, move, name, qa, qg, qb, qp, via, qs))
    return out


def _check_grip_depth(layout: Workcell, grasped: str, riders: Sequence[str]) -> None:
    """Unreachable when the parts riding on the grasped one leave the fingers too little of it."""
    depth = grasp_depth(layout, grasped, riders)
    if depth < MIN_GRIP_DEPTH:
        above = sum(layout.part_type(r).size[2] for r in riders)
        raise Unreachable(
            f"unreachable: the fingers cannot grasp {grasped} under the {len(riders)} part(s) "
            f"on it ({above * 1000:.0f} mm high): the gripper housing would be inside them "
            f"(grip depth {depth * 1000:.0f} mm < {MIN_GRIP_DEPTH * 1000:.0f} mm)"
        )


def _after_transfer(state: WorldState, src: _Source, target: str, parts: list[str]) -> WorldState:
    """The world after ``parts`` went from ``src`` onto the stack at ``target``."""
    after = state.copy()
    if src.slot is not None:
        after.stock.pop(src.slot)
    else:
        after.cells[src.cell] = after.cells[src.cell][: src.level - 1]
        if not after.cells[src.cell]:
            after.cells.pop(src.cell)
    after.cells.setdefault(target, []).extend(parts)
    return after


@dataclass(frozen=True)
class _Transfer:
    """One arm taking ``parts`` from ``src`` to ``target``: the worlds of its ops."""

    arm: Arm
    parts: list[str]
    src: _Source
    target: str
    level: int
    q0: np.ndarray
    w0: WorldSpec  # before the pick
    w_held: WorldSpec  # carrying
    w_after: WorldSpec  # after the place
    after: WorldState
    pick_touch: frozenset[str]  # bodies the pick touches by design
    place_touch: frozenset[str]


def _via_configurations(
    layout: Workcell,
    ik: IkSolver,
    move: _Transfer,
    gp,
    qa: np.ndarray,
    vias: Sequence[TaughtVia],
    name: str,
    bad: list[Infeasible],
) -> dict[str, list[np.ndarray]]:
    """Taught via -> the arm's configurations at its points, for this grasp (a Cartesian
    path without collision-free IK is added to ``bad`` and left out)."""
    lim = arm_motion_limits(move.arm)
    grasped, riders = move.parts[0], move.parts[1:]
    via_qs = {}
    for via in vias:
        if not via.cartesian:
            qv = qa.copy()
            qv[lim.indices] = via.q
            via_qs[via.name] = [qv]
            continue
        path = _taught_path_configurations(
            layout, ik, move.w_held, move.arm, gp, qa, grasped, riders, via
        )
        if path is None:
            bad.append(
                Infeasible(
                    f"{name}, via {via.name}",
                    (move.arm,),
                    Failure(
                        FailureKind.UNREACHABLE,
                        f"unreachable: no collision-free IK along the taught path {via.name}",
                    ),
                )
            )
            continue
        via_qs[via.name] = path
    return via_qs


def _transfer_candidate(
    layout: Workcell, move: _Transfer, name: str, qa, qg, qb, qp, via, via_qs
) -> Candidate:
    """pick (approach ``qa``, grasp ``qg``), the via's points, transfer to ``qb``, place at
    ``qp``, return home."""
    arm, carry = move.arm, len(move.parts) > 1
    ops = OpBuilder(layout, finger_limits())
    ops.pick(arm, qa, qg, move.w0, move.w_held, move.parts, move.src.picked_from, move.pick_touch)
    for k, qv in enumerate(via_qs):
        label = f"via {via.name}" + (f" {k + 1}/{len(via_qs)}" if len(via_qs) > 1 else "")
        ops.free(arm, qv, move.w_held, label, carry=carry)
    ops.free(arm, qb, move.w_held, "transfer", carry=carry)
    ops.place(arm, qb, qp, move.w_held, move.w_after, move.target, move.level, move.place_touch)
    ops.free(arm, move.q0.copy(), move.w_after, "return")
    return Candidate(
        name=name,
        arms=(arm,),
        ops=tuple(ops.ops),
        carries=tuple(ops.carries),
        q_start=move.q0.copy(),
        lower_bound=ops.lower_bound(move.q0),
        after=move.after,
        slot=move.src.slot,
        taught=via.name if via is not None else None,
    )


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

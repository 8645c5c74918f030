"""Motion primitives: a task step becomes candidate sequences of segments ("ops") with IK.

Every op is one rest-to-rest motion of one arm, planned in the situation it happens in:

* ``free``: collision-checked trajectory optimisation between two joint configurations;
* ``line``: the short vertical approach / lift (60 mm) as the joint-space line between the IK
  solutions above and at the block (checked densely like every segment);
* ``grip``: the fingers close on or open from a block at the gripper's own speed.

Single-arm steps (pick_place, move, move_top): home -> above the source -> down -> close ->
up -> (taught via-points) -> above the target -> down -> open -> up -> home.  The grasped
block is the bottom of the moved parts; the parts on it ride along.

The dual-arm ``switch`` of the two top parts (lower, upper) of one stack: arm A lifts the
upper part and holds it aside (``hold_offset`` towards its own side, ``hold_height`` above
the stack), arm B lifts the lower part and holds it aside on its side, A puts its part down
where the lower one stood and goes home, B puts its part on top and goes home.  Each segment
moves one arm; the other arm (with what it holds) is an obstacle where it stands.

Candidates differ by arm, stock slot, grasp yaws at both ends and taught via-points; all IK
is solved here, so the lower bound of each candidate is known before any optimisation.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from foon_drake.motion.bounds import segment_lower_bound
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.segments import grip_duration
from foon_drake.motion.situation import SceneCache, WorldState, cell_block_name
from foon_drake.workcell.grasps import cell_grasps, slot_grasps, tcp_rotation_top_down
from foon_drake.workcell.layout import ARMS, Workcell
from foon_drake.workcell.model import FINGER_STROKE, arm_limits
from foon_drake.workcell.reach import solve_tcp_ik
from foon_drake.workcell.scene import MIN_GRIP_DEPTH, grasp_depth

ARM_NAMES = {"r": "right", "l": "left"}


@dataclass
class WorldSpec:
    """What stands and what is held while an op runs."""

    obstacles: tuple = ()  # PlacedBlock
    held: dict = field(default_factory=dict)  # arm -> parts, bottom first


@dataclass
class Op:
    arm: str
    kind: str  # free | line | grip
    q_end: np.ndarray
    world: WorldSpec
    label: str
    allowed: frozenset = frozenset()  # frozenset({body_a, body_b}) pairs that may touch
    finger_from: float = 0.0
    finger_to: float = 0.0
    carry: bool = False  # loose parts ride on the grasped one: friction limit


@dataclass
class GraspEvent:
    """For the simulator: who grasps what, from where to where (op indices -> times later)."""

    arm: str
    parts: list[str]
    source: dict  # {"from_slot": 3} or {"from_cell": "G5", "level": 2}
    to_cell: str
    to_level: int
    close_op: int
    open_op: int


@dataclass
class Candidate:
    """One way of executing a step: its ops (all IK solved) and its lower bound."""

    name: str
    arm: str  # r | l | both
    ops: list[Op]
    q_start: np.ndarray
    lower_bound: float
    grasps: list[GraspEvent]
    slot: int | None = None
    info: dict = field(default_factory=dict)


@dataclass
class Infeasible:
    """A candidate that failed before optimisation (no IK)."""

    name: str
    arm: str
    reason: str


@dataclass(frozen=True)
class TaughtVia:
    """A taught joint configuration (plans/taught/*.yaml) that a transfer may pass through."""

    name: str
    arm: str
    q: tuple[float, ...]  # 7 joints, URDF order, rad
    action: str | None = None
    part: str | None = None
    to: str | None = None

    def applies(self, action: str, part: str, to: str) -> bool:
        return (
            (self.action is None or self.action == action)
            and (self.part is None or self.part == part)
            and (self.to is None or self.to == to)
        )


def _open(layout: Workcell) -> float:
    return layout.robot.home_finger_opening


def _closed(layout: Workcell, part: str) -> float:
    return layout.part_type(part).size[0] / 2


def _pick_ops(
    layout: Workcell,
    arm: str,
    q_pre: np.ndarray,
    q_grasp: np.ndarray,
    world: WorldSpec,
    world_held: WorldSpec,
    part: str,
    touching: frozenset[str],
    carry: bool = False,
) -> list[Op]:
    """Approach above, descend, close on ``part``, lift (``touching``: the held block and its
    support, in contact as the lift starts): the first half of every manipulation."""
    return [
        Op(arm, "free", q_pre, world, "approach"),
        Op(arm, "line", q_grasp, world, "descend"),
        Op(
            arm,
            "grip",
            q_grasp,
            world,
            "close",
            finger_from=_open(layout),
            finger_to=_closed(layout, part),
        ),
        Op(arm, "line", q_pre, world_held, "lift", frozenset({touching}), carry=carry),
    ]


def _place_ops(
    layout: Workcell,
    arm: str,
    q_pre: np.ndarray,
    q_place: np.ndarray,
    world_held: WorldSpec,
    world_after: WorldSpec,
    part: str,
    touching: frozenset[str],
    carry: bool = False,
) -> list[Op]:
    """Put down (``touching``: the held block and where it lands), open, retreat: the
    second half of every manipulation."""
    return [
        Op(arm, "line", q_place, world_held, "put down", frozenset({touching}), carry=carry),
        Op(
            arm,
            "grip",
            q_place,
            world_after,
            "open",
            finger_from=_closed(layout, part),
            finger_to=_open(layout),
        ),
        Op(arm, "line", q_pre, world_after, "retreat"),
    ]


def held_name(arm: str, index: int, part: str) -> str:
    return f"held_{arm}_{index + 1}_{part}"


def _support(cell: str | None, level: int, below: Sequence[str]) -> str:
    if cell is None or level <= 1:
        return "workbench"
    return cell_block_name(cell, level - 1, below[level - 2])


class IkSolver:
    """IK on cached planning scenes, seeded from where the arm is."""

    def __init__(self, layout: Workcell, cache: SceneCache, config: MotionConfig):
        self.layout, self.cache, self.config = layout, cache, config
        self.calls = 0

    def solve(
        self, world: WorldSpec, arm: str, x: RigidTransform, q: np.ndarray, seeds=()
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
            min_distance=self.config.candidates.ik_min_distance,
            random_seeds=self.config.candidates.ik_random_seeds,
            context=w.context,
        )
        return res.q if res.success else None

    def grasp_configurations(
        self, world: WorldSpec, arm: str, grasps: Sequence, q: np.ndarray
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


def _limits(arm: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lim = arm_limits(arm)
    off = 0 if arm == "r" else 7
    return lim["v_upper"], lim["a_upper"], np.arange(off, off + 7)


def lower_bound(ops: Sequence[Op], q_start: np.ndarray, layout: Workcell) -> float:
    """Sum over the ops of their bang-bang bounds (grips: their exact duration)."""
    total, q = 0.0, q_start
    for op in ops:
        if op.kind == "grip":
            total += grip_duration(abs(op.finger_to - op.finger_from), FINGER_V, FINGER_A)
            continue
        v, a, idx = _limits(op.arm)
        total += segment_lower_bound(q[idx], op.q_end[idx], v, a)
        q = op.q_end
    return total


FINGER_V = 0.025  # m/s, ABB gripper speed (models/yumi/limits.yaml)
FINGER_A = 0.5


def _finger_limits() -> None:
    global FINGER_V, FINGER_A
    from foon_drake.workcell.model import _limits as raw

    j = raw()["joints"]["gripper_r_joint"]
    FINGER_V, FINGER_A = float(j["velocity"]), float(j["acceleration"])


_finger_limits()


@dataclass
class StepSpec:
    """A step of the task plan, normalised."""

    index: int
    action: str
    parts: list[str]  # what moves, bottom first (switch: lower, upper)
    source: str  # "stock" or a cell
    target: str  # a cell (switch: the cell)
    before: dict[str, list[str]]
    after: dict[str, list[str]]


# --------------------------------------------------------------------------------------------
# Single-arm transfer (pick_place, move, move_top).


def transfer_candidates(
    step: StepSpec,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    taught: Sequence[TaughtVia] = (),
    arms: Sequence[str] = ARMS,
) -> tuple[list[Candidate], list[Infeasible]]:
    """Candidates for moving ``step.parts`` from a slot or cell onto ``step.target``."""
    parts = step.parts
    grasped = parts[0]
    q0 = state.q
    dst_below = list(state.cells.get(step.target, []))
    dst_level = len(dst_below) + 1
    if step.source == "stock":
        sources = [(s, None, 1, []) for s, p in sorted(state.stock.items()) if p == grasped]
    else:
        stack = list(state.cells.get(step.source, []))
        level = len(stack) - len(parts) + 1
        sources = [(None, step.source, level, stack[: level - 1])]
    w0 = WorldSpec(tuple(state.blocks(layout)))
    after = state.copy()
    cands: list[Candidate] = []
    bad: list[Infeasible] = []
    n_yaw = config.candidates.grasp_yaws
    for arm in arms:
        for slot, cell, level, below in sources:
            if slot is not None and layout.slot(slot).arm != arm:
                continue  # the workcell file assigns every stock slot to the nearer arm
            where = f"slot {slot}" if slot is not None else f"{cell} level {level}"
            name0 = f"{ARM_NAMES[arm]} arm, {where}"
            riders = parts[1:]
            depth = grasp_depth(layout, grasped, riders)
            if depth < MIN_GRIP_DEPTH:
                above = sum(layout.part_type(r).size[2] for r in riders)
                bad.append(
                    Infeasible(
                        name0,
                        arm,
                        f"unreachable: the fingers cannot grasp {grasped} under the "
                        f"{len(riders)} part(s) on it ({above * 1000:.0f} mm high): the "
                        f"gripper housing would be inside them (grip depth "
                        f"{depth * 1000:.0f} mm < {MIN_GRIP_DEPTH * 1000:.0f} mm)",
                    )
                )
                continue
            grasps = (
                slot_grasps(layout, slot)
                if slot is not None
                else cell_grasps(layout, cell, level, grasped, below, riders)
            )
            picks = list(ik.grasp_configurations(w0, arm, grasps, q0))
            if not picks:
                bad.append(
                    Infeasible(
                        name0, arm, f"unreachable: no collision-free grasp of {grasped} at {where}"
                    )
                )
                continue
            removed = (
                state.blocks(layout, without_slot=slot)
                if slot is not None
                else state.blocks(layout, without_cell=(cell, level))
            )
            w_ik_place = WorldSpec(tuple(removed))
            w_held = WorldSpec(tuple(removed), {arm: list(parts)})
            targets = cell_grasps(layout, step.target, dst_level, grasped, dst_below, riders)
            places = list(ik.grasp_configurations(w_ik_place, arm, targets, q0))
            if not places:
                bad.append(
                    Infeasible(
                        name0,
                        arm,
                        "unreachable: no collision-free placement at "
                        f"{step.target} level {dst_level}",
                    )
                )
                continue
            # world after the step
            after = state.copy()
            if slot is not None:
                after.stock.pop(slot)
            else:
                after.cells[cell] = after.cells[cell][: level - 1]
                if not after.cells[cell]:
                    after.cells.pop(cell)
            after.cells.setdefault(step.target, []).extend(parts)
            w_after = WorldSpec(tuple(after.blocks(layout)))
            src_support = _support(cell, level, below)
            dst_support = _support(step.target, dst_level, dst_below)
            hb = held_name(arm, 0, grasped)
            carry = len(parts) > 1
            vias = [None] + [
                t for t in taught if t.arm == arm and t.applies(step.action, grasped, step.target)
            ]
            for gp, qa, qg in picks:
                for gd, qb, qp in places:
                    for via in vias:
                        ops = _pick_ops(
                            layout,
                            arm,
                            qa,
                            qg,
                            w0,
                            w_held,
                            grasped,
                            frozenset({hb, src_support}),
                            carry,
                        )
                        if via is not None:
                            qv = qa.copy()
                            qv[_limits(arm)[2]] = via.q
                            ops.append(Op(arm, "free", qv, w_held, f"via {via.name}", carry=carry))
                        ops.append(Op(arm, "free", qb, w_held, "transfer", carry=carry))
                        ops += _place_ops(
                            layout,
                            arm,
                            qb,
                            qp,
                            w_held,
                            w_after,
                            grasped,
                            frozenset({hb, dst_support}),
                            carry,
                        )
                        ops.append(Op(arm, "free", q0.copy(), w_after, "return"))
                        src = (
                            {"from_slot": slot}
                            if slot is not None
                            else {"from_cell": cell, "level": level}
                        )
                        event = GraspEvent(
                            arm, list(parts), src, step.target, dst_level, 2, len(ops) - 3
                        )
                        yaw_a = round(math.degrees(gp.relative_yaw))
                        yaw_b = round(math.degrees(gd.relative_yaw))
                        name = f"{name0}, yaw {yaw_a}/{yaw_b}" + (
                            f", via {via.name}" if via else ""
                        )
                        cands.append(
                            Candidate(
                                name,
                                arm,
                                ops,
                                q0.copy(),
                                lower_bound(ops, q0, layout),
                                [event],
                                slot,
                                {"after": after},
                            )
                        )
    cands.sort(key=lambda c: c.lower_bound)
    # keep the best yaw pairs per (arm, slot): at most n_yaw^2 (by lower bound)
    kept, per = [], {}
    for c in cands:
        k = (c.arm, c.slot)
        if per.get(k, 0) < n_yaw * n_yaw:
            kept.append(c)
            per[k] = per.get(k, 0) + 1
    return kept[: config.candidates.max_candidates], bad


# --------------------------------------------------------------------------------------------
# Dual-arm switch.


def _hold_pose(
    layout: Workcell, cell: str, top_z: float, arm: str, yaw: float, config
) -> RigidTransform:
    c = layout.cell(cell)
    side = -1.0 if arm == "r" else 1.0
    p = [
        c.xy[0],
        c.xy[1] + side * config.candidates.hold_offset,
        top_z + config.candidates.hold_height,
    ]
    return RigidTransform(tcp_rotation_top_down(yaw), p)


def switch_candidates(
    step: StepSpec, state: WorldState, layout: Workcell, ik: IkSolver, config: MotionConfig
) -> tuple[list[Candidate], list[Infeasible]]:
    """Candidates for swapping the two top parts of the stack in ``step.target``."""
    cell = step.target
    stack = list(state.cells.get(cell, []))
    lower, upper = step.parts
    n = len(stack)
    below = stack[: n - 2]
    cands, bad = [], []
    base = WorldState(dict(state.stock), {c: list(p) for c, p in state.cells.items()}, state.q)
    top_z = layout.bench_top + sum(layout.part_type(p).size[2] for p in stack)
    for a_arm, b_arm in (("r", "l"), ("l", "r")):
        name = f"{ARM_NAMES[a_arm]} arm lifts {upper}, {ARM_NAMES[b_arm]} arm lifts {lower}"
        q = state.q.copy()
        ops: list[Op] = []
        w0 = WorldSpec(tuple(base.blocks(layout)))
        rest_n = tuple(base.blocks(layout, without_cell=(cell, n)))
        rest_n1 = tuple(base.blocks(layout, without_cell=(cell, n - 1)))
        fail = None

        def first(world, arm, grasps, q):
            return next(ik.grasp_configurations(world, arm, grasps, q), None)

        # A lifts the upper part and holds it aside
        ga = first(w0, a_arm, cell_grasps(layout, cell, n, upper, stack[: n - 1]), q)
        if ga is None:
            bad.append(
                Infeasible(
                    name,
                    "both",
                    f"unreachable: {ARM_NAMES[a_arm]} arm cannot grasp {upper} at {cell}",
                )
            )
            continue
        g, qa_pre, qa_g = ga
        wa = WorldSpec(rest_n, {a_arm: [upper]})
        qa_hold = ik.solve(
            WorldSpec(rest_n), a_arm, _hold_pose(layout, cell, top_z, a_arm, g.yaw, config), qa_pre
        )
        if qa_hold is None:
            bad.append(
                Infeasible(
                    name, "both", f"unreachable: no hold pose for the {ARM_NAMES[a_arm]} arm"
                )
            )
            continue
        hb_a = held_name(a_arm, 0, upper)
        ops += _pick_ops(
            layout,
            a_arm,
            qa_pre,
            qa_g,
            w0,
            wa,
            upper,
            frozenset({hb_a, cell_block_name(cell, n - 1, lower)}),
        )
        ops.append(Op(a_arm, "free", qa_hold, wa, "hold aside"))
        close_a = 2
        # B lifts the lower part
        wb_ik = WorldSpec(rest_n, {a_arm: [upper]})
        gb = first(wb_ik, b_arm, cell_grasps(layout, cell, n - 1, lower, below), qa_hold)
        if gb is None:
            bad.append(
                Infeasible(
                    name,
                    "both",
                    f"unreachable: {ARM_NAMES[b_arm]} arm cannot grasp {lower} at {cell}",
                )
            )
            continue
        g2, qb_pre, qb_g = gb
        wab = WorldSpec(rest_n1, {a_arm: [upper], b_arm: [lower]})
        qb_hold = ik.solve(
            WorldSpec(rest_n1, {a_arm: [upper]}),
            b_arm,
            _hold_pose(layout, cell, top_z, b_arm, g2.yaw, config),
            qb_pre,
        )
        if qb_hold is None:
            bad.append(
                Infeasible(
                    name, "both", f"unreachable: no hold pose for the {ARM_NAMES[b_arm]} arm"
                )
            )
            continue
        hb_b = held_name(b_arm, 0, lower)
        close_b = len(ops) + 2
        ops += _pick_ops(
            layout,
            b_arm,
            qb_pre,
            qb_g,
            wb_ik,
            wab,
            lower,
            frozenset({hb_b, _support(cell, n - 1, below)}),
        )
        ops.append(Op(b_arm, "free", qb_hold, wab, "hold aside"))
        # A puts the upper part where the lower one stood
        wa_ik = WorldSpec(rest_n1, {b_arm: [lower]})
        pa = first(wa_ik, a_arm, cell_grasps(layout, cell, n - 1, upper, below), qb_hold)
        if pa is None:
            fail = f"unreachable: {ARM_NAMES[a_arm]} arm cannot put {upper} at {cell} level {n - 1}"
        if fail:
            bad.append(Infeasible(name, "both", fail))
            continue
        _, qa2_pre, qa2_p = pa
        mid = WorldState(dict(state.stock), {c: list(p) for c, p in state.cells.items()}, state.q)
        mid.cells[cell] = [*below, upper]
        w_mid = WorldSpec(tuple(mid.blocks(layout)), {b_arm: [lower]})
        open_a = len(ops) + 2
        ops.append(Op(a_arm, "free", qa2_pre, wab, "to the stack"))
        ops += _place_ops(
            layout,
            a_arm,
            qa2_pre,
            qa2_p,
            wab,
            w_mid,
            upper,
            frozenset({hb_a, _support(cell, n - 1, below)}),
        )
        q_a_home = state.q.copy()
        q_a_home[_limits(b_arm)[2]] = qb_hold[_limits(b_arm)[2]]
        ops.append(Op(a_arm, "free", q_a_home, w_mid, "return"))
        # B puts the lower part on top
        w_mid_ik = WorldSpec(tuple(mid.blocks(layout)))
        pb = first(w_mid_ik, b_arm, cell_grasps(layout, cell, n, lower, [*below, upper]), q_a_home)
        if pb is None:
            bad.append(
                Infeasible(
                    name, "both", f"unreachable: {ARM_NAMES[b_arm]} arm cannot put {lower} on top"
                )
            )
            continue
        _, qb2_pre, qb2_p = pb
        end = mid.copy()
        end.cells[cell] = [*below, upper, lower]
        w_end = WorldSpec(tuple(end.blocks(layout)))
        open_b = len(ops) + 2
        ops.append(Op(b_arm, "free", qb2_pre, w_mid, "to the stack"))
        ops += _place_ops(
            layout,
            b_arm,
            qb2_pre,
            qb2_p,
            w_mid,
            w_end,
            lower,
            frozenset({hb_b, cell_block_name(cell, n - 1, upper)}),
        )
        ops.append(Op(b_arm, "free", state.q.copy(), w_end, "return"))
        events = [
            GraspEvent(
                a_arm, [upper], {"from_cell": cell, "level": n}, cell, n - 1, close_a, open_a
            ),
            GraspEvent(
                b_arm, [lower], {"from_cell": cell, "level": n - 1}, cell, n, close_b, open_b
            ),
        ]
        cands.append(
            Candidate(
                name,
                "both",
                ops,
                state.q.copy(),
                lower_bound(ops, state.q, layout),
                events,
                None,
                {"after": end},
            )
        )
    cands.sort(key=lambda c: c.lower_bound)
    return cands, bad


def step_candidates(
    step: StepSpec,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    taught: Sequence[TaughtVia] = (),
) -> tuple[list[Candidate], list[Infeasible]]:
    if step.action == "switch":
        return switch_candidates(step, state, layout, ik, config)
    return transfer_candidates(step, state, layout, ik, config, taught)


def check_step_against_state(step: StepSpec, state: WorldState, layout: Workcell) -> str | None:
    """Why ``step`` cannot start in ``state`` (None if it can)."""
    for p in step.parts:
        if p not in layout.part_types:
            return f"unknown part {p!r}"
    for c in (step.target, step.source):
        if c != "stock":
            try:
                layout.cell(c)
            except KeyError:
                return f"unknown cell {c!r}"
    if step.action == "switch":
        stack = state.cells.get(step.target, [])
        if len(stack) < 2 or stack[-2:] != step.parts:
            return (
                f"switch needs {','.join(step.parts)} on top of {step.target}, which holds {stack}"
            )
        return None
    if step.source == "stock":
        if step.parts[0] not in state.stock.values():
            return f"no {step.parts[0]} left in stock"
    else:
        stack = state.cells.get(step.source, [])
        if stack[-len(step.parts) :] != step.parts:
            return f"{step.source} holds {stack}, not {','.join(step.parts)} on top"
    if len(state.cells.get(step.target, [])) + len(step.parts) > 3:
        return f"{step.target} would hold more than 3 blocks"
    return None


def parse_mapping_cells(raw: Mapping) -> dict[str, list[str]]:
    return {str(c): [str(p) for p in parts] for c, parts in raw.items()}


__all__ = [
    "FINGER_STROKE",
    "Candidate",
    "GraspEvent",
    "IkSolver",
    "Infeasible",
    "Op",
    "StepSpec",
    "TaughtVia",
    "WorldSpec",
    "step_candidates",
]

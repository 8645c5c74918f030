"""Collision-free inverse kinematics for the TCPs, and the workcell's reachability table.

:func:`solve_tcp_ik` moves one arm (the other stays where ``q_fixed`` puts it) so that its TCP
reaches a pose, within joint limits and at least ``min_distance`` from everything it could
touch.  It first solves without collision constraints (fast), checks the distance, and only if
needed solves again with Drake's ``MinimumDistanceLowerBoundConstraint``; every answer is
verified independently (pose error, limits, signed distances) before it counts as a success.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    InverseKinematics,
    MinimumDistanceLowerBoundConstraint,
)
from pydrake.solvers import SnoptSolver

from foon_drake.workcell.blocks import PlacedBlock, stack_blocks, stock_blocks
from foon_drake.workcell.grasps import Grasp, cell_grasps, slot_grasps
from foon_drake.workcell.layout import MAX_LEVEL, Workcell
from foon_drake.workcell.model import ARMS
from foon_drake.workcell.scene import Scene, build_planning_scene

# Seeds that point the TCP down over the bench (URDF joint order), tried after the caller's.
READY_SEEDS = {
    "r": [(0.5, -1.2, -1.5, 0.5, 0.0, 1.0, 0.0), (-0.3, -1.0, -2.2, 0.2, 0.4, 1.2, 0.0)],
    "l": [(-0.5, -1.2, 1.5, 0.5, 0.0, 1.0, 0.0), (0.3, -1.0, 2.2, 0.2, -0.4, 1.2, 0.0)],
}


@dataclass(frozen=True)
class IkResult:
    """An IK answer; ``q`` is the full plant position vector (both arms)."""

    success: bool
    arm: str
    q: np.ndarray
    position_error: float  # m
    angle_error: float  # rad
    min_distance: float  # m, smallest signed distance of any unfiltered pair (capped)
    message: str = ""


def _min_distance(scene: Scene, context, q: np.ndarray, cap: float) -> float:
    plant = scene.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    pairs = query.ComputeSignedDistancePairwiseClosestPoints(cap)
    return min([cap, *(p.distance for p in pairs)])


def _pose_error(scene: Scene, context, arm: str, q, x_target: RigidTransform):
    plant = scene.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q)
    x = scene.tcp_frame(arm).CalcPoseInWorld(plant_context)
    dp = float(np.linalg.norm(x.translation() - x_target.translation()))
    r = x.rotation().inverse() @ x_target.rotation()
    angle = float(r.ToAngleAxis().angle())
    return dp, angle


def solve_tcp_ik(
    scene: Scene,
    arm: str,
    x_wtcp: RigidTransform,
    *,
    q_fixed: np.ndarray | None = None,
    seeds: Iterable[Sequence[float]] = (),
    min_distance: float | None = None,
    position_tolerance: float = 5e-4,
    angle_tolerance: float = 5e-3,
    random_seeds: int = 3,
    rng_seed: int = 0,
    context=None,
) -> IkResult:
    """Collision-free joint positions that put ``arm``'s TCP at ``x_wtcp``.

    ``q_fixed`` (full position vector, default the home pose) fixes the other arm; ``seeds``
    are 7-vectors for this arm tried first, then the ready seeds and ``random_seeds`` random
    ones.  ``context`` may be a diagram context of ``scene`` to reuse.  ``min_distance``
    defaults to the workcell's IK clearance (``layout.clearance.ik``: above what the dense
    check of trajectories requires, so an accepted pose is never rejected there).
    """
    if min_distance is None:
        min_distance = scene.layout.clearance.ik
    if arm not in ARMS:
        raise ValueError(f"arm must be 'r' or 'l', not {arm!r}")
    plant = scene.plant
    context = context or scene.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q_fixed = scene.home_positions() if q_fixed is None else np.asarray(q_fixed, float)
    idx = scene.arm_position_indices(arm)
    lower, upper = plant.GetPositionLowerLimits().copy(), plant.GetPositionUpperLimits().copy()
    others = np.ones(plant.num_positions(), bool)
    others[idx] = False
    lower[others] = upper[others] = q_fixed[others]
    rng = np.random.default_rng(rng_seed)
    seed_list = [np.asarray(s, float) for s in seeds] + [np.asarray(s) for s in READY_SEEDS[arm]]
    seed_list += [rng.uniform(lower[idx], upper[idx]) for _ in range(random_seeds)]
    solver = SnoptSolver()
    best: IkResult | None = None
    for seed7 in seed_list:
        seed = q_fixed.copy()
        seed[idx] = np.clip(seed7, lower[idx], upper[idx])
        q = seed
        for with_collision in (False, True):
            ik, prog = _ik_program(
                scene, plant, plant_context, arm, x_wtcp, lower, upper, q, idx,
                position_tolerance, angle_tolerance, min_distance if with_collision else None,
            )  # fmt: skip
            result = solver.Solve(prog, q)
            q = result.GetSolution(ik.q())
            res = _verify(
                scene,
                context,
                arm,
                q,
                x_wtcp,
                min_distance,
                lower,
                upper,
                position_tolerance,
                angle_tolerance,
            )
            if res.success:
                return res
            if best is None or (res.position_error, -res.min_distance) < (
                best.position_error,
                -best.min_distance,
            ):
                best = res
            if res.position_error > 10 * position_tolerance and not with_collision:
                break  # not even the pose: the collision-constrained solve would not help
    assert best is not None
    return best


def _ik_program(
    scene, plant, plant_context, arm, x_wtcp, lower, upper, q, idx, ptol, atol, min_distance
):
    """(the IK, its program): the TCP within ``ptol`` / ``atol`` of ``x_wtcp``, the other
    arm fixed by the bounds, near ``q``, and (``min_distance`` not None) collision-free by it."""
    ik = InverseKinematics(plant, plant_context, with_joint_limits=False)
    prog = ik.get_mutable_prog()
    prog.AddBoundingBoxConstraint(lower, upper, ik.q())
    ik.AddPositionConstraint(
        scene.tcp_frame(arm),
        [0, 0, 0],
        plant.world_frame(),
        x_wtcp.translation() - ptol / math.sqrt(3),
        x_wtcp.translation() + ptol / math.sqrt(3),
    )
    ik.AddOrientationConstraint(
        scene.tcp_frame(arm), RotationMatrix(), plant.world_frame(), x_wtcp.rotation(), atol * 0.9
    )
    prog.AddQuadraticErrorCost(np.eye(len(idx)) * 1e-2, q[idx], ik.q()[idx])
    if min_distance is not None:
        prog.AddConstraint(
            MinimumDistanceLowerBoundConstraint(
                plant, min_distance, plant_context, None, min_distance + 0.01
            ),
            ik.q(),
        )
    return ik, prog  # the program lives in ``ik``: keep both


def _verify(scene, context, arm, q, x_target, min_distance, lower, upper, ptol, atol):
    dp, angle = _pose_error(scene, context, arm, q, x_target)
    dist = _min_distance(scene, context, q, max(min_distance, 1e-4) + 0.01)
    in_limits = bool(np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9))
    ok = dp <= ptol * 1.001 and angle <= atol and dist >= min_distance - 1e-4 and in_limits
    reason = (
        ""
        if ok
        else (
            "pose"
            if dp > ptol * 1.001 or angle > atol
            else "collision"
            if dist < min_distance
            else "limits"
        )
    )
    return IkResult(ok, arm, q.copy(), dp, angle, dist, reason)


# --------------------------------------------------------------------------------------------
# The reachability table.


@dataclass(frozen=True)
class ReachEntry:
    """For one target (a stock slot, or a cell at a stack level) and one arm."""

    target: str  # "slot_3" or "G5"
    level: int  # 1 for slots
    arm: str
    yaws_tried: tuple[float, ...]
    yaws_ok: tuple[float, ...]  # world yaws (rad) with a collision-free IK solution
    solutions: dict[float, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def reachable(self) -> bool:
        return bool(self.yaws_ok)


def reach_part(layout: Workcell) -> str:
    """The part type stacked in a cell when its levels are checked: the tallest (the highest
    top a level can have), the first in the file among equals (the paper's: O1)."""
    return max(layout.part_types.values(), key=lambda p: p.size[2]).name


def target_obstacles(layout: Workcell, target: str, level: int = 1) -> list[PlacedBlock]:
    """The blocks standing when ``target`` (a slot name or a cell at ``level``) is checked:
    every stock block in its slot, plus for a cell a stack of ``level`` blocks in it."""
    stock = stock_blocks(layout)
    if target.startswith("slot_"):
        return stock
    return stock + stack_blocks(layout, target, [reach_part(layout)] * level)


def target_grasps(layout: Workcell, target: str, level: int = 1) -> list[Grasp]:
    """Top-down grasps of the block in slot ``target`` or on top of the stack in a cell."""
    if target.startswith("slot_"):
        return slot_grasps(layout, int(target.removeprefix("slot_")))
    return cell_grasps(layout, target, level, reach_part(layout))


def all_targets(layout: Workcell) -> list[tuple[str, int]]:
    """Every stock slot (level 1) and every cell at levels 1 .. 3."""
    out = [(s.name, 1) for s in layout.stock]
    out += [(c.name, lvl) for c in layout.grid.cells for lvl in range(1, MAX_LEVEL + 1)]
    return out


def reachability(
    layout: Workcell,
    *,
    arms: Sequence[str] = ARMS,
    targets: Iterable[str] | None = None,
    first_only: bool = False,
    min_distance: float | None = None,
) -> list[ReachEntry]:
    """Which arm reaches which slot / cell level top-down, collision-free.

    Each target is checked in a planning scene with every stock block in its slot and, for a
    cell at level L, a stack of L blocks in that cell (the top one is the one grasped, the
    fingers open); the other arm stays at home.  ``first_only`` stops at the first yaw that
    works for a target and arm (enough to decide reachability).  ``min_distance`` defaults
    to the workcell's IK clearance, as the motion level uses it.
    """
    out: list[ReachEntry] = []
    last: dict[str, list[np.ndarray]] = {arm: [] for arm in arms}
    wanted = None if targets is None else set(targets)
    for target, level in all_targets(layout):
        if wanted is not None and target not in wanted:
            continue
        grasps = target_grasps(layout, target, level)
        scene = build_planning_scene(layout, obstacles=target_obstacles(layout, target, level))
        context = scene.diagram.CreateDefaultContext()
        for arm in arms:
            ok, sols = [], {}
            for g in grasps:
                res = _grasp_ik(scene, context, arm, g, last[arm], min_distance)
                if res.success:
                    ok.append(g.yaw)
                    sols[g.yaw] = res.q
                    last[arm] = [res.q[scene.arm_position_indices(arm)], *last[arm][:1]]
                    if first_only:
                        break
            out.append(
                ReachEntry(target, level, arm, tuple(g.yaw for g in grasps), tuple(ok), sols)
            )
    return out


def _grasp_ik(scene, context, arm, grasp: Grasp, seeds, min_distance) -> IkResult:
    return solve_tcp_ik(
        scene,
        arm,
        grasp.X_WTcp,
        seeds=seeds,
        min_distance=min_distance,
        context=context,
        random_seeds=2,
    )


def format_table(entries: Sequence[ReachEntry]) -> str:
    """A text table: one row per target and level, one column per arm (yaws reached)."""
    arms = sorted({e.arm for e in entries}, key=ARMS.index)
    rows: dict[tuple[str, int], dict[str, ReachEntry]] = {}
    for e in entries:
        rows.setdefault((e.target, e.level), {})[e.arm] = e
    head = f"{'target':<9} {'level':>5}  " + "  ".join(f"arm {a:<6}" for a in arms)
    lines = [head, "-" * len(head)]
    for (target, level), by_arm in rows.items():
        cells = []
        for a in arms:
            e = by_arm.get(a)
            cells.append(f"{len(e.yaws_ok)}/{len(e.yaws_tried)}".ljust(10) if e else "-".ljust(10))
        lines.append(f"{target:<9} {level:>5}  " + "  ".join(cells))
    return "\n".join(lines)


def table_json(entries: Sequence[ReachEntry]) -> list[dict]:
    return [
        {
            "target": e.target,
            "level": e.level,
            "arm": e.arm,
            "reachable": e.reachable,
            "yaws_tried_deg": [round(math.degrees(y), 1) for y in e.yaws_tried],
            "yaws_ok_deg": [round(math.degrees(y), 1) for y in e.yaws_ok],
        }
        for e in entries
    ]

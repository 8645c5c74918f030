"""A candidate of a step (its ops, all IK solved, and lower bound), one that could not be
built, and the IK solver that builds them on cached planning scenes (docs/motion.md,
"Motion primitives").
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from foon_drake.motion.candidates.ops import Carry, Op, WorldSpec
from foon_drake.motion.candidates.situation import SceneCache, WorldState
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure
from foon_drake.motion.stage_clock import timed
from foon_drake.workcell.blocks import cell_block_name
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm
from foon_drake.workcell.reach import solve_tcp_ik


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


class IkSolver:
    """IK on cached planning scenes, seeded from where the arm is."""

    def __init__(self, layout: Workcell, cache: SceneCache, config: MotionConfig):
        self.layout, self.cache, self.config = layout, cache, config
        self.calls = 0

    @timed("ik")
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


def support_body(cell: str | None, level: int, below: Sequence[str]) -> str:
    """The body a block at ``level`` of ``cell`` stands on."""
    if cell is None or level <= 1:
        return "workbench"
    return cell_block_name(cell, level - 1, below[level - 2])

"""Top-down grasps of blocks in stock slots and grid cells.

A grasp puts the TCP (between the fingertips; z along the approach, x along the jaw) straight
above the block centre with z pointing down, ``grasp_depth`` below the block top, the jaw
across two opposite faces.  Candidate yaws come from the workcell file (relative to the
block's own yaw); a yaw is kept only if the block side across the jaw fits the open gripper.
The pre-grasp is the same orientation ``approach_height`` higher.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from foon_drake.workcell.blocks import (
    MIN_GRIP_DEPTH,
    block_pose_in_cell,
    block_pose_in_slot,
    grasp_depth,
)
from foon_drake.workcell.layout import MAX_BLOCK_WIDTH, Workcell


@dataclass(frozen=True)
class Grasp:
    """One top-down grasp: world poses of the TCP at the grasp and at the pre-grasp."""

    yaw: float  # world yaw of the jaw direction (TCP x), rad
    relative_yaw: float  # yaw relative to the block's x axis, rad
    X_WTcp: RigidTransform  # Drake monogram notation: X_AB = pose of B in A
    X_WPre: RigidTransform


def tcp_rotation_top_down(yaw: float) -> RotationMatrix:
    """TCP orientation pointing straight down with the jaw (TCP x) at world ``yaw``."""
    return RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(math.pi)


def block_yaw(x_wb: RigidTransform) -> float:
    r = x_wb.rotation().matrix()
    return math.atan2(r[1, 0], r[0, 0])


def top_down_grasps(
    layout: Workcell,
    x_wb: RigidTransform,
    part: str,
    yaws: Sequence[float] | None = None,
    riders: Sequence[str] = (),
) -> list[Grasp]:
    """Grasps of a ``part`` block whose centre is at ``x_wb`` (upright), with ``riders``
    standing on it (none if the fingers cannot hold it under them)."""
    pt = layout.part_type(part)
    depth = grasp_depth(layout, part, riders)
    if depth < MIN_GRIP_DEPTH:
        return []
    centre = x_wb.translation()
    base_yaw = block_yaw(x_wb)
    out = []
    for rel in layout.grasp.yaws if yaws is None else yaws:
        across = pt.size[0] if abs(math.cos(rel)) > 0.5 else pt.size[1]
        if across > MAX_BLOCK_WIDTH + 1e-12:
            continue
        yaw = math.remainder(base_yaw + rel, 2 * math.pi)
        rot = tcp_rotation_top_down(yaw)
        p = centre + np.array([0.0, 0.0, pt.size[2] / 2 - depth])
        out.append(
            Grasp(
                yaw=yaw,
                relative_yaw=rel,
                X_WTcp=RigidTransform(rot, p),
                X_WPre=RigidTransform(rot, p + np.array([0, 0, layout.grasp.approach_height])),
            )
        )
    return out


def slot_grasps(layout: Workcell, slot: int) -> list[Grasp]:
    """Grasps of the block standing in stock slot ``slot``."""
    return top_down_grasps(layout, block_pose_in_slot(layout, slot), layout.slot(slot).part)


def cell_grasps(
    layout: Workcell,
    cell: str,
    level: int,
    part: str,
    below: Sequence[str] | None = None,
    riders: Sequence[str] = (),
) -> list[Grasp]:
    """Grasps (or placements) of a ``part`` block at stack ``level`` in ``cell``, with
    ``riders`` standing on it."""
    pose = block_pose_in_cell(layout, cell, level, part, below)
    return top_down_grasps(layout, pose, part, riders=riders)

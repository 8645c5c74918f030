"""The blocks of a workcell: their bodies in a plant (coloured, pips on top), where a block
stands (its pose in a stock slot or at a level of a grid cell), the names of block bodies,
and how much of a grasped block the finger pads hold - what every scene
(foon_drake.workcell.scene) and check shares.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    Box,
    Cylinder,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import RigidBody, SpatialInertia

from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import FINGER_LENGTH

BLOCK_MODULUS = 1.0e7  # Pa, compliant hydroelastic blocks (docs/execution.md)
BLOCK_DISSIPATION = 5.0  # s/m, Hunt-Crossley
PIP_COLOUR = (0.05, 0.05, 0.05, 1.0)


@dataclass(frozen=True)
class PlacedBlock:
    """A block of type ``part`` whose centre is at ``pose`` (world frame)."""

    name: str
    part: str
    pose: RigidTransform


def block_pose_in_slot(layout: Workcell, slot: int) -> RigidTransform:
    """Pose of the centre of the block standing in stock slot ``slot``."""
    s = layout.slot(slot)
    h = layout.part_type(s.part).size[2]
    return RigidTransform(
        RotationMatrix.MakeZRotation(s.yaw), [s.xy[0], s.xy[1], layout.bench_top + h / 2]
    )


def block_pose_in_cell(
    layout: Workcell,
    cell: str,
    level: int,
    part: str,
    below: Sequence[str] | None = None,
    yaw: float = 0.0,
) -> RigidTransform:
    """Pose of the centre of a ``part`` block at stack ``level`` (1 = on the bench) in ``cell``.

    ``below`` lists the part types under it, bottom first (default: ``level - 1`` blocks of
    the same type).
    """
    if below is None:
        below = [part] * (level - 1)
    c = layout.cell(cell)
    z = layout.bench_top + layout.level_height(level, below) + layout.part_type(part).size[2] / 2
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [c.xy[0], c.xy[1], z])


def stock_blocks(layout: Workcell) -> list[PlacedBlock]:
    """The 12 blocks at the start, each in its stock slot."""
    return [
        PlacedBlock(s.block_name, s.part, block_pose_in_slot(layout, s.index)) for s in layout.stock
    ]


def stack_blocks(
    layout: Workcell, cell: str, parts: Sequence[str], prefix: str = "stack"
) -> list[PlacedBlock]:
    """Blocks of types ``parts`` (bottom first) stacked in ``cell``."""
    return [
        PlacedBlock(
            f"{prefix}_{cell}_{i + 1}",
            part,
            block_pose_in_cell(layout, cell, i + 1, part, below=list(parts[:i])),
        )
        for i, part in enumerate(parts)
    ]


def held_block_name(arm: str, index: int, part: str) -> str:
    """Body name of the ``index``-th block (from 0, bottom first) welded in ``arm``'s gripper
    in a planning scene."""
    return f"held_{arm}_{index + 1}_{part}"


def slot_block_name(slot: int, part: str) -> str:
    """Body name of an obstacle block standing in a stock slot (planning scenes)."""
    return f"slot{slot:02d}_{part}"


def cell_block_name(cell: str, level: int, part: str) -> str:
    """Body name of an obstacle block standing at ``level`` of a cell (planning scenes)."""
    return f"{cell}_L{level}_{part}"


MIN_GRIP_DEPTH = 0.008  # the finger pads must hold at least this much of the grasped block


def grasp_depth(layout: Workcell, part: str, riders: Sequence[str] = ()) -> float:
    """How far below the block top the TCP (between the fingertips) goes for a grasp.

    ``riders`` are the parts standing on the grasped block (a carried component): the
    fingers straddle them, so the gripper housing must stay above their top and the grasp
    gets shallower. A depth under :data:`MIN_GRIP_DEPTH` means the grasp is impossible.
    """
    h = layout.part_type(part).size[2]
    g = layout.grasp
    above = sum(layout.part_type(r).size[2] for r in riders)
    return min(h - g.tip_clearance, FINGER_LENGTH - g.housing_clearance - above)


def held_block_offsets(layout: Workcell, parts: Sequence[str]) -> list[float]:
    """The z of each held block's centre in the TCP frame (TCP z points down, away from the
    gripper, so the blocks above the grasped one have more negative z): ``parts`` from the
    grasped block up. The planning scene welds the held blocks there, and the Cartesian
    limit constrains those points (motion/segment/segment_limits.py)."""
    first = layout.part_type(parts[0]).size[2]
    z = -(grasp_depth(layout, parts[0], parts[1:]) - first / 2)
    out = []
    for i, part in enumerate(parts):
        h = layout.part_type(part).size[2]
        if i > 0:
            z -= h / 2
        out.append(z)
        z -= h / 2
    return out


_PIPS = {
    0: [],
    1: [(0, 0)],
    2: [(-1, -1), (1, 1)],
    3: [(-1, -1), (0, 0), (1, 1)],
    4: [(-1, -1), (-1, 1), (1, -1), (1, 1)],
    5: [(-1, -1), (-1, 1), (0, 0), (1, -1), (1, 1)],
    6: [(-1, -1), (-1, 0), (-1, 1), (1, -1), (1, 0), (1, 1)],
    7: [(-1, -1), (-1, 0), (-1, 1), (0, 0), (1, -1), (1, 0), (1, 1)],
    8: [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)],
    9: [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)],
}


def add_block_body(
    plant: MultibodyPlant, layout: Workcell, name: str, part: str, contact: bool
) -> RigidBody:
    """A block body of type ``part`` in its own model instance (coloured, pips on top)."""
    pt = layout.part_type(part)
    instance = plant.AddModelInstance(name)
    sx, sy, sz = pt.size
    body = plant.AddRigidBody(name, instance, SpatialInertia.SolidBoxWithMass(pt.mass, sx, sy, sz))
    props = ProximityProperties()
    if contact:
        AddContactMaterial(
            dissipation=BLOCK_DISSIPATION,
            friction=CoulombFriction(pt.friction, pt.friction),
            properties=props,
        )
        AddCompliantHydroelasticProperties(
            resolution_hint=sx, hydroelastic_modulus=BLOCK_MODULUS, properties=props
        )
    plant.RegisterCollisionGeometry(body, RigidTransform(), Box(sx, sy, sz), "box", props)
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(
            body, RigidTransform(), Box(sx, sy, sz), "box", np.array(pt.colour)
        )
        r = min(sx, sy) / 12
        for k, (i, j) in enumerate(_PIPS[pt.pips]):
            plant.RegisterVisualGeometry(
                body,
                RigidTransform([i * sx / 4, j * sy / 4, sz / 2 + 0.0005]),
                Cylinder(r, 0.001),
                f"pip_{k}",
                np.array(PIP_COLOUR),
            )
    return body

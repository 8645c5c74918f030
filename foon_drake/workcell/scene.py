"""The workcell in Drake: the YuMi, the bench with its named frames, and the blocks.

Two kinds of scene come out of one function, :func:`add_workcell`:

* the *simulation* scene (:func:`build_scene`): the YuMi with free finger joints (coupled by
  ``<mimic>`` in a discrete SAP plant), the 12 stock blocks as free bodies standing in their
  slots, contact properties for grasping;
* the *planning* scene (:func:`build_planning_scene`): a continuous plant with the 14 arm joints
  only (fingers welded at a given opening, since a continuous plant ignores ``<mimic>``), and
  blocks welded where they are (obstacles) or in a gripper (held).

Frames: ``cell_G1`` .. ``cell_G9`` and ``slot_1`` .. ``slot_12`` on the bench top (world axes,
origin at the cell / slot centre on the bench surface); ``gripper_r_tcp`` / ``gripper_l_tcp``
between the fingertips (z along the approach, x along the jaw).  Default positions are the
home pose, so ``CreateDefaultContext()`` shows the robot at home.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Literal

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    Frame,
    Joint,
    ModelInstanceIndex,
    PrismaticJoint,
    RigidBody,
    SpatialInertia,
)
from pydrake.planning import RobotDiagram, RobotDiagramBuilder

from foon_drake.workcell.blocks import (
    BLOCK_DISSIPATION,
    PlacedBlock,
    add_block_body,
    held_block_name,
    held_block_offsets,
    stock_blocks,
)
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import (
    ARMS,
    FINGER_STROKE,
    YUMI_PACKAGE,
    YUMI_PACKAGE_XML,
    YUMI_URDF,
    arm_joint_names,
    finger_joint_names,
    tcp_frame_name,
)

SLOT_COLOUR = (0.90, 0.88, 0.82, 1.0)

FingerMode = Literal["free", "welded"]


@dataclass
class WorkcellModels:
    """What :func:`add_workcell` added to a plant."""

    yumi: ModelInstanceIndex
    bench: ModelInstanceIndex
    blocks: dict[str, ModelInstanceIndex] = field(default_factory=dict)  # name -> instance
    held: dict[str, list[str]] = field(default_factory=dict)  # arm -> held block names


# --------------------------------------------------------------------------------------------
# Building.


def make_parser(plant: MultibodyPlant) -> Parser:
    """A parser that knows the YuMi package and no remote package (no network)."""
    parser = Parser(plant)
    pm = parser.package_map()
    if pm.Contains("drake_models"):
        pm.Remove("drake_models")  # a remote package: never fetch anything
    if not pm.Contains(YUMI_PACKAGE):
        pm.AddPackageXml(str(YUMI_PACKAGE_XML))
    return parser


@cache
def _urdf_without_mimic() -> str:
    return re.sub(r"\s*<mimic [^>]*/>", "", YUMI_URDF.read_text(encoding="utf-8"))


def _add_yumi(plant: MultibodyPlant, parser: Parser, layout: Workcell) -> ModelInstanceIndex:
    if plant.time_step() > 0:
        (yumi,) = parser.AddModels(url=layout.robot.model_url)
    else:
        # A continuous plant cannot honour <mimic> (and a coupler constraint would block
        # welding the fingers): load the same file without it.
        (yumi,) = parser.AddModelsFromString(_urdf_without_mimic(), "urdf")
    x, y, z = layout.robot.base_xyz
    x_wb = RigidTransform(RotationMatrix.MakeZRotation(layout.robot.base_yaw), [x, y, z])
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("yumi_body", yumi), x_wb)
    for arm in ARMS:
        for name, q in zip(arm_joint_names(arm), layout.robot.home[arm], strict=True):
            plant.GetJointByName(name, yumi).set_default_angle(q)
    return yumi


def _weld_fingers(
    plant: MultibodyPlant, yumi: ModelInstanceIndex, arm: str, opening: float
) -> None:
    """Replace both finger joints of ``arm`` by welds at ``opening`` (each finger's travel)."""
    for name in finger_joint_names(arm):
        joint = plant.GetJointByName(name, yumi)
        assert isinstance(joint, PrismaticJoint)
        frame_f, frame_m, axis = (
            joint.frame_on_parent(),
            joint.frame_on_child(),
            joint.translation_axis(),
        )
        for index in plant.GetJointActuatorIndices():  # (per instance: empty pre-Finalize)
            actuator = plant.get_joint_actuator(index)
            if actuator.joint().index() == joint.index():
                plant.RemoveJointActuator(actuator)
        plant.RemoveJoint(joint)
        plant.WeldFrames(frame_f, frame_m, RigidTransform(np.asarray(axis) * opening))


def add_bench(plant: MultibodyPlant, layout: Workcell) -> ModelInstanceIndex:
    """The bench top (collision and visual), its legs, grid lines, slot patches and the
    cell/slot frames, welded to the world (also the camera scene's, camera/render.py)."""
    bench = plant.AddModelInstance("workbench")
    wb = layout.workbench
    sx, sy, thick = wb.size
    body = plant.AddRigidBody(
        "workbench", bench, SpatialInertia.SolidBoxWithMass(30.0, sx, sy, thick)
    )
    cx, cy = wb.centre_xy
    x_wt = RigidTransform([cx, cy, wb.top_height])  # bench frame: centre of the top face
    plant.WeldFrames(plant.world_frame(), body.body_frame(), x_wt)
    top = RigidTransform([0, 0, -thick / 2])
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=BLOCK_DISSIPATION, friction=CoulombFriction(0.8, 0.8), properties=props
    )
    AddRigidHydroelasticProperties(props)
    plant.RegisterCollisionGeometry(body, top, Box(sx, sy, thick), "top", props)
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(body, top, Box(sx, sy, thick), "top", np.array(wb.colour))
        leg_h = wb.top_height - thick
        for i, (lx, ly) in enumerate(
            [
                (sx / 2 - 0.05, sy / 2 - 0.05),
                (sx / 2 - 0.05, 0.05 - sy / 2),
                (0.05 - sx / 2, sy / 2 - 0.05),
                (0.05 - sx / 2, 0.05 - sy / 2),
            ]
        ):
            plant.RegisterVisualGeometry(
                body,
                RigidTransform([lx, ly, -thick - leg_h / 2]),
                Box(0.05, 0.05, leg_h),
                f"leg_{i}",
                np.array([0.35, 0.30, 0.25, 1.0]),
            )
        _grid_lines(plant, body, layout, x_wt)
    for c in layout.grid.cells:
        _fixed_frame(plant, body, c.frame_name, c.xy, x_wt)
    for s in layout.stock:
        _fixed_frame(plant, body, s.frame_name, s.xy, x_wt, s.yaw)
    return bench


def _fixed_frame(plant, body: RigidBody, name: str, xy, x_wt: RigidTransform, yaw: float = 0.0):
    x_wf = RigidTransform(RotationMatrix.MakeZRotation(yaw), [xy[0], xy[1], x_wt.translation()[2]])
    plant.AddFrame(FixedOffsetFrame(name, body.body_frame(), x_wt.inverse() @ x_wf))


def _grid_lines(plant, body: RigidBody, layout: Workcell, x_wt: RigidTransform) -> None:
    """Visual-only grid lines and slot patches on the bench top."""
    g = layout.grid
    half_x, half_y = g.half_extents()
    colour = np.array(g.line_colour)
    gx, gy = np.array(g.centre_xy) - x_wt.translation()[:2]
    w, h = 0.003, 0.0006
    for i in range(g.rows + 1):  # lines across the bench (constant x) between the rows
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([gx - half_x + i * g.pitch, gy, h / 2]),
            Box(w, 2 * half_y + w, h),
            f"grid_x{i}",
            colour,
        )
    for i in range(g.columns + 1):
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([gx, gy - half_y + i * g.pitch, h / 2]),
            Box(2 * half_x + w, w, h),
            f"grid_y{i}",
            colour,
        )
    for s in layout.stock:
        size = layout.part_type(s.part).size
        xy = np.array(s.xy) - x_wt.translation()[:2]
        plant.RegisterVisualGeometry(
            body,
            RigidTransform(RotationMatrix.MakeZRotation(s.yaw), [xy[0], xy[1], h / 4]),
            Box(size[0] + 0.012, size[1] + 0.012, h / 2),
            f"slot_{s.index}_patch",
            np.array(SLOT_COLOUR),
        )


# Dice-like pip positions on the top face, in units of a quarter of the block side.
def add_workcell(
    plant: MultibodyPlant,
    layout: Workcell,
    *,
    parser: Parser | None = None,
    blocks: Sequence[PlacedBlock] | None = None,
    free_blocks: bool = True,
    fingers: FingerMode = "free",
    finger_opening: float | Mapping[str, float] | None = None,
    held: Mapping[str, Sequence[str]] | None = None,
    contact: bool = True,
) -> WorkcellModels:
    """Add the YuMi, the bench (with cell/slot frames) and blocks to an unfinalized plant.

    ``blocks`` (default: the 12 stock blocks) are free bodies whose default pose is their
    placement if ``free_blocks``, else welded to the world there.  ``fingers="welded"``
    replaces the finger joints by welds at ``finger_opening`` (each finger's travel, m;
    default the home opening).  ``held`` maps an arm to the part types it holds, bottom
    first: the bottom block is grasped top-down (block x along the jaw), the rest stand on
    it; they are welded to the gripper and the fingers close on the grasped block.
    ``contact`` adds friction and hydroelastic properties (simulation).  For a discrete plant
    set the contact approximation (SAP-based, for the finger coupler) before calling this.
    """
    if plant.is_finalized():
        raise ValueError("add_workcell needs a plant that is not finalized yet")
    parser = parser or make_parser(plant)
    pm = parser.package_map()
    if pm.Contains("drake_models"):
        pm.Remove("drake_models")
    if not pm.Contains(YUMI_PACKAGE):
        pm.AddPackageXml(str(YUMI_PACKAGE_XML))
    yumi = _add_yumi(plant, parser, layout)
    held = dict(held or {})
    openings = _openings(layout, finger_opening, held)
    for arm in ARMS:
        if fingers == "welded":
            _weld_fingers(plant, yumi, arm, openings[arm])
        elif fingers == "free":
            for name in finger_joint_names(arm):
                plant.GetJointByName(name, yumi).set_default_translation(openings[arm])
        else:
            raise ValueError(f"fingers must be 'free' or 'welded', not {fingers!r}")
    models = WorkcellModels(yumi=yumi, bench=add_bench(plant, layout))
    for b in stock_blocks(layout) if blocks is None else blocks:
        body = add_block_body(plant, layout, b.name, b.part, contact)
        models.blocks[b.name] = body.model_instance()
        if free_blocks:
            plant.SetDefaultFloatingBaseBodyPose(body, b.pose)
        else:
            plant.WeldFrames(plant.world_frame(), body.body_frame(), b.pose)
    for arm, parts in held.items():
        models.held[arm] = _add_held(plant, layout, yumi, arm, parts, contact, models)
    return models


def _openings(
    layout: Workcell, opening: float | Mapping[str, float] | None, held: Mapping
) -> dict[str, float]:
    if opening is None:
        out = {arm: layout.robot.home_finger_opening for arm in ARMS}
    elif isinstance(opening, Mapping):
        out = {arm: float(opening.get(arm, layout.robot.home_finger_opening)) for arm in ARMS}
    else:
        out = {arm: float(opening) for arm in ARMS}
    for arm, parts in held.items():
        if arm not in ARMS:
            raise ValueError(f"arm must be 'r' or 'l', not {arm!r}")
        if parts:
            out[arm] = layout.part_type(parts[0]).size[0] / 2  # fingers touch the block
    for arm, value in out.items():
        if not 0.0 <= value <= FINGER_STROKE + 1e-12:
            raise ValueError(f"finger opening of arm {arm} must be in [0, 0.025] m")
    return out


def _add_held(
    plant: MultibodyPlant,
    layout: Workcell,
    yumi: ModelInstanceIndex,
    arm: str,
    parts: Sequence[str],
    contact: bool,
    models: WorkcellModels,
) -> list[str]:
    tcp = plant.GetFrameByName(tcp_frame_name(arm), yumi)
    names = []
    # Block centre in the TCP frame: TCP z points down (away from the gripper), so "up" is -z.
    for i, (part, z) in enumerate(zip(parts, held_block_offsets(layout, parts), strict=True)):
        name = held_block_name(arm, i, part)
        body = add_block_body(plant, layout, name, part, contact)
        x_tb = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0, 0, z])
        plant.WeldFrames(tcp, body.body_frame(), x_tb)
        models.blocks[name] = body.model_instance()
        names.append(name)
    return names


def _filter_held(plant: MultibodyPlant, scene_graph: SceneGraph, models: WorkcellModels) -> None:
    """Held blocks touch their gripper's fingers: filter those pairs."""
    for arm, names in models.held.items():
        hand = [
            f"gripper_{arm}_base",
            f"gripper_{arm}_finger_r",
            f"gripper_{arm}_finger_l",
            f"yumi_link_7_{arm}",
        ]
        hand_bodies = [plant.GetBodyByName(n, models.yumi) for n in hand]
        block_bodies = [plant.GetBodyByName(n, models.blocks[n]) for n in names]
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(
                plant.CollectRegisteredGeometries(hand_bodies),
                plant.CollectRegisteredGeometries(block_bodies),
            )
        )


@dataclass
class Scene:
    """A built workcell diagram: the plant, the scene graph and what was added."""

    layout: Workcell
    diagram: RobotDiagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: WorkcellModels
    build_args: dict = field(default_factory=dict, repr=False)

    def arm_joints(self, arm: str) -> list[Joint]:
        return [self.plant.GetJointByName(n, self.models.yumi) for n in arm_joint_names(arm)]

    def arm_position_indices(self, arm: str) -> np.ndarray:
        """Indices of the arm's 7 joints in the plant's position vector."""
        return np.array([j.position_start() for j in self.arm_joints(arm)], dtype=int)

    def arm_velocity_indices(self, arm: str) -> np.ndarray:
        return np.array([j.velocity_start() for j in self.arm_joints(arm)], dtype=int)

    def tcp_frame(self, arm: str) -> Frame:
        return self.plant.GetFrameByName(tcp_frame_name(arm), self.models.yumi)

    def frame(self, name: str) -> Frame:
        """A named frame: ``cell_G5``, ``slot_3``, ``gripper_r_tcp``, ``yumi_link_7_l`` ..."""
        return self.plant.GetFrameByName(name)

    def home_positions(self) -> np.ndarray:
        """The plant's default positions: home pose, blocks where they were placed."""
        return self.plant.GetPositions(self.plant.CreateDefaultContext())

    def arm_limits(self, arm: str) -> dict[str, np.ndarray]:
        """Position, velocity and acceleration limits of an arm's 7 joints (URDF order)."""
        iq, iv = self.arm_position_indices(arm), self.arm_velocity_indices(arm)
        p = self.plant
        return {
            "q_lower": p.GetPositionLowerLimits()[iq],
            "q_upper": p.GetPositionUpperLimits()[iq],
            "v_upper": p.GetVelocityUpperLimits()[iv],
            "a_upper": p.GetAccelerationUpperLimits()[iv],
        }

    def make_collision_checker(self, edge_step_size: float = 0.01):
        """A ``SceneGraphCollisionChecker`` over a fresh copy of this (planning) scene."""
        from pydrake.planning import SceneGraphCollisionChecker

        copy = _build(self.layout, **self.build_args)
        return SceneGraphCollisionChecker(
            model=copy.diagram,
            robot_model_instances=[copy.models.yumi],
            edge_step_size=edge_step_size,
            env_collision_padding=0.0,
            self_collision_padding=0.0,
            implicit_context_parallelism=False,
        )


def _build(layout: Workcell, *, time_step: float = 0.0, meshcat=None, **kwargs) -> Scene:
    builder = RobotDiagramBuilder(time_step=time_step)
    plant, scene_graph = builder.plant(), builder.scene_graph()
    models = add_workcell(plant, layout, parser=builder.parser(), **kwargs)
    plant.Finalize()
    _filter_held(plant, scene_graph, models)
    if meshcat is not None:
        from pydrake.visualization import AddDefaultVisualization

        AddDefaultVisualization(builder.builder(), meshcat=meshcat)
    diagram = builder.Build()
    args = dict(kwargs, time_step=time_step)
    return Scene(layout, diagram, plant, scene_graph, models, args)


def build_scene(
    layout: Workcell,
    *,
    time_step: float = 0.001,
    blocks: Sequence[PlacedBlock] | None = None,
    meshcat=None,
) -> Scene:
    """The simulation scene: free fingers, free blocks (default: stock), contact properties."""
    return _build(layout, time_step=time_step, blocks=blocks, meshcat=meshcat)


def build_planning_scene(
    layout: Workcell,
    *,
    obstacles: Sequence[PlacedBlock] = (),
    held: Mapping[str, Sequence[str]] | None = None,
    finger_opening: float | Mapping[str, float] | None = None,
    fingers: FingerMode = "welded",
    meshcat=None,
) -> Scene:
    """A continuous plant for IK and trajectory optimisation.

    Positions: the 14 arm joints (plus 4 finger joints if ``fingers="free"``); blocks in
    ``obstacles`` are welded where they stand, ``held`` blocks are welded in the grippers.
    """
    return _build(
        layout,
        time_step=0.0,
        blocks=list(obstacles),
        free_blocks=False,
        fingers=fingers,
        finger_opening=finger_opening,
        held=held,
        contact=False,
        meshcat=meshcat,
    )

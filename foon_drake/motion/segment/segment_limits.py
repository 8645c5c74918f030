"""The limits of one arm segment as one value, built once per arm, load and world.

Timing (TOPPRA's constraints, :func:`foon_drake.motion.segment.retime.time_and_check`) and
the dense check (:func:`foon_drake.motion.segment.checks.check_segment`) take the same
:class:`SegmentLimits`, the way toppra composes its constraint objects: the joint position,
velocity and acceleration limits (models/yumi/limits.yaml), ABB's Cartesian TCP limits on
the TCP and every carried block (docs/motion.md "ABB's Cartesian limits"), the friction
limit of loose carried parts ("Physics where it matters") and the one clearance with the
optimiser's margin above it ("One clearance").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from foon_drake.motion.config import MotionConfig
from foon_drake.motion.limits import ArmMotionLimits, arm_motion_limits
from foon_drake.motion.segment.timing import CartesianLimit, TcpAccelerationLimit
from foon_drake.workcell.blocks import held_block_offsets
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm, TcpLimits


@dataclass(frozen=True, eq=False)
class SegmentLimits:
    """What a segment of one arm must keep to (everything it is timed under and checked
    against)."""

    joints: ArmMotionLimits
    lower: np.ndarray  # (14,) joint position limits of the planning plant
    upper: np.ndarray
    cartesian: CartesianLimit | None  # ABB's TCP speed / acceleration (None: not checked)
    friction: TcpAccelerationLimit | None  # loose parts ride on the grasped one (None: none)
    clearance: float  # m: the dense check's, the workcell's clearance.check
    clearance_margin: float = 0.0  # m: the optimiser aims this much above it

    @property
    def arm(self) -> Arm:
        return self.joints.arm

    @property
    def v(self) -> np.ndarray:
        """(14,) joint velocity limits."""
        return self.joints.full_velocity

    @property
    def a(self) -> np.ndarray:
        """(14,) joint acceleration limits."""
        return self.joints.full_acceleration

    @property
    def optimiser_clearance(self) -> float:
        """The least distance the trajectory optimiser keeps: the clearance plus its margin."""
        return self.clearance + self.clearance_margin


def segment_limits(
    world,
    arm: Arm,
    held: Sequence[str],
    carry: bool,
    layout: Workcell,
    config: MotionConfig,
    tcp: TcpLimits,
) -> SegmentLimits:
    """The limits of ``arm`` holding ``held`` (bottom first; ``carry``: loose parts ride on
    it) in the planning world ``world``."""
    plant = world.plant
    friction = None
    if carry and config.timing.carry_friction_limit:
        friction = TcpAccelerationLimit(
            plant,
            world.plant_context,
            world.scene.tcp_frame(arm),
            layout.part_type(held[0]).friction,
            config.timing.friction_safety,
            config.timing.gravity,
            config.timing.friction_polygon_sides,
        )
    return SegmentLimits(
        joints=arm_motion_limits(arm),
        lower=plant.GetPositionLowerLimits(),
        upper=plant.GetPositionUpperLimits(),
        cartesian=cartesian_limit(world, arm, held, tcp, layout),
        friction=friction,
        clearance=layout.clearance.check,
        clearance_margin=config.trajopt.clearance_margin,
    )


def cartesian_limit(
    world, arm: Arm, held: Sequence[str], tcp: TcpLimits, layout: Workcell
) -> CartesianLimit:
    """ABB's TCP speed and acceleration limits for ``arm``, on the TCP and on the centre of
    every block it carries, at the offsets the scene welds them at in the TCP frame
    (workcell.blocks.held_block_offsets): exact, and the same whatever the world's context
    holds (read from the context, they changed in their last bits with its positions, and
    so did the plans: docs/motion.md, "ABB's Cartesian limits")."""
    frame = world.scene.tcp_frame(arm)
    points = [(0.0, 0.0, 0.0)]
    if held:
        points += [(0.0, 0.0, z) for z in held_block_offsets(layout, held)]
    return CartesianLimit(
        world.plant,
        world.plant_context,
        frame,
        tuple(points),
        tcp.max_speed,
        tcp.max_acceleration,
    )

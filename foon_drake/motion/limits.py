"""Joint limits as the motion level uses them: per arm, over the planning plant's 14 positions.

The planning plant (fingers welded) has the right arm's 7 joints first, then the left arm's
(URDF order, ``foon_drake.workcell.model.arm_joint_names``); limits come from
models/yumi/limits.yaml through :func:`foon_drake.workcell.model.arm_limits`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from foon_drake.workcell.model import ARMS, Arm, arm_limits

ARM_DOF = 7
PLANNING_DOF = ARM_DOF * len(ARMS)


@dataclass(frozen=True, eq=False)
class ArmMotionLimits:
    """Velocity and acceleration limits of one arm, as 7-vectors and over all 14 positions.

    In the 14-vectors the other arm's entries are 1 (they never move in this arm's segment;
    a finite value keeps solvers and ratios well defined).
    """

    arm: Arm
    indices: np.ndarray  # positions of this arm's joints in the planning plant
    velocity: np.ndarray  # (7,) rad/s
    acceleration: np.ndarray  # (7,) rad/s^2
    full_velocity: np.ndarray  # (14,)
    full_acceleration: np.ndarray  # (14,)


@cache
def arm_motion_limits(arm: Arm | str) -> ArmMotionLimits:
    arm = Arm.parse(arm)
    lim = arm_limits(arm)
    offset = ARMS.index(arm) * ARM_DOF
    idx = np.arange(offset, offset + ARM_DOF)
    v, a = np.ones(PLANNING_DOF), np.ones(PLANNING_DOF)
    v[idx], a[idx] = lim["v_upper"], lim["a_upper"]
    for array in (idx, v, a, lim["v_upper"], lim["a_upper"]):
        array.flags.writeable = False
    return ArmMotionLimits(arm, idx, lim["v_upper"], lim["a_upper"], v, a)

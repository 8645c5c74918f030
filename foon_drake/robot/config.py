"""Settings of the real-robot routes: the schema of ``plans/robot.yaml`` (docs/robot.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from foon_drake.paths import plans_dir
from foon_drake.settings import SettingError, load_settings, setting

ZONES = ("z0", "z1", "z5", "z10", "z15", "z20")


def default_robot_config_path() -> Path:
    return plans_dir() / "robot.yaml"


@dataclass(frozen=True)
class RapidSettings:
    """How a plan becomes RAPID: via points within ``via_tolerance_deg`` of the path,
    ``zone`` between them, the SmartGripper's holding force."""

    via_tolerance_deg: float = setting(0.5, hi=5.0)
    zone: str = setting("z1", choices=ZONES)
    grip_force: float = setting(15.0, hi=20.0)  # N, ABB's SmartGripper holds at most 20 N


@dataclass(frozen=True)
class EgmSettings:
    """EGM joint streaming: one UDP channel per arm, 4 ms cycles."""

    cycle: float = setting(0.004, hi=0.1)  # s, the controller's EGM cycle
    start_tolerance_deg: float = setting(0.5, hi=10.0)  # robot to the first sample, any axis
    feedback_timeout: float = setting(0.1, hi=5.0)  # s without a robot message: stop
    connect_timeout: float = setting(10.0, hi=600.0)  # s to wait for the first robot message
    stop_ramp: float = setting(0.3, hi=5.0)  # s over which Ctrl-C slows the plan to rest

    def validate(self) -> None:
        if self.feedback_timeout < 2 * self.cycle:
            raise SettingError("feedback_timeout", "must be at least two EGM cycles")


@dataclass(frozen=True)
class Ros2Settings:
    """Joint names and topics as the YuMi's ROS 2 description and controllers name them
    (abb_ros2's IRB 14000 support: ``robl_joint_1..7`` in ABB's axis numbers)."""

    joint_prefix: str | None = setting(None)  # e.g. "yumi_"; none by default
    left_controller: str = setting("left_arm_controller")
    right_controller: str = setting("right_arm_controller")
    left_gripper: str = setting("left_gripper_controller")
    right_gripper: str = setting("right_gripper_controller")


@dataclass(frozen=True)
class RobotConfig:
    rapid: RapidSettings = field(default_factory=RapidSettings)
    egm: EgmSettings = field(default_factory=EgmSettings)
    ros2: Ros2Settings = field(default_factory=Ros2Settings)


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    return load_settings(RobotConfig, path or default_robot_config_path(), "robot settings file")

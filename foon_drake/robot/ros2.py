"""TIMED.json -> ROS 2: ``trajectory_msgs/JointTrajectory`` bags and FollowJointTrajectory
goals (docs/robot.md, "ROS 2"), written with ``rosbags`` (no ROS install needed).

One ``JointTrajectory`` per arm controller (joints named as abb_ros2's IRB 14000 description
names them, ``<prefix>robl_joint_1..7`` in ABB's axis numbers) and one per gripper (the
master finger joint), each with a point at every sample of the plan: positions exactly the
file's, velocities and accelerations of the simulator's reference through them
(:mod:`foon_drake.robot.tracks`), ``time_from_start`` the sample time. Each message is
written at bag time 0 on ``/<controller>/joint_trajectory`` (what a joint trajectory
controller subscribes to); the same trajectories go to ``<controller>.yaml`` as the goal of
``control_msgs/action/FollowJointTrajectory``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from foon_drake.robot.config import Ros2Settings
from foon_drake.robot.tracks import ArmTrack, abb_order
from foon_drake.workcell.model import ARMS, Arm, finger_joint_names

JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
SIDE = {Arm.LEFT: "l", Arm.RIGHT: "r"}


def arm_joint_names_ros(arm: Arm, settings: Ros2Settings) -> list[str]:
    """ABB's axes 1..7 as abb_ros2 names them."""
    prefix = settings.joint_prefix or ""
    return [f"{prefix}rob{SIDE[arm]}_joint_{k}" for k in range(1, 8)]


def controllers(arm: Arm, settings: Ros2Settings) -> tuple[str, str]:
    """(arm controller, gripper controller) of ``arm``."""
    if arm is Arm.LEFT:
        return settings.left_controller, settings.left_gripper
    return settings.right_controller, settings.right_gripper


def trajectories(
    tracks: dict[Arm, ArmTrack], settings: Ros2Settings
) -> dict[str, tuple[list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """{controller: (joint names, t, positions, velocities, accelerations)} for every arm
    and gripper controller; arm joints in ABB's axis order."""
    out = {}
    for arm in ARMS:
        tr = tracks[arm]
        arm_ctrl, grip_ctrl = controllers(arm, settings)
        q = abb_order(tr.q)
        v = abb_order(tr.at(tr.t, 1))
        a = abb_order(tr.at(tr.t, 2))
        v[[0, -1]] = 0.0  # the reference's end conditions, exactly
        out[arm_ctrl] = (arm_joint_names_ros(arm, settings), tr.t, q, v, a)
        f = tr.finger[:, None]
        fv = np.gradient(tr.finger, tr.t)[:, None]
        fa = np.gradient(fv[:, 0], tr.t)[:, None]
        out[grip_ctrl] = ([finger_joint_names(arm)[0]], tr.t, f, fv, fa)
    return out


def _duration(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def goal_yaml(names, t, q, v, a) -> str:
    """A FollowJointTrajectory goal (``ros2 action send_goal ... "$(cat FILE)"``)."""
    points = [
        {
            "positions": [float(x) for x in q[k]],
            "velocities": [float(x) for x in v[k]],
            "accelerations": [float(x) for x in a[k]],
            "time_from_start": _duration(float(t[k])),
        }
        for k in range(len(t))
    ]
    doc = {"trajectory": {"joint_names": list(names), "points": points}}
    return yaml.safe_dump(doc, sort_keys=False, width=1000)


def write_ros2(tracks: dict[Arm, ArmTrack], folder: Path, settings: Ros2Settings) -> list[Path]:
    """Write the bag (``metadata.yaml``, ``bag_0.db3``) and the goals
    (``<controller>.yaml``) into ``folder`` (a staging folder: the caller moves its files
    into place, so the output folder is the bag)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    traj_t = store.types[JOINT_TRAJECTORY]
    point_t = store.types["trajectory_msgs/msg/JointTrajectoryPoint"]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    dur_t = store.types["builtin_interfaces/msg/Duration"]
    written = []
    trajs = trajectories(tracks, settings)
    with Writer(folder / "bag", version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        for controller, (names, t, q, v, a) in trajs.items():
            conn = writer.add_connection(
                f"/{controller}/joint_trajectory", JOINT_TRAJECTORY, typestore=store
            )
            points = [
                point_t(
                    positions=np.ascontiguousarray(q[k], float),
                    velocities=np.ascontiguousarray(v[k], float),
                    accelerations=np.ascontiguousarray(a[k], float),
                    effort=np.zeros(0),
                    time_from_start=dur_t(**_duration(float(t[k]))),
                )
                for k in range(len(t))
            ]
            msg = traj_t(
                header=header_t(stamp=time_t(sec=0, nanosec=0), frame_id=""),
                joint_names=list(names),
                points=points,
            )
            writer.write(conn, 0, store.serialize_cdr(msg, JOINT_TRAJECTORY))
    for f in sorted((folder / "bag").iterdir()):  # the bag is the output folder itself
        f.rename(folder / f.name)
        written.append(folder / f.name)
    (folder / "bag").rmdir()
    for controller, (names, t, q, v, a) in trajs.items():
        path = folder / f"{controller}.yaml"
        path.write_text(goal_yaml(names, t, q, v, a))
        written.append(path)
    return written

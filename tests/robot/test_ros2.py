"""ROS 2 export (issue 27): the bag read back with ``rosbags`` equals TIMED.json sample by
sample; joints are matched by name (``robl_joint_<k>`` is ABB axis k, and the URDF names
its joints after ABB's axes: ``yumi_joint_<k>_l``), so the axis reordering is checked too."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from foon_drake.timed.reader import load_timed

from ..cli import cli

pytestmark = pytest.mark.drake


def read_back(bag) -> dict:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    out = {}
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out[conn.topic] = msg
    return out


def urdf_name(ros_name: str) -> str:
    side, k = ros_name.split("rob")[1].split("_joint_")
    return f"yumi_joint_{k}_{side}"


def check_bag(timed_path, out) -> None:
    proc = cli("export", timed_path, "--ros2-bag", out)
    assert proc.returncode == 0, proc.stderr
    timed = load_timed(timed_path)
    msgs = read_back(out)
    assert set(msgs) == {
        "/left_arm_controller/joint_trajectory",
        "/right_arm_controller/joint_trajectory",
        "/left_gripper_controller/joint_trajectory",
        "/right_gripper_controller/joint_trajectory",
    }
    for topic, msg in msgs.items():
        t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
        np.testing.assert_allclose(t, timed.t - timed.t[0], atol=1e-9)
        q = np.array([p.positions for p in msg.points])
        if "gripper" in topic:
            (name,) = msg.joint_names
            np.testing.assert_array_equal(q[:, 0], timed.column(name))
            continue
        for j, name in enumerate(msg.joint_names):
            np.testing.assert_array_equal(q[:, j], timed.column(urdf_name(name)))
        v = np.array([p.velocities for p in msg.points])
        # velocities: the reference's, close to the samples' differences
        dq = np.gradient(q, t, axis=0)
        assert np.abs(v - dq).max() < 0.05 * max(1.0, np.abs(dq).max())
        assert np.all(v[0] == 0) and np.all(v[-1] == 0)
        # the FollowJointTrajectory goal holds the same points
        goal = yaml.safe_load((out / f"{topic.split('/')[1]}.yaml").read_text())["trajectory"]
        assert goal["joint_names"] == list(msg.joint_names)
        np.testing.assert_array_equal(np.array([p["positions"] for p in goal["points"]]), q)


def test_one_paper_step_as_a_bag(paper_step, tmp_path):
    check_bag(paper_step, tmp_path / "bag")


@pytest.mark.slow
@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_the_paper_plans_as_bags(paper_plans, task, tmp_path):
    check_bag(paper_plans[task], tmp_path / "bag")
    # exported again into the same folder: replaced, still one bag
    check_bag(paper_plans[task], tmp_path / "bag")

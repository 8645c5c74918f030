"""Velocities and accelerations of points on one arm, for many joint states at once.

The dense check of a timing measures, at every 2 ms sample, the world velocity J_P v and
acceleration J_P a + J-dot_P v of the TCP and of the blocks it carries (ABB's Cartesian
limits, the friction limit). Drake gives them one state at a time
(``CalcJacobianTranslationalVelocity``, ``CalcBiasTranslationalAcceleration``), and the
Python round trips cost ~60 us a state; these are the same quantities for all samples in
a few numpy operations, from the plant's own joint data (the frames and axes of the chain
from the world to the TCP: no second model of the robot). Since cde3350 TOPPRA's path
terms and the whole-run optimiser's Cartesian-limit constraint use them too: equal to
Drake's to 1e-12, they moved the plans in their last bits (docs/motion.md, "ABB's Cartesian
limits in the optimiser").

For revolute joints i = 1..k with world axes a_i through origins o_i (joint velocities
v_i = q-dot_i), a point P of the last body moves with

    v_P = sum_i a_i x (P - o_i) v_i,
    a_P = J_P a + sum_i v_i [ (w_{i-1} x a_i) x (P - o_i) + a_i x (v_P - o-dot_i) ],

where w_{i-1} = sum_{j<i} a_j v_j is the angular velocity of joint i's parent and o-dot_i =
sum_{j<i} a_j v_j x (o_i - o_j) the velocity of its origin. tests/motion/test_arm_kinematics.py
compares both with Drake at random states (1e-12).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about the unit ``axis`` by ``angles`` (Rodrigues)."""
    x, y, z = axis
    c, s = np.cos(angles), np.sin(angles)
    k = 1.0 - c
    r = np.empty((len(angles), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = c + x * x * k, x * y * k - z * s, x * z * k + y * s
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = y * x * k + z * s, c + y * y * k, y * z * k - x * s
    r[:, 2, 0], r[:, 2, 1], r[:, 2, 2] = z * x * k - y * s, z * y * k + x * s, c + z * z * k
    return r


class ArmChain:
    """The kinematic chain from the world to ``frame`` of a MultibodyPlant (welds and
    revolute joints), read once from the plant."""

    def __init__(self, plant, frame):
        by_child = {}
        for index in plant.GetJointIndices():
            joint = plant.get_joint(index)
            by_child[joint.child_body().index()] = joint
        joints = []
        body = frame.body()
        while body.index() != plant.world_body().index():
            joint = by_child[body.index()]
            joints.append(joint)
            body = joint.parent_body()
        # per joint: ("weld", X_parent_child) or ("revolute", X_parent_F, X_M_child, axis,
        # position index, velocity index), 4x4 matrices
        self.steps: list[tuple] = []
        for joint in reversed(joints):
            x_pf = joint.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4()
            x_mc = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse().GetAsMatrix4()
            kind = joint.type_name()
            if kind == "weld":
                self.steps.append(("weld", x_pf @ joint.X_FM().GetAsMatrix4() @ x_mc))
            elif kind == "revolute":
                axis = np.asarray(joint.revolute_axis(), float)
                self.steps.append(
                    ("revolute", x_pf, x_mc, axis, joint.position_start(), joint.velocity_start())
                )
            else:
                raise ValueError(f"ArmChain: a {kind} joint on the way to {frame.name()}")
        self.x_body_frame = frame.GetFixedPoseInBodyFrame().GetAsMatrix4()

    def _forward(self, q: np.ndarray):
        """(R, p of ``frame`` in the world (N, 3, 3), (N, 3); joint axes and origins in the
        world (N, k, 3) each; the joints' velocity indices)."""
        n = len(q)
        rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        pos = np.zeros((n, 3))
        axes, origins, vi = [], [], []
        for step in self.steps:
            if step[0] == "weld":
                m = step[1]
                pos = pos + rot @ m[:3, 3]
                rot = rot @ m[:3, :3]
                continue
            _, x_pf, x_mc, axis, qi, v_index = step
            pos = pos + rot @ x_pf[:3, 3]
            rot = rot @ x_pf[:3, :3]
            axes.append(rot @ axis)
            origins.append(pos)
            vi.append(v_index)
            rot = rot @ _rotations(axis, q[:, qi])
            pos = pos + rot @ x_mc[:3, 3]
            rot = rot @ x_mc[:3, :3]
        m = self.x_body_frame
        pos = pos + rot @ m[:3, 3]
        rot = rot @ m[:3, :3]
        return rot, pos, np.stack(axes, 1), np.stack(origins, 1), vi

    def positions(self, q: np.ndarray, points: Sequence = ((0.0, 0.0, 0.0),)) -> np.ndarray:
        """(N, points, 3): the world positions of ``points`` (in ``frame``) at the full
        position vectors ``q`` (N, plant positions)."""
        rot, pos, *_ = self._forward(np.atleast_2d(q))
        return np.stack([pos + rot @ np.asarray(p, float) for p in points], 1)

    def terms(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, points: Sequence) -> np.ndarray:
        """(N, points, 2, 3): each point's world velocity and acceleration at the joint
        states (q, v, a), each (N, plant positions) (v, a: q-dot and q-ddot)."""
        q, v, a = np.atleast_2d(q), np.atleast_2d(v), np.atleast_2d(a)
        rot, pos, axes, origins, vi = self._forward(q)
        n, k = axes.shape[:2]
        vel = v[:, vi]  # (N, k)
        acc = a[:, vi]
        spin = axes * vel[:, :, None]  # a_j v_j
        w_before = np.concatenate([np.zeros((n, 1, 3)), np.cumsum(spin, axis=1)[:, :-1]], 1)
        o_dot = np.zeros((n, k, 3))
        for i in range(1, k):
            o_dot[:, i] = np.sum(np.cross(spin[:, :i], origins[:, i : i + 1] - origins[:, :i]), 1)
        axes_dot = np.cross(w_before, axes)
        out = np.empty((n, len(points), 2, 3))
        for m, point in enumerate(points):
            p = pos + rot @ np.asarray(point, float)
            r = p[:, None, :] - origins  # (N, k, 3)
            jac = np.cross(axes, r)  # J_P's columns
            v_p = np.sum(jac * vel[:, :, None], 1)
            bias = np.sum(
                vel[:, :, None] * (np.cross(axes_dot, r) + np.cross(axes, v_p[:, None] - o_dot)),
                1,
            )
            out[:, m, 0] = v_p
            out[:, m, 1] = np.sum(jac * acc[:, :, None], 1) + bias
        return out

"""The batched point kinematics (foon_drake/motion/segment/arm_kinematics.py) against
Drake's own Jacobians and bias accelerations, at random states of both arms, with the
points of carried blocks."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.drake


@pytest.mark.parametrize("arm", ["r", "l"])
def test_velocities_and_accelerations_equal_drakes(arm) -> None:
    from pydrake.multibody.tree import JacobianWrtVariable

    from foon_drake.motion.segment.arm_kinematics import ArmChain
    from foon_drake.workcell.layout import load_layout
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(load_layout(), held={arm: ["O1", "O2"]})
    plant, frame = scene.plant, scene.tcp_frame(arm)
    ctx = plant.CreateDefaultContext()
    chain = ArmChain(plant, frame)
    rng = np.random.default_rng(3)
    n = plant.num_positions()
    q = plant.GetPositions(ctx) + rng.uniform(-1.0, 1.0, (40, n))
    v, a = rng.uniform(-2.0, 2.0, (40, n)), rng.uniform(-8.0, 8.0, (40, n))
    points = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.0065), (0.01, -0.02, -0.03))
    got = chain.terms(q, v, a, points)
    world = plant.world_frame()
    kv = JacobianWrtVariable.kV
    for i in range(len(q)):
        plant.SetPositions(ctx, q[i])
        plant.SetVelocities(ctx, v[i])
        for m, p in enumerate(points):
            p = np.asarray(p)
            jac = plant.CalcJacobianTranslationalVelocity(ctx, kv, frame, p, world, world)
            bias = plant.CalcBiasTranslationalAcceleration(ctx, kv, frame, p, world, world)
            assert np.allclose(got[i, m, 0], jac @ v[i], rtol=0, atol=1e-12)
            assert np.allclose(got[i, m, 1], jac @ a[i] + bias.reshape(-1), rtol=0, atol=1e-11)
            x = frame.CalcPoseInWorld(ctx).multiply(p)
            assert np.allclose(chain.positions(q[i], [p])[0, 0], x, rtol=0, atol=1e-13)

"""The optimiser's Cartesian-limit constraint (segment/tcp_constraint.py) on the real YuMi plant:
its values are the points' speed and acceleration along the B-spline, its gradient matches
finite differences, and Drake's AutoDiff path gives the same."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.drake

CONTROL_POINTS = 16


@pytest.fixture(scope="module")
def setup():
    from pydrake.math import BsplineBasis, KnotVectorType

    from foon_drake.motion.candidates.situation import SceneCache
    from foon_drake.motion.config import load_motion_config
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.timing import CartesianLimit
    from foon_drake.workcell.layout import load_layout

    cache = SceneCache(load_layout())
    world = cache.get([])
    q_home = world.scene.home_positions()
    # the TCP and a point 3 cm below it, as a carried block's centre would be
    cart = CartesianLimit(
        world.plant,
        world.plant_context,
        world.scene.tcp_frame("r"),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.03)),
        1.5,
        11.0,
    )
    basis = BsplineBasis(4, CONTROL_POINTS, KnotVectorType.kClampedUniform, 0.0, 1.0)
    rng = np.random.default_rng(7)
    idx = arm_motion_limits("r").indices
    cps = np.tile(q_home, (CONTROL_POINTS, 1))
    cps[:, idx] += rng.normal(0.0, 0.3, (CONTROL_POINTS, len(idx)))
    # yield, not return: the scene cache owns the plant the limits point into (a plant
    # whose diagram is freed crashes the next kinematics built from it)
    yield load_motion_config(), cart, basis, q_home, idx, cps
    del cache, world


SAMPLES = (0.13, 0.5, 0.87)


def _constraint(setup, duration: float):
    from foon_drake.motion.segment.tcp_constraint import TcpLimitsRun, basis_weights_all

    _cfg, cart, basis, q_home, idx, cps = setup
    c = TcpLimitsRun(cart, q_home, idx, basis_weights_all(basis, SAMPLES), 1.0)
    x = np.concatenate([cps[:, idx].reshape(-1), [duration]])
    return c, x


def test_values_are_the_points_speed_and_acceleration_along_the_spline(setup) -> None:
    """Against Drake's own Jacobian and bias (timing.CartesianLimit.kinematics)."""
    from pydrake.trajectories import BsplineTrajectory

    _cfg, cart, basis, _q_home, _idx, cps = setup
    duration = 0.8
    c, x = _constraint(setup, duration)
    path = BsplineTrajectory(basis, [row.reshape(-1, 1) for row in cps])
    want = []
    for u in SAMPLES:
        q = path.value(u).reshape(-1)
        v = path.EvalDerivative(u, 1).reshape(-1) / duration
        a = path.EvalDerivative(u, 2).reshape(-1) / duration**2
        k = cart.kinematics(q, v, a)  # (points, velocity | acceleration, 3)
        want += [[p[0] @ p[0], p[1] @ p[1]] for p in k]
    np.testing.assert_allclose(c.values(x), np.ravel(want), rtol=1e-9)


def test_gradient_matches_finite_differences_and_autodiff(setup) -> None:
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    c, x = _constraint(setup, 0.8)
    values, grad = c.gradient(x)
    np.testing.assert_allclose(values, c.values(x), rtol=1e-12)
    numeric = np.empty_like(grad)
    for i in range(len(x)):
        h = 1e-6 * max(1.0, abs(x[i]))
        e = np.zeros(len(x))
        e[i] = h
        numeric[:, i] = (c.values(x + e) - c.values(x - e)) / (2 * h)
    scale = np.max(np.abs(numeric), axis=1, keepdims=True)
    assert np.max(np.abs(grad - numeric) / scale) < 1e-5
    out = c(InitializeAutoDiff(x.reshape(-1, 1)).reshape(-1))
    np.testing.assert_allclose(ExtractValue(out).reshape(-1), values, rtol=1e-12)
    np.testing.assert_allclose(ExtractGradient(out), grad, rtol=1e-12, atol=1e-9)


def test_the_optimiser_keeps_the_tcp_limits_at_its_samples(setup) -> None:
    """A minimum-time KinematicTrajectoryOptimization between two far configurations, with
    the constraint at 12 samples: at those samples the TCP's speed and acceleration, recomputed
    from the solution by timing.CartesianLimit, are within the limits; without it they are
    not (the joint limits alone let the TCP go faster)."""
    from pydrake.planning import KinematicTrajectoryOptimization
    from pydrake.solvers import Solve

    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.tcp_constraint import add_tcp_limits

    _cfg, cart, _basis, q_home, idx, _cps = setup
    lim = arm_motion_limits("r")
    q0 = q_home.copy()
    q1 = q_home.copy()
    q1[idx] += np.array([1.2, -0.6, 0.8, 0.6, -0.9, 0.5, 1.0])
    samples = np.linspace(0.0, 1.0, 14)[1:-1]
    tcp_only = type(cart)(cart.plant, cart.context, cart.frame, ((0.0, 0.0, 0.0),), 1.5, 11.0)

    def solve(with_limits: bool):
        kto = KinematicTrajectoryOptimization(len(q0), 10, 4, 2.0)
        kto.AddDurationCost(1.0)
        fixed = np.ones(len(q0), bool)
        fixed[idx] = False
        lower, upper = q0 - 3.0, q0 + 3.0
        lower[fixed] = upper[fixed] = q0[fixed]
        kto.AddPositionBounds(lower, upper)
        kto.AddVelocityBounds(-lim.full_velocity, lim.full_velocity)
        kto.AddAccelerationBounds(-lim.full_acceleration, lim.full_acceleration)
        kto.AddDurationConstraint(0.05, 5.0)
        kto.AddPathPositionConstraint(q0, q0, 0.0)
        kto.AddPathPositionConstraint(q1, q1, 1.0)
        zero = np.zeros(len(q0))
        kto.AddPathVelocityConstraint(zero, zero, 0.0)
        kto.AddPathVelocityConstraint(zero, zero, 1.0)
        if with_limits:
            add_tcp_limits(kto, tcp_only, q0, idx, samples, 1.0)
        result = Solve(kto.get_mutable_prog())
        assert result.is_success()
        path = kto.ReconstructTrajectory(result)
        worst = [0.0, 0.0]
        for u in samples:
            t = u * path.end_time()
            q, v, a = (path.EvalDerivative(t, k).reshape(-1) if k else path.value(t).reshape(-1)
                       for k in range(3))  # fmt: skip
            speed, acc = tcp_only.ratios(q, v, a)
            worst = [max(worst[0], speed), max(worst[1], acc)]
        return worst, path.end_time()

    (speed, acc), t_with = solve(True)
    assert speed <= 1.5 * (1 + 1e-4) and acc <= 11.0 * (1 + 1e-4)
    (speed0, acc0), t_without = solve(False)
    assert speed0 > 1.5 * 1.05 or acc0 > 11.0 * 1.05
    assert t_with > t_without

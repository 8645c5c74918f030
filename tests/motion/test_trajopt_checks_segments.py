"""Per-module tests of the Drake pieces: the optimiser on a two-link toy, the dense check's
sampling refinement and verdicts, segments rebuilt from their stored data."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from foon_drake.motion.config import ChecksConfig, TimingConfig, TrajoptConfig
from foon_drake.motion.failure import Failure, FailureKind

pytestmark = pytest.mark.drake

TWO_LINK = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="l1">
    <inertial><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.04 0.04"/></geometry></collision>
  </link>
  <link name="l2">
    <inertial><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def toy():
    """A planar two-link arm and a post the straight joint-space path would hit."""
    from pydrake.geometry import Cylinder
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, _scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    Parser(plant).AddModelsFromString(TWO_LINK, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        RigidTransform([0.0, 0.82, 0.0]),
        Cylinder(0.03, 0.2),
        "post",
        CoulombFriction(0.5, 0.5),
    )
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, plant.GetMyMutableContextFromRoot(context)


def _min_distance(plant, ctx, q) -> float:
    plant.SetPositions(ctx, q)
    query = plant.get_geometry_query_input_port().Eval(ctx)
    return min(p.distance for p in query.ComputeSignedDistancePairwiseClosestPoints(1.0))


def test_trajopt_keeps_clear_of_the_post_at_its_samples(toy) -> None:
    """The optimiser's minimum-distance constraints hold at the path samples it was given
    (between samples a thin obstacle can still slip through: that is why every segment is
    checked densely and re-solved with samples added, foon_drake.motion.choice.evaluate)."""
    from foon_drake.motion.segment.trajopt import line_path, optimize_segment

    plant, ctx = toy
    q0, q1 = np.array([0.0, 0.0]), np.array([2.5, 0.0])  # sweeping over +y hits the post
    line = line_path(q0, q1)
    line_clearance = min(
        _min_distance(plant, ctx, line.value(s).ravel()) for s in np.linspace(0, 1, 200)
    )
    assert line_clearance < 0
    v, a = np.full(2, 3.0), np.full(2, 10.0)
    cfg = TrajoptConfig(collision_samples=24)
    res = optimize_segment(
        plant, ctx, q0, q1, [0, 1], v, a, cfg, min_distance=0.01, extra_samples=[0.5]
    )
    path = res.path
    t0, t1 = path.start_time(), path.end_time()
    assert np.allclose(path.value(t0).ravel(), q0, atol=1e-6)
    assert np.allclose(path.value(t1).ravel(), q1, atol=1e-6)
    samples = [*np.linspace(0, 1, cfg.collision_samples + 2)[1:-1], 0.5]
    at_samples = [
        _min_distance(plant, ctx, path.value(t0 + s * (t1 - t0)).ravel()) for s in samples
    ]
    assert min(at_samples) >= 0.01 - 1e-3
    assert res.duration == pytest.approx(t1 - t0)


def test_timing_of_a_toy_path_is_time_optimal_within_limits(toy) -> None:
    from foon_drake.motion.segment.timing import parameterize
    from foon_drake.motion.segment.trajopt import line_path

    path = line_path(np.array([0.0, 0.0]), np.array([1.0, -0.5]))
    v, a = np.full(2, 2.0), np.full(2, 8.0)
    timing = parameterize(path, v, a, TimingConfig(limit_margin=1.0))
    assert not isinstance(timing, Failure)
    t = np.linspace(0, timing.duration, 400)
    qd = np.asarray(timing.trajectory.MakeDerivative(1).vector_values(list(t))).T
    assert np.max(np.abs(qd) / v) <= 1.005
    # rest to rest, joint 1 decides: a trapezoid d / v + v / a (it reaches v)
    assert timing.duration == pytest.approx(1.0 / 2.0 + 2.0 / 8.0, rel=0.01)


@pytest.fixture(scope="module")
def workcell_world():
    from foon_drake.motion.candidates.situation import SceneCache
    from foon_drake.workcell.layout import load_layout

    layout = load_layout()
    return SceneCache(layout).get([])


def test_collision_samples_are_no_further_apart_than_the_tcp_step(workcell_world) -> None:
    from foon_drake.motion.segment.checks import collision_times
    from foon_drake.motion.segment.trajopt import line_path

    q0 = workcell_world.scene.home_positions()
    q1 = q0.copy()
    q1[0] += 0.8
    path = line_path(q0, q1)
    ts = collision_times(workcell_world, path, "r", 0.005)
    tcp = np.array([workcell_world.tcp_position("r", path.value(t).ravel()) for t in ts])
    assert np.max(np.linalg.norm(np.diff(tcp, axis=0), axis=1)) <= 0.005 + 1e-9
    assert len(ts) > 41  # refined beyond the first 41 samples


def test_check_names_the_colliding_pair(workcell_world) -> None:
    """Driving the right arm's shoulder joint through the bench: a COLLISION with both bodies."""
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.checks import check_segment
    from foon_drake.motion.segment.segment_limits import SegmentLimits
    from foon_drake.motion.segment.timing import parameterize
    from foon_drake.motion.segment.trajopt import line_path

    w = workcell_world
    q0 = w.scene.home_positions()
    q1 = q0.copy()
    q1[1] -= 1.2  # joint 2 of the right arm: down into the bench
    lim = arm_motion_limits("r")
    path = line_path(q0, q1)
    timing = parameterize(path, lim.full_velocity, lim.full_acceleration, TimingConfig())
    plant = w.plant
    limits = SegmentLimits(
        lim, plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits(), None, None, 0.002
    )
    result = check_segment(w, timing.trajectory, q0, q1, limits, ChecksConfig())
    assert result.failure is not None and result.failure.kind is FailureKind.COLLISION
    assert result.worst_pair is not None and all(result.worst_pair)
    assert not result.checks.collision_free and result.colliding_t


def test_segment_survives_pickling_and_rebuilds_its_trajectory(workcell_world) -> None:
    from foon_drake.motion.candidates.ops import OpKind
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.segments import finger_profile, grip_segment, segment_from_timing
    from foon_drake.motion.segment.timing import parameterize
    from foon_drake.motion.segment.trajopt import line_path
    from foon_drake.workcell.model import Arm

    q0 = workcell_world.scene.home_positions()
    q1 = q0.copy()
    q1[:7] += 0.3
    lim = arm_motion_limits("r")
    path = line_path(q0, q1)
    timing = parameterize(path, lim.full_velocity, lim.full_acceleration, TimingConfig())
    scaling = timing.trajectory.time_scaling()
    ts = np.asarray(scaling.get_segment_times())
    sd = np.array([scaling.EvalDerivative(t, 1)[0, 0] for t in ts])
    grid = np.array([scaling.value(t)[0, 0] for t in ts])
    seg = segment_from_timing(Arm.RIGHT, OpKind.FREE, path, (ts, grid, sd))
    copy = pickle.loads(pickle.dumps(seg))
    t = np.linspace(0, seg.duration, 37)
    want = np.asarray(timing.trajectory.vector_values(list(t))).T
    assert np.allclose(copy.positions(t), want, atol=1e-9)
    grip = grip_segment(Arm.LEFT, q0, 0.0195, 0.0125, 0.025, 0.5, "close")
    x = finger_profile(np.linspace(0, grip.duration, 200), 0.0195, 0.0125, 0.025, 0.5)
    assert x[0] == pytest.approx(0.0195) and x[-1] == pytest.approx(0.0125)
    assert np.all(np.diff(x) <= 1e-12)  # closing: monotone
    assert np.max(np.abs(np.diff(x))) / (grip.duration / 199) <= 0.025 * 1.01

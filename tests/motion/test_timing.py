"""TOPPRA on optimiser paths: agreement with Drake's Toppra, the carried-parts friction limit."""

from __future__ import annotations

import numpy as np
import pytest

from foon_drake.motion.failure import Failure

pytestmark = pytest.mark.drake


@pytest.fixture(scope="module")
def setup():
    from foon_drake.motion.candidates.situation import SceneCache, WorldState
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.grasps import cell_grasps, slot_grasps
    from foon_drake.workcell.layout import load_layout
    from foon_drake.workcell.reach import solve_tcp_ik

    cfg, layout = load_motion_config(), load_layout()
    cache = SceneCache(layout)
    q_home = cache.get([]).scene.home_positions()
    state = WorldState.initial(layout, q_home)
    world = cache.get(state.blocks(layout, without_slot=1), {"r": ["O1", "O2"]})
    ik_world = cache.get(state.blocks(layout, without_slot=1))
    qa = solve_tcp_ik(
        ik_world.scene, "r", slot_grasps(layout, 1)[2].X_WPre, context=ik_world.context
    ).q
    qb = solve_tcp_ik(
        ik_world.scene,
        "r",
        cell_grasps(layout, "G5", 1, "O1")[2].X_WPre,
        q_fixed=qa,
        seeds=[qa[:7]],
        context=ik_world.context,
    ).q
    return cfg, layout, world, qa, qb


def _limits(world):
    from foon_drake.motion.limits import arm_motion_limits

    lim = arm_motion_limits("r")
    return lim.full_velocity, lim.full_acceleration, lim.indices


def test_toppra_agrees_with_drake_toppra(setup) -> None:
    from foon_drake.motion.segment.timing import drake_toppra_duration, gridpoints_for, parameterize
    from foon_drake.motion.segment.trajopt import line_path, optimize_segment

    cfg, _layout, world, qa, qb = setup
    v, a, idx = _limits(world)
    res = optimize_segment(
        world.plant, world.plant_context, qa, qb, idx, v, a, cfg.trajopt, min_distance=0.006
    )
    for path in (res.path, line_path(qa, qb)):
        grid = gridpoints_for(path, cfg.timing.gridpoints)
        ours = parameterize(path, v, a, cfg.timing, gridpoints=grid)
        m = cfg.timing.limit_margin
        theirs = drake_toppra_duration(path, world.plant, v * m, a * m, grid)
        assert not isinstance(ours, Failure) and theirs is not None
        assert ours.duration == pytest.approx(theirs, rel=0.01)


def test_friction_limit_binds_and_holds(setup) -> None:
    from foon_drake.motion.segment.checks import check_segment
    from foon_drake.motion.segment.timing import TcpAccelerationLimit, parameterize
    from foon_drake.motion.segment.trajopt import optimize_segment

    cfg, layout, world, qa, qb = setup
    v, a, idx = _limits(world)
    res = optimize_segment(
        world.plant, world.plant_context, qa, qb, idx, v, a, cfg.trajopt, min_distance=0.006
    )
    limit = TcpAccelerationLimit(
        world.plant,
        world.plant_context,
        world.scene.tcp_frame("r"),
        layout.part_type("O1").friction,
        cfg.timing.friction_safety,
        cfg.timing.gravity,
        cfg.timing.friction_polygon_sides,
    )
    free = parameterize(res.path, v, a, cfg.timing)
    carried = parameterize(
        res.path,
        v,
        a,
        cfg.timing,
        tcp_limit=limit,
        gridpoints=np.linspace(
            res.path.start_time(), res.path.end_time(), 4 * cfg.timing.gridpoints + 1
        ),
    )
    assert not isinstance(free, Failure) and not isinstance(carried, Failure)
    assert carried.duration > 1.05 * free.duration  # the friction limit binds
    lower, upper = world.plant.GetPositionLowerLimits(), world.plant.GetPositionUpperLimits()
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.segment_limits import SegmentLimits

    limits = SegmentLimits(arm_motion_limits("r"), lower, upper, None, limit, clearance=0.002)
    unlimited = check_segment(world, free.trajectory, qa, qb, limits, cfg.checks)
    assert unlimited.checks.max_friction_ratio > 1.05  # without it the loose part would slide
    ok = check_segment(world, carried.trajectory, qa, qb, limits, cfg.checks)
    assert ok.checks.max_friction_ratio <= 1.01, ok
    # and the sampled TCP acceleration itself stays inside safety x mu x (g + a_z)
    t = np.linspace(0, carried.duration, 400)
    q = np.asarray(carried.trajectory.vector_values(list(t))).T
    qd = np.asarray(carried.trajectory.MakeDerivative(1).vector_values(list(t))).T
    qdd = np.asarray(carried.trajectory.MakeDerivative(2).vector_values(list(t))).T
    acc = np.array([limit.inv_dyn(*x) for x in zip(q, qd, qdd, strict=True)])
    cap = cfg.timing.friction_safety * 0.8 * (9.81 + acc[:, 2])
    assert np.all(np.hypot(acc[:, 0], acc[:, 1]) <= cap * 1.01)

"""Continuous motion between gripper events (foon_drake/motion/continuous/fusing.py), real Drake:
the fused paper step is faster than rest to rest and, recomputed here from its trajectory by
forward kinematics and finite differences, at rest at both ends, in the vertical corridor
above the blocks, within the joint and TCP limits and collision-free; a blend that cuts the
corridor is rejected; grasp events follow the gripper segments."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from .reference.make_reference import cases
from .test_planner import recheck_timed

pytestmark = [pytest.mark.drake, pytest.mark.slow]


@pytest.fixture(scope="module")
def setting():
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import load_layout

    config = load_motion_config()
    on = replace(config, continuous=replace(config.continuous, enabled=True))
    return load_layout(), on


@pytest.fixture(scope="module")
def stacking_step_1(setting):
    """Stacking step 1 of the retrieved paper plan, planned by plan_motions with fusion on."""
    from foon_drake.motion.planner import plan_motions

    layout, config = setting
    _name, task, goal, steps = next(iter(cases()))
    return plan_motions(task, steps[:1], layout, goal=goal, config=config, progress=False)


@pytest.fixture(scope="module")
def rest_to_rest(setting):
    """The same step's chosen candidate planned rest to rest, with its candidate and planner."""
    from foon_drake.motion.candidates.candidate import IkSolver
    from foon_drake.motion.candidates.primitives import step_candidates
    from foon_drake.motion.candidates.situation import WorldState
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.choice.evaluate import CandidatePlanner, evaluate_candidates

    layout, config = setting
    _name, _task, _goal, steps = next(iter(cases()))
    planner = CandidatePlanner(layout, config)
    ik = IkSolver(layout, planner.cache, config)
    q_home = planner.cache.get([]).scene.home_positions()
    state = WorldState.initial(layout, q_home)
    cands, _bad = step_candidates(steps[0], state, layout, ik, config, load_taught())
    results = evaluate_candidates(cands, planner, None, 1)
    chosen = min((r for r in results if r.valid), key=lambda r: r.duration)
    cand = next(c for c in cands if c.name == chosen.name)
    return planner, cand, chosen


def _tcp(scene, ctx, arm: str, q: np.ndarray) -> np.ndarray:
    frame = scene.tcp_frame(arm)
    out = []
    for row in q:
        scene.plant.SetPositions(ctx, row)
        out.append(frame.CalcPoseInWorld(ctx).translation().copy())
    return np.array(out)


def test_fused_paper_step_is_faster_and_valid_recomputed_from_its_trajectory(
    stacking_step_1, setting
) -> None:
    from foon_drake.motion.candidates.ops import OpKind
    from foon_drake.motion.segment.segments import PathKind
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.model import arm_limits, tcp_limits
    from foon_drake.workcell.scene import build_planning_scene

    layout, config = setting
    (step,) = stacking_step_1.steps
    ch = step.chosen
    assert ch is not None and ch.rest_to_rest is not None
    assert ch.duration < ch.rest_to_rest - 0.05  # measured: 3.000 s vs 3.226 s
    fused = [s for s in ch.segments if s.path_kind is PathKind.FUSED]
    # approach, descend, close, lift, transfer, put down, open, retreat, return: each once
    assert fused and sum(s.ops for s in ch.segments) == 9
    scene = build_planning_scene(layout)
    ctx = scene.plant.CreateDefaultContext()
    grips = [s for s in ch.segments if s.kind is OpKind.GRIP]
    poses = [_tcp(scene, ctx, g.arm, g.q_start[None])[0] for g in grips]  # grasp, place
    cfg = config.continuous
    tcp_lim = tcp_limits()
    dt = 1e-3
    for seg in fused:
        lim = arm_limits(seg.arm)
        idx = np.arange(7) if seg.arm == "r" else np.arange(7, 14)
        t = np.arange(0.0, seg.duration, dt)
        t = np.append(t, seg.duration)
        q = seg.positions(t)
        # at rest at both ends, exactly at the pieces' ends
        assert np.allclose(q[0], seg.q_start, atol=1e-9) and np.allclose(
            q[-1], seg.q_end, atol=1e-9
        )
        v_ends = np.asarray(seg.trajectory().MakeDerivative(1).vector_values([0.0, seg.duration]))
        assert np.max(np.abs(v_ends)) < 1e-6
        # joint limits by finite differences (1 ms)
        v = np.diff(q[:, idx], axis=0) / dt
        a = np.diff(v, axis=0) / dt
        assert np.max(np.abs(v) / lim["v_upper"]) <= 1.01
        assert np.max(np.abs(a[:-1]) / lim["a_upper"]) <= 1.02
        # TCP speed and acceleration by finite differences of forward kinematics (every
        # 2 ms: second differences at 1 ms amplify rounding)
        p = _tcp(scene, ctx, seg.arm, q[::2])
        vp = np.diff(p, axis=0) / (2 * dt)
        ap = np.diff(vp, axis=0) / (2 * dt)
        assert np.max(np.linalg.norm(vp, axis=1)) <= tcp_lim.max_speed * 1.02
        assert np.max(np.linalg.norm(ap[:-1], axis=1)) <= tcp_lim.max_acceleration * 1.02
        # the vertical corridor above the grasp and the place pose
        p = _tcp(scene, ctx, seg.arm, q)
        for pose in poses:
            d = p - pose
            horizontal = np.hypot(d[:, 0], d[:, 1])
            near = (d[:, 2] <= cfg.corridor_height) & (horizontal < 0.05)
            if near.any():
                assert horizontal[near].max() <= cfg.corridor_tolerance
    # ... and the whole step, re-checked from TIMED.json alone: joint and TCP limits by finite
    # differences at 100 Hz, no collision in scenes rebuilt from the grasp events
    doc = json.loads(json.dumps(timed_document(stacking_step_1)))
    labels = [s["label"] for s in doc["steps"][0]["segments"]]
    assert "lift + transfer + put down" in labels
    assert doc["steps"][0]["rest_to_rest_duration"] == pytest.approx(ch.rest_to_rest, abs=1e-4)
    assert recheck_timed(doc) > 0


def test_grasp_events_of_a_fused_step_are_the_gripper_segments_times(stacking_step_1) -> None:
    from foon_drake.motion.candidates.ops import OpKind

    (step,) = stacking_step_1.steps
    t, grips = step.start_time, []
    for seg in step.chosen.segments:
        if seg.kind is OpKind.GRIP:
            grips.append((t, t + seg.duration))
        t += seg.duration
    (g,) = step.grasps
    (close, closed), (open_, opened) = grips
    assert (g.t_close, g.t_closed) == (
        pytest.approx(close, abs=1e-4),
        pytest.approx(closed, abs=1e-4),
    )
    assert (g.t_open, g.t_opened) == (
        pytest.approx(open_, abs=1e-4),
        pytest.approx(opened, abs=1e-4),
    )


def test_a_blend_that_cuts_the_corridor_is_rejected(rest_to_rest) -> None:
    """Blending the lift -> transfer -> put down corners down to the blocks (not only above
    the corridor) cuts the corridor: the fused check rejects it; the regular fused path, from
    the same pieces, passes."""
    from foon_drake.motion.continuous.blend import Piece, fused_path
    from foon_drake.motion.continuous.fusing import arm_runs, check_fused
    from foon_drake.motion.failure import FailureKind
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.segment_limits import SegmentLimits
    from foon_drake.motion.segment.timing import parameterize

    planner, cand, res = rest_to_rest
    lift = next(i for i, op in enumerate(cand.ops) if op.label == "lift")
    i, j = next(r for r in arm_runs(cand.ops) if r[0] == lift)
    pieces = [Piece(cand.ops[k], res.segments[k]) for k in range(i, j)]
    lim = arm_motion_limits(pieces[0].op.arm)
    v, a = lim.full_velocity, lim.full_acceleration
    world = planner.cache.get(pieces[0].op.world.obstacles, pieces[0].op.world.held)
    plant = world.plant
    limits = SegmentLimits(  # joint limits and the clearance, no Cartesian or friction limit
        lim,
        plant.GetPositionLowerLimits(),
        plant.GetPositionUpperLimits(),
        None,
        None,
        planner.layout.clearance.check,
    )
    verdicts = {}
    for name, blend_above in (("regular", None), ("cutting", 0.0)):
        fp = fused_path(planner, pieces, 1.0, blend_above=blend_above)
        timing = parameterize(
            fp.path, v, a, planner.config.timing, gridpoints=np.linspace(0, 1, 1441)
        )
        deviation = [0.0]
        verdicts[name] = (
            check_fused(
                planner,
                pieces,
                fp,
                timing.trajectory,
                pieces[0].segment.q_start,
                pieces[-1].segment.q_end,
                limits,
                deviation,
            ),
            deviation[0],
        )
    bad, deviation = verdicts["cutting"]
    assert bad.failure is not None and bad.failure.kind is FailureKind.CORRIDOR, bad.failure
    assert deviation > planner.config.continuous.corridor_tolerance
    good, deviation = verdicts["regular"]
    assert good.failure is None or good.failure.kind is not FailureKind.CORRIDOR
    assert deviation <= planner.config.continuous.corridor_tolerance


def test_fuse_result_keeps_grips_and_covers_every_op(rest_to_rest) -> None:
    from foon_drake.motion.candidates.ops import OpKind
    from foon_drake.motion.continuous.whole_run import fuse_result

    planner, cand, res = rest_to_rest
    fused = fuse_result(planner, cand, res)
    assert fused.valid and fused.duration < res.duration
    assert sum(s.ops for s in fused.segments) == len(cand.ops)
    grips = [s for s in fused.segments if s.kind is OpKind.GRIP]
    assert [g.label for g in grips] == ["close", "open"]
    assert fused.duration == pytest.approx(sum(s.duration for s in fused.segments))


def test_corridor_deviation_counts_the_path_from_the_pose_until_it_leaves_the_top() -> None:
    from foon_drake.motion.continuous.blend import Corridor

    pose = np.array([0.3, 0.1, 0.05])
    path = np.array(
        [
            [0.3, 0.1, 0.05],  # at the pose
            [0.301, 0.1, 0.07],  # 1 mm off, inside
            [0.31, 0.1, 0.095],  # 10 mm off but above the corridor: out
            [0.36, 0.1, 0.06],  # later, low again but 60 mm away: the free path's business
        ]
    )
    assert Corridor(pose, 0.04, 0.002, at_start=True).deviation(path) == pytest.approx(0.001)
    cut = path.copy()
    cut[1, 1] += 0.004  # 4.1 mm off at 20 mm above the pose
    assert Corridor(pose, 0.04, 0.002, at_start=True).deviation(cut) > 0.004
    # a path that ends at the pose is walked from its end
    assert Corridor(pose, 0.04, 0.002, at_start=False).deviation(cut[::-1]) > 0.004


def test_the_whole_run_optimisation_is_faster_and_keeps_the_corridors(rest_to_rest) -> None:
    """lift + transfer + put down of the paper step: blended (optimise_runs off), then one
    trajectory optimisation of the whole run (continuous/whole_run.py) from it - faster than the
    blend, and recomputed here from its trajectory: at rest at both ends, within the joint
    limits (finite differences), the TCP on the vertical line below the corridor height at
    both blocks, the gripper within a few degrees of its pose there."""
    from foon_drake.motion.continuous.blend import Piece
    from foon_drake.motion.continuous.fusing import arm_runs, fuse, run_limits
    from foon_drake.motion.continuous.whole_run import ORIENTATION_TOLERANCE, optimise_run
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.segment.segments import PathKind, Segment
    from foon_drake.workcell.scene import build_planning_scene

    planner, cand, res = rest_to_rest
    cfg = planner.config
    lift = next(i for i, op in enumerate(cand.ops) if op.label == "lift")
    i, j = next(r for r in arm_runs(cand.ops) if r[0] == lift)
    pieces = [Piece(cand.ops[k], res.segments[k]) for k in range(i, j)]
    planner.config = replace(cfg, continuous=replace(cfg.continuous, optimise_runs=False))
    try:
        blended = fuse(planner, pieces)
    finally:
        planner.config = cfg
    assert isinstance(blended, Segment) and blended.optimiser_duration is None
    run = optimise_run(planner, pieces, blended, run_limits(planner, pieces))
    assert isinstance(run, Segment), run
    assert run.path_kind is PathKind.FUSED and run.optimiser_duration is not None
    assert run.duration < blended.duration - 0.05  # measured 0.605 s against 0.734 s
    assert run.lower_bound == pytest.approx(blended.lower_bound)
    dt = 1e-3
    t = np.append(np.arange(0.0, run.duration, dt), run.duration)
    q = run.positions(t)
    assert np.allclose(q[0], pieces[0].segment.q_start, atol=1e-9)
    assert np.allclose(q[-1], pieces[-1].segment.q_end, atol=1e-9)
    ends = np.asarray(run.trajectory().MakeDerivative(1).vector_values([0.0, run.duration]))
    assert np.max(np.abs(ends)) < 1e-6
    lim = arm_motion_limits(run.arm)
    v = np.diff(q[:, lim.indices], axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.max(np.abs(v) / lim.velocity) <= 1.01
    assert np.max(np.abs(a[:-1]) / lim.acceleration) <= 1.02
    scene = build_planning_scene(planner.layout)
    ctx = scene.plant.CreateDefaultContext()
    frame = scene.tcp_frame(run.arm)
    poses = []
    for row in q:
        scene.plant.SetPositions(ctx, row)
        poses.append(frame.CalcPoseInWorld(ctx))
    p = np.array([x.translation() for x in poses])
    h, tol = cfg.continuous.corridor_height, cfg.continuous.corridor_tolerance
    for k in (0, len(q) - 1):  # the grasp and the place pose
        d = p - p[k]
        horizontal = np.hypot(d[:, 0], d[:, 1])
        near = (d[:, 2] <= h) & (horizontal < 0.05)
        assert near.sum() > 20 and horizontal[near].max() <= tol
        tilt = [
            abs(poses[k].rotation().inverse().multiply(x.rotation()).ToAngleAxis().angle())
            for x, inside in zip(poses, near, strict=True)
            if inside
        ]
        assert max(tilt) <= ORIENTATION_TOLERANCE + np.radians(1.0)

"""The motion level: every step of a task plan -> the minimum-time valid trajectory.

For each step (in execution order, each in the world the steps before it left): generate
candidates (arm, stock slot, grasp yaws, taught via-points; all IK solved; candidates/),
plan them by branch and bound (optimise, TOPPRA, dense check; choice/) and keep the
fastest valid one.  With ``workers > 1`` candidates run in worker processes that build their
own scenes.  The data flow and its types are drawn in docs/motion.md.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor

from foon_drake.errors import InputError
from foon_drake.foon.model import AssemblyState
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.candidates.candidate import IkSolver
from foon_drake.motion.candidates.situation import SceneCache, WorldState
from foon_drake.motion.candidates.steps import MotionStep, advance, why_not_startable
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.motion.choice.evaluate import (
    CandidatePlanner,
    CandidateResult,
    init_worker,
    warm_up,
)
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.continuous.whole_run import fuse_chosen
from foon_drake.motion.dual_planner import plan_dual
from foon_drake.motion.failure import explain
from foon_drake.motion.planning import Planning, grasp_events, progress_bar, step_candidates_of
from foon_drake.motion.segment.store import TrajectoryStore
from foon_drake.timed.results import GraspEvent, ScheduleKind, StepResult, TimedPlan
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, arm_joint_names


def plan_motions(
    task: str,
    steps: Sequence[MotionStep],
    layout: Workcell,
    *,
    goal: AssemblyState | None = None,
    workers: int = 1,
    progress: bool = True,
    config: MotionConfig | None = None,
    taught: Sequence[TaughtVia] = (),
    layout_path: str | None = None,
    initial_cells: Mapping[str, Sequence[str]] | None = None,
    stop_at_failure: bool = True,
    source: str = "<plan>",
    schedule: ScheduleKind = ScheduleKind.SEQUENTIAL,
    scenes: SceneCache | None = None,
    store: TrajectoryStore | None = None,
) -> TimedPlan:
    """Timed, collision-checked trajectories for every step of a task plan.

    ``schedule`` DUAL puts the steps on both arms at once (each step planned in a world safe
    for any order, the makespan minimised, arm-arm conflicts resolved by delays:
    docs/motion.md, "Two-arm schedule"); SEQUENTIAL does one step at a time in plan order.

    ``initial_cells`` puts stacks in the grid at the start (default: empty grid, full stock);
    ``taught``: the workcell's via-points (the commands load plans/taught).  A step that
    cannot start in the world the steps before it leave raises InputError (naming ``source``
    and the step); a step without a valid trajectory is reported in the result.

    ``scenes``: planning scenes of ``layout`` built before (a worker that plans many units
    builds them once, :mod:`foon_drake.measure.units`); scenes are keyed by their contents,
    so the result is the same as with fresh ones. ``store``: the trajectory store whose
    pieces are reused and which keeps the new ones (motion/segment/store.py; the same plan
    as without it).
    """
    start = time.perf_counter()
    config = config or MotionConfig()  # the shipped plans/motion.yaml's values
    taught = list(taught)
    cache = scenes if scenes is not None else SceneCache(layout)
    ik = IkSolver(layout, cache, config)
    base = cache.get([])
    q_home = base.scene.home_positions()
    state = WorldState.initial(layout, q_home, initial_cells)
    _check_startable(steps, state.copy(), layout, source)
    planner = CandidatePlanner(layout, config, scenes, store) if workers <= 1 else None
    pool = (
        ProcessPoolExecutor(workers, initializer=init_worker, initargs=(layout, config, store))
        if workers > 1
        else None
    )
    if pool is not None:  # start the workers now: they load Drake while IK runs here
        for _ in range(workers):
            pool.submit(warm_up)
    initial_stock = dict(state.stock)
    ctx = Planning(layout, config, taught, ik, planner, pool, workers, progress)
    info = None
    try:
        if schedule is not ScheduleKind.SEQUENTIAL:
            results, info = plan_dual(ctx, steps, q_home, initial_cells, base, cache, schedule)
        else:
            results = _plan_sequential(ctx, steps, state, q_home, stop_at_failure)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return TimedPlan(
        task=task,
        layout=layout,
        layout_path=layout_path or layout.source,
        steps=results,
        planning_seconds=time.perf_counter() - start,
        q_home=q_home,
        position_names=_position_names(base.scene),
        rate_hz=config.output.rate_hz,
        initial_stock=initial_stock,
        goal=goal,
        schedule=info,
        initial_cells={c: tuple(p) for c, p in sorted((initial_cells or {}).items()) if p},
    )


def _check_startable(steps: Sequence[MotionStep], abstract: WorldState, layout, source) -> None:
    """InputError naming the first step that cannot start in the world the steps before it
    leave (before anything is planned)."""
    for step in steps:
        why = why_not_startable(step, abstract, layout)
        if why:
            raise InputError(why, source, f"step {step.index + 1}")
        advance(abstract, step)


def _plan_sequential(ctx: Planning, steps, state, q_home, stop_at_failure) -> list[StepResult]:
    """One step at a time in plan order, each with its fastest candidate."""
    results: list[StepResult] = []
    t_now = 0.0
    outer = progress_bar(len(steps), "motion steps", ctx.progress)
    for step in steps:
        raise_if_interrupted()
        t0 = time.perf_counter()
        cands, bad = step_candidates_of(
            step, state, ctx.layout, ctx.ik, ctx.config, ctx.taught, ctx.pool
        )
        evaluated = ctx.evaluate(cands, f"step {step.index + 1} candidates")
        everything = evaluated + [CandidateResult.infeasible(b) for b in bad]
        valid = [r for r in evaluated if r.valid]
        chosen = min(valid, key=lambda r: r.duration) if valid else None
        grasps: list[GraspEvent] = []
        failure = None
        if chosen is None:
            failure = explain(r.failure for r in everything if r.failure is not None)
        else:
            cand = next(c for c in cands if c.name == chosen.name)
            if ctx.config.continuous.enabled:  # stop only at gripper events
                chosen = fuse_chosen(cand, chosen, ctx.planner, ctx.pool)
            grasps = grasp_events(step.index, cand, chosen, t_now)
            state = WorldState(cand.after.stock, cand.after.cells, q_home.copy())
        results.append(
            StepResult(step, t_now, chosen, everything, grasps, time.perf_counter() - t0, failure)
        )
        outer.update(1)
        if chosen is None and stop_at_failure:
            break
        t_now += chosen.duration if chosen else 0.0
    outer.close()
    return results


def _position_names(scene) -> list[str]:
    names = [""] * scene.plant.num_positions()
    for arm in ARMS:
        for i, n in zip(scene.arm_position_indices(arm), arm_joint_names(arm), strict=True):
            names[i] = n
    return names

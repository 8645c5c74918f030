"""The motion level: every step of a task plan -> the minimum-time valid trajectory.

For each step (in execution order, each in the world the steps before it left): generate
candidates (arm, stock slot, grasp yaws, taught via-points; all IK solved; primitives.py),
plan them by branch and bound (optimise, TOPPRA, dense check; evaluate.py) and keep the
fastest valid one.  With ``workers > 1`` candidates run in worker processes that build their
own scenes.  The data flow and its types are drawn in docs/motion.md.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.model import Action, AssemblyState
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.config import MotionConfig, load_config
from foon_drake.motion.continuous import fuse_chosen
from foon_drake.motion.evaluate import (
    CandidatePlanner,
    CandidateResult,
    candidates_in_worker,
    evaluate_candidates,
    init_worker,
    warm_up,
)
from foon_drake.motion.failure import Failure, FailureKind, explain
from foon_drake.motion.primitives import (
    Candidate,
    IkSolver,
    arms_label,
    step_candidates,
    transfer_candidates,
)
from foon_drake.motion.situation import SceneCache, WorldState
from foon_drake.motion.steps import MotionStep, advance, why_not_startable
from foon_drake.motion.taught import TaughtVia, load_taught
from foon_drake.motion.timed_json import GraspEvent
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, Arm, arm_joint_names


@dataclass
class StepResult:
    """One step planned: the chosen candidate (None: no valid one) and every candidate."""

    step: MotionStep
    start_time: float
    chosen: CandidateResult | None
    candidates: list[CandidateResult]
    grasps: list[GraspEvent]
    planning_seconds: float
    failure: Failure | None = None

    @property
    def ok(self) -> bool:
        return self.chosen is not None

    @property
    def duration(self) -> float:
        return self.chosen.duration if self.chosen else 0.0

    @property
    def reason(self) -> str | None:
        return None if self.failure is None else str(self.failure)

    def search(self) -> dict[str, int]:
        """How the branch and bound went: candidates built (and without IK), planned, and
        pruned by the bound before or during planning."""
        return {
            "candidates": len(self.candidates),
            "without_ik": sum(
                1
                for c in self.candidates
                if c.failure and c.failure.kind is FailureKind.UNREACHABLE and not c.planned
            ),
            "planned": sum(c.planned for c in self.candidates),
            "pruned_before_planning": sum(c.pruned and not c.planned for c in self.candidates),
            "stopped_by_bound": sum(c.pruned and c.planned for c in self.candidates),
            "valid": sum(c.valid for c in self.candidates),
        }

    @property
    def arm_label(self) -> str | None:
        return arms_label(self.chosen.arms) if self.chosen else None

    def label(self) -> str:
        return self.step.label()


@dataclass
class TimedPlan:
    """Timed trajectories of a whole task plan (foon_drake.motion.timed_json writes it)."""

    task: str
    layout: Workcell
    layout_path: str
    steps: list[StepResult]
    planning_seconds: float
    q_home: np.ndarray
    position_names: list[str]
    rate_hz: float = 100.0
    initial_stock: dict[int, str] = field(default_factory=dict)
    goal: AssemblyState | None = None

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.steps)

    @property
    def failures(self) -> list[StepResult]:
        return [s for s in self.steps if not s.ok]

    @property
    def total_duration(self) -> float:
        return sum(s.duration for s in self.steps)

    def failure_line(self) -> str | None:
        if self.ok:
            return None
        f = self.failures[0]
        return f"{f.label()} cannot be executed: {f.reason}"


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not enabled, leave=False)


def plan_motions(
    task: str,
    steps: Sequence[MotionStep],
    layout: Workcell,
    *,
    goal: AssemblyState | None = None,
    workers: int = 1,
    progress: bool = True,
    config: MotionConfig | None = None,
    taught: Sequence[TaughtVia] | None = None,
    layout_path: str | None = None,
    initial_cells: Mapping[str, Sequence[str]] | None = None,
    stop_at_failure: bool = True,
    source: str = "<plan>",
) -> TimedPlan:
    """Timed, collision-checked trajectories for every step of a task plan.

    ``initial_cells`` puts stacks in the grid at the start (default: empty grid, full stock);
    ``taught`` via-points default to plans/taught.  A step that cannot start in the world
    the steps before it leave raises InputError (naming ``source`` and the step); a step
    without a valid trajectory is reported in the result.
    """
    start = time.perf_counter()
    config = config or load_config()
    taught = load_taught() if taught is None else list(taught)
    cache = SceneCache(layout)
    ik = IkSolver(layout, cache, config)
    base = cache.get([])
    q_home = base.scene.home_positions()
    state = WorldState.initial(layout, q_home, initial_cells)
    abstract = state.copy()
    for step in steps:
        why = why_not_startable(step, abstract, layout)
        if why:
            raise InputError(why, source, f"step {step.index + 1}")
        advance(abstract, step)
    planner = CandidatePlanner(layout, config) if workers <= 1 else None
    pool = (
        ProcessPoolExecutor(workers, initializer=init_worker, initargs=(layout, config))
        if workers > 1
        else None
    )
    if pool is not None:  # start the workers now: they load Drake while IK runs here
        for _ in range(workers):
            pool.submit(warm_up)
    results: list[StepResult] = []
    t_now = 0.0
    initial_stock = dict(state.stock)
    try:
        outer = _progress(len(steps), "motion steps", progress)
        for step in steps:
            raise_if_interrupted()
            t0 = time.perf_counter()
            cands, bad = _candidates(step, state, layout, ik, config, taught, pool)
            bar = _progress(len(cands), f"step {step.index + 1} candidates", progress)
            evaluated = evaluate_candidates(cands, planner, pool, workers, bar)
            bar.close()
            everything = evaluated + [CandidateResult.infeasible(b) for b in bad]
            valid = [r for r in evaluated if r.valid]
            chosen = min(valid, key=lambda r: r.duration) if valid else None
            grasps: list[GraspEvent] = []
            failure = None
            if chosen is None:
                failure = explain(r.failure for r in everything if r.failure is not None)
            else:
                cand = next(c for c in cands if c.name == chosen.name)
                if config.continuous.enabled:  # stop only at gripper events
                    chosen = fuse_chosen(cand, chosen, planner, pool)
                grasps = grasp_events(step.index, cand, chosen, t_now)
                state = WorldState(cand.after.stock, cand.after.cells, q_home.copy())
            results.append(
                StepResult(
                    step, t_now, chosen, everything, grasps, time.perf_counter() - t0, failure
                )
            )
            outer.update(1)
            if chosen is None and stop_at_failure:
                break
            t_now += chosen.duration if chosen else 0.0
        outer.close()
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
    )


def _candidates(step, state, layout, ik, config, taught, pool):
    """A step's candidates; with a worker pool the left arm's IK runs in a worker while the
    main process solves the right arm's (the same list, in the same order: each arm's
    candidates sorted by lower bound, the right arm's first among equal bounds)."""
    if pool is None or step.action is Action.SWITCH:
        return step_candidates(step, state, layout, ik, config, taught)
    left = pool.submit(candidates_in_worker, step, state, taught, (Arm.LEFT,))
    right, bad_right = transfer_candidates(
        step, state, layout, ik, config, taught, arms=(Arm.RIGHT,)
    )
    left_cands, bad_left = left.result()
    return sorted(right + left_cands, key=lambda c: c.lower_bound), bad_right + bad_left


def grasp_events(
    step_index: int, cand: Candidate, res: CandidateResult, t0: float
) -> list[GraspEvent]:
    """The candidate's carries with plan times: each op's start is the sum of the segments
    before it (the fingers start closing at ``t_close``, hold from ``t_closed``, ...).  A
    fused segment covers several ops (``Segment.ops``); grips are never fused, so every
    grip and the op after it start a segment."""
    starts: dict[int, float] = {}
    op, t = 0, 0.0
    for s in res.segments:
        starts[op] = t
        op, t = op + s.ops, t + s.duration
    starts[op] = t

    def at(op: int) -> float:
        return round(float(t0 + starts[op]), 4)

    return [
        GraspEvent(
            step=step_index,
            arm=c.arm,
            parts=c.parts,
            from_slot=c.from_slot,
            from_cell=c.from_cell,
            from_level=c.from_level,
            to_cell=c.to_cell,
            to_level=c.to_level,
            t_close=at(c.close_op),
            t_closed=at(c.close_op + 1),
            t_open=at(c.open_op),
            t_opened=at(c.open_op + 1),
        )
        for c in cand.carries
    ]


def _position_names(scene) -> list[str]:
    names = [""] * scene.plant.num_positions()
    for arm in ARMS:
        for i, n in zip(scene.arm_position_indices(arm), arm_joint_names(arm), strict=True):
            names[i] = n
    return names

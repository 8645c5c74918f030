"""What planning a step needs, shared by the two schedules (foon_drake.motion.planner).

:class:`Planning` carries the workcell, settings, taught via-points, IK and where candidates
are planned (here or in a worker pool); :func:`step_candidates_of` builds a step's candidates
(both arms' IK at once with a pool); :func:`grasp_events` puts a chosen candidate's carries
on the plan's clock.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from foon_drake.foon.model import Action
from foon_drake.motion.candidates.candidate import Candidate, IkSolver
from foon_drake.motion.candidates.primitives import step_candidates
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.motion.candidates.transfer import transfer_candidates
from foon_drake.motion.choice.evaluate import (
    CandidatePlanner,
    CandidateResult,
    candidates_in_worker,
    evaluate_candidates,
)
from foon_drake.motion.config import MotionConfig
from foon_drake.timed.results import GraspEvent
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm


def progress_bar(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not enabled, leave=False)


@dataclass
class Planning:
    """What planning a step needs, passed around by the two schedules."""

    layout: Workcell
    config: MotionConfig
    taught: Sequence[TaughtVia]
    ik: IkSolver
    planner: CandidatePlanner | None
    pool: ProcessPoolExecutor | None
    workers: int
    progress: bool

    def evaluate(self, cands, desc: str) -> list[CandidateResult]:
        bar = progress_bar(len(cands), desc, self.progress)
        try:
            return evaluate_candidates(cands, self.planner, self.pool, self.workers, bar)
        finally:
            bar.close()


def step_candidates_of(step, state, layout, ik, config, taught, pool):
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

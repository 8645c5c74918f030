"""Evaluating candidates: optimise, time (TOPPRA) and check every op of a candidate, and
choose among a step's candidates by branch and bound.

:class:`CandidatePlanner` plans one candidate op by op and stops as soon as it cannot beat the
best valid duration found so far (its elapsed time plus the bang-bang bounds of the ops
left).  :func:`evaluate_candidates` plans a step's candidates in increasing lower-bound order
and skips every candidate whose lower bound cannot beat the best valid duration found; the
bound is a true lower bound (foon_drake.motion.bounds), so the minimum over the valid
candidates is the same as exhaustive evaluation would give.  With a process pool, candidates
run in worker processes that each build their own scenes.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.bounds import segment_lower_bound, synchronised_trapezoid_time
from foon_drake.motion.candidates.candidate import Candidate, IkSolver, Infeasible
from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.candidates.situation import SceneCache
from foon_drake.motion.candidates.transfer import transfer_candidates
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.segment.checks import CheckResult, Checks, check_segment
from foon_drake.motion.segment.retime import time_and_check
from foon_drake.motion.segment.segment_limits import SegmentLimits, segment_limits
from foon_drake.motion.segment.segments import PathKind, Segment, grip_segment, segment_from_timing
from foon_drake.motion.segment.store import TrajectoryStore, op_piece
from foon_drake.motion.segment.timing import (
    Timing,
)
from foon_drake.motion.segment.trajopt import line_path, optimize_segment
from foon_drake.timed.results import arms_label
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm, finger_limits, tcp_limits


@dataclass
class CandidateResult:
    """A candidate planned (or why not): its timed segments and what the checks measured."""

    name: str
    arms: tuple[Arm, ...]
    lower_bound: float
    solve_seconds: float = 0.0
    duration: float | None = None  # set when valid
    failure: Failure | None = None
    segments: list[Segment] = field(default_factory=list)
    checks: Checks | None = None  # the worst over the segments, when valid
    planned: bool = False  # its planning started (False: pruned by its bound, or no IK)
    taught: str | None = None  # the taught via-points it passes through
    rest_to_rest: float | None = None  # fused (continuous/fusing.py): its rest-to-rest duration

    @property
    def valid(self) -> bool:
        return self.failure is None and self.duration is not None

    @property
    def pruned(self) -> bool:
        return self.failure is not None and self.failure.kind is FailureKind.PRUNED

    @property
    def without_ik(self) -> bool:
        """Built but never planned: no collision-free IK for one of its poses."""
        return (
            self.failure is not None
            and self.failure.kind is FailureKind.UNREACHABLE
            and not self.planned
        )

    @property
    def reason(self) -> str | None:
        return None if self.failure is None else str(self.failure)

    @classmethod
    def infeasible(cls, bad: Infeasible) -> CandidateResult:
        return cls(bad.name, bad.arms, math.inf, failure=bad.failure)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "arm": arms_label(self.arms),
            "valid": self.valid,
            "duration": None if self.duration is None else round(self.duration, 4),
            # no bound without IK: JSON has no infinity
            "lower_bound": round(self.lower_bound, 4) if math.isfinite(self.lower_bound) else None,
            "reason": self.reason,
            "failure": None if self.failure is None else self.failure.kind.value,
            "solve_seconds": round(self.solve_seconds, 3),
        }


class CandidatePlanner:
    """Plans candidates on its own scene cache (one per worker process)."""

    def __init__(
        self,
        layout: Workcell,
        config: MotionConfig,
        cache: SceneCache | None = None,
        store: TrajectoryStore | None = None,
    ):
        self.layout, self.config = layout, config
        self.cache = cache if cache is not None else SceneCache(layout)
        self.store = store  # pieces planned before, by any plan (motion/segment/store.py)
        self.fingers = finger_limits()
        self.tcp = tcp_limits()
        self._memo: dict[tuple, tuple[object, Segment | Failure]] = {}
        self._limits: dict[tuple, tuple[object, SegmentLimits]] = {}

    def run(self, cand: Candidate, bound: float = math.inf) -> CandidateResult:
        """Plan ``cand`` op by op; give up once it cannot finish under ``bound``."""
        start = time.perf_counter()
        q = cand.q_start.copy()
        segs: list[Segment] = []
        total = 0.0
        remaining = cand.lower_bound

        def result(**kw) -> CandidateResult:
            return CandidateResult(
                cand.name,
                cand.arms,
                cand.lower_bound,
                time.perf_counter() - start,
                segments=segs,
                planned=True,
                taught=cand.taught,
                **kw,
            )

        for op in cand.ops:
            if op.kind is OpKind.GRIP:
                f = self.fingers
                seg = grip_segment(
                    op.arm, q, op.finger_from, op.finger_to, f.velocity, f.acceleration, op.label
                )
                remaining -= seg.duration
            else:
                lim = arm_motion_limits(op.arm)
                remaining -= segment_lower_bound(
                    q[lim.indices], op.q_end[lim.indices], lim.velocity, lim.acceleration
                )
                planned = self.arm_segment(op, q)
                if isinstance(planned, Failure):
                    return result(failure=planned.prefixed(op.label))
                seg = planned
                q = op.q_end
            segs.append(seg)
            total += seg.duration
            at_least = total + max(remaining, 0.0)
            if at_least >= bound:
                return result(
                    failure=Failure(
                        FailureKind.PRUNED,
                        f"pruned: cannot beat {bound:.3f} s (at least {at_least:.3f} s)",
                    )
                )
        checks = Checks.worst(s.checks for s in segs if s.checks is not None)
        return result(duration=total, checks=checks)

    def arm_segment(self, op: Op, q0: np.ndarray) -> Segment | Failure:
        """A checked, timed segment for ``op``.  A free op is optimised (KTO, then TOPPRA);
        the joint-space straight line between the same configurations is timed and checked
        too, and the faster valid one is kept (the line is often within 2 % of the bound,
        while the optimiser's shortest-path cost does not aim at minimum time)."""
        if op.kind is OpKind.LINE:
            return self._plan(op, q0, as_line=True)
        opt = self._plan(op, q0, as_line=False)
        if not self.config.trajopt.try_line:
            return opt
        line = self._plan(op, q0, as_line=True)
        if isinstance(line, Segment) and (isinstance(opt, Failure) or line.duration < opt.duration):
            if isinstance(opt, Segment):
                line.optimiser_duration = opt.optimiser_duration
                line.trajopt_seconds = opt.trajopt_seconds
                line.optimised_path_duration = opt.duration
            return line
        return opt

    def limits(self, world, op: Op) -> SegmentLimits:
        """The limits of ``op``'s arm with its load in ``world`` (:meth:`limits_of`)."""
        return self.limits_of(world, op.arm, tuple(op.world.held.get(op.arm, ())), op.carry)

    def limits_of(self, world, arm: Arm, held: tuple[str, ...], carry: bool) -> SegmentLimits:
        """The limits of ``arm`` carrying ``held`` in ``world``, built once per arm, load and
        world: they depend on nothing else (docs/motion.md, "ABB's Cartesian limits")."""
        key = (id(world), arm, held, carry)
        if key not in self._limits:  # the world kept with it: its id is not reused meanwhile
            made = segment_limits(world, arm, held, carry, self.layout, self.config, self.tcp)
            self._limits[key] = (world, made)
        return self._limits[key][1]

    def _plan(self, op: Op, q0: np.ndarray, as_line: bool) -> Segment | Failure:
        world = self.cache.get(op.world.obstacles, op.world.held)
        key = (id(world), as_line, q0.tobytes(), op.q_end.tobytes(), op.allowed)
        if key not in self._memo:  # the world kept with it: its id is not reused meanwhile
            stored = (
                None if self.store is None else self.store.key("segment", op_piece(op, q0, as_line))
            )
            value = None if stored is None else self.store.get("segment", stored)
            if value is None:
                value = self._plan_uncached(world, op, q0, self.limits(world, op), as_line)
                if stored is not None:
                    self.store.put("segment", stored, value)
            self._memo[key] = (world, value)
        return self._memo[key][1]

    def _plan_uncached(self, world, op: Op, q0, limits: SegmentLimits, as_line: bool):
        """Optimise (or take the line), time and check; a collision between the optimiser's
        samples constrains it there and it solves again (``trajopt.retries`` times)."""
        cfg = self.config
        idx, v, a = limits.joints.indices, limits.v, limits.a
        bounds = {
            "lower_bound": segment_lower_bound(q0[idx], op.q_end[idx], v[idx], a[idx]),
            "trapezoid": synchronised_trapezoid_time(q0[idx], op.q_end[idx], v[idx], a[idx]),
        }
        if np.max(np.abs(op.q_end - q0)) < 1e-9:
            return Failure(FailureKind.ZERO_LENGTH, "zero-length segment")
        extra: list[float] = []
        guess = None
        failure = Failure(FailureKind.COLLISION, "no collision-free path")
        for _ in range(1 if as_line else cfg.trajopt.retries + 1):
            path, t_opt, t_solve = self._path(world, op, q0, limits, as_line, guess, extra)

            def check(timing: Timing) -> CheckResult:
                return check_segment(
                    world, timing.trajectory, q0, op.q_end, limits, cfg.checks, allowed=op.allowed
                )

            timed = time_and_check(path, limits, cfg, check)
            if isinstance(timed, Failure):
                failure = timed
                break
            timing, grid, checked = timed
            if checked.ok:
                return _checked_segment(
                    op, path, timing, grid, checked, as_line, t_opt, t_solve, bounds
                )
            failure = checked.failure
            if as_line or not checked.colliding_t:
                break
            # collided between the optimiser's samples: constrain there and solve again
            extra += _colliding_path_parameters(path, timing, checked)
            guess = path
        if failure.kind is FailureKind.COLLISION:
            failure = Failure(failure.kind, f"no collision-free path ({failure.detail})")
        return failure

    def _path(self, world, op: Op, q0, limits: SegmentLimits, as_line: bool, guess, extra):
        """(path, the optimiser's duration or None, its solve seconds)."""
        if as_line:
            return line_path(q0, op.q_end), None, 0.0
        res = optimize_segment(
            world.plant,
            world.plant_context,
            q0,
            op.q_end,
            limits.joints.indices,
            limits.v,
            limits.a,
            self.config.trajopt,
            min_distance=limits.optimiser_clearance,
            initial_guess=guess,
            extra_samples=extra,
        )
        return res.path, res.duration, res.seconds


def _checked_segment(op: Op, path, timing, grid, checked, as_line, t_opt, t_solve, bounds):
    """The picklable segment of a path that was timed and passed its check."""
    scaling = timing.trajectory.time_scaling()
    ts = np.asarray(scaling.get_segment_times())
    sd = np.array([scaling.EvalDerivative(t, 1)[0, 0] for t in ts])
    return segment_from_timing(
        op.arm,
        op.kind,
        path,
        (ts, grid, sd),
        label=op.label,
        optimiser_duration=t_opt,
        path_kind=PathKind.LINE if as_line else PathKind.OPTIMISED,
        toppra_seconds=timing.seconds,
        trajopt_seconds=t_solve,
        checks=checked.checks,
        **bounds,
    )


def _colliding_path_parameters(path, timing, checked) -> list[float]:
    """Path parameters in [0, 1] of (at most about six of) the samples that collided."""
    scaling = timing.trajectory.time_scaling()
    span = path.end_time() - path.start_time()
    return [
        float(np.clip((scaling.value(t)[0, 0] - path.start_time()) / span, 0.0, 1.0))
        for t in checked.colliding_t[:: max(1, len(checked.colliding_t) // 6)]
    ]


# Worker processes: one planner each, built on first use.
_PLANNER: CandidatePlanner | None = None


def init_worker(layout: Workcell, config: MotionConfig, store: TrajectoryStore | None) -> None:
    """Process-pool initializer: this worker's planner (on the same trajectory store).
    Workers ignore Ctrl-C: the main process handles it and shuts the pool down."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    global _PLANNER
    _PLANNER = CandidatePlanner(layout, config, store=store)


def worker_planner() -> CandidatePlanner:
    """This worker process's planner (after :func:`init_worker`)."""
    assert _PLANNER is not None
    return _PLANNER


def warm_up() -> bool:
    """Build the empty scene (imports, parsing) while the main process solves IK."""
    assert _PLANNER is not None
    _PLANNER.cache.get([])
    return True


def run_in_worker(cand: Candidate, bound: float) -> CandidateResult:
    assert _PLANNER is not None
    return _PLANNER.run(cand, bound)


def candidates_in_worker(step, state, taught, arms) -> tuple[list, list]:
    """One arm's transfer candidates (IK) built in a worker while the main process builds
    the other arm's: the same candidates as building both in one process."""
    assert _PLANNER is not None
    ik = IkSolver(_PLANNER.layout, _PLANNER.cache, _PLANNER.config)
    return transfer_candidates(step, state, _PLANNER.layout, ik, _PLANNER.config, taught, arms=arms)


def _pruned_by_bound(c: Candidate, best: float) -> CandidateResult:
    return CandidateResult(
        c.name,
        c.arms,
        c.lower_bound,
        failure=Failure(
            FailureKind.PRUNED, f"pruned: lower bound {c.lower_bound:.3f} s >= best {best:.3f} s"
        ),
    )


def evaluate_candidates(
    cands: Sequence[Candidate],
    planner: CandidatePlanner | None,
    pool: ProcessPoolExecutor | None = None,
    workers: int = 1,
    bar=None,
    prune: bool = True,
) -> list[CandidateResult]:
    """Plan candidates in lower-bound order, pruning those that cannot beat the best."""
    results: list[CandidateResult] = []
    best = math.inf

    def record(_c: Candidate, r: CandidateResult) -> None:
        nonlocal best
        results.append(r)
        if r.valid and r.duration < best:
            best = r.duration
        if bar is not None:
            bar.update(1)

    _plan_in_bound_order(
        cands, lambda _c: best if prune else math.inf, record, planner, pool, workers
    )
    return results


def evaluate_per_arm(
    cands: Sequence[Candidate],
    planner: CandidatePlanner | None,
    pool: ProcessPoolExecutor | None = None,
    workers: int = 1,
    bar=None,
) -> tuple[dict[tuple, CandidateResult], list[CandidateResult]]:
    """The fastest valid candidate of each arm (or pair of arms) over all its stock slots, by
    branch and bound over every candidate at once (in lower-bound order, in parallel over
    the pool's workers): a candidate is planned only while it can beat its arms' best.
    Returns ({(arms, slot): best}, one entry per arms; every result)."""
    best: dict[tuple, tuple[Candidate, CandidateResult]] = {}  # arms -> fastest
    results: list[CandidateResult] = []

    def bound_for(c: Candidate) -> float:
        return best[c.arms][1].duration if c.arms in best else math.inf

    def rank(c: Candidate, r: CandidateResult) -> tuple:  # equal durations: the lower slot
        return (r.duration, -1 if c.slot is None else c.slot)

    def record(c: Candidate, r: CandidateResult) -> None:
        results.append(r)
        if r.valid and (c.arms not in best or rank(c, r) < rank(*best[c.arms])):
            best[c.arms] = (c, r)
        if bar is not None:
            bar.update(1)

    _plan_in_bound_order(cands, bound_for, record, planner, pool, workers)
    return {(c.arms, c.slot): r for c, r in best.values()}, results


def evaluate_groups(
    groups: Sequence[Sequence[Candidate]],
    known: Sequence[CandidateResult | None],
    planner: CandidatePlanner | None,
    pool: ProcessPoolExecutor | None = None,
    workers: int = 1,
    bar=None,
) -> tuple[list[CandidateResult | None], list[list[CandidateResult]]]:
    """The best valid result of each group of candidates (None: none), by one branch and
    bound over all groups at once (lower-bound order, the pool's workers): a candidate is
    planned only while it can beat its group's best, which starts at ``known[i]`` (a valid
    result of group i found before, or None).  Returns (each group's best, each group's
    results)."""
    index = {id(c): i for i, group in enumerate(groups) for c in group}
    best = list(known)
    results: list[list[CandidateResult]] = [[] for _ in groups]

    def bound_for(c: Candidate) -> float:
        b = best[index[id(c)]]
        return math.inf if b is None else b.duration

    def record(c: Candidate, r: CandidateResult) -> None:
        i = index[id(c)]
        results[i].append(r)
        if r.valid and (best[i] is None or r.duration < best[i].duration):
            best[i] = r
        if bar is not None:
            bar.update(1)

    every = [c for group in groups for c in group]
    _plan_in_bound_order(every, bound_for, record, planner, pool, workers)
    return best, results


def _plan_in_bound_order(
    cands: Sequence[Candidate],
    bound_for: Callable[[Candidate], float],
    record: Callable[[Candidate, CandidateResult], None],
    planner: CandidatePlanner | None,
    pool: ProcessPoolExecutor | None,
    workers: int,
) -> None:
    """The branch and bound's loop: candidates in lower-bound order, each planned under
    ``bound_for(c)`` when its lower bound can beat it (else recorded as pruned), in the
    pool's workers when there is one; ``record`` sees every result as it comes."""
    order = sorted(cands, key=lambda c: c.lower_bound)
    if pool is None or workers <= 1:
        assert planner is not None
        for c in order:
            raise_if_interrupted()
            b = bound_for(c)
            record(c, _pruned_by_bound(c, b) if c.lower_bound >= b else planner.run(c, b))
        return
    queue, running = list(order), {}
    while queue or running:
        while queue and len(running) < workers:
            c = queue.pop(0)
            b = bound_for(c)
            if c.lower_bound >= b:
                record(c, _pruned_by_bound(c, b))
                continue
            running[pool.submit(run_in_worker, c, b)] = c
        if not running:
            break
        done, _ = wait(list(running), return_when=FIRST_COMPLETED)
        raise_if_interrupted()
        for f in done:
            record(running.pop(f), f.result())

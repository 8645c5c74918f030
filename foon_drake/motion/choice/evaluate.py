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
from dataclasses import dataclass, field, replace

import numpy as np

from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.bounds import segment_lower_bound, synchronised_trapezoid_time
from foon_drake.motion.candidates.candidate import Candidate, IkSolver, Infeasible
from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.candidates.situation import SceneCache
from foon_drake.motion.candidates.transfer import transfer_candidates
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import ArmMotionLimits, arm_motion_limits
from foon_drake.motion.segment.checks import CheckResult, Checks, check_segment
from foon_drake.motion.segment.segments import PathKind, Segment, grip_segment, segment_from_timing
from foon_drake.motion.segment.timing import (
    CartesianLimit,
    TcpAccelerationLimit,
    Timing,
    gridpoints_for,
    parameterize,
)
from foon_drake.motion.segment.trajopt import line_path, optimize_segment
from foon_drake.timed.results import arms_label
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm, finger_limits, tcp_limits
from foon_drake.workcell.scene import held_block_name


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

    def __init__(self, layout: Workcell, config: MotionConfig, cache: SceneCache | None = None):
        self.layout, self.config = layout, config
        self.cache = cache if cache is not None else SceneCache(layout)
        self.fingers = finger_limits()
        self.tcp = tcp_limits()
        self._memo: dict[tuple, tuple[object, Segment | Failure]] = {}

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
                planned = self.arm_segment(op, q, lim)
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

    def arm_segment(self, op: Op, q0: np.ndarray, lim: ArmMotionLimits) -> Segment | Failure:
        """A checked, timed segment for ``op``.  A free op is optimised (KTO, then TOPPRA);
        the joint-space straight line between the same configurations is timed and checked
        too, and the faster valid one is kept (the line is often within 2 % of the bound,
        while the optimiser's shortest-path cost does not aim at minimum time)."""
        if op.kind is OpKind.LINE:
            return self._plan(op, q0, lim, as_line=True)
        opt = self._plan(op, q0, lim, as_line=False)
        if not self.config.trajopt.try_line:
            return opt
        line = self._plan(op, q0, lim, as_line=True)
        if isinstance(line, Segment) and (isinstance(opt, Failure) or line.duration < opt.duration):
            if isinstance(opt, Segment):
                line.optimiser_duration = opt.optimiser_duration
                line.trajopt_seconds = opt.trajopt_seconds
                line.optimised_path_duration = opt.duration
            return line
        return opt

    def cartesian_limit(self, world, op: Op) -> CartesianLimit:
        """ABB's TCP speed and acceleration limits for ``op``'s arm, on the TCP and on the
        centre of every block it carries (welded in the gripper in ``world``)."""
        tcp = world.scene.tcp_frame(op.arm)
        points = [(0.0, 0.0, 0.0)]
        for i, part in enumerate(op.world.held.get(op.arm, ())):
            body = world.plant.GetBodyByName(held_block_name(op.arm, i, part))
            x_tb = body.body_frame().CalcPose(world.plant_context, tcp)
            points.append(tuple(float(x) for x in x_tb.translation()))
        return CartesianLimit(
            world.plant,
            world.plant_context,
            tcp,
            tuple(points),
            self.tcp.max_speed,
            self.tcp.max_acceleration,
        )

    def _plan(
        self, op: Op, q0: np.ndarray, lim: ArmMotionLimits, as_line: bool
    ) -> Segment | Failure:
        world = self.cache.get(op.world.obstacles, op.world.held)
        key = (id(world), as_line, q0.tobytes(), op.q_end.tobytes(), op.allowed)
        if key not in self._memo:  # the world kept with it: its id is not reused meanwhile
            self._memo[key] = (world, self._plan_uncached(world, op, q0, lim, as_line))
        return self._memo[key][1]

    def _plan_uncached(self, world, op: Op, q0, lim: ArmMotionLimits, as_line: bool):
        cfg = self.config
        v, a, idx = lim.full_velocity, lim.full_acceleration, lim.indices
        tcp_limit = None
        if op.carry and cfg.timing.carry_friction_limit:
            mu = self.layout.part_type(op.world.held[op.arm][0]).friction
            tcp_limit = TcpAccelerationLimit(
                world.plant,
                world.plant_context,
                world.scene.tcp_frame(op.arm),
                mu,
                cfg.timing.friction_safety,
                cfg.timing.gravity,
                cfg.timing.friction_polygon_sides,
            )
        cartesian = self.cartesian_limit(world, op)
        lower = world.plant.GetPositionLowerLimits()
        upper = world.plant.GetPositionUpperLimits()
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
            t_opt, t_solve = None, 0.0
            if as_line:
                path = line_path(q0, op.q_end)
            else:
                res = optimize_segment(
                    world.plant,
                    world.plant_context,
                    q0,
                    op.q_end,
                    idx,
                    v,
                    a,
                    cfg.trajopt,
                    min_distance=self.layout.clearance.check + cfg.trajopt.clearance_margin,
                    initial_guess=guess,
                    extra_samples=extra,
                )
                path, t_opt, t_solve = res.path, res.duration, res.seconds

            def check(timing: Timing) -> CheckResult:
                return check_segment(
                    world,
                    timing.trajectory,
                    op.arm,
                    q0,
                    op.q_end,
                    lower,
                    upper,
                    v,
                    a,
                    cfg.checks,
                    min_clearance=self.layout.clearance.check,
                    allowed=op.allowed,
                    tcp_limit=tcp_limit,
                    cartesian=cartesian,
                )

            timed = time_and_check(path, v, a, cfg, tcp_limit, cartesian, check)
            if isinstance(timed, Failure):
                failure = timed
                break
            timing, grid, checked = timed
            if checked.ok:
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
            failure = checked.failure
            if as_line or not checked.colliding_t:
                break
            # collided between the optimiser's samples: constrain there and solve again
            scaling = timing.trajectory.time_scaling()
            span = path.end_time() - path.start_time()
            extra += [
                float(np.clip((scaling.value(t)[0, 0] - path.start_time()) / span, 0.0, 1.0))
                for t in checked.colliding_t[:: max(1, len(checked.colliding_t) // 6)]
            ]
            guess = path
        if failure.kind is FailureKind.COLLISION:
            failure = Failure(failure.kind, f"no collision-free path ({failure.detail})")
        return failure


def time_and_check(
    path, v, a, cfg: MotionConfig, tcp_limit, cartesian, check: Callable, grid_for=gridpoints_for
):
    """TOPPRA then the dense check; a curvy path can overshoot between grid points, so on a
    TOPPRA or limit failure re-time on a 4x finer grid, then with the limits lowered by the
    overshoot measured there (accelerations scale with the margin), and last with 10 %
    lower limits (a cusp in the path defeats collocation).  Returns (timing, grid, check
    result), or the TIMING failure when the last TOPPRA attempt failed.
    ``grid_for(path, n)``: the grid points (default uniform)."""
    n0, m0 = cfg.timing.gridpoints, cfg.timing.limit_margin
    checked = None
    for n_grid, margin in ((n0, m0), (4 * n0, m0), (4 * n0, None), (4 * n0, 0.9 * m0)):
        if margin is None:  # the overshoot of the finer grid taken off the limits
            if checked is None:
                continue
            over = _overshoot(checked[2].checks, cartesian)
            margin = checked[3] * (1.0 + 0.5 * cfg.checks.limit_tolerance) / over
            if not 0.9 * m0 < margin < checked[3]:
                continue
        grid = grid_for(path, n_grid)
        tcfg = replace(cfg.timing, limit_margin=margin)
        timing = parameterize(
            path, v, a, tcfg, tcp_limit=tcp_limit, cartesian=cartesian, gridpoints=grid
        )
        if isinstance(timing, Failure):
            continue
        checked = (timing, grid, check(timing), margin)
        if checked[2].ok or not checked[2].failure.kind.is_limit:
            break
    if isinstance(timing, Failure) or checked is None:
        return timing
    return checked[:3]


def _overshoot(checks: Checks | None, cartesian) -> float:
    """The largest measured ratio of a limit (joint velocity and acceleration, and with
    ``cartesian`` the TCP's speed and acceleration) to the limit itself."""
    if checks is None:
        return 1.0
    ratios = [checks.max_velocity_ratio, checks.max_acceleration_ratio]
    if cartesian is not None:
        ratios += [
            checks.max_tcp_speed_m_s / cartesian.max_speed,
            checks.max_tcp_acceleration_m_s2 / cartesian.max_acceleration,
        ]
    return max(1.0, *ratios)


# Worker processes: one planner each, built on first use.
_PLANNER: CandidatePlanner | None = None


def init_worker(layout: Workcell, config: MotionConfig) -> None:
    """Process-pool initializer: this worker's planner.  Workers ignore Ctrl-C: the main
    process handles it and shuts the pool down (no traceback from every worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    global _PLANNER
    _PLANNER = CandidatePlanner(layout, config)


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

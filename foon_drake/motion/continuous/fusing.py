"""Continuous motion between gripper events: the arm stops only where the gripper opens or
closes (and at the step's start and end), not at every via-point.

A candidate is planned op by op as rest-to-rest segments (evaluate.CandidatePlanner).
:func:`fuse` takes a run of consecutive arm segments of one arm (FREE or LINE ops, already
planned and checked) and makes them one segment: one geometric path through all of them,
timed by TOPPRA as a whole under every limit the single segments obey (joint velocity and
acceleration, ABB's Cartesian TCP speed and acceleration on the TCP and on every carried
block, the friction limit of carried loose parts), and checked densely like any segment.
:func:`fuse_result` fuses every such run of a planned candidate and keeps the result only
if every fused segment is valid and the candidate gets faster.

The fused path and its corridors are built by foon_drake.motion.continuous.blend.

**Checks.**  The fused segment is accepted only by the same dense check as every segment
(checks.check_segment: joint position, velocity and acceleration limits, Cartesian limits,
friction, endpoints exact), with every sample's clearance checked in the world of the op
it belongs to (both neighbours' worlds inside a blend) with that op's allowed contacts, and
the corridor.  On a failure the blends shrink (``BLEND_SCALES``); when none passes, the
rest-to-rest pieces stay.  Nothing is returned that was not checked.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from foon_drake.motion.bounds import segment_lower_bound
from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.choice.evaluate import CandidatePlanner
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.continuous.blend import FusedPath, Piece, blend_grid, fused_path
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.segment.checks import CheckResult, check_segment, sample_clearance
from foon_drake.motion.segment.retime import time_and_check
from foon_drake.motion.segment.segment_limits import SegmentLimits
from foon_drake.motion.segment.segments import PathKind, Segment, segment_from_timing
from foon_drake.motion.stage_clock import timed

BLEND_SCALES = (1.0, 0.5, 0.25)  # tried in turn: each failure shrinks every blend


@dataclass(frozen=True)
class RunLimits:
    """What every path of one run is timed and checked under: the run's endpoints (rest)
    and the limits of its arm and load (joint, ABB's Cartesian, friction where it carries
    loose parts, the clearance), with TOPPRA's grid scaled to the number of pieces."""

    q0: np.ndarray
    q1: np.ndarray
    segment: SegmentLimits
    config: MotionConfig


def run_limits(planner: CandidatePlanner, pieces: Sequence[Piece]) -> RunLimits:
    """The limits of the run ``pieces`` (consecutive FREE / LINE ops of one arm)."""
    arm = pieces[0].op.arm
    if any(p.op.arm != arm or p.op.kind is OpKind.GRIP for p in pieces):
        raise ValueError("fuse: pieces must be arm ops of one arm")
    held = [tuple(p.op.world.held.get(arm, ())) for p in pieces]
    if len(set(held)) != 1:
        raise ValueError("fuse: the arm's load changes between the pieces")
    cfg = planner.config
    first = pieces[0]
    world0 = planner.cache.get(first.op.world.obstacles, first.op.world.held)
    carry = any(p.op.carry for p in pieces)
    limits = planner.limits_of(world0, arm, held[0], carry)
    return RunLimits(
        first.segment.q_start,
        pieces[-1].segment.q_end,
        limits,
        replace(cfg, timing=replace(cfg.timing, gridpoints=cfg.timing.gridpoints * len(pieces))),
    )


def time_run(
    planner: CandidatePlanner,
    pieces: Sequence[Piece],
    fp: FusedPath,
    limits: RunLimits,
    grid_for,
    **stats,
) -> tuple[Segment | Failure, list[float]]:
    """``fp`` timed by TOPPRA under ``limits`` and densely checked (:func:`check_fused`):
    the run as one segment, or the failure and the path parameters (of ``fp.path``) where
    a sample collided."""
    lim = limits

    def check(timing) -> CheckResult:
        return check_fused(planner, pieces, fp, timing.trajectory, lim.q0, lim.q1, lim.segment)

    timed = time_and_check(fp.path, lim.segment, lim.config, check, grid_for=grid_for)
    if isinstance(timed, Failure):
        return timed, []
    timing, grid, checked = timed
    scaling = timing.trajectory.time_scaling()
    if not checked.ok:
        return checked.failure, [float(scaling.value(t)[0, 0]) for t in checked.colliding_t]
    ts = np.asarray(scaling.get_segment_times())
    sd = np.array([scaling.EvalDerivative(t, 1)[0, 0] for t in ts])
    idx = arm_motion_limits(pieces[0].op.arm).indices
    seg = segment_from_timing(
        pieces[0].op.arm,
        OpKind.FREE,
        fp.path,
        (ts, grid, sd),
        label=" + ".join(p.op.label for p in pieces),
        path_kind=PathKind.FUSED,
        ops=len(pieces),
        # a true bound for any motion from rest at q0 to rest at q1
        lower_bound=segment_lower_bound(
            lim.q0[idx], lim.q1[idx], lim.segment.v[idx], lim.segment.a[idx]
        ),
        trapezoid=sum(p.segment.trapezoid for p in pieces),
        checks=checked.checks,
        **stats,
    )
    return seg, []


@timed("blend")
def fuse(planner: CandidatePlanner, pieces: Sequence[Piece]) -> Segment | Failure:
    """One checked segment through ``pieces`` (consecutive FREE / LINE ops of one arm, each
    planned rest to rest), stopping only at the first start and the last end; or the
    failure of the last attempt (the blends shrink on every failure).
    :func:`foon_drake.motion.continuous.whole_run.fuse_run` adds the whole-run optimisation."""
    if len(pieces) < 2:
        return Failure(FailureKind.TIMING, "nothing to fuse")
    start = time.perf_counter()
    limits = run_limits(planner, pieces)
    failure: Failure = Failure(FailureKind.TIMING, "not fused")
    for scale in BLEND_SCALES:
        fp = fused_path(planner, pieces, scale)
        if isinstance(fp, Failure):
            return fp
        seg, _ = time_run(
            planner,
            pieces,
            fp,
            limits,
            lambda _path, n, fp=fp: blend_grid(fp, n),
            optimiser_duration=None,
            trajopt_seconds=sum(p.segment.trajopt_seconds for p in pieces),
        )
        if isinstance(seg, Failure):
            failure = seg
            continue
        seg.toppra_seconds = time.perf_counter() - start  # the whole fusion's wall time
        return seg
    return failure


@timed("checks")
def check_fused(
    planner: CandidatePlanner,
    pieces: Sequence[Piece],
    fp: FusedPath,
    traj,
    q0: np.ndarray,
    q1: np.ndarray,
    limits: SegmentLimits,
    deviation: list[float] | None = None,
) -> CheckResult:
    """The dense check of a timed fused path: checks.check_segment, each sample's clearance
    in the world(s) of the piece(s) it belongs to, then the corridors."""
    cfg = planner.config
    first = pieces[0].op
    world0 = planner.cache.get(first.world.obstacles, first.world.held)
    samples = _PieceClearance(planner, pieces, fp, traj, world0, limits)
    result = check_segment(
        world0, traj, q0, q1, limits, cfg.checks, clearance_of=samples.clearance_of
    )
    tcp = np.array([p for _, p in sorted(samples.tcp_points, key=lambda x: x[0])])  # in time
    worst = max((c.deviation(tcp) for c in fp.corridors), default=0.0)
    if deviation is not None:
        deviation[0] = worst
    tol = cfg.continuous.corridor_tolerance
    if result.ok and worst > tol:
        failure = Failure(
            FailureKind.CORRIDOR,
            f"leaves the vertical corridor above the block by {worst * 1000:.1f} mm"
            f" (> {tol * 1000:.1f} mm)",
        )
        return replace(result, failure=failure)
    return result


class _PieceClearance:
    """A fused path's samples checked in the world of every piece whose span holds them (a
    blend: both), the TCP of each sample recorded for the corridor check."""

    def __init__(self, planner, pieces, fp: FusedPath, traj, world0, limits: SegmentLimits):
        self.planner, self.pieces, self.fp, self.world0 = planner, pieces, fp, world0
        self.limits = limits
        self.scaling = traj.time_scaling()
        self.tcp_points: list[tuple[float, np.ndarray]] = []  # (t, TCP) of every sample
        self.recorded: set[float] = set()  # times in tcp_points (a sample may be measured twice)

    def clearance_of(self, t: float, q: np.ndarray, cap: float):
        """One sample in the world of every piece whose span holds it (a blend: both)."""
        s = self.scaling.value(t)[0, 0]
        if t not in self.recorded:
            self.recorded.add(t)
            self.tcp_points.append((t, self.world0.tcp_position(self.limits.arm, q).copy()))
        worst, bad, pair = math.inf, False, None
        tolerance = self.planner.config.checks.contact_tolerance
        for p, (lo, hi) in zip(self.pieces, self.fp.spans, strict=True):
            if not lo <= s <= hi:
                continue
            world = self.planner.cache.get(p.op.world.obstacles, p.op.world.held)
            c, b, pr = sample_clearance(
                world, q, p.op.allowed, tolerance, self.limits.clearance, cap
            )
            # the nearer piece's pair (distances at most ``cap``: on a blend sample bad only
            # by an allowed pair's contact, both at the screen, the first piece's)
            if b and (pair is None or c < worst):
                pair = pr
            bad = bad or b
            worst = min(worst, c)
        return worst, bad, pair


def arm_runs(ops: Sequence[Op]) -> list[tuple[int, int]]:
    """(first, last + 1) of every maximal run of at least two consecutive arm ops of one
    arm (no GRIP op, no other arm's op in between)."""
    runs, i = [], 0
    while i < len(ops):
        if ops[i].kind is OpKind.GRIP:
            i += 1
            continue
        j = i + 1
        while j < len(ops) and ops[j].kind is not OpKind.GRIP and ops[j].arm == ops[i].arm:
            j += 1
        if j - i >= 2:
            runs.append((i, j))
        i = j
    return runs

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

**The path.**  Each piece's own path (the checked B-spline or line) is sampled densely; at
every junction the corner is replaced by a cubic Bezier blend from a point ``r_in`` before
the corner to a point ``r_out`` after it, tangent to both pieces there (with straight legs:
the degree-elevated quadratic through the corner point).  That blended polyline is
resampled at equal joint-space arc length (``control_spacing``) and the samples are the
control points of a clamped cubic B-spline on [0, 1].  Why this construction:

* a cubic B-spline is C2 with bounded curvature, so TOPPRA sees finite q'' everywhere (a
  polyline corner would make q'' infinite and stop the arm there);
* the curve stays in the convex hull of every 4 consecutive control points: where they lie
  on a LINE piece (a joint-space line) the fused path *is* that line, exactly, so the part
  of a vertical approach / lift below the blend is the path the rest-to-rest segment had;
* a clamped B-spline starts and ends exactly at its first and last control points (the
  pieces' endpoints), with q' != 0 there (the degenerate q'(0) = 0 of docs/motion.md,
  step 4, does not arise); TOPPRA makes it rest-to-rest;
* the blend radius is explicit per corner, so it can be limited where it matters (the
  corridor) and reduced when the blended path fails its check.

**The vertical corridor.**  A LINE piece is the short vertical move above a grasp or place
pose.  While the TCP is within ``corridor_height`` above that pose it must stay within
``corridor_tolerance`` of the pose's vertical line (fingers never sweep a neighbour block):
blends on a LINE piece reach only into the part of it above ``corridor_height`` (with a
safety factor), and :func:`corridor_deviation` checks the timed result at every dense sample.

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
from foon_drake.motion.choice.evaluate import CandidatePlanner, time_and_check
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.segment.checks import CheckResult, check_segment, sample_clearance
from foon_drake.motion.segment.segments import PathKind, Segment, segment_from_timing
from foon_drake.motion.segment.timing import TcpAccelerationLimit

BLEND_SCALES = (1.0, 0.5, 0.25)  # tried in turn: each failure shrinks every blend
LINE_BLEND_SHARE = 0.8  # of a LINE piece's length above the corridor a blend may use
FREE_BLEND_SHARE = 0.4  # of a FREE piece's length one blend may use (two ends: < 1)
DENSE = 200  # samples per piece for the blended polyline


@dataclass(frozen=True)
class Piece:
    """One planned arm op and its rest-to-rest segment."""

    op: Op
    segment: Segment


@dataclass(frozen=True)
class Corridor:
    """The vertical line above a grasp / place pose (the TCP there, world frame) at one end
    of a fused path."""

    point: np.ndarray
    height: float
    tolerance: float
    at_start: bool  # the path starts at the pose (a lift / retreat) or ends there

    def deviation(self, tcp: np.ndarray) -> float:
        """The largest horizontal distance from the line of the TCP positions (rows, in the
        order of the path, dense) while the TCP is in the corridor: from the pose until it
        first rises more than ``height`` above it (from the end backwards for a path that
        ends at the pose).  Later excursions are the free path's, checked for collisions
        like any segment."""
        d = np.asarray(tcp, float) - self.point
        if not self.at_start:
            d = d[::-1]
        above = np.nonzero(d[:, 2] > self.height)[0]
        inside = d[: above[0]] if len(above) else d
        return float(np.hypot(inside[:, 0], inside[:, 1]).max()) if len(inside) else 0.0


def piece_path(seg: Segment):
    """A segment's geometric path q(s) as a Drake B-spline."""
    from pydrake.math import BsplineBasis
    from pydrake.trajectories import BsplineTrajectory

    basis = BsplineBasis(seg.order, list(seg.knots))
    return BsplineTrajectory(basis, [c.reshape(-1, 1) for c in seg.control_points])


@dataclass
class _Dense:
    """A piece's path sampled densely: positions and cumulative joint-space arc length."""

    q: np.ndarray  # (n, 14)
    arc: np.ndarray  # (n,)

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def at(self, x: float) -> np.ndarray:
        """Position at arc length ``x`` (linear between samples)."""
        x = float(np.clip(x, 0.0, self.length))
        return np.array([np.interp(x, self.arc, col) for col in self.q.T])

    def tangent(self, x: float) -> np.ndarray:
        """Unit direction of motion at arc length ``x``."""
        h = max(self.length * 1e-3, 1e-9)
        d = self.at(min(x + h, self.length)) - self.at(max(x - h, 0.0))
        return d / max(float(np.linalg.norm(d)), 1e-12)


def _dense(seg: Segment) -> _Dense:
    path = piece_path(seg)
    s = np.linspace(path.start_time(), path.end_time(), DENSE + 1)
    q = np.asarray(path.vector_values(list(s))).T
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    return _Dense(q, arc)


def _straighten(world, arm, dense: _Dense, point: np.ndarray, indices) -> _Dense:
    """A LINE piece's samples moved onto the vertical line through ``point`` (the TCP at
    the block), TCP orientation as there: the joint-space line between the IK solutions
    bulges 2.5 mm sideways (measured on the paper plans), more than the corridor allows.
    A few Newton steps of the 6-D TCP error per sample (min-norm over the arm's 7 joints,
    so each sample stays near the line's); the endpoints are already on the line."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, ctx = world.plant, world.plant_context
    frame = world.scene.tcp_frame(arm)
    wf = plant.world_frame()
    end_q = (
        dense.q[0]
        if np.linalg.norm(world.tcp_position(arm, dense.q[0]) - point)
        < np.linalg.norm(world.tcp_position(arm, dense.q[-1]) - point)
        else dense.q[-1]
    )
    plant.SetPositions(ctx, end_q)
    rot = frame.CalcPoseInWorld(ctx).rotation()
    q = dense.q.copy()
    idx = np.asarray(indices)
    for k in range(1, len(q) - 1):
        qk = q[k].copy()
        plant.SetPositions(ctx, qk)
        z = frame.CalcPoseInWorld(ctx).translation()[2]
        target = np.array([point[0], point[1], z])
        for _ in range(4):
            plant.SetPositions(ctx, qk)
            pose = frame.CalcPoseInWorld(ctx)
            dp = target - pose.translation()
            dr = (rot.multiply(pose.rotation().inverse())).ToAngleAxis()
            err = np.concatenate([dr.axis() * dr.angle(), dp])
            if np.max(np.abs(err)) < 1e-8:
                break
            jac = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), wf, wf
            )[:, idx]
            qk[idx] += np.linalg.lstsq(jac, err, rcond=None)[0]
        q[k] = qk
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    return _Dense(q, arc)


def block_end(world, piece: Piece) -> tuple[int, np.ndarray]:
    """For a LINE piece: which end (0 start, 1 end) is at the block (the lower TCP), and the
    TCP there."""
    seg = piece.segment
    a = world.tcp_position(piece.op.arm, seg.q_start).copy()
    b = world.tcp_position(piece.op.arm, seg.q_end).copy()
    return (0, a) if a[2] < b[2] else (1, b)


def _line_blend_room(world, piece: Piece, dense: _Dense, height: float) -> tuple[int, float]:
    """(block end, arc length of the LINE piece above ``height`` over the block), measured
    from the end away from the block."""
    end, point = block_end(world, piece)
    arm = piece.op.arm
    lo, hi = 0.0, dense.length  # arc from the block end
    q_at = (lambda x: dense.at(x)) if end == 0 else (lambda x: dense.at(dense.length - x))
    if world.tcp_position(arm, q_at(hi))[2] - point[2] <= height:
        return end, 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if world.tcp_position(arm, q_at(mid))[2] - point[2] <= height:
            lo = mid
        else:
            hi = mid
    return end, dense.length - hi


@dataclass(frozen=True)
class FusedPath:
    """The blended path and what the checks need to know about it."""

    path: object  # BsplineTrajectory on [0, 1]
    spans: tuple[tuple[float, float], ...]  # per piece, its part of [0, 1] (blends shared)
    corridors: tuple[Corridor, ...]


def fused_path(
    planner: CandidatePlanner,
    pieces: Sequence[Piece],
    scale: float,
    blend_above: float | None = None,
) -> FusedPath | Failure:
    """The pieces' paths with every corner blended (radii times ``scale``), as a clamped
    cubic B-spline through dense control points (see the module docstring).  Blends on a
    LINE piece stay above ``blend_above`` over the block (default: the corridor height; a
    test passes 0 to make a blend that cuts the corridor)."""
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.trajectories import BsplineTrajectory

    cfg = planner.config.continuous
    world = planner.cache.get(pieces[0].op.world.obstacles, pieces[0].op.world.held)
    dense = [_dense(p.segment) for p in pieces]
    # room for a blend at each end of each piece: (at its start, at its end)
    room: list[list[float]] = []
    corridors: list[Corridor] = []
    indices = arm_motion_limits(pieces[0].op.arm).indices
    for i, p in enumerate(pieces):
        if p.op.kind is OpKind.LINE:
            _, point = block_end(world, p)
            dense[i] = d = _straighten(world, p.op.arm, dense[i], point, indices)
            height = cfg.corridor_height if blend_above is None else blend_above
            end, above = _line_blend_room(world, p, d, height)
            corridors.append(
                Corridor(point, cfg.corridor_height, cfg.corridor_tolerance, at_start=i == 0)
            )
            r = LINE_BLEND_SHARE * above
            interior_block_end = (end == 0 and i > 0) or (end == 1 and i < len(pieces) - 1)
            if interior_block_end:
                return Failure(FailureKind.TIMING, f"{p.op.label}: a corner at a block")
            room.append([0.0, r] if end == 0 else [r, 0.0])
        else:
            d = dense[i]
            r = min(cfg.blend_radius, FREE_BLEND_SHARE * d.length)
            room.append([r, r])
    pts: list[np.ndarray] = []
    owner: list[tuple[int, ...]] = []  # which pieces each polyline point belongs to
    starts = [0.0] * len(pieces)
    for i, d in enumerate(dense):
        lo = scale * room[i][0] if i > 0 else 0.0
        hi = d.length - (scale * room[i][1] if i < len(pieces) - 1 else 0.0)
        if i > 0:  # the blend from the previous piece into this one
            prev = dense[i - 1]
            r_in = scale * room[i - 1][1]
            p0 = prev.at(prev.length - r_in)
            p3 = d.at(lo)
            if r_in <= 0 or lo <= 0:
                return Failure(FailureKind.TIMING, "a corner without room to blend")
            p1 = p0 + (2.0 / 3.0) * r_in * prev.tangent(prev.length - r_in)
            p2 = p3 - (2.0 / 3.0) * lo * d.tangent(lo)
            for u in np.linspace(0.0, 1.0, 41)[1:-1]:
                b = (1 - u) ** 3 * p0 + 3 * u * (1 - u) ** 2 * p1 + 3 * u**2 * (1 - u) * p2
                pts.append(b + u**3 * p3)
                owner.append((i - 1, i))
        keep = (d.arc >= lo) & (d.arc <= hi)
        inner = [d.at(lo), *d.q[keep], d.at(hi)]
        starts[i] = len(pts)
        for q in inner:
            pts.append(q)
            owner.append((i,))
    poly = np.array(pts)
    step = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-12])
    poly, owner_arr = poly[keep], [o for o, k in zip(owner, keep, strict=True) if k]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    total = float(arc[-1])
    if total <= 1e-9:
        return Failure(FailureKind.ZERO_LENGTH, "zero-length fused path")
    n = max(math.ceil(total / cfg.control_spacing) + 1, 8)
    basis = BsplineBasis(4, n, KnotVectorType.kClampedUniform, 0.0, 1.0)
    # Control points at the Greville abscissae (knot averages) of arc length: a B-spline
    # with c_k = f(greville_k) reproduces a linear f exactly, so on straight stretches the
    # path is parameterised by arc length (no speed-up of q' near the clamped ends, which
    # made TOPPRA's constant s-ddot per grid interval overshoot the acceleration x2-x15).
    knots = np.asarray(basis.knots())
    greville = np.array([knots[k + 1 : k + 4].mean() for k in range(n)])
    xs = greville * total
    cps = np.array([[np.interp(x, arc, col) for col in poly.T] for x in xs])
    cps[0], cps[-1] = pieces[0].segment.q_start, pieces[-1].segment.q_end
    path = BsplineTrajectory(basis, [c.reshape(-1, 1) for c in cps])
    spans = []
    for i in range(len(pieces)):
        mine = [arc[j] for j, o in enumerate(owner_arr) if i in o]
        lo_s = float(np.interp(min(mine), xs, greville))
        hi_s = float(np.interp(max(mine), xs, greville))
        margin = 3.0 / max(n - 3, 1)  # a few knot intervals: the curve's local support
        spans.append(
            (0.0 if i == 0 else lo_s - margin, 1.0 if i == len(pieces) - 1 else hi_s + margin)
        )
    return FusedPath(path, tuple(spans), tuple(corridors))


BLEND_GRID_DENSITY = 16  # TOPPRA grid points in a blend, relative to the rest of the path


def blend_grid(fp: FusedPath, n: int) -> np.ndarray:
    """``n`` uniform grid points on [0, 1] plus :data:`BLEND_GRID_DENSITY` times as many
    inside every blend (where two pieces' spans overlap): the curvature there changes fast
    and TOPPRA's constant s-ddot between grid points overshot the joint acceleration by up
    to x1.47 on a uniform grid of 120 points per piece (x1.03 at 16 times as many)."""
    parts = [np.linspace(0.0, 1.0, max(n, 10) + 1)]
    for (_, hi), (lo, _) in zip(fp.spans, fp.spans[1:], strict=False):
        if hi > lo:
            k = math.ceil((hi - lo) * n * BLEND_GRID_DENSITY)
            parts.append(np.linspace(max(lo, 0.0), min(hi, 1.0), k + 1))
    grid = np.unique(np.concatenate(parts))
    return grid[np.concatenate([[True], np.diff(grid) > 1e-9])]


@dataclass(frozen=True)
class RunLimits:
    """What every path of one run is timed and checked under: the run's endpoints (rest),
    joint limits, ABB's Cartesian limits, the friction limit where it carries loose parts."""

    q0: np.ndarray
    q1: np.ndarray
    v: np.ndarray  # (14,) joint velocity limits
    a: np.ndarray  # (14,) joint acceleration limits
    lower: np.ndarray  # joint position limits
    upper: np.ndarray
    cartesian: object  # timing.CartesianLimit
    tcp_limit: TcpAccelerationLimit | None
    config: object  # MotionConfig with TOPPRA's grid scaled to the number of pieces


def run_limits(planner: CandidatePlanner, pieces: Sequence[Piece]) -> RunLimits:
    """The limits of the run ``pieces`` (consecutive FREE / LINE ops of one arm)."""
    arm = pieces[0].op.arm
    if any(p.op.arm != arm or p.op.kind is OpKind.GRIP for p in pieces):
        raise ValueError("fuse: pieces must be arm ops of one arm")
    held = [tuple(p.op.world.held.get(arm, ())) for p in pieces]
    if len(set(held)) != 1:
        raise ValueError("fuse: the arm's load changes between the pieces")
    cfg = planner.config
    lim = arm_motion_limits(arm)
    first = pieces[0]
    world0 = planner.cache.get(first.op.world.obstacles, first.op.world.held)
    carry = next((p.op for p in pieces if p.op.carry), None)
    tcp_limit = None
    if carry is not None and cfg.timing.carry_friction_limit:
        mu = planner.layout.part_type(carry.world.held[arm][0]).friction
        tcp_limit = TcpAccelerationLimit(
            world0.plant,
            world0.plant_context,
            world0.scene.tcp_frame(arm),
            mu,
            cfg.timing.friction_safety,
            cfg.timing.gravity,
            cfg.timing.friction_polygon_sides,
        )
    return RunLimits(
        first.segment.q_start,
        pieces[-1].segment.q_end,
        lim.full_velocity,
        lim.full_acceleration,
        world0.plant.GetPositionLowerLimits(),
        world0.plant.GetPositionUpperLimits(),
        planner.cartesian_limit(world0, first.op),
        tcp_limit,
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
        return check_fused(
            planner, pieces, fp, timing.trajectory, lim.q0, lim.q1, lim.lower, lim.upper,
            lim.v, lim.a, lim.tcp_limit, lim.cartesian,
        )  # fmt: skip

    timed = time_and_check(
        fp.path, lim.v, lim.a, lim.config, lim.tcp_limit, lim.cartesian, check, grid_for=grid_for
    )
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
        lower_bound=segment_lower_bound(lim.q0[idx], lim.q1[idx], lim.v[idx], lim.a[idx]),
        trapezoid=sum(p.segment.trapezoid for p in pieces),
        checks=checked.checks,
        **stats,
    )
    return seg, []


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


def check_fused(
    planner: CandidatePlanner,
    pieces: Sequence[Piece],
    fp: FusedPath,
    traj,
    q0: np.ndarray,
    q1: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    tcp_limit,
    cartesian,
    deviation: list[float] | None = None,
) -> CheckResult:
    """The dense check of a timed fused path: checks.check_segment, each sample's clearance
    in the world(s) of the piece(s) it belongs to, then the corridors."""
    cfg = planner.config
    arm = pieces[0].op.arm
    first = pieces[0].op
    world0 = planner.cache.get(first.world.obstacles, first.world.held)
    scaling = traj.time_scaling()
    tcp_points: list[tuple[float, np.ndarray]] = []  # (t, TCP) of every checked sample

    recorded: set[float] = (
        set()
    )  # times whose TCP is in tcp_points (a sample can be measured twice)

    def clearance_of(t: float, q: np.ndarray, cap: float):
        """One sample in the world of every piece whose span holds it (a blend: both)."""
        s = scaling.value(t)[0, 0]
        if t not in recorded:
            recorded.add(t)
            tcp_points.append((t, world0.tcp_position(arm, q).copy()))
        worst, bad, pair = math.inf, False, None
        for p, (lo, hi) in zip(pieces, fp.spans, strict=True):
            if not lo <= s <= hi:
                continue
            world = planner.cache.get(p.op.world.obstacles, p.op.world.held)
            c, b, pr = sample_clearance(
                world,
                q,
                p.op.allowed,
                cfg.checks.contact_tolerance,
                planner.layout.clearance.check,
                cap,
            )
            # the nearer piece's pair (distances at most ``cap``: on a blend sample bad only
            # by an allowed pair's contact, both at the screen, the first piece's)
            if b and (pair is None or c < worst):
                pair = pr
            bad = bad or b
            worst = min(worst, c)
        return worst, bad, pair

    result = check_segment(
        world0,
        traj,
        arm,
        q0,
        q1,
        lower,
        upper,
        v,
        a,
        cfg.checks,
        min_clearance=planner.layout.clearance.check,
        tcp_limit=tcp_limit,
        cartesian=cartesian,
        clearance_of=clearance_of,
    )
    tcp = np.array([p for _, p in sorted(tcp_points, key=lambda x: x[0])])  # in time order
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

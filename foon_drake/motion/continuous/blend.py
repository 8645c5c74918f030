"""The fused path of a run of arm ops: their paths blended at every corner into one
clamped cubic B-spline (foon_drake.motion.continuous.fusing times and checks it).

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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.choice.evaluate import CandidatePlanner
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.segment.segments import Segment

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
    world = planner.cache.get(pieces[0].op.world.obstacles, pieces[0].op.world.held)
    dense = [_dense(p.segment) for p in pieces]
    rooms = _blend_rooms(planner.config.continuous, world, pieces, dense, blend_above)
    if isinstance(rooms, Failure):
        return rooms
    room, corridors = rooms
    polyline = _blended_polyline(dense, room, scale)
    if isinstance(polyline, Failure):
        return polyline
    pts, owner = polyline
    poly = np.array(pts)
    step = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-12])
    poly, owner_arr = poly[keep], [o for o, k in zip(owner, keep, strict=True) if k]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    if float(arc[-1]) <= 1e-9:
        return Failure(FailureKind.ZERO_LENGTH, "zero-length fused path")
    path, xs, greville, n = _spline_by_arc_length(
        poly, arc, planner.config.continuous.control_spacing, pieces
    )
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


def _blend_rooms(cfg, world, pieces: Sequence[Piece], dense: list, blend_above: float | None):
    """(room for a blend at each end of each piece: (at its start, at its end), the
    corridors above the blocks), or the failure of a corner at a block; a LINE piece's
    dense path is straightened onto its vertical line in ``dense``."""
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
    return room, corridors


def _blended_polyline(dense: list, room: list[list[float]], scale: float):
    """(points, which pieces each point belongs to): every piece's dense path trimmed by its
    rooms, consecutive pieces joined by cubic Bezier blends; or a failure when a corner has
    no room to blend."""
    pts: list[np.ndarray] = []
    owner: list[tuple[int, ...]] = []
    last = len(dense) - 1
    for i, d in enumerate(dense):
        lo = scale * room[i][0] if i > 0 else 0.0
        hi = d.length - (scale * room[i][1] if i < last else 0.0)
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
        for q in [d.at(lo), *d.q[keep], d.at(hi)]:
            pts.append(q)
            owner.append((i,))
    return pts, owner


def _spline_by_arc_length(poly: np.ndarray, arc: np.ndarray, spacing: float, pieces):
    """(the clamped cubic B-spline through ``poly``, the control points' arc lengths, their
    Greville abscissae, their number), from the first piece's start to the last one's end."""
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.trajectories import BsplineTrajectory

    total = float(arc[-1])
    n = max(math.ceil(total / spacing) + 1, 8)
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
    return BsplineTrajectory(basis, [c.reshape(-1, 1) for c in cps]), xs, greville, n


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

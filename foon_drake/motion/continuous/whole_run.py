"""One trajectory optimisation over a whole run between gripper events.

:func:`foon_drake.motion.continuous.fusing.fuse` blends the rest-to-rest pieces of a run (e.g.
lift + transfer + put down) into one path.  Its blends may only start above the vertical
corridors, so the arm slows down at every corner: on the paper plans the carrying
transfers took 1.84x their joint bang-bang bound, with some joint at its acceleration limit
96-100 % of the time (docs/motion.md, "Whole-run optimisation").  Here that blended and
checked path is the warm start of one ``KinematicTrajectoryOptimization`` of the whole run:

* minimum duration from rest at the run's start to rest at its end, under the joint
  position, velocity and acceleration bounds (on the B-spline's control points, so
  conservative), only the run's arm moving;
* each corridor as constraints on the TCP: at samples of the share of the run that the
  blended path spends in the corridor (its timing), the TCP within half the corridor
  tolerance of the pose's vertical line and the gripper within ``ORIENTATION_TOLERANCE``
  of its orientation at the pose, and at the last sample at least the corridor height
  (+ ``HEIGHT_MARGIN``) above the pose, so that the path has left the corridor there;
* the clearance (``MinimumDistanceLowerBoundConstraint`` with the optimiser's margin, in the
  free piece's world) at ``run_collision_samples`` samples between the corridors;
* ABB's TCP speed and acceleration limits at ``run_tcp_samples`` samples
  (motion/segment/tcp_constraint.py): TOPPRA times the path under them, so a path that ignores them
  is slowed down afterwards (docs/motion.md, "ABB's Cartesian limits in the optimiser").

The optimiser's path is resampled as an arc-length cubic B-spline (as ``fuse`` does: TOPPRA
needs q' != 0 at the ends), timed by TOPPRA under every limit of the run - the carried
blocks' Cartesian limits and the friction limit too, which the optimiser does not know - and
accepted only by the same dense check as the blended path (``check_fused``: clearance of
every sample in the world of each piece it belongs to, the corridors, joint and Cartesian
limits).  Where it collides between the optimiser's samples, constraints are added there
and it is solved again (``trajopt.retries``).  :func:`fuse_run` keeps it only where it is
valid and faster.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from foon_drake.digests import digest
from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.ops import OpKind
from foon_drake.motion.choice.evaluate import CandidatePlanner, CandidateResult, worker_planner
from foon_drake.motion.continuous.blend import Corridor, FusedPath, Piece, block_end
from foon_drake.motion.continuous.fusing import RunLimits, arm_runs, fuse, run_limits, time_run
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.segment.checks import Checks
from foon_drake.motion.segment.segments import Segment, segment_to_json
from foon_drake.motion.segment.store import op_piece
from foon_drake.motion.segment.tcp_constraint import add_tcp_limits
from foon_drake.motion.segment.timing import gridpoints_for
from foon_drake.motion.stage_clock import timed

CORRIDOR_SAMPLES = 6  # TCP constraints per corridor
ORIENTATION_TOLERANCE = math.radians(5.0)  # the gripper's tilt from its pose in the corridor
HEIGHT_MARGIN = 0.004  # m above the corridor height at the corridor's last sample
SAMPLES = 600  # the optimiser's path sampled for the arc-length B-spline
MAX_EXTRA = 6  # clearance constraints added per retry where the result collided
END_SHARE = 0.03  # of the path at each end timed on a grid ``END_DENSITY`` times as dense
END_DENSITY = 16


@dataclass(frozen=True)
class CorridorEnd:
    """A corridor at one end of the run, as the optimiser constrains it."""

    point: np.ndarray  # the TCP at the block (world)
    rotation: object  # RotationMatrix of the TCP there
    top: float  # m, height of the LINE piece's upper end above ``point``
    at_start: bool
    share: float  # of the run's time in the corridor: samples in [0, share] or [1 - share, 1]


def optimise_run(
    planner: CandidatePlanner, pieces: Sequence[Piece], fused: Segment, limits: RunLimits
) -> Segment | Failure:
    """The run ``pieces`` as one minimum-time trajectory optimisation warm-started from
    ``fused`` (their checked blended segment), timed and checked like it; or why not."""
    start = time.perf_counter()
    free = [p for p in pieces if p.op.kind is OpKind.FREE]
    if len(free) != 1:
        return Failure(FailureKind.TIMING, "whole-run optimisation: one free piece expected")
    cfg = planner.config
    arm = pieces[0].op.arm
    world = planner.cache.get(free[0].op.world.obstacles, free[0].op.world.held)
    ends = _corridor_ends(planner, pieces, fused, world)
    if isinstance(ends, Failure):
        return ends
    extra: list[float] = []
    guess = None
    failure = Failure(FailureKind.TIMING, "whole-run optimisation: no result")
    solving = 0.0  # s in the optimiser (and building its problem)
    for _ in range(cfg.trajopt.retries + 1):
        t0 = time.perf_counter()
        kto_path, guess = _solve(planner, arm, world, fused, limits, ends, extra, guess)
        solving += time.perf_counter() - t0
        qs = np.asarray(
            kto_path.vector_values(list(np.linspace(0.0, kto_path.end_time(), SAMPLES + 1)))
        ).T
        path, arc = arc_length_spline(qs, cfg.continuous.control_spacing)
        fp = FusedPath(path, _spans(world, arm, path, pieces, ends, cfg), _corridors(ends, cfg))
        seg, bad_s = time_run(
            planner,
            pieces,
            fp,
            limits,
            end_grid,
            optimiser_duration=float(kto_path.end_time()),
            trajopt_seconds=sum(p.segment.trajopt_seconds for p in pieces) + solving,
        )
        if isinstance(seg, Segment):
            # TOPPRA, the checks and the path's preparation: the rest of this call's time
            seg.toppra_seconds = time.perf_counter() - start - solving
            return seg
        failure = seg
        if failure.kind is not FailureKind.COLLISION or not bad_s:
            break
        # collided between the optimiser's samples: the spline's parameter is the share of
        # arc length, mapped back to the optimiser's parameter (its samples are uniform)
        picked = bad_s[:: max(1, len(bad_s) // MAX_EXTRA)]
        extra += [float(np.interp(s, arc, np.linspace(0.0, 1.0, SAMPLES + 1))) for s in picked]
    return failure


def fuse_run(planner: CandidatePlanner, pieces: Sequence[Piece]) -> Segment | Failure:
    """The run ``pieces`` as one segment: blended (continuous.fuse), then with
    ``continuous.optimise_runs`` re-shaped by :func:`optimise_run` where that is valid and
    faster."""
    store = planner.store
    key = None if store is None else store.key("run", run_pieces(pieces))
    stored = None if key is None else store.get("run", key)
    if stored is not None:
        return stored
    blended = fuse(planner, pieces)
    out = blended
    if isinstance(blended, Segment) and planner.config.continuous.optimise_runs:
        better = optimise_run(planner, pieces, blended, run_limits(planner, pieces))
        if isinstance(better, Segment) and better.duration < blended.duration:
            out = better
    if key is not None:
        store.put("run", key, out)
    return out


def run_pieces(pieces: Sequence[Piece]) -> list[dict]:
    """What decides a run's fused segment: each piece's op and start (a ``segment`` key's
    parts) and its planned segment (wall-clock figures left out)."""
    out = []
    for p in pieces:
        seg = segment_to_json(p.segment)
        for clock in ("toppra_seconds", "trajopt_seconds"):
            seg.pop(clock)
        out.append({**op_piece(p.op, p.segment.q_start), "segment": digest(seg)})
    return out


def fuse_result(
    planner: CandidatePlanner, cand: Candidate, result: CandidateResult
) -> CandidateResult:
    """``result`` (a valid candidate planned rest to rest) with every run of consecutive arm
    segments of one arm fused (GRIP segments stay); a run whose fused segment fails its
    check, or is not faster, keeps its pieces.  The result is returned unchanged when
    nothing got faster."""
    if not result.valid or len(result.segments) != len(cand.ops):
        return result
    start = time.perf_counter()
    out: list[Segment] = []
    i = 0
    runs = dict(arm_runs(cand.ops))
    while i < len(cand.ops):
        j = runs.get(i)
        if j is None:
            out.append(result.segments[i])
            i += 1
            continue
        pieces = [Piece(cand.ops[k], result.segments[k]) for k in range(i, j)]
        fused = fuse_run(planner, pieces)
        rest = sum(p.segment.duration for p in pieces)
        if isinstance(fused, Segment) and fused.duration < rest:
            out.append(fused)
        else:
            out.extend(p.segment for p in pieces)
        i = j
    duration = sum(s.duration for s in out)
    if duration >= result.duration:
        return result
    return replace(
        result,
        segments=out,
        duration=duration,
        checks=Checks.worst(s.checks for s in out if s.checks is not None),
        solve_seconds=result.solve_seconds + time.perf_counter() - start,
        rest_to_rest=result.duration,
    )


def fuse_in_worker(cand: Candidate, result: CandidateResult) -> CandidateResult:
    """:func:`fuse_result` in a worker process, on its own scenes."""
    return fuse_result(worker_planner(), cand, result)


def fuse_chosen(
    cand: Candidate, result: CandidateResult, planner: CandidatePlanner | None, pool=None
) -> CandidateResult:
    """:func:`fuse_result` with ``planner``, or in a worker of ``pool`` (a process pool whose
    workers run evaluate.init_worker) when there is no planner in this process."""
    if planner is None:
        assert pool is not None
        return pool.submit(fuse_in_worker, cand, result).result()
    return fuse_result(planner, cand, result)


def _corridor_ends(
    planner: CandidatePlanner, pieces: Sequence[Piece], fused: Segment, world
) -> list[CorridorEnd] | Failure:
    """The corridors at the run's ends, each with the share of the blended path's time
    spent in it (the TCP up to the corridor height + ``HEIGHT_MARGIN``)."""
    h = planner.config.continuous.corridor_height
    arm = pieces[0].op.arm
    tt = np.linspace(0.0, fused.duration, 401)
    qs = fused.positions(tt)
    z = np.array([world.tcp_position(arm, q)[2] for q in qs])
    ends = []
    for i, p in enumerate(pieces):
        if p.op.kind is not OpKind.LINE:
            continue
        end, point = block_end(world, p)
        at_start = end == 0
        if at_start != (i == 0) or (not at_start and i != len(pieces) - 1):
            return Failure(FailureKind.TIMING, "whole-run optimisation: a corridor inside")
        world.set_q(p.segment.q_start if at_start else p.segment.q_end)
        rotation = world.scene.tcp_frame(arm).CalcPoseInWorld(world.plant_context).rotation()
        other = p.segment.q_end if at_start else p.segment.q_start
        top = float(world.tcp_position(arm, other)[2] - point[2])
        above = np.nonzero(z - point[2] > h + HEIGHT_MARGIN)[0]
        if not len(above):
            return Failure(FailureKind.TIMING, "whole-run optimisation: never leaves a corridor")
        share = tt[above[0]] / fused.duration if at_start else 1 - tt[above[-1]] / fused.duration
        ends.append(CorridorEnd(point.copy(), rotation, top, at_start, float(share)))
    return ends


@timed("whole_run")
def _solve(planner, arm, world, fused: Segment, limits: RunLimits, ends, extra, guess):
    """(the optimiser's path, the guess to warm-start the next solve from)."""
    from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
    from pydrake.planning import KinematicTrajectoryOptimization
    from pydrake.solvers import SnoptSolver, SolverOptions

    cfg = planner.config
    plant, ctx = world.plant, world.plant_context
    n = plant.num_positions()
    ncp = cfg.continuous.run_control_points
    m = cfg.timing.limit_margin
    q0, q1 = limits.q0, limits.q1
    lower, upper = limits.segment.lower.copy(), limits.segment.upper.copy()
    fixed = np.ones(n, bool)
    fixed[arm_motion_limits(arm).indices] = False
    lower[fixed] = upper[fixed] = q0[fixed]
    kto = KinematicTrajectoryOptimization(n, ncp, 4, fused.duration)
    kto.AddDurationCost(1.0)
    kto.AddPositionBounds(lower, upper)
    kto.AddVelocityBounds(-limits.segment.v * m, limits.segment.v * m)
    kto.AddAccelerationBounds(-limits.segment.a * m, limits.segment.a * m)
    kto.AddDurationConstraint(cfg.trajopt.min_duration, fused.duration)
    kto.AddPathPositionConstraint(q0, q0, 0.0)
    kto.AddPathPositionConstraint(q1, q1, 1.0)
    zero = np.zeros(n)
    kto.AddPathVelocityConstraint(zero, zero, 0.0)  # rest to rest (the timing is TOPPRA's)
    kto.AddPathVelocityConstraint(zero, zero, 1.0)
    _add_corridors(kto, world, arm, ends, cfg)
    lo_u = max((e.share for e in ends if e.at_start), default=0.0)
    hi_u = min((1.0 - e.share for e in ends if not e.at_start), default=1.0)
    clearance = MinimumDistanceLowerBoundConstraint(
        plant,
        limits.segment.optimiser_clearance,
        ctx,
        None,
        cfg.trajopt.influence_offset,
    )
    m_samples = cfg.continuous.run_collision_samples
    for u in [*np.linspace(lo_u, hi_u, m_samples + 2)[1:-1], *extra]:
        kto.AddPathPositionConstraint(clearance, float(u))
    n_tcp = cfg.continuous.run_tcp_samples
    if n_tcp:  # ABB's Cartesian limits, which TOPPRA will time the path under
        samples = np.linspace(0.0, 1.0, n_tcp + 2)[1:-1]
        # on the TCP only: the optimiser shapes the path, TOPPRA times it under the limits
        # of the carried blocks too (their centres are a few cm from the TCP)
        tcp_only = replace(limits.segment.cartesian, points=limits.segment.cartesian.points[:1])
        add_tcp_limits(kto, tcp_only, q0, arm_motion_limits(arm).indices, samples, m)
    if guess is None:  # the blended path, fitted to the optimiser's B-spline (least squares)
        guess = _fitted_guess(fused, ncp, q0, q1)
    kto.SetInitialGuess(guess)
    solver = SnoptSolver()
    options = SolverOptions()
    options.SetOption(
        solver.solver_id(), "Major iterations limit", cfg.continuous.run_major_iterations
    )
    result = solver.Solve(kto.get_mutable_prog(), None, options)
    path = kto.ReconstructTrajectory(result)
    return path, path  # is_success() is not trusted: the dense check decides


def _add_corridors(kto, world, arm, ends, cfg) -> None:
    """At each block end, the TCP on the vertical line above the block (within half the
    corridor tolerance) and top down, up to the corridor height plus a margin."""
    from pydrake.multibody.inverse_kinematics import OrientationConstraint, PositionConstraint

    plant, ctx = world.plant, world.plant_context
    frame, wf = world.scene.tcp_frame(arm), plant.world_frame()
    h = cfg.continuous.corridor_height
    tol = 0.5 * cfg.continuous.corridor_tolerance
    for e in ends:
        shares = np.linspace(0.0, e.share, CORRIDOR_SAMPLES + 1)[1:]
        if not e.at_start:
            shares = 1.0 - shares
        for k, u in enumerate(shares):
            lo = e.point + np.array([-tol, -tol, -0.002])
            hi = e.point + np.array([tol, tol, max(e.top, h) + 0.05])
            if k == len(shares) - 1:
                lo[2] = e.point[2] + h + HEIGHT_MARGIN
            kto.AddPathPositionConstraint(
                PositionConstraint(plant, wf, lo, hi, frame, np.zeros(3), ctx), float(u)
            )
            kto.AddPathPositionConstraint(
                OrientationConstraint(
                    plant, wf, e.rotation, frame, _identity(), ORIENTATION_TOLERANCE, ctx
                ),
                float(u),
            )


def _fitted_guess(fused: Segment, ncp: int, q0: np.ndarray, q1: np.ndarray):
    """The blended path fitted to the optimiser's B-spline by least squares, at rest at both
    ends (the optimiser's first guess)."""
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.trajectories import BsplineTrajectory

    basis = BsplineBasis(4, ncp, KnotVectorType.kClampedUniform, 0.0, fused.duration)
    tt = np.linspace(0.0, fused.duration, 4 * ncp + 1)
    design = np.array([[basis.EvaluateBasisFunctionI(j, t) for j in range(ncp)] for t in tt])
    cps = np.linalg.lstsq(design, fused.positions(tt), rcond=None)[0]
    cps[0], cps[1], cps[-2], cps[-1] = q0, q0, q1, q1  # at rest at both ends
    return BsplineTrajectory(basis, [c.reshape(-1, 1) for c in cps])


def end_grid(path, n: int) -> np.ndarray:
    """``n`` uniform grid points on the path plus ``END_DENSITY`` times as many in its first
    and last ``END_SHARE``: the optimiser's path starts and ends at rest, so its direction
    turns fastest there, and TOPPRA's constant s-ddot between grid points overshot the
    joint acceleration x1.36 there on 360 uniform points (x1.02 at 5760)."""
    uniform = gridpoints_for(path, n)
    k = math.ceil(END_SHARE * n * END_DENSITY)
    grid = np.unique(
        np.concatenate(
            [uniform, np.linspace(0.0, END_SHARE, k + 1), np.linspace(1 - END_SHARE, 1.0, k + 1)]
        )
    )
    return grid[np.concatenate([[True], np.diff(grid) > 1e-9])]


def _identity():
    from pydrake.math import RotationMatrix

    return RotationMatrix()


def arc_length_spline(qs: np.ndarray, spacing: float):
    """(the clamped cubic B-spline on [0, 1] through ``qs`` (rows, in path order) with
    control points every ``spacing`` of joint-space arc length at the Greville abscissae
    (as continuous.fused_path builds its path), the arc length share of every row)."""
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.trajectories import BsplineTrajectory

    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(qs, axis=0), axis=1))])
    total = float(arc[-1])
    n = max(math.ceil(total / spacing) + 1, 8)
    basis = BsplineBasis(4, n, KnotVectorType.kClampedUniform, 0.0, 1.0)
    knots = np.asarray(basis.knots())
    greville = np.array([knots[k + 1 : k + 4].mean() for k in range(n)])
    cps = np.array([[np.interp(x, arc, col) for col in qs.T] for x in greville * total])
    cps[0], cps[-1] = qs[0], qs[-1]
    return BsplineTrajectory(basis, [c.reshape(-1, 1) for c in cps]), arc / total


def _spans(world, arm, path, pieces: Sequence[Piece], ends, cfg) -> tuple:
    """Which piece's world checks which part of the path (a sample in two spans is checked
    in both): a corridor's LINE piece from its pose until the TCP first reaches the piece's
    upper end, the free piece from where the TCP first leaves the start corridor until it
    last enters the end corridor - every sample in at least one span."""
    h = cfg.continuous.corridor_height
    ss = np.linspace(0.0, 1.0, 801)
    z = np.array([world.tcp_position(arm, path.value(s).reshape(-1))[2] for s in ss])
    step = ss[1]
    spans = []
    by_start = {e.at_start: e for e in ends}
    for p in pieces:
        if p.op.kind is OpKind.FREE:
            lo = hi = None
            if True in by_start:
                e = by_start[True]
                lo = _first_above(ss, z - e.point[2], h, True) - 2 * step
            if False in by_start:
                e = by_start[False]
                hi = _first_above(ss, z - e.point[2], h, False) + 2 * step
            spans.append((max(lo or 0.0, 0.0), min(1.0 if hi is None else hi, 1.0)))
            continue
        at_start = p is pieces[0] and True in by_start
        e = by_start[at_start]
        top = _first_above(ss, z - e.point[2], e.top - 0.001, at_start)
        spans.append((0.0, min(top + 2 * step, 1.0)) if at_start else (max(top - 2 * step, 0), 1.0))
    return tuple(spans)


def _first_above(ss: np.ndarray, height: np.ndarray, level: float, from_start: bool) -> float:
    """The first (or, from the end, the last) parameter where ``height`` exceeds ``level``;
    1 (or 0) where it never does."""
    above = np.nonzero(height > level)[0]
    if not len(above):
        return 1.0 if from_start else 0.0
    return float(ss[above[0]] if from_start else ss[above[-1]])


def _corridors(ends, cfg) -> tuple[Corridor, ...]:
    c = cfg.continuous
    return tuple(
        Corridor(e.point, c.corridor_height, c.corridor_tolerance, e.at_start) for e in ends
    )

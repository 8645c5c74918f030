"""The dense acceptance test of a timed segment (the optimiser's own success flag is not
trusted: docs/motion.md, "What is trusted").

Collision: signed distances of every unfiltered pair at samples no more than
``max_tcp_step`` of TCP travel apart, refined where the arm is near something: between two
samples of which one is within ``REFINE_MARGIN`` of the clearance, samples are halved until
they are at most ``REFINE_TCP_STEP`` of TCP travel apart (a finger passing the robot's torso
can dip below the clearance between two samples 5 mm apart: the independent re-check,
foon_drake.execute.clearance, found 1.88 mm where the samples said 2.18).  A pair listed in
``allowed`` (a held block and the surface it leaves or is put on) may touch within
``contact_tolerance``, every other pair keeps more than ``min_clearance`` (the workcell's
one clearance, ``layout.clearance.check``).
Limits: joint positions, velocities and accelerations sampled every ``time_step`` (analytic
derivatives), within ``limit_tolerance`` of the limits; endpoints exact.  Optionally the
carried-parts friction ratio; with ``cartesian`` the speed and acceleration of the TCP and
the blocks it carries (ABB's 1.5 m/s and 11 m/s^2), within the same tolerance.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass

import numpy as np

from foon_drake.motion.candidates.situation import PlanningWorld
from foon_drake.motion.config import ChecksConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.segment.segment_limits import SegmentLimits
from foon_drake.motion.stage_clock import timed

CLEARANCE_CAP = 0.05  # m: distances above this are not computed (reported as the cap)
REFINE_MARGIN = 0.005  # m above the clearance: samples this near something are refined
REFINE_TCP_STEP = 0.0005  # m of TCP travel between refined samples
# m beyond clearance + REFINE_MARGIN: every sample is first measured only this far (the query
# costs 0.10 ms there against 0.16 ms at the cap); a segment with nothing that near gets its
# smallest distance at the cap afterwards, so the result is the same (docs/motion.md)
SCREEN_EXTRA = 0.003


@dataclass(frozen=True)
class Checks:
    """What the dense check measured on a segment, or the worst over several segments."""

    collision_free: bool = True
    min_clearance_m: float = math.inf
    max_velocity_ratio: float = 0.0  # |q-dot| / limit, the largest over joints and samples
    max_acceleration_ratio: float = 0.0
    max_friction_ratio: float | None = None  # carried loose parts: <= 1 means they stay put
    max_tcp_speed_m_s: float = 0.0  # the TCP and the blocks it carries
    max_tcp_acceleration_m_s2: float = 0.0

    @staticmethod
    def worst(items: Iterable[Checks]) -> Checks:
        out = Checks()
        for c in items:
            friction = [x for x in (out.max_friction_ratio, c.max_friction_ratio) if x is not None]
            out = Checks(
                out.collision_free and c.collision_free,
                min(out.min_clearance_m, c.min_clearance_m),
                max(out.max_velocity_ratio, c.max_velocity_ratio),
                max(out.max_acceleration_ratio, c.max_acceleration_ratio),
                max(friction) if friction else None,
                max(out.max_tcp_speed_m_s, c.max_tcp_speed_m_s),
                max(out.max_tcp_acceleration_m_s2, c.max_tcp_acceleration_m_s2),
            )
        return out

    def to_json(self) -> dict:
        out = {
            "collision_free": self.collision_free,
            "min_clearance_m": round(float(self.min_clearance_m), 6)
            if math.isfinite(self.min_clearance_m)
            else None,
            "max_velocity_ratio": round(self.max_velocity_ratio, 5),
            "max_acceleration_ratio": round(self.max_acceleration_ratio, 5),
            "max_tcp_speed_m_s": round(self.max_tcp_speed_m_s, 4),
            "max_tcp_acceleration_m_s2": round(self.max_tcp_acceleration_m_s2, 3),
        }
        if self.max_friction_ratio is not None:
            out["max_friction_ratio"] = round(self.max_friction_ratio, 5)
        return out


@dataclass(frozen=True)
class CheckResult:
    failure: Failure | None  # None: the segment passed
    checks: Checks
    endpoint_error: float
    colliding_t: tuple[float, ...] = ()  # times on the trajectory where it collided
    worst_pair: tuple[str, str] | None = None

    @property
    def ok(self) -> bool:
        return self.failure is None


def collision_times(world: PlanningWorld, traj, arm: str, max_step: float) -> np.ndarray:
    """Times on ``traj`` with at most ``max_step`` TCP travel between neighbours."""
    t0, t1 = traj.start_time(), traj.end_time()
    ts = np.linspace(t0, t1, 41)
    for _ in range(6):
        pts = np.array([world.tcp_position(arm, traj.value(t).reshape(-1)) for t in ts])
        gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.all(gaps <= max_step):
            return ts
        extra = []
        for i in np.nonzero(gaps > max_step)[0]:
            k = int(np.ceil(gaps[i] / max_step))
            extra.extend(np.linspace(ts[i], ts[i + 1], k + 1)[1:-1])
        ts = np.sort(np.concatenate([ts, extra]))
    return ts


def sample_clearance(
    world: PlanningWorld,
    q: np.ndarray,
    allowed: Collection[frozenset[str]],
    contact_tolerance: float,
    min_clearance: float,
    cap: float = CLEARANCE_CAP,
) -> tuple[float, bool, tuple[str, str] | None]:
    """(smallest distance of the pairs that keep the clearance, at most ``cap``, violated,
    the worst pair); the last two do not depend on ``cap`` while it exceeds the clearance."""
    worst = cap
    bad = False
    pair = None
    for d, a, b in world.distances(q, cap):
        if frozenset((a, b)) in allowed:
            if d < -contact_tolerance:
                bad, pair = True, (a, b)
            continue
        if d < worst:
            worst = d
            if d <= min_clearance:
                pair = (a, b)
        if d <= min_clearance:
            bad = True
    return worst, bad, pair


def refined_clearance(
    world: PlanningWorld,
    traj,
    arm: str,
    ts: np.ndarray,
    clearance_of: Callable[[float, np.ndarray, float], tuple],
    min_clearance: float,
) -> tuple[float, list[float], tuple[str, str] | None]:
    """The smallest clearance on the samples ``ts`` of ``traj``, refined near obstacles (the
    module docstring), the times closer than the clearance (or colliding, for the allowed
    pairs) and the pair of the first of them.  ``clearance_of(t, q, cap)`` measures one
    sample up to ``cap`` (:func:`sample_clearance`); ``world`` gives the TCP for the
    refinement.

    Samples are measured up to a screening distance (``SCREEN_EXTRA`` beyond the refinement's
    threshold): what is refined and what violates the clearance only depends on distances
    below it, and the smallest distance is the same as at ``CLEARANCE_CAP`` whenever one
    sample is below it; otherwise the samples are measured again at the cap."""
    screen = min(min_clearance + REFINE_MARGIN + SCREEN_EXTRA, CLEARANCE_CAP)
    samples: dict[float, tuple[float, bool, tuple[str, str] | None]] = {}
    qs: dict[float, np.ndarray] = {}
    tcps: dict[float, np.ndarray] = {}

    def q_at(t: float) -> np.ndarray:
        if t not in qs:
            qs[t] = traj.value(t).reshape(-1)
        return qs[t]

    def at(t: float):
        if t not in samples:
            samples[t] = clearance_of(t, q_at(t), screen)
        return samples[t]

    def tcp(t: float) -> np.ndarray:
        if t not in tcps:
            tcps[t] = np.array(world.tcp_position(arm, q_at(t)), copy=True)
        return tcps[t]

    todo = [(float(a), float(b)) for a, b in itertools.pairwise(ts)]
    for t in ts:
        at(float(t))
    while todo:
        a, b = todo.pop()
        near = min(at(a)[0], at(b)[0]) < min_clearance + REFINE_MARGIN
        if not near:
            continue
        travel = float(np.linalg.norm(tcp(b) - tcp(a)))
        if travel <= REFINE_TCP_STEP:
            continue
        m = (a + b) / 2
        at(m)
        todo += [(a, m), (m, b)]
    worst = min(v[0] for v in samples.values())
    if worst >= screen:  # nothing within the screening distance: measure up to the cap
        worst = min(clearance_of(t, q_at(t), CLEARANCE_CAP)[0] for t in samples)
    bad = sorted(t for t, v in samples.items() if v[1])
    pair = next((samples[t][2] for t in bad if samples[t][2]), None)
    return worst, bad, pair


@timed("checks")
def check_segment(
    world: PlanningWorld,
    traj,
    q_start: np.ndarray,
    q_end: np.ndarray,
    limits: SegmentLimits,
    config: ChecksConfig,
    *,
    allowed: Collection[frozenset[str]] = (),
    clearance_of: Callable[[float, np.ndarray, float], tuple] | None = None,
) -> CheckResult:
    """Check one timed segment of ``limits.arm`` densely against ``limits`` (see the module
    docstring).  ``clearance_of(t, q, cap)`` replaces the collision check of one sample in
    ``world`` with ``allowed``: it returns what :func:`sample_clearance` does (a fused
    segment checks each sample in the world of the op it belongs to,
    foon_drake.motion.continuous.fusing)."""
    arm, min_clearance = limits.arm, limits.clearance
    q_lower, q_upper, v_max, a_max = limits.lower, limits.upper, limits.v, limits.a
    tcp_limit, cartesian = limits.friction, limits.cartesian
    t0, t1 = traj.start_time(), traj.end_time()
    ts = collision_times(world, traj, arm, config.max_tcp_step)
    if clearance_of is None:

        def clearance_of(t: float, q: np.ndarray, cap: float):
            return sample_clearance(world, q, allowed, config.contact_tolerance, min_clearance, cap)

    clearance, bad_times, pair = refined_clearance(
        world, traj, arm, ts, clearance_of, min_clearance
    )
    n = max(int(np.ceil((t1 - t0) / config.time_step)), 2)
    tt = list(np.linspace(t0, t1, n + 1))
    q = np.asarray(traj.vector_values(tt)).T
    v = np.asarray(traj.MakeDerivative(1).vector_values(tt)).T
    a = np.asarray(traj.MakeDerivative(2).vector_values(tt)).T
    pos_ok = bool(np.all(q >= q_lower - 1e-7) and np.all(q <= q_upper + 1e-7))
    vr = float(np.max(np.abs(v) / v_max))
    ar = float(np.max(np.abs(a) / a_max))
    end_err = float(
        max(
            np.max(np.abs(traj.value(t0).reshape(-1) - q_start)),
            np.max(np.abs(traj.value(t1).reshape(-1) - q_end)),
        )
    )
    friction = None
    if tcp_limit is not None:  # every sample at once (motion/segment/arm_kinematics.py)
        friction = float(np.max(tcp_limit.horizontal_ratios(tcp_limit.accelerations(q, v, a))))
    speed = accel = 0.0
    if cartesian is not None:
        speed, accel = cartesian.ratios(q, v, a)
    bad = bool(bad_times)
    measured = Checks(not bad, clearance, vr, ar, friction, speed, accel)
    failure = _first_failure(measured, pair, pos_ok, end_err, cartesian, config)
    return CheckResult(
        failure,
        measured,
        end_err,
        tuple(bad_times),
        pair,
    )


def _first_failure(
    m: Checks, pair, pos_ok: bool, end_err: float, cartesian, config: ChecksConfig
) -> Failure | None:
    """The first limit the measured segment breaks, in the order people fix them:
    collision, position, velocity, acceleration, TCP speed and acceleration, endpoint,
    friction (``limit_tolerance`` above each limit allowed)."""
    tol = 1.0 + config.limit_tolerance
    if not m.collision_free:
        clearance = m.min_clearance_m
        what = "collision" if clearance <= 0 else f"clearance {clearance * 1000:.1f} mm"
        return Failure(FailureKind.COLLISION, f"{what} ({pair[0]} / {pair[1]})" if pair else what)
    if not pos_ok:
        return Failure(FailureKind.POSITION_LIMIT, "joint position limit")
    if m.max_velocity_ratio > tol:
        return Failure(FailureKind.VELOCITY_LIMIT, f"velocity limit x{m.max_velocity_ratio:.3f}")
    if m.max_acceleration_ratio > tol:
        ar = m.max_acceleration_ratio
        return Failure(FailureKind.ACCELERATION_LIMIT, f"acceleration limit x{ar:.3f}")
    speed, accel = m.max_tcp_speed_m_s, m.max_tcp_acceleration_m_s2
    if cartesian is not None and speed > tol * cartesian.max_speed:
        return Failure(FailureKind.TCP_SPEED_LIMIT, f"TCP speed {speed:.3f} m/s")
    if cartesian is not None and accel > tol * cartesian.max_acceleration:
        return Failure(FailureKind.TCP_ACCELERATION_LIMIT, f"TCP acceleration {accel:.2f} m/s^2")
    if end_err > config.endpoint_tolerance:
        return Failure(FailureKind.ENDPOINT, f"endpoint error {end_err:.2e} rad")
    friction = m.max_friction_ratio
    if friction is not None and friction > tol:
        return Failure(FailureKind.FRICTION_LIMIT, f"carried parts would slide (x{friction:.3f})")
    return None

"""Executing one candidate: optimise, time (TOPPRA) and check every op; keep going only while
the candidate can still beat the best one found so far."""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass, field, replace

import numpy as np

from foon_drake.motion.bounds import segment_lower_bound, synchronised_trapezoid_time
from foon_drake.motion.checks import check_segment
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.primitives import FINGER_A, FINGER_V, Candidate, Op, _limits
from foon_drake.motion.segments import Segment, grip_segment, segment_from_timing
from foon_drake.motion.situation import SceneCache
from foon_drake.motion.timing import TcpAccelerationLimit, gridpoints_for, parameterize
from foon_drake.motion.trajopt import line_path, optimize_segment
from foon_drake.workcell.layout import Workcell


@dataclass
class CandidateResult:
    name: str
    arm: str
    valid: bool
    duration: float | None
    reason: str | None
    solve_seconds: float
    lower_bound: float
    segments: list[Segment] = field(default_factory=list)
    checks: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "arm": {"r": "right", "l": "left"}.get(self.arm, self.arm),
            "valid": self.valid,
            "duration": None if self.duration is None else round(self.duration, 4),
            "lower_bound": round(self.lower_bound, 4),
            "reason": self.reason,
            "solve_seconds": round(self.solve_seconds, 3),
        }


def _full_limits(arm: str, n: int = 14) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v_arm, a_arm, idx = _limits(arm)
    v, a = np.full(n, 1.0), np.full(n, 1.0)
    v[idx], a[idx] = v_arm, a_arm
    return v, a, idx


class Executor:
    """Plans candidates on its own scene cache (one per worker process)."""

    def __init__(self, layout: Workcell, config: MotionConfig):
        self.layout, self.config = layout, config
        self.cache = SceneCache(layout)
        self._free: dict[tuple, tuple[Segment | None, str | None]] = {}

    def run(self, cand: Candidate, bound: float = math.inf) -> CandidateResult:
        start = time.perf_counter()
        q = cand.q_start.copy()
        segs: list[Segment] = []
        total = 0.0
        remaining = cand.lower_bound
        worst = {
            "collision_free": True,
            "min_clearance_m": math.inf,
            "max_velocity_ratio": 0.0,
            "max_acceleration_ratio": 0.0,
        }
        for op in cand.ops:
            if op.kind == "grip":
                seg = grip_segment(
                    op.arm, q, op.finger_from, op.finger_to, FINGER_V, FINGER_A, op.label
                )
                remaining -= seg.duration
            else:
                v, a, idx = _full_limits(op.arm)
                remaining -= segment_lower_bound(q[idx], op.q_end[idx], v[idx], a[idx])
                seg, reason = self._arm_segment(op, q, v, a, idx)
                if seg is None:
                    return CandidateResult(
                        cand.name,
                        cand.arm,
                        False,
                        None,
                        f"{op.label}: {reason}",
                        time.perf_counter() - start,
                        cand.lower_bound,
                        segs,
                    )
                c = seg.checks
                worst["min_clearance_m"] = min(worst["min_clearance_m"], c["min_clearance_m"])
                worst["max_velocity_ratio"] = max(
                    worst["max_velocity_ratio"], c["max_velocity_ratio"]
                )
                worst["max_acceleration_ratio"] = max(
                    worst["max_acceleration_ratio"], c["max_acceleration_ratio"]
                )
            segs.append(seg)
            total += seg.duration
            q = op.q_end if op.kind != "grip" else q
            if total + max(remaining, 0.0) >= bound:
                return CandidateResult(
                    cand.name,
                    cand.arm,
                    False,
                    None,
                    f"pruned: cannot beat {bound:.3f} s "
                    f"(at least {total + max(remaining, 0):.3f} s)",
                    time.perf_counter() - start,
                    cand.lower_bound,
                    segs,
                )
        return CandidateResult(
            cand.name,
            cand.arm,
            True,
            total,
            None,
            time.perf_counter() - start,
            cand.lower_bound,
            segs,
            worst,
        )

    def _arm_segment(self, op: Op, q0: np.ndarray, v, a, idx) -> tuple[Segment | None, str | None]:
        """A checked, timed segment for ``op``.  A free op is optimised (KTO, then TOPPRA);
        the joint-space straight line between the same configurations is timed and checked
        too, and the faster valid one is kept (the line is often within 2 % of the bound,
        while the optimiser's shortest-path cost does not aim at minimum time)."""
        if op.kind == "line":
            return self._plan(op, q0, v, a, idx, as_line=True)
        opt, why = self._plan(op, q0, v, a, idx, as_line=False)
        if not self.config.trajopt.try_line:
            return opt, why
        line, _ = self._plan(op, q0, v, a, idx, as_line=True)
        if line is not None and (opt is None or line.duration < opt.duration):
            if opt is not None:
                line.optimiser_duration = opt.optimiser_duration
                line.trajopt_seconds = opt.trajopt_seconds
                line.checks["optimised_path_duration"] = round(opt.duration, 5)
            return line, None
        return opt, why

    def _plan(
        self, op: Op, q0: np.ndarray, v, a, idx, as_line: bool
    ) -> tuple[Segment | None, str | None]:
        world = self.cache.get(op.world.obstacles, op.world.held)
        key = (id(world), as_line, q0.tobytes(), op.q_end.tobytes(), op.allowed)
        if key in self._free:
            return self._free[key]
        cfg = self.config
        tcp_limit = None
        if op.carry:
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
        lower = world.plant.GetPositionLowerLimits()
        upper = world.plant.GetPositionUpperLimits()
        stats = {
            "label": op.label,
            "lower_bound": segment_lower_bound(q0[idx], op.q_end[idx], v[idx], a[idx]),
            "trapezoid": synchronised_trapezoid_time(q0[idx], op.q_end[idx], v[idx], a[idx]),
        }
        if np.max(np.abs(op.q_end - q0)) < 1e-9:
            result = (None, "zero-length segment")
            self._free[key] = result
            return result
        extra: list[float] = []
        guess = None
        reason = "no collision-free path"
        tries = 1 if as_line else cfg.trajopt.retries + 1
        for _ in range(tries):
            t_opt = None
            t_solve = 0.0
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
                    initial_guess=guess,
                    extra_samples=extra,
                )
                path, t_opt, t_solve = res.path, res.duration, res.seconds
            check = None
            # A curvy path can overshoot between grid points: re-time on a 4x finer grid.
            # Last resort: plan with 10 % lower limits (a cusp in the path defeats collocation).
            n0, m0 = cfg.timing.gridpoints, cfg.timing.limit_margin
            for n_grid, margin in ((n0, m0), (4 * n0, m0), (4 * n0, 0.9 * m0)):
                grid = gridpoints_for(path, n_grid)
                tcfg = replace(cfg.timing, limit_margin=margin)
                timing = parameterize(path, v, a, tcfg, tcp_limit=tcp_limit, gridpoints=grid)
                if timing is None:
                    continue
                check = check_segment(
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
                    allowed=op.allowed,
                    tcp_limit=tcp_limit,
                )
                if check.ok or not (check.reason or "").startswith(("acceleration", "velocity")):
                    break
            if timing is None or check is None:
                reason = "TOPPRA failed"
                break
            if check.ok:
                scaling = timing.trajectory.time_scaling()
                ts = np.asarray(scaling.get_segment_times())
                sd = np.array([scaling.EvalDerivative(t, 1)[0, 0] for t in ts])
                seg = segment_from_timing(
                    op.arm,
                    op.kind,
                    path,
                    (ts, grid, sd),
                    optimiser_duration=t_opt,
                    path_kind="line" if as_line else "optimised",
                    toppra_seconds=timing.seconds,
                    trajopt_seconds=t_solve,
                    checks=check.to_json(),
                    **stats,
                )
                if check.max_friction_ratio is not None:
                    seg.checks["max_friction_ratio"] = round(check.max_friction_ratio, 5)
                self._free[key] = (seg, None)
                return seg, None
            reason = check.reason or "check failed"
            if as_line or not check.colliding_t:
                break
            scaling = timing.trajectory.time_scaling()
            span = path.end_time() - path.start_time()
            extra += [
                float(np.clip((scaling.value(t)[0, 0] - path.start_time()) / span, 0.0, 1.0))
                for t in check.colliding_t[:: max(1, len(check.colliding_t) // 6)]
            ]
            guess = path
        if reason.startswith(("collision", "clearance")):
            reason = f"no collision-free path ({reason})"
        self._free[key] = (None, reason)
        return None, reason


# Worker processes: one executor each, built on first use.
_EXECUTOR: Executor | None = None


def _init_worker(layout: Workcell, config: MotionConfig) -> None:
    global _EXECUTOR
    # Ctrl-C is the main process's to handle (it shuts the pool down); a worker that got it
    # too would print a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _EXECUTOR = Executor(layout, config)


def warm_up() -> bool:
    """Build the empty scene (imports, parsing) while the main process solves IK."""
    assert _EXECUTOR is not None
    _EXECUTOR.cache.get([])
    return True


def run_in_worker(cand: Candidate, bound: float) -> CandidateResult:
    assert _EXECUTOR is not None
    return _EXECUTOR.run(cand, bound)

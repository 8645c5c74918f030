"""Time a path and check it, re-timing where the check finds a limit exceeded between
TOPPRA's grid points (docs/motion.md, "Pipeline per step").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from foon_drake.motion.config import MotionConfig
from foon_drake.motion.failure import Failure
from foon_drake.motion.segment.checks import Checks
from foon_drake.motion.segment.segment_limits import SegmentLimits
from foon_drake.motion.segment.timing import gridpoints_for, parameterize


def time_and_check(
    path, limits: SegmentLimits, cfg: MotionConfig, check: Callable, grid_for=gridpoints_for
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
            over = _overshoot(checked[2].checks, limits.cartesian)
            margin = checked[3] * (1.0 + 0.5 * cfg.checks.limit_tolerance) / over
            if not 0.9 * m0 < margin < checked[3]:
                continue
        grid = grid_for(path, n_grid)
        tcfg = replace(cfg.timing, limit_margin=margin)
        timing = parameterize(
            path,
            limits.v,
            limits.a,
            tcfg,
            tcp_limit=limits.friction,
            cartesian=limits.cartesian,
            gridpoints=grid,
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

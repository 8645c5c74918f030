"""Least times of a TCP under ABB's Cartesian limits and the primitives' vertical corridors
(no Drake): the Cartesian terms of the makespan's lower bound, each derived in
docs/motion.md ("Lower bound") and tried against a time-optimal solver in
tests/motion/test_bound_terms.py.

A TCP keeps ``|v| <= v`` and ``|a| <= a``. On a fused path (continuous/blend.py) it also
keeps to the *vertical corridor* above every grasp and place pose: within ``tolerance`` of
the pose's vertical line until it first rises ``height`` above the pose (counted from the
path's end backwards where the path ends at the pose). The column above a cell is the box
one arm serves at a time (workcell.layout.in_column).

Every function takes numbers or numpy arrays (elementwise) so that the bound of every entry
of every candidate is one vector operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from foon_drake.motion.bounds import rest_to_rest_time


@dataclass(frozen=True)
class VerticalCorridor:
    """The corridor every fused path keeps above a grasp or place pose."""

    height: float  # m above the pose
    tolerance: float  # m from the pose's vertical line, horizontally


@dataclass(frozen=True)
class BoundModel:
    """What the lower bound assumes of every execution: the TCP's speed and acceleration
    limits and a factor on the joints' (each as far as the dense check accepts: ABB's and
    the YuMi's limits times 1 + ``checks.limit_tolerance``), and the corridor of fused paths
    (None: no fused paths, so no corridor is assumed)."""

    v: float
    a: float
    joint_scale: float
    corridor: VerticalCorridor | None


@dataclass(frozen=True)
class Column:
    """The column above one cell: centre (x, y), half its width, its top (m)."""

    centre: tuple[float, float]
    half: float
    top: float

    def margins(self, p) -> tuple[float, float, float]:
        """How far ``p`` is inside the column's x sides, y sides and top (negative: out)."""
        return (
            self.half - abs(float(p[0]) - self.centre[0]),
            self.half - abs(float(p[1]) - self.centre[1]),
            self.top - float(p[2]),
        )

    def distance(self, p) -> float:
        """How far a point is from the column (0 inside)."""
        mx, my, mz = self.margins(p)
        return math.sqrt(max(-mx, 0.0) ** 2 + max(-my, 0.0) ** 2 + max(-mz, 0.0) ** 2)


def from_rest(d, v: float, a: float):
    """Least time to cover a path of length ``d`` starting (or ending) at rest, with speed
    at most ``v`` and acceleration at most ``a`` (the tangential acceleration is at most the
    acceleration: full acceleration, then full speed)."""
    d = np.maximum(d, 0.0)
    return np.where(d <= v * v / (2 * a), np.sqrt(2 * d / a), d / v + v / (2 * a))


def between_speeds(d, u0, u1, v: float, a: float):
    """Least time to cover ``d`` along one direction, starting at a speed of at most ``u0``
    and ending at a speed of at most ``u1`` along it (both <= ``v``): full acceleration from
    ``u0``, full speed if reached, full braking to ``u1``; where ``d`` is too short to brake
    from ``u0`` to ``u1`` (or speed up from ``u1``...), one ramp from the lower end speed."""
    d = np.maximum(np.asarray(d, float), 0.0)
    u0, u1 = np.minimum(u0, v), np.minimum(u1, v)
    lo = np.minimum(u0, u1)
    ramp = (np.sqrt(lo * lo + 2 * a * d) - lo) / a
    peak = np.sqrt(a * d + (u0 * u0 + u1 * u1) / 2)
    triangle = (2 * peak - u0 - u1) / a
    cruise = (2 * v - u0 - u1) / a + (d - (2 * v * v - u0 * u0 - u1 * u1) / (2 * a)) / v
    one_ramp = a * d <= np.abs(u0 * u0 - u1 * u1) / 2
    return np.where(one_ramp, ramp, np.where(peak <= v, triangle, cruise))


def corridor_exit_speed(tolerance: float, a: float) -> float:
    """The largest horizontal speed a TCP can have when it leaves the corridor, having
    started at rest on its line and stayed within ``tolerance`` of it: gaining speed ``u``
    along a direction at acceleration <= ``a`` covers at least u^2 / (2 a) along it, which
    the corridor's width 2 * tolerance must hold."""
    return math.sqrt(4.0 * a * tolerance)


def run_time(p0, p1, corridor_at_start: bool, corridor_at_end: bool, model: BoundModel):
    """Least TCP time from rest at ``p0`` to rest at ``p1`` (rows: one per start), with a
    corridor above either end where the path is fused and that end is a grasp or place
    pose. The largest of: the straight line; the path through the corridors' tops (each
    corridor rises its height, then the line between the tops, less the tolerances); the
    phases - each corridor's height from rest, and between them the horizontal distance
    (less the tolerances) from and to at most :func:`corridor_exit_speed`. The corridor
    terms need the two corridors apart (no point within the tolerance of both lines)."""
    p0, p1 = np.atleast_2d(np.asarray(p0, float)), np.asarray(p1, float)
    v, a, c = model.v, model.a, model.corridor
    straight = rest_to_rest_time(np.linalg.norm(p1 - p0, axis=-1), v, a)
    if c is None or not (corridor_at_start or corridor_at_end):
        return straight
    h0, h1 = (c.height if corridor_at_start else 0.0), (c.height if corridor_at_end else 0.0)
    tol0 = c.tolerance if corridor_at_start else 0.0
    tol1 = c.tolerance if corridor_at_end else 0.0
    apart = np.linalg.norm(p1[..., :2] - p0[..., :2], axis=-1) - tol0 - tol1
    rise = np.array([0.0, 0.0, h1 - h0])
    tops = np.linalg.norm(p1 - p0 + rise, axis=-1) - tol0 - tol1
    via_tops = rest_to_rest_time(h0 + np.maximum(tops, 0.0) + h1, v, a)
    u = corridor_exit_speed(c.tolerance, a)
    phases = from_rest(h0, v, a) * corridor_at_start + from_rest(h1, v, a) * corridor_at_end
    phases = phases + between_speeds(
        apart, u if corridor_at_start else 0.0, u if corridor_at_end else 0.0, v, a
    )
    return np.where(apart > 0.0, np.maximum(straight, np.maximum(via_tops, phases)), straight)


def exit_time(column: Column, pose, model: BoundModel, corridor: bool = True) -> float:
    """Least time from rest at ``pose`` (a TCP position inside the column) until the TCP is
    out of the column - or, reversed in time, from entering it until resting at ``pose``.

    Through the top it must rise ``top - z``. Through a side at distance ``s`` it must cover
    ``s``; on a fused path (``corridor`` and the model has one) wider than the tolerance it
    must first rise the corridor's height from rest within the corridor, then cover ``s -
    tolerance`` horizontally from at most :func:`corridor_exit_speed`. The least over the
    five faces.
    """
    v, a = model.v, model.a
    c = model.corridor if corridor else None
    mx, my, mz = column.margins(pose)
    if min(mx, my, mz) <= 0.0:
        return 0.0
    best = float(from_rest(mz, v, a))  # straight up through the top
    for side in (mx, my):
        if c is None or side <= c.tolerance:
            best = min(best, float(from_rest(side, v, a)))
        elif c.height < mz:  # the corridor ends inside the column
            rise = from_rest(c.height, v, a)
            u = corridor_exit_speed(c.tolerance, a)
            best = min(best, float(rise + between_speeds(side - c.tolerance, u, v, v, a)))
    return best


def exit_time_via_rest(column: Column, pose, rest, model: BoundModel) -> float:
    """Least time from rest at ``pose`` until out of the column when the TCP rests at
    ``rest`` (inside the column) on the way - an unfused path, whose vertical line is a
    move of its own: that move rest to rest, then out of the column from rest."""
    d = float(np.linalg.norm(np.asarray(rest, float) - np.asarray(pose, float)))
    return float(rest_to_rest_time(d, model.v, model.a)) + exit_time(column, rest, model, False)

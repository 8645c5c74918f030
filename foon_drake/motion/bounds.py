"""Lower bounds on motion time (no Drake): bang-bang and rest-to-rest trapezoids per joint.

A joint that must move by ``d`` from rest to rest with ``|v| <= v_max`` and ``|a| <= a_max``
needs at least the bang-bang / trapezoid time below; a segment of several joints needs at
least the maximum over its joints.  No trajectory of any candidate can beat it, so it prunes
candidates before any optimisation.
"""

from __future__ import annotations

import numpy as np


def rest_to_rest_time(distance: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Minimum rest-to-rest time per joint (bang-bang, or trapezoid when v_max is reached)."""
    d = np.abs(np.asarray(distance, float))
    v = np.asarray(v_max, float)
    a = np.asarray(a_max, float)
    d_full = v * v / a  # distance covered when accelerating to v_max and back to rest
    bang = 2.0 * np.sqrt(d / a)
    trap = d / v + v / a
    return np.where(d <= d_full, bang, trap)


def segment_lower_bound(
    q_start: np.ndarray, q_end: np.ndarray, v_max: np.ndarray, a_max: np.ndarray
) -> float:
    """The bound of one rest-to-rest segment: the slowest joint's minimum time."""
    t = rest_to_rest_time(np.asarray(q_end) - np.asarray(q_start), v_max, a_max)
    return float(np.max(t)) if t.size else 0.0


def synchronised_trapezoid_time(
    q_start: np.ndarray, q_end: np.ndarray, v_max: np.ndarray, a_max: np.ndarray
) -> float:
    """Duration of the joint-space straight line timed by one common trapezoid.

    The classic industrial point-to-point move: every joint follows the same profile
    s(t) in [0, 1], so the path speed and acceleration are limited by the tightest joint
    (v_s = min v_i / |d_i|, a_s = min a_i / |d_i|).  The benchmark's baseline.
    """
    d = np.abs(np.asarray(q_end, float) - np.asarray(q_start, float))
    # in reciprocals (1 / v_s, 1 / a_s), finite for any d: v / d overflows for a denormal d
    t_v = float(np.max(d / np.asarray(v_max, float), initial=0.0))
    t_a2 = float(np.max(d / np.asarray(a_max, float), initial=0.0))
    if t_v <= 0.0 or t_a2 <= 0.0:
        return 0.0
    if t_v * t_v <= t_a2:  # v_s is never reached: bang-bang, 2 sqrt(1 / a_s)
        return 2.0 * float(np.sqrt(t_a2))
    return t_v + t_a2 / t_v  # trapezoid: 1 / v_s + v_s / a_s


def grip_duration(distance: float, v: float, a: float) -> float:
    """Rest-to-rest time of a finger travelling ``distance`` at the gripper's limits."""
    return float(rest_to_rest_time(np.array([distance]), np.array([v]), np.array([a]))[0])

"""The dense check refines near obstacles (motion/segment/checks.py): a narrow dip below the
clearance between two samples 5 mm of TCP travel apart is found (the independent re-check
once found a finger 1.88 mm from the torso that the 5 mm samples had missed)."""

from __future__ import annotations

import numpy as np

from foon_drake.motion.segment.checks import CLEARANCE_CAP, refined_clearance

CLEARANCE = 0.002


class _Line:
    """q(t) = t (one joint); the TCP moves 5 mm per 0.01 s."""

    def value(self, t: float) -> np.ndarray:
        return np.array([[t]])


class _Tcp:
    def tcp_position(self, arm: str, q: np.ndarray) -> np.ndarray:
        return np.array([0.5 * float(q[0]), 0.0, 0.0])


def _dip(t: float, q: np.ndarray, cap: float = 0.05):
    """3.5 mm everywhere but a 4 ms wide dip to 1.5 mm at t = 0.0153 s."""
    d = 0.0035 - 0.002 * max(0.0, 1.0 - abs(t - 0.0153) / 0.002)
    return d, d <= CLEARANCE, ("finger", "torso") if d <= CLEARANCE else None


def test_a_dip_between_samples_is_found():
    ts = np.array([0.0, 0.01, 0.02, 0.03])  # 5 mm of TCP travel apart
    assert all(not _dip(t, None)[1] for t in ts)  # the samples alone see 3.5 mm
    worst, bad, pair = refined_clearance(_Tcp(), _Line(), "r", ts, _dip, CLEARANCE)
    assert bad and pair == ("finger", "torso")
    assert worst < CLEARANCE
    assert all(0.0133 < t < 0.0173 for t in bad)


def test_far_from_everything_nothing_is_refined():
    """Samples are screened at a short distance first; with nothing that near they are
    measured again up to the cap, so the smallest distance is the one the cap gives."""
    calls = []

    def far(t: float, q: np.ndarray, cap: float):
        calls.append((t, cap))
        return min(0.03, cap), False, None

    ts = np.array([0.0, 0.01, 0.02, 0.03])
    worst, bad, _ = refined_clearance(_Tcp(), _Line(), "r", ts, far, CLEARANCE)
    assert worst == 0.03 and not bad
    caps = sorted({cap for _, cap in calls})
    assert len(calls) == 2 * len(ts) and len(caps) == 2 and caps[1] == CLEARANCE_CAP
    assert caps[0] < CLEARANCE_CAP


def test_one_sample_within_the_screen_needs_no_second_pass():
    """A sample nearer than the screening distance (but not near enough to refine) gives the
    smallest distance at once: the others, capped there, cannot be smaller."""
    calls = []

    def near_end(t: float, q: np.ndarray, cap: float):
        calls.append(cap)
        d = 0.0085 if t == 0.03 else 0.03
        return min(d, cap), False, None

    ts = np.array([0.0, 0.01, 0.02, 0.03])
    worst, bad, _ = refined_clearance(_Tcp(), _Line(), "r", ts, near_end, CLEARANCE)
    assert worst == 0.0085 and not bad and len(calls) == len(ts)
    assert max(calls) < CLEARANCE_CAP

"""Picklable timed segments (they cross process boundaries) and their Drake trajectories.

A segment is one rest-to-rest motion of one arm (a B-spline path q(s) and a time scaling
s(t) from TOPPRA; a fused one covers several ops, ``ops``, foon_drake.motion.continuous.fusing), or
a gripper move (a trapezoid of the finger opening at the gripper's own
speed).  Paths are stored by their B-spline data and s(t) by its grid (t, s, s-dot), from
which :meth:`Segment.trajectory` rebuilds the exact Drake trajectory.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields

import numpy as np

from foon_drake.motion.bounds import grip_duration
from foon_drake.motion.candidates.ops import OpKind
from foon_drake.motion.segment.checks import Checks
from foon_drake.workcell.model import Arm


class PathKind(enum.StrEnum):
    """Where an arm segment's geometric path came from."""

    OPTIMISED = "optimised"  # KinematicTrajectoryOptimization's B-spline
    LINE = "line"  # the joint-space straight line between the same configurations
    FUSED = "fused"  # several ops' paths blended into one (foon_drake.motion.continuous.fusing)


@dataclass
class Segment:
    """One timed piece of a motion."""

    arm: Arm
    kind: OpKind
    duration: float
    label: str = ""
    path_kind: PathKind | None = None  # arm segments only
    # arm motion: B-spline path (full 14 positions) and its time scaling
    order: int = 0
    knots: np.ndarray | None = None
    control_points: np.ndarray | None = None  # (n_cp, 14)
    scaling_t: np.ndarray | None = None
    scaling_s: np.ndarray | None = None
    scaling_sd: np.ndarray | None = None
    q_start: np.ndarray | None = None
    q_end: np.ndarray | None = None
    # gripper move: each finger's travel from -> to
    finger_from: float = 0.0
    finger_to: float = 0.0
    finger_v: float = 0.025
    finger_a: float = 0.5
    # statistics
    lower_bound: float = 0.0  # bang-bang bound of the segment
    trapezoid: float = 0.0  # joint-space line timed by one common trapezoid
    optimiser_duration: float | None = None
    optimised_path_duration: float | None = None  # when the line won: the optimised path's
    toppra_seconds: float = 0.0
    trajopt_seconds: float = 0.0
    checks: Checks | None = None  # arm segments: what the dense check measured
    ops: int = 1  # how many of the candidate's ops it covers (> 1: fused, continuous/fusing.py)
    _cache: object = field(default=None, repr=False, compare=False)

    @property
    def moves_fingers(self) -> bool:
        """A gripper move (the arm stands still)."""
        return self.kind is OpKind.GRIP

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_cache"] = None
        return state

    def trajectory(self):
        """The Drake trajectory q(t), t in [0, duration] (arm segments only)."""
        if self._cache is None:
            from pydrake.math import BsplineBasis
            from pydrake.trajectories import (
                BsplineTrajectory,
                PathParameterizedTrajectory,
                PiecewisePolynomial,
            )

            basis = BsplineBasis(self.order, list(self.knots))
            path = BsplineTrajectory(basis, [c.reshape(-1, 1) for c in self.control_points])
            scaling = PiecewisePolynomial.CubicHermite(
                self.scaling_t, self.scaling_s.reshape(1, -1), self.scaling_sd.reshape(1, -1)
            )
            self._cache = PathParameterizedTrajectory(path, scaling)
        return self._cache

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Arm positions (rows, 14) at local times ``t`` (clipped to the segment)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        if self.kind is OpKind.GRIP:
            return np.tile(self.q_start, (len(t), 1))
        return np.asarray(self.trajectory().vector_values(list(t))).T

    def finger(self, t: np.ndarray) -> np.ndarray:
        """Each finger's travel of this segment's arm at local times ``t`` (grip only)."""
        return finger_profile(
            np.asarray(t, float), self.finger_from, self.finger_to, self.finger_v, self.finger_a
        )


def segment_from_timing(
    arm: Arm, kind: OpKind, path, scaling_grid: tuple[np.ndarray, np.ndarray, np.ndarray], **stats
) -> Segment:
    """Store a Drake B-spline path and a TOPPRA grid as a picklable segment."""
    basis = path.basis()
    cps = np.array([np.asarray(c).reshape(-1) for c in path.control_points()])
    t, s, sd = scaling_grid
    seg = Segment(
        arm=arm,
        kind=kind,
        duration=float(t[-1]),
        order=basis.order(),
        knots=np.asarray(basis.knots(), float),
        control_points=cps,
        scaling_t=np.asarray(t, float),
        scaling_s=np.asarray(s, float),
        scaling_sd=np.asarray(sd, float),
        q_start=np.asarray(path.value(path.start_time())).reshape(-1),
        q_end=np.asarray(path.value(path.end_time())).reshape(-1),
        **stats,
    )
    return seg


def grip_segment(
    arm: Arm, q: np.ndarray, start: float, end: float, v: float, a: float, label: str
) -> Segment:
    """Fingers from ``start`` to ``end`` (each finger's travel) at the gripper's speed."""
    d = grip_duration(abs(end - start), v, a)
    return Segment(
        arm=arm,
        kind=OpKind.GRIP,
        duration=d,
        label=label,
        q_start=np.asarray(q, float).copy(),
        q_end=np.asarray(q, float).copy(),
        finger_from=start,
        finger_to=end,
        finger_v=v,
        finger_a=a,
        lower_bound=d,
        trapezoid=d,
        optimiser_duration=d,
    )


def finger_profile(t: np.ndarray, start: float, end: float, v: float, a: float) -> np.ndarray:
    """Rest-to-rest trapezoid (or triangle) from ``start`` to ``end``."""
    d = abs(end - start)
    sign = 1.0 if end >= start else -1.0
    if d == 0:
        return np.full_like(t, start)
    total = grip_duration(d, v, a)
    t = np.clip(t, 0.0, total)
    if d <= v * v / a:  # triangle
        vp = np.sqrt(d * a)
        tp = vp / a
        x = np.where(t <= tp, 0.5 * a * t**2, d - 0.5 * a * (total - t) ** 2)
    else:
        ta = v / a
        x = np.where(
            t <= ta,
            0.5 * a * t**2,
            np.where(
                t <= total - ta, 0.5 * a * ta**2 + v * (t - ta), d - 0.5 * a * (total - t) ** 2
            ),
        )
    return start + sign * x


# --------------------------------------------------------------------------------------------
# JSON, exact: the trajectory store's entries (motion/segment/store.py).

_ARRAYS = ("knots", "control_points", "scaling_t", "scaling_s", "scaling_sd", "q_start", "q_end")


def _number(x: float | None) -> float | str | None:
    """JSON has no infinity or NaN: those as text (``repr`` round-trips every float)."""
    return x if x is None or math.isfinite(x) else repr(float(x))


def segment_to_json(seg: Segment) -> dict:
    """Every field of ``seg`` as JSON data; :func:`segment_from_json` gives it back exactly."""
    out: dict = {}
    for f in fields(seg):
        value = getattr(seg, f.name)
        if f.name.startswith("_"):
            continue
        if f.name in _ARRAYS:
            out[f.name] = (
                None
                if value is None
                else {
                    "shape": list(value.shape),
                    "data": [float(x) for x in np.asarray(value, float).reshape(-1)],
                }
            )
        elif f.name == "checks":
            out[f.name] = (
                None
                if value is None
                else {g.name: _number(getattr(value, g.name)) for g in fields(value)}
            )
        elif isinstance(value, enum.Enum):
            out[f.name] = value.value
        elif isinstance(value, float):
            out[f.name] = _number(value)
        else:
            out[f.name] = value
    return out


def segment_from_json(doc: dict) -> Segment:
    """The segment :func:`segment_to_json` wrote (KeyError / ValueError / TypeError if it is
    not one)."""
    values = {}
    for f in fields(Segment):
        if f.name.startswith("_"):
            continue
        raw = doc[f.name]
        if f.name in _ARRAYS:
            values[f.name] = (
                None
                if raw is None
                else np.array([float(x) for x in raw["data"]], float).reshape(raw["shape"])
            )
        elif f.name == "checks":
            values[f.name] = (
                None
                if raw is None
                else Checks(**{g.name: _float_or_keep(raw[g.name]) for g in fields(Checks)})
            )
        elif f.name == "arm":
            values[f.name] = Arm(raw)
        elif f.name == "kind":
            values[f.name] = OpKind(raw)
        elif f.name == "path_kind":
            values[f.name] = None if raw is None else PathKind(raw)
        elif f.name == "label":
            values[f.name] = str(raw)
        else:
            values[f.name] = _float_or_keep(raw)
    return Segment(**values)


def _float_or_keep(raw):
    """``"inf"`` / ``"nan"`` back to floats; anything else as it is."""
    return float(raw) if isinstance(raw, str) and raw in ("inf", "-inf", "nan") else raw

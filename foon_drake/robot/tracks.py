"""Each arm's part of a TIMED.json: joints, fingers, gripper events, rests (docs/robot.md).

TIMED.json samples both arms on one time grid (the plan's rate, 100 Hz) in URDF order,
shoulder to wrist: ABB axes 1, 2, 7, 3, 4, 5, 6 (models/yumi; docs/robot.md, "Axis
order", says where that comes from). A controller numbers them ABB's way: the robot axes
``rax_1..rax_6`` are URDF joints 1, 2, 4, 5, 6, 7 of the chain and the 7th axis (the arm
angle, URDF joint 3) is the external axis ``eax_a`` of RAPID's ``jointtarget`` and EGM's
``externalJoints``.

Between samples every route uses the simulator's reference: Drake's
``PiecewisePolynomial.CubicWithContinuousSecondDerivatives`` through the samples with zero
end velocities (foon_drake/execute/diagram.py builds the same), so what is streamed or
exported is what was simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from foon_drake.timed.reader import TimedPlanFile
from foon_drake.workcell.model import ARMS, Arm, arm_limits

DEGREE = math.pi / 180.0
# URDF chain index of ABB's axes 1..6 and of axis 7 (eax_a)
ROBOT_AXES = (0, 1, 3, 4, 5, 6)
EXTERNAL_AXIS = 2
# ABB's names of the arms' mechanical units and motion tasks (MultiMove)
MECHANICAL_UNIT = {Arm.LEFT: "ROB_L", Arm.RIGHT: "ROB_R"}
MOTION_TASK = {Arm.LEFT: "T_ROB_L", Arm.RIGHT: "T_ROB_R"}
REST_SPEED = 1e-3  # rad/s: below this on every joint between two samples, an arm is at rest


def abb_order(q_urdf: np.ndarray) -> np.ndarray:
    """(..., 7) URDF-order joints -> ABB axes 1..7 (``rax_1..rax_6, eax_a``)."""
    q = np.asarray(q_urdf, float)
    return q[..., [*ROBOT_AXES, EXTERNAL_AXIS]]


def urdf_order(q_abb: np.ndarray) -> np.ndarray:
    """(..., 7) ABB axes 1..7 -> URDF chain order (the inverse of :func:`abb_order`)."""
    q = np.asarray(q_abb, float)
    out = np.empty_like(q)
    out[..., [*ROBOT_AXES, EXTERNAL_AXIS]] = q
    return out


@dataclass(frozen=True)
class GripperEvent:
    """The fingers of one arm start to close on a block (``grip``) or to open (``release``)
    at ``t``; ``jaw`` is the jaw opening they go to (m, both fingers)."""

    t: float
    kind: str  # "grip" | "release"
    jaw: float
    part: str
    step: int  # from 1, as TIMED.json numbers steps
    done: float  # when the fingers are there (the end of the plan's grip segment)


@dataclass(frozen=True)
class Motion:
    """A piece of an arm's trajectory between two rests (``t0`` to ``t1``): the arm moves
    from the first to the last sample and stands still at both ends."""

    t0: float
    t1: float


@dataclass
class ArmTrack:
    """One arm of a TIMED.json: ``q`` (N, 7) in URDF order at the file's times ``t``,
    ``finger`` (N,) each finger's opening, the gripper events and the arm's joint limits."""

    arm: Arm
    t: np.ndarray
    q: np.ndarray
    finger: np.ndarray
    events: list[GripperEvent]
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_upper: np.ndarray
    segments: list[Motion] = field(default_factory=list)  # the plan's arm segments

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @cached_property
    def spline(self):
        """The simulator's reference through the samples (module docstring)."""
        from pydrake.trajectories import PiecewisePolynomial

        zero = np.zeros(7)
        return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            self.t, self.q.T, zero, zero
        )

    def at(self, times: np.ndarray, derivative: int = 0) -> np.ndarray:
        """(len(times), 7): the reference (or its ``derivative``) at ``times``, clipped to
        the trajectory's time span; positions are exactly the file's at its sample times."""
        times = np.clip(np.atleast_1d(np.asarray(times, float)), self.t[0], self.t[-1])
        curve = self.spline if derivative == 0 else self.spline.derivative(derivative)
        out = np.asarray(curve.vector_values(list(times))).T.reshape(len(times), 7)
        if derivative == 0:
            i = np.minimum(np.searchsorted(self.t, times), len(self.t) - 1)
            exact = self.t[i] == times
            out[exact] = self.q[i[exact]]
        return out

    def motions(self) -> list[Motion]:
        """The pieces between rests, in time order: the plan's consecutive arm segments
        (TIMED.json ``steps[].segments`` that move the arm, not the fingers) merged; for a
        file without segments, maximal runs of samples between which some joint moves
        faster than :data:`REST_SPEED`."""
        if self.segments:
            out: list[Motion] = []
            for m in sorted(self.segments, key=lambda m: m.t0):
                if out and m.t0 <= out[-1].t1 + 1e-6:
                    out[-1] = Motion(out[-1].t0, max(out[-1].t1, m.t1))
                else:
                    out.append(m)
            return out
        dt = np.diff(self.t)
        moving = np.any(np.abs(np.diff(self.q, axis=0)) > REST_SPEED * dt[:, None], axis=1)
        out, i, n = [], 0, len(moving)
        while i < n:
            if not moving[i]:
                i += 1
                continue
            j = i
            while j < n and moving[j]:
                j += 1
            out.append(Motion(float(self.t[i]), float(self.t[j])))
            i = j
        return out


def arm_tracks(timed: TimedPlanFile) -> dict[Arm, ArmTrack]:
    """Both arms of a validated TIMED.json."""
    out = {}
    t0 = float(timed.t[0])
    end = round(float(timed.t[-1]) - t0, 4)
    for arm in ARMS:
        lim = arm_limits(arm)
        events = []
        finger = timed.finger_q(arm)
        for g in timed.grasps:
            if g.arm is not arm:
                continue
            opened = g.t_opened if g.t_opened is not None else float(timed.t[-1])
            grip_jaw = 2 * _value_at(timed.t, finger, g.t_grip)  # closed on the block
            open_jaw = 2 * _value_at(timed.t, finger, opened)
            closed = g.t_closed if g.t_closed is not None else g.t_close
            step = g.step + 1
            events.append(GripperEvent(g.t_close, "grip", grip_jaw, g.part, step, closed))
            events.append(GripperEvent(g.t_open, "release", open_jaw, g.part, step, opened))
        events.sort(key=lambda e: e.t)
        segments = [
            # the file states times to 1e-4 s: a segment ends where the next event starts
            # (each rounded on its own: an end may pass the trajectory's by 1e-4 s)
            Motion(
                round(float(g["start_time"]) - t0, 4),
                min(round(float(g["start_time"] + g["duration"]) - t0, 4), end),
            )
            for s in timed.raw.get("steps", [])
            for g in (s.get("segments") or [])
            if g.get("arm") == arm.word and g.get("kind") != "grip" and g.get("duration", 0) > 0
        ]
        out[arm] = ArmTrack(
            arm=arm,
            t=timed.t - timed.t[0],
            q=timed.arm_q(arm),
            finger=finger,
            events=events,
            q_lower=lim["q_lower"],
            q_upper=lim["q_upper"],
            v_upper=lim["v_upper"],
            segments=_snapped(segments, events),
        )
    return out


ROUNDING = 2e-4  # s: the file rounds each start and duration to 1e-4 s on its own


def _snapped(segments: list[Motion], events: list[GripperEvent]) -> list[Motion]:
    """Arm segments made to end where the next gripper event starts and to start where the
    last one ended, where the file's rounding leaves them a step apart (a motion that
    seemed to end 0.1 ms after the fingers start to open)."""
    out = []
    for m in segments:
        t0, t1 = m.t0, m.t1
        for e in events:
            if 0 < t1 - e.t <= ROUNDING:
                t1 = e.t
            if 0 < e.done - t0 <= ROUNDING:
                t0 = e.done
        out.append(Motion(t0, t1))
    return out


def _value_at(t: np.ndarray, values: np.ndarray, at: float) -> float:
    return float(values[min(int(np.searchsorted(t, at - 1e-9)), len(values) - 1)])


def limit_violation(
    track: ArmTrack, q: np.ndarray, times: np.ndarray, margin: float = 0.0
) -> str | None:
    """The first target of ``q`` (len(times), 7; URDF order) outside the arm's joint limits
    shrunk by ``margin`` (rad), as a sentence naming the ABB axis and the time; ``None``
    when every target is within."""
    lo, hi = track.q_lower + margin, track.q_upper - margin
    bad = (q < lo) | (q > hi)
    if not bad.any():
        return None
    k, j = np.argwhere(bad)[0]
    axis = _abb_axis(int(j))
    return (
        f"{MECHANICAL_UNIT[track.arm]} axis {axis} at t = {times[k]:.3f} s: "
        f"{q[k, j] / DEGREE:.3f} deg is outside [{lo[j] / DEGREE:.3f}, {hi[j] / DEGREE:.3f}] deg"
        + (f" (the joint limits less a margin of {margin / DEGREE:g} deg)" if margin else "")
    )


def _abb_axis(urdf_index: int) -> int:
    """ABB's axis number (1..7) of a URDF chain index (0..6)."""
    return 7 if urdf_index == EXTERNAL_AXIS else ROBOT_AXES.index(urdf_index) + 1

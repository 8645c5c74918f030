"""TIMED.json's reader: the file -> :class:`TimedPlanFile` (format in docs/motion.md).

The reader (:func:`load_timed`, :func:`parse_timed`) validates everything and raises
:class:`InputError` naming the file and the key; execute/ reads plans only through it.

The file is physics input and is validated like any other input before anything is
simulated (:func:`check_trajectory`): every joint name is a YuMi joint and appears once,
sample times start at or after 0 and increase strictly, the duration is at most
``MAX_TIMED_DURATION`` and the samples at most ``MAX_TIMED_SAMPLES``
(:mod:`foon_drake.limits`), every position lies within its joint's limits and every
velocity between samples within its joint's velocity limit (with a 5 % margin for the
file's rounding); the first violation names the joint and the time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.model import Action, AssemblyState, Motion
from foon_drake.foon.report import grid_from_json, motion_from_json
from foon_drake.limits import MAX_STACK_HEIGHT, MAX_TIMED_DURATION, MAX_TIMED_SAMPLES
from foon_drake.readers import read_json
from foon_drake.timed.results import FORMAT, GraspEvent
from foon_drake.workcell.model import (
    ARMS,
    FINGER_STROKE,
    Arm,
    arm_joint_names,
    arm_limits,
    finger_joint_names,
    finger_limits,
)

# Positions may exceed a limit by this much (the file rounds to 1e-7 rad); velocities
# between samples by this fraction plus the rounding of times (1e-4 s) and positions.
POSITION_SLACK = 1e-6
VELOCITY_MARGIN = 0.05


@dataclass(frozen=True)
class TimedStep:
    index: int  # from 0
    motion: Motion
    arms: tuple[Arm, ...]  # the arms the chosen candidate moves
    start_time: float
    duration: float
    grasps: tuple[GraspEvent, ...]

    @property
    def action(self) -> Action:
        return self.motion.action

    @property
    def part(self) -> str:
        return ",".join(self.motion.parts)

    @property
    def source(self) -> str:
        return self.motion.source

    @property
    def target(self) -> str:
        return self.motion.target

    @property
    def end_time(self) -> float:
        return self.start_time + self.duration

    def label(self) -> str:
        return f"step {self.index + 1} ({self.motion.label})"


@dataclass(frozen=True)
class ScheduleSummary:
    """TIMED.json's ``schedule``: how the steps were put on the arms."""

    kind: str  # "dual" | "one-at-a-time" | "sequential"
    sequential_duration: float  # the same steps one after another
    lower_bound: float | None = None  # on the makespan (two-arm schedules)
    linked: int = 0  # steps that go on from their arm's previous step without home


@dataclass
class TimedPlanFile:
    """A validated TIMED.json: steps, grasp events and the sampled joint trajectory."""

    source: str
    task: str
    ok: bool
    failure: str | None
    goal: AssemblyState | None
    total_duration: float
    layout: str | None
    initial_stock: dict[int, str]
    steps: list[TimedStep]
    joint_names: list[str]
    t: np.ndarray  # (N,)
    q: np.ndarray  # (N, len(joint_names))
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
    schedule: ScheduleSummary | None = None  # None: a file from before two-arm schedules
    # stacks standing in the grid at the start, {cell: parts bottom first} (a unit measured
    # alone by `foon-drake measure`); empty: the grid starts empty
    initial_cells: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def grasps(self) -> list[GraspEvent]:
        return [g for s in self.steps for g in s.grasps]

    def column(self, name: str) -> np.ndarray:
        return self.q[:, self.joint_names.index(name)]

    def arm_q(self, arm: str) -> np.ndarray:
        """(N, 7) positions of an arm's joints in URDF order."""
        return np.stack([self.column(n) for n in arm_joint_names(arm)], axis=1)

    def finger_q(self, arm: str) -> np.ndarray:
        """(N,) position of the master finger joint of ``arm``."""
        return self.column(finger_joint_names(arm)[0])


def load_timed(path: str | Path) -> TimedPlanFile:
    """Read TIMED.json (``InputError`` on an unreadable or malformed file)."""
    return parse_timed(read_json(path, "TIMED.json"), str(path))


def _fail(source: str, where: str, message: str) -> InputError:
    return InputError(message, source, where)


def _num(node: Mapping, key: str, source: str, where: str) -> float:
    v = node.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(source, f"{where}.{key}", f"expected a number, got {v!r}")
    return float(v)


def _str(node: Mapping, key: str, source: str, where: str) -> str:
    v = node.get(key)
    if not isinstance(v, str):
        raise _fail(source, f"{where}.{key}", f"expected a string, got {v!r}")
    return v


def _goal(data: Mapping, source: str) -> AssemblyState | None:
    goal = data.get("goal")
    if goal is None:
        return None
    try:
        return grid_from_json(goal)
    except ValueError as exc:
        raise _fail(source, "goal", str(exc)) from None


def parse_timed(data: Any, source: str = "<timed>") -> TimedPlanFile:
    """Validate a TIMED.json document already parsed into Python objects."""
    if not isinstance(data, dict):
        raise _fail(source, "top level", "expected a JSON object")
    if "plan" in data and "steps" not in data:
        raise _fail(
            source,
            "top level",
            "this is a task plan (foon-drake plan --json), not a TIMED.json: "
            "run 'foon-drake motion PLAN.json -o TIMED.json' first",
        )
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        raise _fail(source, "format", f"expected {FORMAT!r}, got {fmt!r}")
    for key in ("task", "steps", "trajectory", "initial_stock"):
        if key not in data:
            raise _fail(source, key, "missing key")
    if not isinstance(data["task"], str):
        raise _fail(source, "task", f"expected a task name, got {data['task']!r}")
    stock = data["initial_stock"]
    if not isinstance(stock, dict):
        raise _fail(source, "initial_stock", "expected an object {slot: part}")
    initial_stock = {}
    for k, v in stock.items():
        if not k.isdigit() or len(k) > 6 or not isinstance(v, str):
            raise _fail(source, f"initial_stock.{k}", "expected a slot number -> a part type name")
        initial_stock[int(k)] = v
    traj = data["trajectory"]
    if not isinstance(traj, dict):
        raise _fail(source, "trajectory", "expected an object")
    names, t, q = check_trajectory(traj, source)
    steps = data["steps"]
    if not isinstance(steps, list):
        raise _fail(source, "steps", "expected a list")
    parsed = [_step(s, i, source, t[0], t[-1]) for i, s in enumerate(steps)]
    total = float(t[-1] - t[0])
    if "total_duration" in data:
        total = _num(data, "total_duration", source, "top level")
        if not 0 <= total <= MAX_TIMED_DURATION:
            raise _fail(
                source, "total_duration", f"must be in [0, {MAX_TIMED_DURATION:g}] s, got {total}"
            )
    layout = data.get("layout")
    failure = data.get("failure")
    return TimedPlanFile(
        source=source,
        task=str(data["task"]),
        ok=data.get("ok") is not False,
        failure=str(failure) if failure is not None else None,
        goal=_goal(data, source),
        total_duration=total,
        layout=layout if isinstance(layout, str) else None,
        initial_stock=initial_stock,
        steps=parsed,
        joint_names=list(names),
        t=t,
        q=q,
        raw=data,
        schedule=_schedule(data, source),
        initial_cells=_initial_cells(data, source),
    )


def _initial_cells(data: Mapping, source: str) -> dict[str, tuple[str, ...]]:
    """The optional ``initial_cells``: {cell: [parts, bottom first]} standing at the start."""
    node = data.get("initial_cells")
    if node is None:
        return {}
    try:
        grid = grid_from_json(node)
    except ValueError as exc:
        raise _fail(source, "initial_cells", str(exc)) from None
    for cell, parts in grid.cells:
        if len(parts) > MAX_STACK_HEIGHT:
            raise _fail(source, f"initial_cells.{cell}", f"more than {MAX_STACK_HEIGHT} parts")
    return {cell: tuple(parts) for cell, parts in grid.cells if parts}


def _schedule(data: Mapping, source: str) -> ScheduleSummary | None:
    node = data.get("schedule")
    if node is None:
        return None
    if not isinstance(node, dict):
        raise _fail(source, "schedule", "expected an object")
    kind = node.get("kind")
    if kind not in ("dual", "sequential", "one-at-a-time"):
        raise _fail(
            source,
            "schedule.kind",
            f"expected 'dual', 'one-at-a-time' or 'sequential', got {kind!r}",
        )
    seq = _num(node, "sequential_duration", source, "schedule")
    bound = node.get("lower_bound")
    if bound is not None:
        bound = _num(node, "lower_bound", source, "schedule")
    for name, value in (("sequential_duration", seq), ("lower_bound", bound)):
        if value is not None and not 0 <= value <= MAX_TIMED_DURATION:
            raise _fail(source, f"schedule.{name}", f"must be in [0, {MAX_TIMED_DURATION:g}] s")
    linked = node.get("linked", 0)
    if isinstance(linked, bool) or not isinstance(linked, int) or linked < 0:
        raise _fail(source, "schedule.linked", f"expected a count, got {linked!r}")
    return ScheduleSummary(kind, seq, bound, linked)


def _known_joints() -> dict[str, tuple[float, float, float]]:
    """Every joint a TIMED.json may name: (lower, upper, velocity limit)."""
    known = {}
    finger_speed = finger_limits().velocity
    for arm in ARMS:
        lim = arm_limits(arm)
        for j, name in enumerate(arm_joint_names(arm)):
            known[name] = (lim["q_lower"][j], lim["q_upper"][j], lim["v_upper"][j])
        for name in finger_joint_names(arm):
            known[name] = (0.0, FINGER_STROKE, finger_speed)
    return known


def check_trajectory(traj: Mapping, source: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Validate ``trajectory`` {joint_names, t, q} as physics input (module docstring)."""
    where = "trajectory"
    names = traj.get("joint_names")
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise _fail(source, f"{where}.joint_names", "expected a list of joint names")
    known = _known_joints()
    seen: set[str] = set()
    for name in names:
        if name not in known:
            raise _fail(source, f"{where}.joint_names", f"unknown joint {name!r} (not the YuMi's)")
        if name in seen:
            raise _fail(source, f"{where}.joint_names", f"joint {name!r} is listed twice")
        seen.add(name)
    needed = [n for arm in ARMS for n in (*arm_joint_names(arm), finger_joint_names(arm)[0])]
    missing = [n for n in needed if n not in seen]
    if missing:
        raise _fail(source, f"{where}.joint_names", f"missing joint(s) {missing}")
    raw_t, raw_q = traj.get("t"), traj.get("q")
    if not isinstance(raw_t, list) or len(raw_t) < 2:
        raise _fail(source, f"{where}.t", "expected a list of at least two sample times")
    if len(raw_t) > MAX_TIMED_SAMPLES:
        raise _fail(
            source, f"{where}.t", f"{len(raw_t)} samples; at most {MAX_TIMED_SAMPLES} are read"
        )
    if not isinstance(raw_q, list) or len(raw_q) != len(raw_t):
        raise _fail(source, f"{where}.q", f"expected {len(raw_t)} rows, one per sample time")
    for i, row in enumerate(raw_q):
        if not isinstance(row, list) or len(row) != len(names):
            raise _fail(source, f"{where}.q[{i}]", f"expected a list of {len(names)} numbers")
    try:
        t = np.array(raw_t, dtype=float)
        q = np.array(raw_q, dtype=float)
    except (TypeError, ValueError):
        raise _fail(source, where, "t and q must be numbers") from None
    if any(isinstance(v, bool) for v in raw_t) or not np.all(np.isfinite(t)):
        raise _fail(source, f"{where}.t", "sample times must be finite numbers")
    if not np.all(np.isfinite(q)):
        i, j = np.argwhere(~np.isfinite(q))[0]
        raise _fail(source, f"{where}.q[{i}]", f"joint {names[j]}: non-finite value")
    if t[0] < 0:
        raise _fail(source, f"{where}.t", f"sample times start at {t[0]} s, before 0")
    steps_dt = np.diff(t)
    if np.any(steps_dt <= 0):
        i = int(np.argmax(steps_dt <= 0)) + 1
        raise _fail(
            source,
            f"{where}.t[{i}]",
            f"sample times must increase strictly: t = {t[i]} s after {t[i - 1]} s",
        )
    if t[-1] - t[0] > MAX_TIMED_DURATION:
        raise _fail(
            source,
            f"{where}.t",
            f"the trajectory lasts {t[-1] - t[0]:.6g} s; at most {MAX_TIMED_DURATION:g} s are "
            "simulated",
        )
    lower, upper, speed = (np.array([known[n][k] for n in names]) for k in range(3))
    outside = (q < lower - POSITION_SLACK) | (q > upper + POSITION_SLACK)
    if outside.any():
        i, j = np.argwhere(outside)[0]
        raise _fail(
            source,
            f"{where}.q[{i}]",
            f"joint {names[j]} at t = {t[i]:.4f} s: {q[i, j]:.6g} is outside its limits "
            f"[{lower[j]:.6g}, {upper[j]:.6g}]",
        )
    dq = np.abs(np.diff(q, axis=0))
    allowed = speed * (1 + VELOCITY_MARGIN) * (steps_dt[:, None] + 1e-4) + 2 * POSITION_SLACK
    fast = dq > allowed
    if fast.any():
        i, j = np.argwhere(fast)[0]
        v = dq[i, j] / steps_dt[i]
        raise _fail(
            source,
            f"{where}.q[{i + 1}]",
            f"joint {names[j]} between t = {t[i]:.4f} s and {t[i + 1]:.4f} s: speed "
            f"{v:.6g} exceeds its velocity limit {speed[j]:.6g}",
        )
    return list(names), t, q


def _arms(node: Mapping, source: str, where: str) -> tuple[Arm, ...]:
    arm = node.get("arm")
    if arm is None:  # a step without a valid candidate
        return ()
    if arm == "both":
        return ARMS
    try:
        return (Arm.parse(arm),)
    except ValueError as exc:
        raise _fail(source, f"{where}.arm", str(exc)) from None


def _step(node: Any, i: int, source: str, t0: float, t1: float) -> TimedStep:
    where = f"steps[{i}]"
    if not isinstance(node, dict):
        raise _fail(source, where, "expected an object")
    parts = node.get("parts", [])
    if not (isinstance(parts, list) and all(isinstance(p, str) for p in parts)):
        raise _fail(source, f"{where}.parts", "expected a list of part types")
    try:
        motion = motion_from_json(node)
    except KeyError as exc:
        raise _fail(source, where, f"missing key {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise _fail(source, where, f"malformed step: {exc}") from None
    grasps_raw = node.get("grasps", [])
    if not isinstance(grasps_raw, list):
        raise _fail(source, f"{where}.grasps", "expected a list")
    grasps = tuple(_grasp(g, i, j, source, t0, t1) for j, g in enumerate(grasps_raw))
    for key in ("part", "from", "to", "arm"):
        if node.get(key) is not None and not isinstance(node[key], str):
            raise _fail(source, f"{where}.{key}", f"expected a string, got {node[key]!r}")
    start = _num(node, "start_time", source, where)
    duration = _num(node, "duration", source, where)
    if duration < 0 or not t0 - 1e-6 <= start <= t1 + 1e-6:
        raise _fail(
            source,
            where,
            f"start_time {start} s and duration {duration} s must lie in the trajectory's "
            f"[{t0}, {t1}] s",
        )
    return TimedStep(
        index=i,
        motion=motion,
        arms=_arms(node, source, where),
        start_time=start,
        duration=duration,
        grasps=grasps,
    )


def _grasp(node: Any, step: int, j: int, source: str, t0: float, t1: float) -> GraspEvent:
    where = f"steps[{step}].grasps[{j}]"
    if not isinstance(node, dict):
        raise _fail(source, where, "expected an object")
    try:
        arm = Arm.parse(node.get("arm"))
    except ValueError as exc:
        raise _fail(source, f"{where}.arm", str(exc)) from None
    from_slot = node.get("from_slot")
    from_cell = node.get("from_cell")
    if (from_slot is None) == (from_cell is None):
        raise _fail(source, where, "needs exactly one of from_slot and from_cell")
    if from_slot is not None and (isinstance(from_slot, bool) or not isinstance(from_slot, int)):
        raise _fail(source, f"{where}.from_slot", "expected a slot number")
    if from_cell is not None and not isinstance(from_cell, str):
        raise _fail(source, f"{where}.from_cell", "expected a cell name")
    level = node.get("level")
    if from_cell is not None and not _is_level(level):
        raise _fail(
            source,
            f"{where}.level",
            f"a grasp from a cell needs its stack level 1..{MAX_STACK_HEIGHT}",
        )
    to_level = node.get("to_level")
    if not _is_level(to_level):
        raise _fail(source, f"{where}.to_level", f"expected a stack level 1..{MAX_STACK_HEIGHT}")
    parts = node.get("parts")
    if parts is None:
        parts = [_str(node, "part", source, where)]
    if not (isinstance(parts, list) and parts and all(isinstance(p, str) for p in parts)):
        raise _fail(source, f"{where}.parts", "expected a non-empty list of part types")
    t_close = _num(node, "t_close", source, where)
    t_open = _num(node, "t_open", source, where)
    if not t0 <= t_close < t_open <= t1 + 1e-9:
        raise _fail(source, where, f"need {t0} <= t_close < t_open <= {t1}")
    t_closed = _optional_time(node, "t_closed", t_close, t_open, source, where)
    t_opened = _optional_time(node, "t_opened", t_open, t1 + 1e-9, source, where)
    return GraspEvent(
        step=step,
        arm=arm,
        parts=tuple(parts),
        from_slot=from_slot,
        from_cell=str(from_cell) if from_cell is not None else None,
        from_level=level if from_cell is not None else None,
        to_cell=_str(node, "to_cell", source, where),
        to_level=to_level,
        t_close=t_close,
        t_open=t_open,
        t_closed=t_closed,
        t_opened=t_opened,
    )


def _is_level(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= MAX_STACK_HEIGHT


def _optional_time(node: Mapping, key: str, lo: float, hi: float, source: str, where: str):
    if node.get(key) is None:
        return None
    t = _num(node, key, source, where)
    if not lo <= t <= hi:
        raise _fail(source, f"{where}.{key}", f"must lie between {lo} and {hi}")
    return t

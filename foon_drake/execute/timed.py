"""The timed plan that the motion level writes (TIMED.json), read and validated.

Format (docs/motion.md): task, total_duration, layout, initial_stock {slot: part}, steps
(action, part, from, to, arm, start_time, duration, grasps [{arm, part (or parts: the
grasped block first, then the blocks riding on it), from_slot |
from_cell + level, to_cell, to_level, t_close, t_open}]) and trajectory {joint_names, t, q}.
Every error raises :class:`InputError` naming the file and the key.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from foon_drake.errors import InputError
from foon_drake.workcell.model import ARMS, arm_joint_names, finger_joint_names

_ARM_NAMES = {"r": "r", "l": "l", "right": "r", "left": "l"}


@dataclass(frozen=True)
class GraspEvent:
    """One block carried by one gripper: closed at ``t_close``, opened at ``t_open``."""

    step: int  # index into TimedPlanFile.steps
    arm: str  # "r" | "l"
    part: str  # the grasped block's type
    riders: tuple[str, ...]  # types of loose blocks standing on it (a carried component)
    from_slot: int | None
    from_cell: str | None
    from_level: int | None
    to_cell: str
    to_level: int
    t_close: float  # the fingers start closing
    t_open: float  # the fingers start opening
    t_closed: float | None = None  # the fingers reach the block (if the file says)

    @property
    def t_grip(self) -> float:
        """When the fingers are on the block: ``t_closed`` if known, else ``t_close``."""
        return self.t_closed if self.t_closed is not None else self.t_close


@dataclass(frozen=True)
class TimedStep:
    index: int
    action: str
    part: str
    source: str  # "from"
    target: str  # "to"
    arm: str  # "left" | "right" | "both" (as written)
    start_time: float
    duration: float
    grasps: tuple[GraspEvent, ...]

    @property
    def end_time(self) -> float:
        return self.start_time + self.duration

    def label(self) -> str:
        return f"step {self.index + 1} ({self.action} {self.part} {self.source}->{self.target})"


@dataclass
class TimedPlanFile:
    """A validated TIMED.json: steps, grasp events and the sampled joint trajectory."""

    source: str
    task: str
    total_duration: float
    layout: str | None
    initial_stock: dict[int, str]
    steps: list[TimedStep]
    joint_names: list[str]
    t: np.ndarray  # (N,)
    q: np.ndarray  # (N, len(joint_names))
    raw: dict[str, Any] = field(default_factory=dict, repr=False)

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
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", str(path)) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc.msg}", str(path), f"line {exc.lineno}") from None
    return parse_timed(data, str(path))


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
    fmt = data.get("format", "foon-drake-timed")
    if fmt != "foon-drake-timed":
        raise _fail(source, "format", f"expected 'foon-drake-timed', got {fmt!r}")
    for key in ("task", "steps", "trajectory", "initial_stock"):
        if key not in data:
            raise _fail(source, key, "missing key")
    stock = data["initial_stock"]
    if not isinstance(stock, dict):
        raise _fail(source, "initial_stock", "expected an object {slot: part}")
    try:
        initial_stock = {int(k): str(v) for k, v in stock.items()}
    except ValueError:
        raise _fail(source, "initial_stock", "slot keys must be integers") from None
    traj = data["trajectory"]
    if not isinstance(traj, dict):
        raise _fail(source, "trajectory", "expected an object")
    names = traj.get("joint_names")
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise _fail(source, "trajectory.joint_names", "expected a list of joint names")
    needed = [n for arm in ARMS for n in (*arm_joint_names(arm), finger_joint_names(arm)[0])]
    missing = [n for n in needed if n not in names]
    if missing:
        raise _fail(source, "trajectory.joint_names", f"missing joint(s) {missing}")
    try:
        t = np.asarray(traj.get("t"), dtype=float)
        q = np.asarray(traj.get("q"), dtype=float)
    except (TypeError, ValueError):
        raise _fail(source, "trajectory", "t and q must be numbers") from None
    if t.ndim != 1 or len(t) < 2:
        raise _fail(source, "trajectory.t", "expected at least two sample times")
    if q.shape != (len(t), len(names)):
        raise _fail(
            source,
            "trajectory.q",
            f"expected {len(t)} rows of {len(names)} values, got shape {q.shape}",
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise _fail(source, "trajectory", "non-finite value")
    if np.any(np.diff(t) <= 0):
        raise _fail(source, "trajectory.t", "sample times must increase strictly")
    steps = data["steps"]
    if not isinstance(steps, list):
        raise _fail(source, "steps", "expected a list")
    parsed = [_step(s, i, source, t[0], t[-1]) for i, s in enumerate(steps)]
    total = float(data.get("total_duration", t[-1] - t[0]))
    layout = data.get("layout")
    return TimedPlanFile(
        source=source,
        task=str(data["task"]),
        total_duration=total,
        layout=layout if isinstance(layout, str) else None,
        initial_stock=initial_stock,
        steps=parsed,
        joint_names=list(names),
        t=t,
        q=q,
        raw=data,
    )


def _step(node: Any, i: int, source: str, t0: float, t1: float) -> TimedStep:
    where = f"steps[{i}]"
    if not isinstance(node, dict):
        raise _fail(source, where, "expected an object")
    grasps_raw = node.get("grasps", [])
    if not isinstance(grasps_raw, list):
        raise _fail(source, f"{where}.grasps", "expected a list")
    grasps = tuple(_grasp(g, i, j, source, t0, t1) for j, g in enumerate(grasps_raw))
    return TimedStep(
        index=i,
        action=_str(node, "action", source, where),
        part=str(node.get("part") or "+".join(map(str, node.get("parts", [])))),
        source=str(node.get("from", "")),
        target=str(node.get("to", "")),
        arm=str(node.get("arm", "")),
        start_time=_num(node, "start_time", source, where),
        duration=_num(node, "duration", source, where),
        grasps=grasps,
    )


def _grasp(node: Any, step: int, j: int, source: str, t0: float, t1: float) -> GraspEvent:
    where = f"steps[{step}].grasps[{j}]"
    if not isinstance(node, dict):
        raise _fail(source, where, "expected an object")
    arm = _ARM_NAMES.get(str(node.get("arm")))
    if arm is None:
        raise _fail(source, f"{where}.arm", f"expected r or l, got {node.get('arm')!r}")
    from_slot = node.get("from_slot")
    from_cell = node.get("from_cell")
    if (from_slot is None) == (from_cell is None):
        raise _fail(source, where, "needs exactly one of from_slot and from_cell")
    if from_slot is not None and (isinstance(from_slot, bool) or not isinstance(from_slot, int)):
        raise _fail(source, f"{where}.from_slot", "expected a slot number")
    level = node.get("level")
    if from_cell is not None and not isinstance(level, int):
        raise _fail(source, f"{where}.level", "a grasp from a cell needs its stack level")
    to_level = node.get("to_level")
    if not isinstance(to_level, int) or not 1 <= to_level <= 3:
        raise _fail(source, f"{where}.to_level", "expected a stack level 1..3")
    parts = node.get("parts")
    if parts is None:
        parts = [_str(node, "part", source, where)]
    if not (isinstance(parts, list) and parts and all(isinstance(p, str) for p in parts)):
        raise _fail(source, f"{where}.parts", "expected a non-empty list of part types")
    t_close = _num(node, "t_close", source, where)
    t_open = _num(node, "t_open", source, where)
    if not t0 <= t_close < t_open <= t1 + 1e-9:
        raise _fail(source, where, f"need {t0} <= t_close < t_open <= {t1}")
    return GraspEvent(
        step=step,
        arm=arm,
        part=parts[0],
        riders=tuple(parts[1:]),
        from_slot=from_slot,
        from_cell=str(from_cell) if from_cell is not None else None,
        from_level=level if from_cell is not None else None,
        to_cell=_str(node, "to_cell", source, where),
        to_level=to_level,
        t_close=t_close,
        t_open=t_open,
        t_closed=_closed_time(node, t_close, t_open, source, where),
    )


def _closed_time(node: Mapping, t_close: float, t_open: float, source: str, where: str):
    if node.get("t_closed") is None:
        return None
    t = _num(node, "t_closed", source, where)
    if not t_close <= t <= t_open:
        raise _fail(source, f"{where}.t_closed", "must lie between t_close and t_open")
    return t


def sorted_grasps(grasps: Sequence[GraspEvent]) -> list[GraspEvent]:
    return sorted(grasps, key=lambda g: g.t_close)

"""Ops: the rest-to-rest pieces a candidate is made of, and the builder that writes them.

Every op is one motion of one arm, planned in the situation it happens in:

* ``FREE``: collision-checked trajectory optimisation between two joint configurations;
* ``LINE``: the short vertical approach / lift as the joint-space line between the IK
  solutions above and at the block (checked densely like every segment);
* ``GRIP``: the fingers close on or open from a block at the gripper's own speed.

:class:`OpBuilder` appends ops and records, for every block carried, the op where the
gripper closes on it and the op where it opens (a :class:`Carry`); the planner turns those
op indices into the times of TIMED.json's grasp events.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from foon_drake.motion.bounds import grip_duration, segment_lower_bound
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm, FingerLimits


class OpKind(enum.StrEnum):
    FREE = "free"
    LINE = "line"
    GRIP = "grip"


@dataclass(frozen=True)
class WorldSpec:
    """What stands and what is held while an op runs (the key of a planning scene)."""

    obstacles: tuple = ()  # PlacedBlock (foon_drake.workcell.scene)
    held: Mapping[Arm, Sequence[str]] = field(default_factory=dict)  # arm -> parts, bottom first


@dataclass(frozen=True, eq=False)
class Op:
    arm: Arm
    kind: OpKind
    q_end: np.ndarray
    world: WorldSpec
    label: str
    allowed: frozenset = frozenset()  # frozenset({body_a, body_b}) pairs that may touch
    finger_from: float = 0.0
    finger_to: float = 0.0
    carry: bool = False  # loose parts ride on the grasped one: friction limit


@dataclass(frozen=True)
class Carry:
    """One grasp of a candidate: which arm carries which parts from where to where, and the
    indices of the ops in which its gripper closes and opens."""

    arm: Arm
    parts: tuple[str, ...]  # the grasped block first, then the blocks riding on it
    from_slot: int | None
    from_cell: str | None
    from_level: int | None
    to_cell: str
    to_level: int
    close_op: int
    open_op: int


@dataclass(frozen=True)
class PickedFrom:
    """Where a carry starts: a stock slot, or a level of a cell's stack."""

    slot: int | None = None
    cell: str | None = None
    level: int | None = None


@dataclass
class _OpenCarry:
    parts: tuple[str, ...]
    source: PickedFrom
    close_op: int


class OpBuilder:
    """Appends ops; :meth:`pick` and :meth:`place` record the carries between them."""

    def __init__(self, layout: Workcell, fingers: FingerLimits):
        self.layout = layout
        self.fingers = fingers
        self.ops: list[Op] = []
        self.carries: list[Carry] = []
        self._holding: dict[Arm, _OpenCarry] = {}

    def free(self, arm: Arm, q_end: np.ndarray, world: WorldSpec, label: str, carry=False):
        self.ops.append(Op(arm, OpKind.FREE, q_end, world, label, carry=carry))

    def line(
        self,
        arm: Arm,
        q_end: np.ndarray,
        world: WorldSpec,
        label: str,
        allowed: frozenset = frozenset(),
        carry: bool = False,
    ) -> None:
        self.ops.append(Op(arm, OpKind.LINE, q_end, world, label, allowed, carry=carry))

    def _grip(self, arm, q, world, label, start, end) -> int:
        self.ops.append(Op(arm, OpKind.GRIP, q, world, label, finger_from=start, finger_to=end))
        return len(self.ops) - 1

    def pick(
        self,
        arm: Arm,
        q_pre: np.ndarray,
        q_grasp: np.ndarray,
        world: WorldSpec,
        world_held: WorldSpec,
        parts: Sequence[str],
        source: PickedFrom,
        touching: frozenset[str],
    ) -> None:
        """Approach above, descend, close on ``parts[0]``, lift (``touching``: the held block
        and its support, in contact as the lift starts): the first half of a manipulation."""
        if arm in self._holding:
            raise ValueError(f"the {arm.word} arm already holds {self._holding[arm].parts}")
        carry = len(parts) > 1
        self.free(arm, q_pre, world, "approach")
        self.line(arm, q_grasp, world, "descend")
        close = self._grip(
            arm, q_grasp, world, "close", self.open_width, self.closed_width(parts[0])
        )
        self.line(arm, q_pre, world_held, "lift", frozenset({touching}), carry=carry)
        self._holding[arm] = _OpenCarry(tuple(parts), source, close)

    def place(
        self,
        arm: Arm,
        q_pre: np.ndarray,
        q_place: np.ndarray,
        world_held: WorldSpec,
        world_after: WorldSpec,
        to_cell: str,
        to_level: int,
        touching: frozenset[str],
    ) -> None:
        """Put down (``touching``: the held block and where it lands), open, retreat: the
        second half of a manipulation.  The arm must be above the target (``q_pre``)."""
        held = self._holding.pop(arm)
        carry = len(held.parts) > 1
        self.line(arm, q_place, world_held, "put down", frozenset({touching}), carry=carry)
        opened = self._grip(
            arm, q_place, world_after, "open", self.closed_width(held.parts[0]), self.open_width
        )
        self.line(arm, q_pre, world_after, "retreat")
        src = held.source
        self.carries.append(
            Carry(
                arm,
                held.parts,
                src.slot,
                src.cell,
                src.level,
                to_cell,
                to_level,
                held.close_op,
                opened,
            )
        )

    @property
    def open_width(self) -> float:
        return self.layout.robot.home_finger_opening

    def closed_width(self, part: str) -> float:
        return self.layout.part_type(part).size[0] / 2

    def holding(self, arm: Arm) -> bool:
        return arm in self._holding

    def lower_bound(self, q_start: np.ndarray) -> float:
        return lower_bound(self.ops, q_start, self.fingers)


def lower_bound(ops: Sequence[Op], q_start: np.ndarray, fingers: FingerLimits) -> float:
    """Sum over the ops of their bang-bang bounds (grips: their exact duration)."""
    total, q = 0.0, q_start
    for op in ops:
        if op.kind is OpKind.GRIP:
            distance = abs(op.finger_to - op.finger_from)
            total += grip_duration(distance, fingers.velocity, fingers.acceleration)
            continue
        lim = arm_motion_limits(op.arm)
        total += segment_lower_bound(
            q[lim.indices], op.q_end[lim.indices], lim.velocity, lim.acceleration
        )
        q = op.q_end
    return total

"""What the motion level hands on: a planned task, its steps and grasps (TIMED.json's content).

:class:`TimedPlan` is what :func:`foon_drake.motion.planner.plan_motions` returns and what
:func:`foon_drake.timed.writer.timed_document` writes; execute/ reads the file back as
:class:`foon_drake.timed.reader.TimedPlanFile`. The motion level's own objects (the steps it
plans, the candidates and their segments) are named here by the protocols below - what the
file needs of them - so this package imports nothing of the motion level and both levels
import it (docs/motion.md, "Data flow and types").
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from foon_drake.foon.model import AssemblyState, Motion
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import Arm

FORMAT = "foon-drake-timed"
FORMAT_VERSION = 1


def arms_label(arms: Sequence[Arm]) -> str:
    """``right`` / ``left`` for one arm, ``both`` for two (TIMED.json's ``arm``)."""
    return arms[0].word if len(arms) == 1 else "both"


@dataclass(frozen=True)
class GraspEvent:
    """One block carried by one gripper: the fingers start closing at ``t_close``, hold it
    from ``t_closed``, start opening at ``t_open`` and are open at ``t_opened``."""

    step: int  # index into the plan's steps, from 0
    arm: Arm
    parts: tuple[str, ...]  # the grasped block's type first, then the blocks riding on it
    from_slot: int | None
    from_cell: str | None
    from_level: int | None
    to_cell: str
    to_level: int
    t_close: float
    t_open: float
    t_closed: float | None = None  # None: the file does not say
    t_opened: float | None = None

    @property
    def part(self) -> str:
        return self.parts[0]

    @property
    def riders(self) -> tuple[str, ...]:
        """Loose blocks standing on the grasped one (a carried component)."""
        return self.parts[1:]

    @property
    def t_grip(self) -> float:
        """When the fingers are on the block: ``t_closed`` if known, else ``t_close``."""
        return self.t_closed if self.t_closed is not None else self.t_close

    def to_json(self) -> dict[str, Any]:
        src: dict[str, Any] = (
            {"from_slot": self.from_slot}
            if self.from_slot is not None
            else {"from_cell": self.from_cell, "level": self.from_level}
        )
        out = {"arm": self.arm.word, "part": self.part, "parts": list(self.parts), **src}
        out.update({"to_cell": self.to_cell, "to_level": self.to_level, "t_close": self.t_close})
        for key in ("t_closed", "t_open", "t_opened"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


class PlanStep(Protocol):
    """A step of the task plan (foon_drake.motion.candidates.steps.MotionStep)."""

    index: int  # from 0
    motion: Motion
    before: AssemblyState
    after: AssemblyState

    def label(self) -> str: ...


class StepFailure(Protocol):
    """Why a step or candidate has no trajectory (foon_drake.motion.failure.Failure)."""

    @property
    def kind(self) -> enum.StrEnum: ...  # TIMED.json's ``failure``


class TimedSegment(Protocol):
    """One timed piece of a chosen candidate (foon_drake.motion.segment.segments.Segment)."""

    arm: Arm
    kind: enum.StrEnum  # free | line | grip
    path_kind: enum.StrEnum | None
    label: str
    ops: int
    duration: float
    lower_bound: float
    trapezoid: float
    optimiser_duration: float | None
    toppra_seconds: float
    trajopt_seconds: float
    q_end: np.ndarray | None
    finger_to: float

    @property
    def moves_fingers(self) -> bool: ...

    def positions(self, t: np.ndarray) -> np.ndarray: ...

    def finger(self, t: np.ndarray) -> np.ndarray: ...


class PlannedCandidate(Protocol):
    """A candidate planned, or why not (foon_drake.motion.choice.evaluate.CandidateResult)."""

    name: str
    arms: tuple[Arm, ...]
    duration: float | None
    segments: Sequence[TimedSegment]
    checks: Any  # what the dense check measured (has to_json()), when valid
    planned: bool
    taught: str | None
    rest_to_rest: float | None

    @property
    def valid(self) -> bool: ...

    @property
    def pruned(self) -> bool: ...

    @property
    def without_ik(self) -> bool: ...

    def to_json(self) -> dict: ...


@dataclass
class StepResult:
    """One step planned: the chosen candidate (None: no valid one) and every candidate."""

    step: PlanStep
    start_time: float
    chosen: PlannedCandidate | None
    candidates: list[PlannedCandidate]
    grasps: list[GraspEvent]
    planning_seconds: float
    failure: StepFailure | None = None

    @property
    def ok(self) -> bool:
        return self.chosen is not None

    @property
    def duration(self) -> float:
        return self.chosen.duration if self.chosen else 0.0

    @property
    def reason(self) -> str | None:
        return None if self.failure is None else str(self.failure)

    def search(self) -> dict[str, int]:
        """How the branch and bound went: candidates built (and without IK), planned, and
        pruned by the bound before or during planning."""
        return {
            "candidates": len(self.candidates),
            "without_ik": sum(c.without_ik for c in self.candidates),
            "planned": sum(c.planned for c in self.candidates),
            "pruned_before_planning": sum(c.pruned and not c.planned for c in self.candidates),
            "stopped_by_bound": sum(c.pruned and c.planned for c in self.candidates),
            "valid": sum(c.valid for c in self.candidates),
        }

    @property
    def arm_label(self) -> str | None:
        return arms_label(self.chosen.arms) if self.chosen else None

    def label(self) -> str:
        return self.step.label()


class ScheduleKind(enum.StrEnum):
    """How the steps are put on the arms (docs/motion.md, "Two-arm schedule")."""

    DUAL = "dual"  # both arms at once, the makespan minimised
    SEQUENTIAL = "sequential"  # one step at a time in plan order, the best arm per step
    # one arm moves at a time, an arm's consecutive steps linked: a baseline (docs/motion.md)
    ONE_AT_A_TIME = "one-at-a-time"


@dataclass
class ScheduleInfo:
    """How a two-arm schedule was found, and how good it is."""

    kind: ScheduleKind
    sequential_duration: float  # the chosen options one after the other
    lower_bound: float | None = None  # on the makespan of any schedule (docs/motion.md)
    optimal: bool = True  # the search finished (not stopped by its node limit)
    nodes: int = 0
    rounds: int = 1  # searches, each after adding the delays of arm-arm conflicts found
    delays: list[dict] = field(default_factory=list)  # the arm-arm delays added
    options: int = 0  # options planned (steps x arms x stock slots)
    late_slot_groups: int = 0  # slot groups planned because a schedule used them provisionally
    arm_arm_queries: int = 0
    links_planned: int = (
        0  # links between an arm's consecutive steps planned (motion/continuous/links.py)
    )
    linked: int = 0  # steps of the schedule that continue their arm's previous step

    def to_json(self) -> dict:
        return {
            "kind": self.kind.value,
            "sequential_duration": round(self.sequential_duration, 4),
            "lower_bound": None if self.lower_bound is None else round(self.lower_bound, 4),
            "optimal": self.optimal,
            "nodes": self.nodes,
            "rounds": self.rounds,
            "delays": self.delays,
            "options": self.options,
            "late_slot_groups": self.late_slot_groups,
            "arm_arm_queries": self.arm_arm_queries,
            "links_planned": self.links_planned,
            "linked": self.linked,
        }


@dataclass
class TimedPlan:
    """Timed trajectories of a whole task plan (:mod:`foon_drake.timed.writer` writes it)."""

    task: str
    layout: Workcell
    layout_path: str
    steps: list[StepResult]
    planning_seconds: float
    q_home: np.ndarray
    position_names: list[str]
    rate_hz: float = 100.0
    initial_stock: dict[int, str] = field(default_factory=dict)
    goal: AssemblyState | None = None
    schedule: ScheduleInfo | None = None  # None: sequential
    # stacks standing in the grid at the start ({cell: parts, bottom first}; empty: none)
    initial_cells: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.steps)

    @property
    def failures(self) -> list[StepResult]:
        return [s for s in self.steps if not s.ok]

    @property
    def total_duration(self) -> float:
        """The makespan: when the last step ends (steps may overlap in a two-arm schedule)."""
        return max((s.start_time + s.duration for s in self.steps if s.ok), default=0.0)

    @property
    def schedule_kind(self) -> ScheduleKind:
        return self.schedule.kind if self.schedule else ScheduleKind.SEQUENTIAL

    def failure_line(self) -> str | None:
        if self.ok:
            return None
        f = self.failures[0]
        return f"{f.label()} cannot be executed: {f.reason}"

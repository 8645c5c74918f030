"""The data of a two-arm schedule: options (one way of doing one step), scheduled steps,
schedules, and how a schedule's steps follow each other on the arms (docs/motion.md,
"Two-arm schedule"). Pure data, no Drake; searched by foon_drake.motion.schedule.search.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from foon_drake.errors import NoPlanError
from foon_drake.workcell.model import Arm


@dataclass(frozen=True)
class CellBound:
    """Lower bounds (s) of an option's visit to a cell's column: from the option's start
    until its gripper can enter the column, inside it, and from leaving it to the end."""

    head: float
    inside: float
    tail: float


@dataclass(frozen=True)
class OptionBound:
    """Physical lower bounds of an option (schedule/options.py: joint bang-bang between
    the configurations where an arm rests, gripper times, TCP limits near the cells)."""

    total: float
    cells: Mapping[str, CellBound] = field(default_factory=dict)
    # For a one-arm option: the parts of ``total`` from home to its first gripper event and
    # from its last one back home, and the bounds from where other steps' grippers opened
    # (a linked step, docs/motion.md "Lower bound"); ``entry`` is the least way in.
    one_arm: bool = False  # head, tail and from_steps hold (else: not relaxed, a switch)
    head: float = 0.0
    tail: float = 0.0
    from_steps: Mapping[int, float] = field(default_factory=dict)  # step -> least bound
    # from that step's last gripper opening (same arm) to this option's first gripper event

    @property
    def entry(self) -> float:
        """The least bound of the way in: from home or from any other step."""
        return min([self.head, *self.from_steps.values()])

    @property
    def linked_total(self) -> float:
        """The bound of the option without its way home, entered from anywhere."""
        if not self.one_arm:
            return self.total
        return self.total - self.head - self.tail + self.entry


@dataclass(frozen=True)
class Option:
    """One way of doing one step: by these arms, taking from this slot, in this time."""

    step: int  # index of the step in the plan
    key: str  # unique among the step's options (e.g. "right arm, slot 1")
    arms: tuple[Arm, ...]
    duration: float
    windows: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # cell -> times
    slot: int | None = None
    bound: OptionBound | None = None
    # A *linked* option (docs/motion.md, "Linked steps") continues the arm's previous step
    # without returning home: it may only directly follow, on its arm, an option derived
    # from ``after`` (an option id), and starts ``lead`` s before that option's end (where
    # its gripper has opened: the option's way home is not run) or later: then the arm
    # waits there, at rest with its gripper open, and holds that cell meanwhile.
    after: str | None = None
    lead: float = 0.0
    base: str | None = None  # the id of the home-to-home option it was derived from
    # cell -> when, in the time of the option it follows, the link leaves that option's
    # columns (later than that option's own way home would: its window grows to there)
    extends: Mapping[str, float] = field(default_factory=dict)
    # cell -> when, in the same time, the link leaves each column of that option it starts
    # in, if it starts at the opening (a wait there moves these later by the wait)
    exits: Mapping[str, float] = field(default_factory=dict)
    # A *provisional* option stands for one not planned yet (schedule_resolving): a lower
    # bound on its duration, no cell windows; a search that uses it has it planned.
    provisional: bool = False


@dataclass(frozen=True)
class Scheduled:
    option: Option
    start: float

    @property
    def end(self) -> float:
        return self.start + self.option.duration


@dataclass
class Schedule:
    """The chosen option and start of every step, in plan order."""

    steps: list[Scheduled]
    makespan: float
    optimal: bool
    nodes: int


class NoSchedule(NoPlanError):
    """No option of some step can be scheduled (e.g. the stock slots run out)."""


def option_id(o: Option) -> str:
    """The id of an option in ``forbidden``."""
    return f"{o.step}:{o.key}"


def base_id(o: Option) -> str:
    """The id of the home-to-home option ``o`` is (or was derived from)."""
    return o.base or option_id(o)


def arm_sequences(steps: Sequence[Scheduled]) -> dict[Arm, list[Scheduled]]:
    """Each arm's steps (a switch on both) in the order of their start times."""
    by_arm: dict[Arm, list[Scheduled]] = {}
    for s in sorted(steps, key=lambda s: s.start):
        for arm in s.option.arms:
            by_arm.setdefault(arm, []).append(s)
    return by_arm


def linked_successors(steps: Sequence[Scheduled]) -> dict[int, Scheduled]:
    """For every step whose option's way home is not run, the linked step after it (by
    step index of the earlier step)."""
    out = {}
    for mine in arm_sequences(steps).values():
        for prev, nxt in itertools.pairwise(mine):
            if nxt.option.after is not None and nxt.option.after == base_id(prev.option):
                out[prev.option.step] = nxt
    return out


def run_end(s: Scheduled, successors: Mapping[int, Scheduled]) -> float:
    """When the step's arms are done with it: its end, or where its gripper opened when a
    linked step continues from there."""
    nxt = successors.get(s.option.step)
    return s.end - nxt.option.lead if nxt is not None else s.end


def run_makespan(steps: Sequence[Scheduled]) -> float:
    """The makespan of scheduled steps (a step continued by a linked one ends early)."""
    successors = linked_successors(steps)
    return max((run_end(s, successors) for s in steps), default=0.0)

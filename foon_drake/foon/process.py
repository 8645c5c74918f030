"""Assembly processes: sequences of unit executions, replayed and weighted (eq. 2).

An assembly process is what a robot executes: functional units in order, each one runnable
in the grid the previous ones left, ending in exactly the goal grid. Its integrated weight is
the product of W_FU over its executions (a unit executed twice counts twice), which equals
the paper's product over distinct units when no unit repeats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from foon_drake.foon.model import AssemblyState, Component, FunctionalUnit, ObjectState
from foon_drake.foon.weights import UnitWeight, WeightTable
from foon_drake.foon.world import apply_unit


@dataclass(frozen=True)
class PlanStep:
    unit: FunctionalUnit
    weight: UnitWeight
    before: AssemblyState
    after: AssemblyState


@dataclass(frozen=True)
class Plan:
    """A replayed, weighted assembly process."""

    steps: tuple[PlanStep, ...]
    goal: AssemblyState

    @property
    def units(self) -> tuple[FunctionalUnit, ...]:
        return tuple(s.unit for s in self.steps)

    @property
    def success_rate(self) -> float:
        return math.prod(s.weight.success_rate for s in self.steps)

    @property
    def efficiency(self) -> float:
        return math.prod(s.weight.efficiency for s in self.steps)

    @property
    def integrated_weight(self) -> float:
        """Eq. 2: the product of W_FU = W_SR x W_e over the executions."""
        return math.prod(s.weight.weight for s in self.steps)

    @property
    def distinct_units(self) -> int:
        return len(set(self.units))

    def __len__(self) -> int:
        return len(self.steps)


class NotExecutable(ValueError):
    """A sequence of units that does not replay to the goal (message says where)."""


def goal_nodes(goal: AssemblyState) -> frozenset[ObjectState]:
    """The goal decomposed into one object-state node per occupied cell."""
    return goal.object_states()


def replay_process(
    units: Sequence[FunctionalUnit],
    goal: AssemblyState,
    weights: WeightTable,
    start: AssemblyState | None = None,
) -> Plan:
    """Replay ``units`` from ``start`` (the empty grid); raise :class:`NotExecutable` unless
    every unit can run where it stands and the final grid is exactly ``goal``."""
    grid: dict[str, Component] = dict(start.cells) if start else {}
    steps = []
    for index, unit in enumerate(units, start=1):
        before = AssemblyState.from_mapping(grid)
        after = apply_unit(grid, unit)
        if after is None:
            raise NotExecutable(
                f"step {index} ({unit.motion.label}) cannot run in [{before.label}]"
            )
        grid = after
        steps.append(PlanStep(unit, weights.of(unit), before, AssemblyState.from_mapping(grid)))
    final = AssemblyState.from_mapping(grid)
    if final != goal:
        raise NotExecutable(f"the process ends in [{final.label}], not [{goal.label}]")
    return Plan(tuple(steps), goal)

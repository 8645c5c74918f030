"""Failure is information: re-run retrieval until the robot can execute the plan.

A step with no valid trajectory gets W_SR = 0.01 (the paper's value for motions the robot
cannot execute, section II.B) and the task plan is retrieved again with that weight, until
every step of the best plan has a valid trajectory or no plan is left.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import AssemblyState, FunctionalUnit
from foon_drake.foon.retrieval import RetrievalResult, retrieve
from foon_drake.foon.weights import UNEXECUTABLE_SR, UnitWeight, WeightTable
from foon_drake.motion.candidates.steps import steps_from_plan
from foon_drake.motion.planner import plan_motions
from foon_drake.timed.results import TimedPlan
from foon_drake.workcell.layout import Workcell


@dataclass
class ExecutablePlan:
    retrieval: RetrievalResult | None  # the retrieval whose plan the robot can execute
    timed: TimedPlan | None
    rounds: int
    penalised: dict[str, str] = field(default_factory=dict)  # unit label -> reason

    @property
    def ok(self) -> bool:
        return self.timed is not None and self.timed.ok


def plan_executable(
    foon: Foon,
    goal: AssemblyState,
    weights: WeightTable,
    layout: Workcell,
    *,
    task: str = "task",
    workers: int = 1,
    progress: bool = False,
    max_rounds: int = 10,
    **motion_kwargs,
) -> ExecutablePlan:
    """The best task plan whose every step has a valid trajectory, and its timed plan."""
    penalties: dict[FunctionalUnit, UnitWeight] = {}
    reasons: dict[str, str] = {}
    seen: set[tuple] = set()
    for rounds in range(1, max_rounds + 1):
        table = weights.with_unit_weights(penalties)
        result = retrieve(foon, goal, table)
        if result.plan is None:
            return ExecutablePlan(None, None, rounds, reasons)
        key = tuple(s.unit.label for s in result.plan.steps)
        timed = plan_motions(
            task,
            steps_from_plan(result.plan),
            layout,
            goal=goal,
            workers=workers,
            progress=progress,
            **motion_kwargs,
        )
        if timed.ok or key in seen:
            return ExecutablePlan(result, timed, rounds, reasons)
        seen.add(key)
        for f in timed.failures:
            unit = result.plan.steps[f.step.index].unit
            w = table.of(unit)
            penalties[unit] = UnitWeight(UNEXECUTABLE_SR, w.efficiency, f"motion level: {f.reason}")
            reasons[unit.label] = f.reason or "no valid trajectory"
    return ExecutablePlan(None, None, max_rounds, reasons)

"""The motion level's input: the steps of a task plan, typed, and what each does to the world.

A :class:`MotionStep` is one execution of a functional unit: its motion node
(:class:`foon_drake.foon.model.Motion`: action, parts bottom first - for a switch the lower
and the upper part -, from, to, onto) and the grids before and after it.  Steps come from a
retrieved :class:`~foon_drake.foon.process.Plan` (:func:`steps_from_plan`) or from a PLAN.json
file, which only the CLI reads (``foon_drake.motion.commands``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from foon_drake.foon.model import Action, AssemblyState, Motion
from foon_drake.foon.process import Plan, PlanStep
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.workcell.layout import MAX_LEVEL, Workcell


@dataclass(frozen=True)
class MotionStep:
    index: int  # position in the plan, from 0
    motion: Motion
    before: AssemblyState = field(default_factory=AssemblyState)
    after: AssemblyState = field(default_factory=AssemblyState)

    @property
    def action(self) -> Action:
        return self.motion.action

    @property
    def parts(self) -> tuple[str, ...]:
        return self.motion.parts

    @property
    def source(self) -> str:
        return self.motion.source

    @property
    def target(self) -> str:
        return self.motion.target

    def label(self) -> str:
        what = ",".join(self.parts)
        if self.action is Action.SWITCH:
            return f"step {self.index + 1} (switch {what} at {self.target})"
        return f"step {self.index + 1} ({self.action} {what} {self.source}->{self.target})"

    @classmethod
    def from_plan_step(cls, index: int, step: PlanStep) -> MotionStep:
        return cls(index, step.unit.motion, step.before, step.after)


def steps_from_plan(plan: Plan) -> list[MotionStep]:
    """The executions of a retrieved process, in order."""
    return [MotionStep.from_plan_step(i, s) for i, s in enumerate(plan.steps)]


def why_not_startable(step: MotionStep, state: WorldState, layout: Workcell) -> str | None:
    """Why ``step`` cannot start in ``state`` (None if it can)."""
    for p in step.parts:
        if p not in layout.part_types:
            return f"unknown part {p!r}"
    for c in (step.target, step.source):
        if c != "stock":
            try:
                layout.cell(c)
            except KeyError:
                return f"unknown cell {c!r}"
    parts = list(step.parts)
    if step.action is Action.SWITCH:
        stack = state.cells.get(step.target, [])
        if len(stack) < 2 or stack[-2:] != parts:
            return f"switch needs {','.join(parts)} on top of {step.target}, which holds {stack}"
        return None
    if step.source == "stock":
        if step.parts[0] not in state.stock.values():
            return f"no {step.parts[0]} left in stock"
    else:
        stack = state.cells.get(step.source, [])
        if stack[-len(parts) :] != parts:
            return f"{step.source} holds {stack}, not {','.join(parts)} on top"
    if len(state.cells.get(step.target, [])) + len(parts) > MAX_LEVEL:
        return f"{step.target} would hold more than {MAX_LEVEL} blocks"
    return None


def advance(state: WorldState, step: MotionStep) -> None:
    """Apply ``step`` to ``state`` in place (the first stock slot holding the part empties)."""
    if step.action is Action.SWITCH:
        stack = state.cells[step.target]
        stack[-2], stack[-1] = stack[-1], stack[-2]
        return
    if step.source == "stock":
        slot = next(s for s, p in sorted(state.stock.items()) if p == step.parts[0])
        state.stock.pop(slot)
    else:
        stack = state.cells[step.source]
        del stack[-len(step.parts) :]
        if not stack:
            state.cells.pop(step.source)
    state.cells.setdefault(step.target, []).extend(step.parts)

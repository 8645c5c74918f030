"""Plain-data views of plans and FOONs for JSON output and human-readable summaries."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import STOCK, Action, AssemblyState, Motion
from foon_drake.foon.process import Plan, PlanStep
from foon_drake.foon.retrieval import RetrievalResult


def grid_json(state: AssemblyState) -> dict[str, list[str]]:
    return {cell: list(comp) for cell, comp in state.cells}


def grid_from_json(value: Any) -> AssemblyState:
    """Inverse of :func:`grid_json`; ValueError when ``value`` is not {cell: [parts]}."""
    if not isinstance(value, Mapping) or not all(
        isinstance(c, str) and isinstance(p, list) and all(isinstance(x, str) for x in p)
        for c, p in value.items()
    ):
        raise ValueError("expected an object {cell: [parts, bottom first]}")
    return AssemblyState.from_mapping(value)


def motion_json(m: Motion) -> dict[str, Any]:
    """A motion keyed like a demonstration step (``part``/``from``/``to``/``at``) plus
    ``onto``: how PLAN.json and TIMED.json write the motion of a step."""
    entry: dict[str, Any] = {"action": m.action.value}
    if m.action is Action.PICK_PLACE:
        entry.update({"part": m.parts[0], "from": m.source, "to": m.target})
    elif m.action is Action.SWITCH:
        entry.update({"at": m.source, "parts": list(m.parts)})
    else:
        entry.update({"from": m.source, "to": m.target, "parts": list(m.parts)})
    entry["onto"] = list(m.onto)
    return entry


def motion_from_json(entry: Any) -> Motion:
    """Inverse of :func:`motion_json` (``onto`` optional); KeyError, TypeError or ValueError
    (a message naming what is wrong) on a malformed entry."""
    try:
        action = Action(entry["action"])
    except ValueError:
        raise ValueError(f"unknown action {entry['action']!r}") from None
    onto = tuple(str(p) for p in entry.get("onto") or ())
    if action is Action.PICK_PLACE:
        if entry.get("from", STOCK) != STOCK:
            raise ValueError("pick_place takes parts from 'stock'")
        return Motion(action, (str(entry["part"]),), STOCK, str(entry["to"]), onto)
    parts = tuple(str(p) for p in entry["parts"])
    if not parts:
        raise ValueError("parts: expected at least one part")
    if action is Action.SWITCH:
        if len(parts) != 2:
            raise ValueError("parts: a switch swaps two parts")
        cell = str(entry["at"])
        return Motion(action, parts, cell, cell, onto)
    return Motion(action, parts, str(entry["from"]), str(entry["to"]), onto)


def step_json(step: PlanStep, foon: Foon | None) -> dict[str, Any]:
    """One execution, keyed like a demonstration step (``part``/``from``/``to``/``at``)."""
    entry = motion_json(step.unit.motion)
    entry.update(
        {
            "kind": step.unit.motion.kind.value,
            "inputs": [n.label for n in sorted(step.unit.inputs)],
            "outputs": [n.label for n in sorted(step.unit.outputs)],
            "before": grid_json(step.before),
            "after": grid_json(step.after),
            "success_rate": step.weight.success_rate,
            "efficiency": step.weight.efficiency,
            "weight": step.weight.weight,
            "weight_source": step.weight.source,
            "sources": foon.sources(step.unit) if foon is not None and step.unit in foon else [],
        }
    )
    return entry


def plan_summary(plan: Plan | None) -> dict[str, Any] | None:
    """Units, W_SR, W_e and W_I of a process (a row of the paper's tables)."""
    if plan is None:
        return None
    return {
        "functional_units": len(plan),
        "success_rate": plan.success_rate,
        "efficiency": plan.efficiency,
        "integrated_weight": plan.integrated_weight,
    }


def plan_json(plan: Plan | None, foon: Foon | None) -> dict[str, Any] | None:
    if plan is None:
        return None
    return {
        **plan_summary(plan),
        "distinct_units": plan.distinct_units,
        "steps": [step_json(s, foon) for s in plan.steps],
    }


def retrieval_json(
    task: str, goal: AssemblyState, foon: Foon, result: RetrievalResult
) -> dict[str, Any]:
    """A retrieval as plain data. No wall times: equal inputs give byte-equal files (the
    time is printed by ``plan`` and kept in :attr:`RetrievalResult.seconds`)."""
    counts = foon.counts()
    return {
        "task": task,
        "goal": grid_json(goal),
        "foon": {
            k: counts[k]
            for k in (
                "object_state_nodes",
                "assembly_state_nodes",
                "motion_nodes",
                "functional_units",
            )
        },
        "method": result.method,
        "trees_enumerated": result.trees_enumerated,
        "best_tree_executable": result.best_tree_executable,
        "expansions": result.expansions,
        "reason": result.reason,
        "plan": plan_json(result.plan, foon),
    }


def format_plan(plan: Plan, foon: Foon | None = None) -> str:
    lines = []
    for i, step in enumerate(plan.steps, start=1):
        w = step.weight
        src = (
            f"  [from {', '.join(foon.sources(step.unit))}]"
            if foon is not None and step.unit in foon
            else ""
        )
        lines.append(
            f"{i:>3}. {step.unit.motion.label:<38} W_SR={w.success_rate:.3f} "
            f"W_e={w.efficiency:.3f} ({w.source}){src}"
        )
    lines.append(
        f"     {len(plan)} units: W_SR={plan.success_rate:.3f} "
        f"W_e={plan.efficiency:.3f} W_I={plan.integrated_weight:.3f}"
    )
    return "\n".join(lines)


def format_counts(foon: Foon) -> str:
    c = foon.counts()
    return (
        f"{c['object_state_nodes']} object-state nodes, {c['assembly_state_nodes']} "
        f"assembly-state nodes, {c['motion_nodes']} motion nodes, "
        f"{c['functional_units']} functional units"
    )

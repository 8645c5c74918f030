"""Demonstration and goal files, and automatic subgraph creation (paper section III.A).

A demonstration file (YAML)::

    task: stacking                    # task name
    goal: {G5: [O1, O2, O3]}          # goal assembly state: cell -> parts, bottom to top
    steps:                            # observed manipulations, in order
      - {action: pick_place, part: O1, to: G1}   # a part from stock onto cell G1
      - {action: move, from: G1, to: G5}         # the whole component standing at G1
      - {action: move_top, from: G1, to: G7}     # only the top part of G1
      - {action: switch, at: G5}                 # swap the top two parts (both arms)

A goal file has the ``task`` and ``goal`` keys only. Every error names the file, the line and
the step, and says what is wrong (:class:`~foon_drake.errors.InputError`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from foon_drake.errors import InputError
from foon_drake.foon.graph import Foon
from foon_drake.foon.model import (
    PAPER,
    Action,
    AssemblyState,
    FunctionalUnit,
    Observation,
    Vocabulary,
)
from foon_drake.foon.world import StepImpossible, observe_step
from foon_drake.limits import MAX_DEMO_STEPS
from foon_drake.readers import parse_yaml, read_yaml, yaml_child, yaml_line

# Keys each action takes (besides ``action``): required, then optional.
STEP_KEYS: dict[Action, tuple[str, ...]] = {
    Action.PICK_PLACE: ("part", "to"),
    Action.MOVE: ("from", "to"),
    Action.MOVE_TOP: ("from", "to"),
    Action.SWITCH: ("at",),
}
OPTIONAL_STEP_KEYS = {Action.PICK_PLACE: ("from",)}  # ``from: stock`` may be written out
# Any step may carry what segmentation inferred about it (``foon-drake segment``): the time
# span in the recording (s) and a confidence in [0, 1]. They are checked, then not used.
ANNOTATION_KEYS = ("span", "confidence")


@dataclass(frozen=True)
class Step:
    """One observed manipulation, as written in the file."""

    action: Action
    part: str | None = None
    source: str | None = None
    target: str | None = None
    line: int | None = None  # 1-based line in the file

    def as_dict(self) -> dict[str, str]:
        if self.action is Action.PICK_PLACE:
            return {"action": self.action.value, "part": self.part, "to": self.target}
        if self.action is Action.SWITCH:
            return {"action": self.action.value, "at": self.source}
        return {"action": self.action.value, "from": self.source, "to": self.target}


@dataclass(frozen=True)
class Goal:
    task: str
    state: AssemblyState
    source: str = "<string>"


@dataclass(frozen=True)
class Demonstration:
    task: str
    goal: AssemblyState
    steps: tuple[Step, ...]
    source: str = "<string>"
    name: str = "demo"


# -- YAML with line numbers ------------------------------------------------------------------


_child, _at = yaml_child, yaml_line  # short local names for the many error sites below


def _line(node: yaml.Node | None) -> int | None:
    return node.start_mark.line + 1 if node is not None else None


def _height_rule(vocab: Vocabulary) -> str:
    h = vocab.max_height
    return f"a stack is at most {h} parts high (the workcell's stack levels 1-{h})"


# -- goals -----------------------------------------------------------------------------------


def parse_goal(
    value: Any, source: str, node: yaml.Node | None = None, vocab: Vocabulary = PAPER
) -> AssemblyState:
    """Validate a ``goal:`` mapping (cell -> list of parts, bottom to top) against the
    workcell's names."""
    if not isinstance(value, Mapping) or not value:
        raise InputError("'goal' must be a non-empty mapping cell -> [parts]", source, _at(node))
    grid: dict[str, tuple[str, ...]] = {}
    for cell, parts in value.items():
        where = _at(_child(node, str(cell))) or _at(node)
        if cell not in vocab.cells:
            raise InputError(
                f"goal: unknown cell {cell!r} (cells are {vocab.cells_text()}{vocab.where()})",
                source,
                where,
            )
        if isinstance(parts, str):
            parts = [parts]
        if not isinstance(parts, list) or not parts:
            raise InputError(f"goal: {cell} must list at least one part", source, where)
        for part in parts:
            if part not in vocab.parts:
                raise InputError(
                    f"goal: unknown part {part!r} at {cell} (parts are "
                    f"{vocab.parts_text()}{vocab.where()})",
                    source,
                    where,
                )
        if len(parts) > vocab.max_height:
            raise InputError(
                f"goal: {cell} stacks {len(parts)} parts; {_height_rule(vocab)}", source, where
            )
        grid[cell] = tuple(parts)
    return AssemblyState.from_mapping(grid)


def _task_name(data: Mapping, source: str, node: yaml.Node | None) -> str:
    task = data.get("task")
    if not isinstance(task, str) or not task.strip():
        raise InputError("missing key 'task' (a task name)", source, _at(_child(node, "task")))
    return task.strip()


def _require_mapping(data: Any, source: str, what: str) -> Mapping:
    if not isinstance(data, Mapping):
        raise InputError(f"expected a mapping with {what} at the top level", source, "line 1")
    return data


def load_goal(path: str | os.PathLike[str], vocab: Vocabulary = PAPER) -> Goal:
    """Read a goal file (``task:`` and ``goal:``) in the workcell of ``vocab``."""
    data, node, source = (*read_yaml(path), str(path))
    data = _require_mapping(data, source, "'task' and 'goal'")
    unknown = sorted(set(data) - {"task", "goal", "steps"})
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r}", source, _at(_child(node, unknown[0])))
    if "goal" not in data:
        raise InputError("missing key 'goal'", source)
    return Goal(
        _task_name(data, source, node),
        parse_goal(data["goal"], source, _child(node, "goal"), vocab),
        source,
    )


# -- demonstrations --------------------------------------------------------------------------


def _parse_step(
    raw: Any, index: int, source: str, node: yaml.Node | None, vocab: Vocabulary
) -> Step:
    where = f"line {_line(node)}, step {index}" if node is not None else f"step {index}"
    if not isinstance(raw, Mapping):
        raise InputError(
            "a step must be a mapping like {action: pick_place, part: O1, to: G1}", source, where
        )
    action_name = raw.get("action")
    try:
        action = Action(action_name)
    except ValueError:
        known = ", ".join(a.value for a in Action)
        raise InputError(
            f"unknown action {action_name!r} (known: {known})", source, where
        ) from None
    required = STEP_KEYS[action]
    allowed = {"action", *required, *OPTIONAL_STEP_KEYS.get(action, ()), *ANNOTATION_KEYS}
    for key in raw:
        if key not in allowed:
            raise InputError(
                f"{action.value} takes no key {key!r} (it takes {', '.join(required)})",
                source,
                where,
            )
    for key in required:
        if key not in raw:
            raise InputError(f"{action.value} needs key {key!r}", source, where)
    _check_annotations(raw, source, where)
    part = raw.get("part")
    if action is Action.PICK_PLACE:
        if part not in vocab.parts:
            raise InputError(
                f"unknown part {part!r} (parts are {vocab.parts_text()}{vocab.where()})",
                source,
                where,
            )
        if raw.get("from", "stock") != "stock":
            raise InputError(
                f"pick_place takes parts from 'stock', not {raw['from']!r}", source, where
            )
    for key in ("from", "to", "at"):
        if key in raw and key in required and raw[key] not in vocab.cells:
            raise InputError(
                f"unknown cell {raw[key]!r} for {key!r} (cells are "
                f"{vocab.cells_text()}{vocab.where()})",
                source,
                where,
            )
    return Step(
        action=action,
        part=part if action is Action.PICK_PLACE else None,
        source=raw.get("at") if action is Action.SWITCH else raw.get("from", "stock"),
        target=raw.get("at") if action is Action.SWITCH else raw.get("to"),
        line=_line(node),
    )


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value


def _check_annotations(raw: Mapping, source: str, where: str) -> None:
    span = raw.get("span")
    if "span" in raw and not (
        isinstance(span, list)
        and len(span) == 2
        and all(_number(v) for v in span)
        and span[0] <= span[1]
    ):
        raise InputError("'span' must be [start, end] in seconds, start <= end", source, where)
    confidence = raw.get("confidence")
    if "confidence" in raw and not (_number(confidence) and 0 <= confidence <= 1):
        raise InputError("'confidence' must be a number in [0, 1]", source, where)


def parse_demonstration(
    data: Any,
    source: str = "<string>",
    node: yaml.Node | None = None,
    vocab: Vocabulary = PAPER,
) -> Demonstration:
    """A demonstration from parsed YAML, checked against the names of ``vocab``'s workcell."""
    data = _require_mapping(data, source, "'task', 'goal' and 'steps'")
    unknown = sorted(set(data) - {"task", "goal", "steps"})
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r}", source, _at(_child(node, unknown[0])))
    task = _task_name(data, source, node)
    if "goal" not in data:
        raise InputError("missing key 'goal'", source)
    goal = parse_goal(data["goal"], source, _child(node, "goal"), vocab)
    steps_node = _child(node, "steps")
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise InputError(
            "missing key 'steps' (a non-empty list of manipulations)", source, _at(steps_node)
        )
    if len(raw_steps) > MAX_DEMO_STEPS:
        raise InputError(
            f"{len(raw_steps)} steps; a demonstration has at most {MAX_DEMO_STEPS}",
            source,
            _at(steps_node),
        )
    item_nodes = steps_node.value if isinstance(steps_node, yaml.SequenceNode) else []
    steps = tuple(
        _parse_step(raw, i + 1, source, item_nodes[i] if i < len(item_nodes) else None, vocab)
        for i, raw in enumerate(raw_steps)
    )
    _check_heights(steps, source, vocab)
    name = Path(source).stem if source != "<string>" else task
    return Demonstration(task, goal, steps, source, name)


def _check_heights(steps: tuple[Step, ...], source: str, vocab: Vocabulary) -> None:
    """No step of a demonstration file stacks higher than the workcell allows (counting
    parts only: an impossible step is :func:`replay`'s to report)."""
    heights: dict[str, int] = {}
    for index, step in enumerate(steps, start=1):
        if step.action is Action.SWITCH:
            continue
        if step.action is Action.PICK_PLACE:
            moved = 1
        else:
            below = heights.get(step.source, 0)
            moved = below if step.action is Action.MOVE else min(below, 1)
            heights[step.source] = below - moved
        heights[step.target] = heights.get(step.target, 0) + moved
        if heights[step.target] > vocab.max_height:
            where = f"line {step.line}, step {index}" if step.line else f"step {index}"
            raise InputError(
                f"{step.action.value}: {step.target} would hold {heights[step.target]} parts; "
                f"{_height_rule(vocab)}",
                source,
                where,
            )


def load_demonstration(path: str | os.PathLike[str], vocab: Vocabulary = PAPER) -> Demonstration:
    data, node, source = (*read_yaml(path), str(path))
    return parse_demonstration(data, source, node, vocab)


def demonstration_from_yaml(
    text: str, source: str = "<string>", vocab: Vocabulary = PAPER
) -> Demonstration:
    data, node = parse_yaml(text, source)
    return parse_demonstration(data, source, node, vocab)


# -- automatic subgraph creation -------------------------------------------------------------


def replay(demo: Demonstration) -> list[tuple[FunctionalUnit, Observation]]:
    """Replay ``demo`` from the empty grid: one functional unit per step, with its observation.

    Raises :class:`InputError` for a step that is impossible where it happens, and for a
    demonstration that does not end in its own goal state.
    """
    grid: dict[str, tuple[str, ...]] = {}
    result = []
    for index, step in enumerate(demo.steps, start=1):
        where = f"line {step.line}, step {index}" if step.line else f"step {index}"
        before = AssemblyState.from_mapping(grid)
        try:
            unit, grid = observe_step(
                grid, step.action, part=step.part, source=step.source, target=step.target
            )
        except StepImpossible as exc:
            raise InputError(f"{step.action.value}: {exc}", demo.source, where) from None
        after = AssemblyState.from_mapping(grid)
        result.append((unit, Observation(demo.name, index, before, after)))
    final = AssemblyState.from_mapping(grid)
    if final != demo.goal:
        raise InputError(
            f"the demonstration ends in [{final.label}], not in its goal [{demo.goal.label}]",
            demo.source,
            f"step {len(demo.steps)}",
        )
    return result


def subgraph(demo: Demonstration) -> Foon:
    """The FOON subgraph of one demonstration (units in step order, with provenance)."""
    units: dict[FunctionalUnit, set[Observation]] = {}
    for unit, obs in replay(demo):
        units.setdefault(unit, set()).add(obs)
    return Foon(units)


def demonstrated_process(demo: Demonstration) -> list[FunctionalUnit]:
    """The demonstration's own assembly process (a unit repeated in it appears twice)."""
    return [unit for unit, _ in replay(demo)]

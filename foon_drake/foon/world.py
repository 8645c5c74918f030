"""The world state (the grid) and the two ways to change it.

* :func:`observe_step` turns one observed manipulation into the functional unit it is
  (automatic subgraph creation, paper section III.A);
* :func:`apply_unit` executes a functional unit on a grid, or says it cannot run there.

Both agree by construction: replaying a demonstration's units with :func:`apply_unit` gives
the same grids as observing it. Parts never go back to the stock, so the number of parts in
the grid only grows - a fact retrieval uses for pruning.
"""

from __future__ import annotations

from collections.abc import Mapping

from foon_drake.foon.model import (
    STOCK,
    Action,
    Component,
    FunctionalUnit,
    Motion,
    ObjectState,
)

Grid = Mapping[str, Component]  # cell -> component (bottom to top); empty cells absent


class StepImpossible(ValueError):
    """A step that cannot happen in the current world state (message says why)."""


def observe_step(
    grid: Grid,
    action: Action,
    *,
    part: str | None = None,
    source: str | None = None,
    target: str | None = None,
) -> tuple[FunctionalUnit, dict[str, Component]]:
    """Return the unit of one observed manipulation and the grid after it.

    ``pick_place`` takes ``part`` and ``target``; ``move``/``move_top`` take ``source`` and
    ``target``; ``switch`` takes ``source`` (the cell). Raises :class:`StepImpossible`.
    """
    after = dict(grid)
    if action is Action.PICK_PLACE:
        assert part is not None and target is not None
        under = grid.get(target, ())
        moved: Component = (part,)
        inputs = {ObjectState(moved, STOCK)}
        if under:
            inputs.add(ObjectState(under, target))
        after[target] = (*under, part)
        motion = Motion(action, moved, STOCK, target, under)
        outputs = {ObjectState(after[target], target)}
    elif action in (Action.MOVE, Action.MOVE_TOP):
        assert source is not None and target is not None
        if source == target:
            raise StepImpossible(f"'from' and 'to' are the same cell {source}")
        stack = grid.get(source, ())
        if not stack:
            raise StepImpossible(f"cell {source} is empty, nothing to move")
        if action is Action.MOVE_TOP and len(stack) == 1:
            # Grasping the top of a one-part stack is grasping the whole component.
            action = Action.MOVE
        moved = stack if action is Action.MOVE else stack[-1:]
        rest = stack[: len(stack) - len(moved)]
        under = grid.get(target, ())
        inputs = {ObjectState(stack, source)}
        if under:
            inputs.add(ObjectState(under, target))
        if rest:
            after[source] = rest
        else:
            after.pop(source, None)
        after[target] = (*under, *moved)
        motion = Motion(action, moved, source, target, under)
        outputs = {ObjectState(after[target], target)}
        if rest:
            outputs.add(ObjectState(rest, source))
    elif action is Action.SWITCH:
        assert source is not None
        stack = grid.get(source, ())
        if len(stack) < 2:
            what = "is empty" if not stack else f"holds only {stack[0]}"
            raise StepImpossible(f"cannot switch at {source}: the cell {what}, two parts needed")
        swapped = (*stack[:-2], stack[-1], stack[-2])
        after[source] = swapped
        motion = Motion(action, stack[-2:], source, source, stack[:-2])
        inputs = {ObjectState(stack, source)}
        outputs = {ObjectState(swapped, source)}
    else:  # pragma: no cover - Action is a closed enum
        raise StepImpossible(f"unknown action {action!r}")
    return FunctionalUnit(frozenset(inputs), motion, frozenset(outputs)), after


def apply_unit(grid: Grid, unit: FunctionalUnit) -> dict[str, Component] | None:
    """Execute ``unit`` on ``grid``; ``None`` when an input is missing or a target is taken.

    Each cell a unit touches must hold exactly the unit's input component there (or be empty
    when the unit has no input there); afterwards it holds the output component (or is empty).
    Stock inputs are always available here (stock counts are the workcell's business).
    """
    touched: dict[str, Component] = {}
    for node in unit.inputs:
        if node.location == STOCK:
            continue
        if grid.get(node.location) != node.component:
            return None
        touched[node.location] = ()
    for node in unit.outputs:
        if node.location not in touched and node.location in grid:
            return None
        touched[node.location] = node.component
    after = dict(grid)
    for cell, comp in touched.items():
        if comp:
            after[cell] = comp
        else:
            after.pop(cell, None)
    return after


def rebuild_unit(unit: FunctionalUnit) -> FunctionalUnit | None:
    """Observe ``unit``'s motion on a grid holding exactly its inputs; ``None`` if impossible.

    A unit read from a file is consistent iff this gives the same unit back.
    """
    grid = {n.location: n.component for n in unit.grid_inputs}
    m = unit.motion
    try:
        if m.action is Action.PICK_PLACE:
            if len(m.parts) != 1 or m.source != STOCK:
                return None
            rebuilt, _ = observe_step(grid, m.action, part=m.parts[0], target=m.target)
        else:
            rebuilt, _ = observe_step(grid, m.action, source=m.source, target=m.target)
    except (StepImpossible, AssertionError):
        return None
    return rebuilt


def is_consistent(unit: FunctionalUnit) -> bool:
    """``rebuild_unit(unit) == unit``, without building a unit (loading checks every unit).

    The same rules as :func:`observe_step`, on plain tuples; a property test checks that both
    agree on consistent and on corrupted units.
    """
    m = unit.motion
    grid: dict[str, Component] = {}
    stock: list[Component] = []
    for node in unit.inputs:
        if node.location == STOCK:
            stock.append(node.component)
        elif node.location in grid or not node.component:
            return False  # two inputs in one cell, or an empty one: no grid holds that
        else:
            grid[node.location] = node.component
    source, target = m.source, m.target
    if m.action is Action.PICK_PLACE:
        if len(m.parts) != 1 or source != STOCK or stock != [m.parts] or set(grid) - {target}:
            return False
        under = grid.get(target, ())
        expected = (m.parts, STOCK, target, under)
        outputs = {(under + m.parts, target)}
    elif m.action in (Action.MOVE, Action.MOVE_TOP):
        stack = grid.get(source, ())
        if source == target or not stack or stock or set(grid) - {source, target}:
            return False
        if m.action is Action.MOVE_TOP and len(stack) == 1:
            return False  # observed as a move of the whole component
        moved = stack if m.action is Action.MOVE else stack[-1:]
        rest = stack[: len(stack) - len(moved)]
        under = grid.get(target, ())
        expected = (moved, source, target, under)
        outputs = {(under + moved, target)}
        if rest:
            outputs.add((rest, source))
    elif m.action is Action.SWITCH:
        stack = grid.get(source, ())
        if len(stack) < 2 or stock or len(grid) != 1:
            return False
        expected = (stack[-2:], source, source, stack[:-2])
        outputs = {((*stack[:-2], stack[-1], stack[-2]), source)}
    else:  # pragma: no cover - Action is a closed enum
        return False
    return (m.parts, m.source, m.target, m.onto) == expected and outputs == {
        (n.component, n.location) for n in unit.outputs
    }

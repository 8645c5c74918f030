"""Hypothesis strategies: random valid demonstrations and the FOONs merged from them.

Every generated step is possible where it happens (pick_place: any part onto any cell;
move/move_top: from an occupied cell to another cell; switch: at a cell holding 2+ parts),
and the goal is the final grid, so :func:`foon_drake.foon.demo.replay` always accepts them.
"""

from __future__ import annotations

from hypothesis import strategies as st

from foon_drake.foon.demo import Demonstration, Step, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import CELLS, PARTS, Action, AssemblyState

TASKS = ("stacking", "shape")


@st.composite
def demonstrations(
    draw: st.DrawFn,
    max_steps: int = 8,
    names: st.SearchStrategy[str] | None = None,
) -> Demonstration:
    """A random demonstration of 1..``max_steps`` steps, replayable from the empty grid."""
    count = draw(st.integers(1, max_steps))
    grid: dict[str, tuple[str, ...]] = {}
    steps: list[Step] = []
    for _ in range(count):
        options = [Action.PICK_PLACE]
        if grid:
            options += [Action.MOVE, Action.MOVE_TOP]
        if any(len(stack) >= 2 for stack in grid.values()):
            options.append(Action.SWITCH)
        action = draw(st.sampled_from(options))
        if action is Action.PICK_PLACE:
            part, cell = draw(st.sampled_from(PARTS)), draw(st.sampled_from(CELLS))
            steps.append(Step(action, part=part, source="stock", target=cell))
            grid[cell] = (*grid.get(cell, ()), part)
        elif action is Action.SWITCH:
            cell = draw(st.sampled_from(sorted(c for c, s in grid.items() if len(s) >= 2)))
            steps.append(Step(action, source=cell, target=cell))
            stack = grid[cell]
            grid[cell] = (*stack[:-2], stack[-1], stack[-2])
        else:
            source = draw(st.sampled_from(sorted(grid)))
            target = draw(st.sampled_from([c for c in CELLS if c != source]))
            steps.append(Step(action, source=source, target=target))
            stack = grid.pop(source)
            moved = stack if action is Action.MOVE or len(stack) == 1 else stack[-1:]
            if len(moved) < len(stack):
                grid[source] = stack[: len(stack) - len(moved)]
            grid[target] = (*grid.get(target, ()), *moved)
    task = draw(st.sampled_from(TASKS))
    name = draw(names) if names is not None else f"{task}_{draw(st.integers(1, 9))}"
    return Demonstration(task, AssemblyState.from_mapping(grid), tuple(steps), name=name)


@st.composite
def foons(draw: st.DrawFn, max_demos: int = 4, max_steps: int = 8, min_demos: int = 1) -> Foon:
    """The merge of the subgraphs of ``min_demos``..``max_demos`` random demonstrations."""
    demos = draw(st.lists(demonstrations(max_steps), min_size=min_demos, max_size=max_demos))
    return merge(*(subgraph(d) for d in demos))

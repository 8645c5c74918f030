"""Random demonstrations a human could do in a workcell (tests and benchmarks draw their
recordings from them: docs/benchmarks.md, "Segmentation")."""

from __future__ import annotations

import random

from foon_drake.foon.demo import Demonstration, Step
from foon_drake.foon.model import STOCK, Action, AssemblyState
from foon_drake.workcell.layout import MAX_LEVEL, Workcell


def random_recordable_demonstration(
    rng: random.Random, steps: int, layout: Workcell, name: str = "random"
) -> Demonstration:
    """Random possible manipulations a human could do in this workcell (stock counts, stack
    heights of at most ``MAX_LEVEL``); the goal is where they end. All four actions occur."""
    stock: dict[str, int] = {}
    for slot in layout.stock:
        stock[slot.part] = stock.get(slot.part, 0) + 1
    grid: dict[str, list[str]] = {}
    out: list[Step] = []
    cells = tuple(c.name for c in layout.grid.cells)
    for _ in range(steps):
        options: list[tuple[Action, str, str, str]] = []
        for part, left in sorted(stock.items()):
            if left:
                options += [
                    (Action.PICK_PLACE, part, STOCK, c)
                    for c in cells
                    if len(grid.get(c, [])) < MAX_LEVEL
                ]
        moves, tops, switches = [], [], []
        for src, stack in sorted(grid.items()):
            for dst in cells:
                if dst == src:
                    continue
                height = len(grid.get(dst, []))
                if height + len(stack) <= MAX_LEVEL:
                    moves.append((Action.MOVE, "", src, dst))
                if len(stack) >= 2 and height < MAX_LEVEL:
                    tops.append((Action.MOVE_TOP, "", src, dst))
            if len(stack) >= 2:
                switches.append((Action.SWITCH, "", src, src))
        kinds = [k for k in (options, moves, tops, switches) if k]
        weights = [3 if k is options else 1 for k in kinds]
        action, part, src, dst = rng.choice(rng.choices(kinds, weights)[0])
        if action is Action.PICK_PLACE:
            stock[part] -= 1
            grid.setdefault(dst, []).append(part)
            out.append(Step(action, part=part, source=STOCK, target=dst))
        elif action is Action.SWITCH:
            s = grid[src]
            s[-2:] = [s[-1], s[-2]]
            out.append(Step(action, source=src, target=src))
        else:
            stack = grid[src]
            k = 1 if action is Action.MOVE_TOP else len(stack)
            moved = stack[len(stack) - k :]
            del stack[len(stack) - k :]
            if not stack:
                grid.pop(src)
            grid.setdefault(dst, []).extend(moved)
            out.append(Step(action, source=src, target=dst))
    goal = AssemblyState.from_mapping({c: tuple(s) for c, s in grid.items()})
    return Demonstration("random", goal, tuple(out), f"<{name}>", name)

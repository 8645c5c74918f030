"""Synthetic non-expert demonstrations, for property tests and benchmarks.

A synthetic demonstrator builds a goal the way the paper's non-experts did: sometimes at the
right cell, sometimes elsewhere and then moved; sometimes with two parts in the wrong order
fixed by a switch; sometimes in two halves joined by moving one onto the other; sometimes with
a part put down at a wrong cell first. Everything is driven by a ``random.Random`` so a seed
gives the same demonstration.
"""

from __future__ import annotations

import random
from collections.abc import Iterator

from foon_drake.foon.demo import Demonstration, Step
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import CELLS, PARTS, Action, AssemblyState, Component


def random_goal(
    rng: random.Random,
    max_stacks: int = 3,
    max_height: int = 3,
    max_parts: int = 5,
    parts: tuple[str, ...] = PARTS,
    cells: tuple[str, ...] = CELLS,
) -> AssemblyState:
    """A random goal: 1..max_stacks stacks of 1..max_height parts, at most max_parts parts,
    on ``cells`` (a workcell's, default the paper's)."""
    stacks = rng.randint(1, max_stacks)
    cells = rng.sample(cells, stacks)
    grid: dict[str, Component] = {}
    left = max_parts
    for i, cell in enumerate(cells):
        room = left - (stacks - i - 1)
        height = rng.randint(1, max(1, min(max_height, room)))
        grid[cell] = tuple(rng.choice(parts) for _ in range(height))
        left -= height
    return AssemblyState.from_mapping(grid)


class _Builder:
    def __init__(self, rng: random.Random, goal: AssemblyState, sloppiness: float):
        self.rng = rng
        self.goal = goal.as_dict()
        self.grid: dict[str, Component] = {}
        self.steps: list[Step] = []
        self.sloppiness = sloppiness

    def spare_cell(self, avoid: set[str]) -> str | None:
        free = [c for c in CELLS if c not in self.grid and c not in self.goal and c not in avoid]
        return self.rng.choice(free) if free else None

    def pick(self, part: str, cell: str) -> None:
        self.steps.append(Step(Action.PICK_PLACE, part=part, source="stock", target=cell))
        self.grid[cell] = (*self.grid.get(cell, ()), part)

    def move(self, source: str, target: str, top_only: bool = False) -> None:
        stack = self.grid.pop(source)
        moved = stack[-1:] if top_only and len(stack) > 1 else stack
        rest = stack[: len(stack) - len(moved)]
        if rest:
            self.grid[source] = rest
        action = Action.MOVE_TOP if top_only and len(stack) > 1 else Action.MOVE
        self.steps.append(Step(action, source=source, target=target))
        self.grid[target] = (*self.grid.get(target, ()), *moved)

    def switch(self, cell: str) -> None:
        s = self.grid[cell]
        self.grid[cell] = (*s[:-2], s[-1], s[-2])
        self.steps.append(Step(Action.SWITCH, source=cell, target=cell))

    def add_part(self, part: str, cell: str) -> None:
        """Put ``part`` on ``cell``, maybe via a detour through a wrong cell."""
        spare = self.spare_cell({cell})
        if spare is not None and self.rng.random() < self.sloppiness * 0.4:
            self.pick(part, spare)
            self.move(spare, cell)
        else:
            self.pick(part, cell)

    def build(self, parts: Component, cell: str) -> None:
        """Build ``parts`` (bottom to top) at the empty ``cell``."""
        rng = self.rng
        i = 0
        while i < len(parts):
            left = len(parts) - i
            roll = rng.random()
            if left >= 2 and roll < self.sloppiness * 0.3:
                # wrong order, then a dual-arm switch
                self.add_part(parts[i + 1], cell)
                self.add_part(parts[i], cell)
                self.switch(cell)
                i += 2
                continue
            if left >= 2 and roll < self.sloppiness * 0.6:
                spare = self.spare_cell({cell})
                if spare is not None:
                    # the upper part built elsewhere, then moved onto this one
                    cut = rng.randint(i + 1, len(parts) - 1)
                    for part in parts[i:cut]:
                        self.add_part(part, cell)
                    for part in parts[cut:]:
                        self.add_part(part, spare)
                    self.move(spare, cell)
                    return
            self.add_part(parts[i], cell)
            i += 1

    def run(self) -> list[Step]:
        order = list(self.goal.items())
        self.rng.shuffle(order)
        for cell, parts in order:
            site = cell
            if self.rng.random() < self.sloppiness * 0.5:
                site = self.spare_cell({cell}) or cell
            self.build(parts, site)
            if site != cell:
                self.move(site, cell)
        return self.steps


def random_demonstration(
    rng: random.Random, goal: AssemblyState, name: str = "synthetic", sloppiness: float = 0.6
) -> Demonstration:
    """A non-expert demonstration that ends in ``goal`` (``sloppiness`` in [0, 1])."""
    steps = _Builder(rng, goal, sloppiness).run()
    return Demonstration("synthetic", goal, tuple(steps), f"<{name}>", name)


def random_demonstrations(
    rng: random.Random, goals: list[AssemblyState], count: int, sloppiness: float = 0.6
) -> Iterator[Demonstration]:
    for i in range(count):
        yield random_demonstration(rng, goals[i % len(goals)], f"synthetic_{i}", sloppiness)


def synthetic_foon(
    seed: int, demos: int, goals: int = 4, **goal_options
) -> tuple[Foon, list[AssemblyState]]:
    """A universal FOON merged from ``demos`` synthetic demonstrations over ``goals`` goals."""
    from foon_drake.foon.demo import subgraph

    rng = random.Random(seed)
    targets = [random_goal(rng, **goal_options) for _ in range(goals)]
    foon = merge(*(subgraph(d) for d in random_demonstrations(rng, targets, demos)))
    return foon, targets


def random_walk_demonstration(
    rng: random.Random,
    steps: int,
    name: str = "walk",
    parts: tuple[str, ...] = PARTS,
    cells: tuple[str, ...] = CELLS,
) -> Demonstration:
    """Random possible manipulations from the empty grid; the goal is wherever it ends.

    Not goal-directed: these make large, varied FOONs for the merge benchmark and noise for
    retrieval tests.
    """
    grid: dict[str, Component] = {}
    out: list[Step] = []
    for _ in range(steps):
        options = [Action.PICK_PLACE] * 3
        if grid:
            options += [Action.MOVE, Action.MOVE_TOP]
        tall = sorted(c for c, s in grid.items() if len(s) >= 2)
        if tall:
            options.append(Action.SWITCH)
        action = rng.choice(options)
        if action is Action.PICK_PLACE:
            part, cell = rng.choice(parts), rng.choice(cells)
            out.append(Step(action, part=part, source="stock", target=cell))
            grid[cell] = (*grid.get(cell, ()), part)
        elif action is Action.SWITCH:
            cell = rng.choice(tall)
            s = grid[cell]
            grid[cell] = (*s[:-2], s[-1], s[-2])
            out.append(Step(action, source=cell, target=cell))
        else:
            source = rng.choice(sorted(grid))
            target = rng.choice([c for c in cells if c != source])
            stack = grid.pop(source)
            top_only = action is Action.MOVE_TOP and len(stack) > 1
            moved = stack[-1:] if top_only else stack
            if top_only:
                grid[source] = stack[:-1]
            grid[target] = (*grid.get(target, ()), *moved)
            out.append(
                Step(Action.MOVE_TOP if top_only else Action.MOVE, source=source, target=target)
            )
    return Demonstration("walk", AssemblyState.from_mapping(grid), tuple(out), f"<{name}>", name)

"""Test oracles for retrieval: searches that are slow but obviously exact.

``uniform_cost`` is Dijkstra over world states with every unit of the FOON and no heuristic
or relevance pruning; the only bound is the one fact that makes the space finite: parts
never leave the grid, so a grid holding more of a part type than the goal is dead.
``brute_force`` enumerates every sequence of units up to a length.
"""

from __future__ import annotations

import heapq
import math
from collections import Counter

from foon_drake.foon.world import apply_unit


def _within(grid, budget) -> bool:
    counts = Counter(p for comp in grid.values() for p in comp)
    return all(budget.get(p, 0) >= n for p, n in counts.items())


def uniform_cost(foon, goal, weights) -> float | None:
    """The best integrated weight of any process reaching exactly ``goal`` (None: none)."""
    budget = goal.part_counts()
    target = dict(goal.cells)
    units = list(foon)
    cost = {u: weights.of(u).cost for u in units}
    start = ()
    best = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        g, key = heapq.heappop(heap)
        if g > best[key]:
            continue
        grid = dict(key)
        if grid == target:
            return math.exp(-g)
        for unit in units:
            after = apply_unit(grid, unit)
            if after is None or not _within(after, budget):
                continue
            new_key = tuple(sorted(after.items()))
            new_g = g + cost[unit]
            if new_g < best.get(new_key, math.inf):
                best[new_key] = new_g
                heapq.heappush(heap, (new_g, new_key))
    return None


def brute_force(foon, goal, weights, max_length: int) -> float | None:
    """Every sequence of up to ``max_length`` units, by depth-first search."""
    target = dict(goal.cells)
    budget = goal.part_counts()
    units = list(foon)
    best: float | None = None

    def walk(grid, weight, depth):
        nonlocal best
        if grid == target:
            best = weight if best is None else max(best, weight)
        if depth == max_length:
            return
        for unit in units:
            after = apply_unit(grid, unit)
            if after is not None and _within(after, budget):
                walk(after, weight * weights.of(unit).weight, depth + 1)

    walk({}, 1.0, 0)
    return best

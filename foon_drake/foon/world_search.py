"""The exact method's search problem (foon_drake.foon.retrieval, "exact"): the units that
can be part of a process for the goal (:func:`relevant_units`), compiled into operations on
world states (the grid as one component per cell), with the relaxed heuristic and the quick
bound the A* search uses (:class:`SearchProblem`; the module docstring of
foon_drake.foon.retrieval says why both are admissible).
"""

from __future__ import annotations

import heapq
import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import CELLS, AssemblyState, Component, FunctionalUnit, ObjectState
from foon_drake.foon.process import goal_nodes
from foon_drake.foon.weights import WeightTable

COST_SCALE = 1e9  # integer cost units per unit of -log W


def cell_index(cell: str) -> int:
    """``G5`` -> 4: a grid state's index of a cell (cells are G1 .. Gn, docs/workcell.md)."""
    return int(cell[1:]) - 1


def cell_name(index: int) -> str:
    return f"G{index + 1}"


def relevant_units(foon: Foon, goal: AssemblyState) -> list[FunctionalUnit]:
    """Units that can appear in a process ending in exactly ``goal`` (backward closure of
    the goal nodes, without units whose outputs hold more parts than the goal)."""
    budget = goal.part_counts()
    fits: dict[ObjectState, bool] = {}  # node -> its component fits the budget

    def fits_budget(node: ObjectState) -> bool:
        ok = fits.get(node)
        if ok is None:
            comp = node.component
            ok = fits[node] = all(comp.count(p) <= budget.get(p, 0) for p in set(comp))
        return ok

    seen_nodes = set(goal_nodes(goal))
    queue = list(seen_nodes)
    units: set[FunctionalUnit] = set()
    producers = foon.producers
    while queue:
        node = queue.pop()
        for unit in producers.get(node, ()):
            if unit in units or not all(map(fits_budget, unit.outputs)):
                continue
            units.add(unit)
            for needed in unit.inputs:
                if needed not in seen_nodes and not needed.in_stock:
                    seen_nodes.add(needed)
                    queue.append(needed)
    return sorted(units, key=_unit_key)


_unit_key = FunctionalUnit.key.fget  # sort by the key itself: no Python-level comparisons


# -- the compiled problem --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CompiledUnit:
    """A relevant unit compiled for the search."""

    rank: int
    unit: FunctionalUnit
    cost: int
    needs: tuple[tuple[int, Component], ...]  # cell -> component it must hold
    empties: tuple[int, ...]  # cells that must be empty
    writes: tuple[tuple[int, Component], ...]  # cell -> component afterwards (() = empty)
    adds: str | None  # part type taken from the stock, if any
    in_ids: tuple[int, ...]  # relaxed-graph node ids of the grid inputs
    out_ids: tuple[int, ...]


def compile_unit(unit: FunctionalUnit, rank: int, cost: int, node_id: dict) -> CompiledUnit:
    needs = tuple(sorted((cell_index(n.location), n.component) for n in unit.grid_inputs))
    need_cells = {c for c, _ in needs}
    writes = {c: () for c in need_cells}
    for n in unit.outputs:
        writes[cell_index(n.location)] = n.component
    empties = tuple(sorted(c for c in writes if c not in need_cells))
    stock = [n.component[0] for n in unit.inputs if n.in_stock]
    return CompiledUnit(
        rank,
        unit,
        cost,
        needs,
        empties,
        tuple(sorted(writes.items())),
        stock[0] if stock else None,
        tuple(node_id[n] for n in unit.grid_inputs),
        tuple(node_id[n] for n in sorted(unit.outputs)),
    )


class SearchProblem:
    """Everything the A* search needs, built once per (FOON, goal, weights)."""

    def __init__(self, foon: Foon, goal: AssemblyState, weights: WeightTable):
        self.goal = goal
        self.budget = Counter(goal.part_counts())
        units = relevant_units(foon, goal)
        # a state holds every cell the units or the goal name (at least the paper's nine)
        used = [cell_index(c) + 1 for c, _ in goal.cells]
        used += [
            cell_index(n.location) + 1
            for u in units
            for n in (*u.grid_inputs, *u.outputs)
            if not n.in_stock
        ]
        self.width = max([len(CELLS), *used])
        self.empty: tuple[Component, ...] = ((),) * self.width
        self.cell_names = tuple(cell_name(i) for i in range(self.width))  # per state: a lookup
        self.goal_state = state_of(goal, self.width)
        nodes = sorted(
            {n for u in units for n in (*u.grid_inputs, *u.outputs)} | set(goal_nodes(goal))
        )
        self.node_id = {n: i for i, n in enumerate(nodes)}
        self.nodes = nodes
        self.goal_ids = tuple(self.node_id[n] for n in sorted(goal_nodes(goal)))
        self.ops = [
            compile_unit(u, rank, round(weights.of(u).cost * COST_SCALE), self.node_id)
            for rank, u in enumerate(units)
        ]
        self.consumers: list[list[CompiledUnit]] = [[] for _ in nodes]
        for op in self.ops:
            for i in set(op.in_ids):
                self.consumers[i].append(op)
        # the consumers as plain tuples for _relax: (cost, input, second input, outputs, k);
        # units have one or two grid inputs, a missing second one is the always-0 last entry
        none = len(nodes)
        self.edges = [
            tuple(
                (
                    op.cost,
                    op.in_ids[0],
                    op.in_ids[1] if len(op.in_ids) > 1 else none,
                    op.out_ids,
                    len(op.out_ids),
                )
                for op in ops
            )
            for ops in self.consumers
        ]
        assert all(len(op.in_ids) <= 2 for op in self.ops)
        # successors: ops keyed by their first needed (cell, component), or by target cell
        self.by_need: dict[tuple[int, Component], list[CompiledUnit]] = {}
        self.by_empty_cell: dict[int, list[CompiledUnit]] = {}
        for op in self.ops:
            if op.needs:
                self.by_need.setdefault(op.needs[0], []).append(op)
            else:
                self.by_empty_cell.setdefault(op.empties[0], []).append(op)
        self.base = self._relax(())
        self.h_cache: dict[tuple, float] = {}
        self.cheapest_share = [math.inf] * len(nodes)
        for op in self.ops:
            share = op.cost / len(op.out_ids)
            for o in op.out_ids:
                self.cheapest_share[o] = min(self.cheapest_share[o], share)

    # relaxed costs ------------------------------------------------------------------------
    def _relax(self, present: Iterable[int], base: list[float] | None = None) -> list[float]:
        """Knuth-style label correction; ``present`` nodes cost 0. Starts from ``base`` (the
        nothing-present table) or from scratch, and returns the full value table (one extra
        last entry, always 0, stands for "no second input")."""
        inf = math.inf
        edges = self.edges
        push, pop = heapq.heappush, heapq.heappop
        if base is None:
            val = [inf] * len(self.nodes) + [0.0]
            heap: list[tuple[float, int]] = []
            seeds = [op for op in self.ops if not op.in_ids]
        else:
            val = base.copy()
            heap = []
            seeds = []
        for i in present:
            if val[i] > 0.0:
                val[i] = 0.0
                heap.append((0.0, i))
        for op in seeds:
            candidate = op.cost / len(op.out_ids)
            for o in op.out_ids:
                if candidate < val[o]:
                    val[o] = candidate
                    heap.append((candidate, o))
        heapq.heapify(heap)
        while heap:
            v, i = pop(heap)
            if v > val[i]:
                continue
            for cost, a, b, outs, k in edges[i]:
                total = cost + val[a] + val[b]
                if total == inf:
                    continue
                candidate = total / k
                for o in outs:
                    # a decrease below 1e-3 cost units is noise; heuristic() keeps a margin
                    if candidate < val[o] - 1e-3:
                        val[o] = candidate
                        push(heap, (candidate, o))
        return val

    def _present(self, state: tuple[Component, ...]) -> list[int] | None:
        """The relevant nodes standing in ``state``; None for a dead state (a component
        nothing relevant consumes, or a leftover that can never be removed)."""
        present = []
        for cell, comp in enumerate(state):
            if comp:
                node = self.node_id.get(ObjectState(comp, self.cell_names[cell]))
                if node is None or (node not in self.goal_ids and not self.consumers[node]):
                    return None
                present.append(node)
        return present

    def quick_bound(self, state: tuple[Component, ...]) -> float:
        """A cheap admissible bound (math.inf for a dead state): every missing goal node
        needs at least its cheapest producer's share of cost, whatever the grid holds."""
        present = self._present(state)
        if present is None:
            return math.inf
        total = 0.0
        for g in self.goal_ids:
            if g not in present:
                total += self.cheapest_share[g]
        return total if total == math.inf else max(0.0, math.floor(total - 1.0))

    def heuristic(self, state: tuple[Component, ...]) -> float:
        """Admissible lower bound on the remaining cost (math.inf for a dead state)."""
        cached = self.h_cache.get(state)
        if cached is not None:
            return cached
        present = self._present(state)
        if present is None:
            return math.inf
        val = self._relax(present, self.base)
        total = 0.0
        for g in self.goal_ids:
            if g not in present:
                total += val[g]
        h = total if total == math.inf else max(0.0, math.floor(total - 1.0))  # float margin
        self.h_cache[state] = h
        return h

    # transitions --------------------------------------------------------------------------
    def successors(self, state: tuple[Component, ...]) -> Iterator[tuple[CompiledUnit, tuple]]:
        candidates: list[CompiledUnit] = []
        for cell, comp in enumerate(state):
            if comp:
                candidates.extend(self.by_need.get((cell, comp), ()))
            else:
                candidates.extend(self.by_empty_cell.get(cell, ()))
        for op in candidates:
            if any(state[c] != comp for c, comp in op.needs):
                continue
            if any(state[c] for c in op.empties):
                continue
            if (
                op.adds is not None
                and sum(comp.count(op.adds) for comp in state) >= self.budget[op.adds]
            ):
                continue
            new = list(state)
            for c, comp in op.writes:
                new[c] = comp
            yield op, tuple(new)


def state_of(grid: AssemblyState, width: int = len(CELLS)) -> tuple[Component, ...]:
    """A grid as the search's state: one component per cell, ``()`` for an empty one."""
    state: list[Component] = [()] * width
    for cell, comp in grid.cells:
        state[cell_index(cell)] = comp
    return tuple(state)


# -- exact retrieval -------------------------------------------------------------------------

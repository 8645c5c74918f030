"""Optimal task-tree retrieval (paper section IV): the best assembly process for a goal.

Two methods, same answer on the paper's experiment:

``exact`` (default)
    A* over world states (the grid), exact and fast. Costs are ``-log W_FU``, so the most
    weighted process (eq. 2-3) is the cheapest path from the empty grid to exactly the goal
    grid. Exactness rests on these facts, each checked by property tests:

    1. *Relevance.* Every execution of a process that ends in exactly the goal grid outputs a
       goal node or a node a later execution consumes (a unit never re-emits its input, and
       nothing leaves the grid). So only units in the backward closure of the goal nodes can
       appear. Units that put more of a part type in the grid than the goal holds are dead
       too: parts never go back to the stock.
    2. *Admissible heuristic.* ``h(W)`` is a relaxed cost: grid nodes present in ``W`` and
       stock nodes are free (and reusable), every other node costs the cheapest
       ``(c(u) + sum of its inputs' costs) / k(u)`` over its producers ``u`` with ``k(u)``
       outputs (Knuth's generalised Dijkstra with the unit cost split over its outputs).
       Each real execution's cost flows to its outputs, each output instance is consumed at
       most once, so the sum over the goal nodes never exceeds the real remaining cost.
       The heuristic is computed incrementally from a precomputed "nothing present" table:
       only nodes downstream of what ``W`` holds are revisited.
    3. *A\\* with re-opening* on lexicographic keys (cost, executions, unit ranks): the
       first goal popped is optimal, ties go to fewer executions, then to the smallest
       sequence of canonical unit ranks (a documented, merge-order-independent order).
       Both arguments only need *some* admissible bound in each queue entry (consistency
       is not used: a state reached again more cheaply is re-opened).
    4. *Lazy evaluation.* The relaxation costs milliseconds on FOONs of 100,000 units, and
       most generated states are never popped. A generated state is queued with a quick
       bound - the sum over missing goal nodes of their cheapest producer's cost share
       ``c(u) / k(u)``, a relaxation of the relaxation (inputs free), so admissible too.
       When it is popped, the relaxed heuristic replaces it; if that raises the key it goes
       back into the queue. Any entry that is expanded therefore carries the relaxed bound,
       and no entry left in the queue has a smaller one: states are expanded in the same
       order as with the relaxed heuristic everywhere, and the result is the same.

    Costs are integers (nano-units of ``-log W``) so equal products tie exactly.

``paper``
    Algorithm 2 as published: candidate producers per input that are not ancestors, the
    Cartesian product (all task trees), integrated weight over the distinct units of a tree,
    argmax over the trees that turn into an executable process. Exponential; it stops with
    :class:`~foon_drake.errors.SearchLimitError` past ``max_trees``.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from foon_drake.errors import SearchLimitError
from foon_drake.foon.graph import Foon
from foon_drake.foon.model import AssemblyState, FunctionalUnit, ObjectState
from foon_drake.foon.process import NotExecutable, Plan, goal_nodes, replay_process
from foon_drake.foon.weights import WeightTable
from foon_drake.foon.world_search import SearchProblem, relevant_units

__all__ = [
    "RetrievalResult",
    "diagnose",
    "execution_order",
    "relevant_units",
    "retrieve",
    "retrieve_exact",
    "retrieve_paper",
]

DEFAULT_MAX_TREES = 200_000
DEFAULT_MAX_EXPANSIONS = 2_000_000


@dataclass
class RetrievalResult:
    """What a retrieval found, and how much work it took."""

    method: str
    plan: Plan | None
    seconds: float = 0.0
    trees_enumerated: int | None = None  # the paper's method only
    best_tree_executable: bool | None = None  # paper: was the best-weighted tree executable?
    expansions: int | None = None  # exact: A* states expanded
    reason: str | None = None  # why there is no plan
    stats: dict = field(default_factory=dict)


# -- relevance -------------------------------------------------------------------------------


def retrieve_exact(
    foon: Foon,
    goal: AssemblyState,
    weights: WeightTable,
    max_expansions: int = DEFAULT_MAX_EXPANSIONS,
) -> RetrievalResult:
    """The best assembly process for ``goal`` in ``foon`` (exact; see the module doc)."""
    started = time.perf_counter()
    problem = SearchProblem(foon, goal, weights)
    start = problem.empty
    h0 = problem.heuristic(start)
    expansions = 0
    if h0 == math.inf:
        return RetrievalResult(
            "exact",
            None,
            time.perf_counter() - started,
            expansions=0,
            reason=diagnose(foon, goal),
            stats={"relevant_units": len(problem.ops)},
        )
    best: dict[tuple, tuple[int, int, tuple[int, ...]]] = {start: (0, 0, ())}
    # Entries: (f, executions, ranks, g, state, bounded): ``bounded`` entries carry the
    # relaxed heuristic; the others only the quick bound, replaced when they are popped.
    heap = [(int(h0), 0, (), 0, start, True)]
    found: tuple[int, ...] | None = None
    while heap:
        f, count, ranks, g, state, bounded = heapq.heappop(heap)
        if best.get(state) != (g, count, ranks):
            continue  # stale entry
        if not bounded:
            h = problem.heuristic(state)
            if h == math.inf:
                continue
            if g + int(h) > f:
                heapq.heappush(heap, (g + int(h), count, ranks, g, state, True))
                continue
        if state == problem.goal_state:
            found = ranks
            break
        expansions += 1
        if expansions > max_expansions:
            raise SearchLimitError(
                f"exact retrieval expanded more than {max_expansions} world states"
            )
        for op, new in problem.successors(state):
            key = (g + op.cost, count + 1, (*ranks, op.rank))
            old = best.get(new)
            if old is not None and old <= key:
                continue
            h = problem.quick_bound(new)
            if h == math.inf:
                continue
            best[new] = key
            heapq.heappush(heap, (key[0] + int(h), key[1], key[2], key[0], new, False))
    seconds = time.perf_counter() - started
    stats = {
        "relevant_units": len(problem.ops),
        "states_seen": len(best),
        "relaxations": len(problem.h_cache) + 1,
    }
    if found is None:
        return RetrievalResult(
            "exact", None, seconds, expansions=expansions, reason=diagnose(foon, goal), stats=stats
        )
    plan = replay_process([problem.ops[r].unit for r in found], goal, weights)
    return RetrievalResult("exact", plan, seconds, expansions=expansions, stats=stats)


# -- diagnostics -----------------------------------------------------------------------------


def diagnose(foon: Foon, goal: AssemblyState) -> str:
    """Say why no process reaches ``goal``: which goal or input nodes nothing produces."""
    producible = _producible(foon)
    missing_goals = [n for n in sorted(goal_nodes(goal)) if n not in producible]
    if not missing_goals:
        return (
            f"every goal node of [{goal.label}] can be produced, but no sequence of units "
            "replays from the empty grid to exactly the goal grid"
        )
    # Walk back from the missing goals to the nodes that no unit outputs at all.
    roots: set[ObjectState] = set()
    seen = set(missing_goals)
    queue = list(missing_goals)
    while queue:
        node = queue.pop()
        makers = foon.producers.get(node, ())
        if not makers:
            roots.add(node)
        for unit in makers:
            for needed in unit.grid_inputs:
                if needed not in producible and needed not in seen:
                    seen.add(needed)
                    queue.append(needed)
    goals = ", ".join(n.label for n in missing_goals)
    text = f"no process reaches the goal: nothing can produce goal node(s) {goals}"
    extra = sorted(roots - set(missing_goals))
    if extra:
        text += f"; no unit outputs input node(s) {', '.join(n.label for n in extra)}"
    return text


def _producible(foon: Foon) -> set[ObjectState]:
    """Nodes some chain of units can make from the stock alone (relaxed reachability)."""
    made: set[ObjectState] = set()
    waiting = {u: len(u.grid_inputs) for u in foon}
    queue = [u for u, n in waiting.items() if n == 0]
    while queue:
        unit = queue.pop()
        for out in unit.outputs:
            if out not in made:
                made.add(out)
                for consumer in foon.consumers.get(out, ()):
                    waiting[consumer] -= 1  # inputs are distinct nodes
                    if waiting[consumer] == 0:
                        queue.append(consumer)
    return made


# -- the paper's Algorithm 2 -----------------------------------------------------------------

Tree = tuple[FunctionalUnit, tuple["Tree", ...]]


class _TreeEnumerator:
    """Algorithm 2's candidate expansion as generators, with a depth and a time limit.

    Each *need* (an input node occurrence) takes every producer that is not an ancestor of
    it; a tree deeper than ``max_depth`` units or a run past ``deadline`` stops the search
    with :class:`SearchLimitError` instead of exhausting the stack or the clock.
    """

    def __init__(self, foon: Foon, max_depth: int, deadline: float | None):
        self.foon = foon
        self.max_depth = max_depth
        self.deadline = deadline
        self.ticks = 0

    def _tick(self, depth: int) -> None:
        if depth > self.max_depth:
            raise SearchLimitError(
                f"the paper's Algorithm 2 reached task trees deeper than "
                f"{self.max_depth} units; use --method exact"
            )
        self.ticks += 1
        if (
            self.deadline is not None
            and self.ticks % 1024 == 0
            and time.perf_counter() > self.deadline
        ):
            raise SearchLimitError("the paper's Algorithm 2 ran out of time; use --method exact")

    def trees(self, node: ObjectState, ancestors: frozenset[FunctionalUnit]) -> Iterator[Tree]:
        """Every task tree producing ``node`` whose units are not ancestors of the need."""
        self._tick(len(ancestors))
        for unit in self.foon.producers.get(node, ()):
            if unit in ancestors:
                continue
            below = ancestors | {unit}
            for children in self.products(unit.grid_inputs, below):
                yield unit, children

    def products(
        self, needs: Sequence[ObjectState], ancestors: frozenset[FunctionalUnit]
    ) -> Iterator[tuple[Tree, ...]]:
        """The Cartesian product of the needs' candidate trees."""
        if not needs:
            yield ()
            return
        for first in self.trees(needs[0], ancestors):
            for rest in self.products(needs[1:], ancestors):
                yield (first, *rest)


def _tree_units(forest: Sequence[Tree]) -> tuple[set[FunctionalUnit], dict]:
    units: set[FunctionalUnit] = set()
    preds: dict[FunctionalUnit, set[FunctionalUnit]] = {}
    stack = list(forest)
    while stack:
        unit, children = stack.pop()
        units.add(unit)
        deps = preds.setdefault(unit, set())
        for child in children:
            deps.add(child[0])
            stack.append(child)
    return units, preds


def execution_order(
    units: set[FunctionalUnit], preds: dict, goal: AssemblyState
) -> list[FunctionalUnit] | None:
    """A topological order of the tree's distinct units (producers first) that replays from
    the empty grid to exactly ``goal``; ``None`` if there is none."""
    from foon_drake.foon.world import apply_unit

    ordered = sorted(units)
    target = dict(goal.cells)
    failed: set = set()

    def search(done: frozenset, grid: dict, seq: list) -> list | None:
        if len(done) == len(ordered):
            return list(seq) if grid == target else None
        memo = (done, tuple(sorted(grid.items())))
        if memo in failed:
            return None
        for unit in ordered:
            if unit in done or not preds.get(unit, set()) <= done:
                continue
            after = apply_unit(grid, unit)
            if after is None:
                continue
            seq.append(unit)
            result = search(done | {unit}, after, seq)
            if result is not None:
                return result
            seq.pop()
        failed.add(memo)
        return None

    return search(frozenset(), {}, [])


def retrieve_paper(
    foon: Foon,
    goal: AssemblyState,
    weights: WeightTable,
    max_trees: int = DEFAULT_MAX_TREES,
    max_seconds: float | None = None,
    max_depth: int = 100,
) -> RetrievalResult:
    """Algorithm 2 + eq. 2-3 as published, with an execution-order check per tree.

    Stops with :class:`SearchLimitError` past ``max_trees`` trees, ``max_seconds`` or trees
    deeper than ``max_depth`` units.
    """
    started = time.perf_counter()
    deadline = None if max_seconds is None else started + max_seconds
    enumerator = _TreeEnumerator(foon, max_depth, deadline)
    needs = sorted(goal_nodes(goal))
    count = 0
    best_key = None
    best_order: list[FunctionalUnit] | None = None
    top_weight = -1.0
    top_executable: bool | None = None
    rank = {u: i for i, u in enumerate(sorted(foon))}
    for forest in enumerator.products(needs, frozenset()):
        count += 1
        if count > max_trees:
            raise SearchLimitError(
                f"the paper's Algorithm 2 enumerated more than {max_trees} task trees; "
                "use --method exact (or raise --max-trees)"
            )
        units, preds = _tree_units(forest)
        weight = math.prod(weights.of(u).weight for u in units)
        order = None
        if best_key is None or weight >= best_key[0] - 1e-12 or weight > top_weight:
            order = execution_order(units, preds, goal)
        if weight > top_weight + 1e-12:
            top_weight = weight
            top_executable = order is not None
        if order is None:
            continue
        key = (weight, -len(units), tuple(-r for r in sorted(rank[u] for u in units)))
        if best_key is None or _better(key, best_key):
            best_key, best_order = key, order
    seconds = time.perf_counter() - started
    if best_order is None:
        reason = (
            diagnose(foon, goal)
            if count == 0
            else (f"none of the {count} task trees turns into an executable process")
        )
        return RetrievalResult(
            "paper",
            None,
            seconds,
            trees_enumerated=count,
            best_tree_executable=top_executable,
            reason=reason,
        )
    try:
        plan = replay_process(best_order, goal, weights)
    except NotExecutable as exc:  # pragma: no cover - execution_order checked it
        raise AssertionError(str(exc)) from exc
    return RetrievalResult(
        "paper", plan, seconds, trees_enumerated=count, best_tree_executable=top_executable
    )


def _better(a: tuple, b: tuple) -> bool:
    """Higher weight (beyond float noise) first, then fewer units, then unit ranks."""
    if abs(a[0] - b[0]) > 1e-12 * max(a[0], b[0]):
        return a[0] > b[0]
    return a[1:] > b[1:]


def retrieve(
    foon: Foon, goal: AssemblyState, weights: WeightTable, method: str = "exact", **limits
) -> RetrievalResult:
    if method == "exact":
        return retrieve_exact(foon, goal, weights, **limits)
    if method == "paper":
        return retrieve_paper(foon, goal, weights, **limits)
    raise ValueError(f"unknown retrieval method {method!r} (exact or paper)")

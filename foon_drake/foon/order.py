"""Which executions of an assembly process depend on which: its partial order.

The rule (README, "Partial order"): execution j must follow execution i < j when
they touch a common grid cell - as its source, its target, or the stack it is put onto.
That covers both reasons for an order: j needs a node that i produced (a component at a cell
is produced by the last earlier execution that touched that cell), and two executions that
change the same cell must keep their plan order (what stands there when each runs is fixed
by the plan). The stock gives parts in any order, so taking a part from the stock orders
nothing. Every order consistent with this graph replays to the same grid as the plan
(``tests/foon/test_order.py`` replays all of them on the paper's processes).
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx

from foon_drake.foon.model import STOCK, Motion


def cells_touched(motion: Motion) -> frozenset[str]:
    """The grid cells an execution of ``motion`` reads or changes."""
    return frozenset(c for c in (motion.source, motion.target) if c != STOCK)


def precedence(motions: Sequence[Motion]) -> nx.DiGraph:
    """The partial order of a process: nodes 0..n-1 (plan positions), an edge i -> j when j
    must follow i; transitively reduced (only the direct predecessors)."""
    graph = nx.DiGraph()
    graph.add_nodes_from(range(len(motions)))
    last: dict[str, int] = {}  # cell -> the latest execution touching it so far
    for j, motion in enumerate(motions):
        for cell in cells_touched(motion):
            if cell in last:
                graph.add_edge(last[cell], j)
            last[cell] = j
    return nx.transitive_reduction(graph) if graph.number_of_edges() else graph


def independent_groups(motions: Sequence[Motion]) -> list[list[int]]:
    """Executions that share no cell with the others, directly or through a chain: each
    group could be done by another arm without any ordering between the groups."""
    graph = precedence(motions).to_undirected()
    return sorted(sorted(g) for g in nx.connected_components(graph))

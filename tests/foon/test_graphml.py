"""GraphML export: reads back with networkx, same nodes and edges, plain attributes."""

from __future__ import annotations

import io
from pathlib import Path

import networkx as nx
from hypothesis import given, settings

from foon_drake.foon.demo import load_demonstration, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.graphml import dumps_graphml, node_id

from .strategies import foons

DEMOS = sorted((Path(__file__).resolve().parents[2] / "plans" / "demos").glob("*.yaml"))


def read_back(foon: Foon) -> nx.DiGraph:
    text = dumps_graphml(foon)
    assert text.startswith("<graphml") or text.startswith("<?xml")
    return nx.read_graphml(io.StringIO(text))


def check_same_graph(foon: Foon) -> nx.DiGraph:
    g = read_back(foon)
    assert isinstance(g, nx.DiGraph)
    assert g.number_of_nodes() == foon.graph.number_of_nodes()
    assert g.number_of_edges() == foon.graph.number_of_edges()
    assert set(g.nodes) == {node_id(n) for n in foon.graph.nodes}
    assert set(g.edges) == {(node_id(a), node_id(b)) for a, b in foon.graph.edges}
    for _, data in g.nodes(data=True):
        assert all(isinstance(v, str | int | float) for v in data.values())
    return g


def test_universal_foon_exports() -> None:
    universal = merge(*(subgraph(load_demonstration(p)) for p in DEMOS))
    g = check_same_graph(universal)
    kinds = [d["kind"] for _, d in g.nodes(data=True)]
    assert kinds.count("motion") == len(universal)
    assert kinds.count("object") == len(universal.object_states)
    assert kinds.count("assembly") == len(universal.assembly_states)
    motion = g.nodes["M:0"]
    first = universal.units[0]
    assert motion["action"] == first.motion.action.value
    assert motion["from"] == first.motion.source and motion["to"] == first.motion.target
    assert motion["parts"] == ",".join(first.motion.parts)
    assert motion["manipulation"] == first.motion.kind.value
    assert motion["sources"].split() == universal.sources(first)
    roles = {d["role"] for _, _, d in g.edges(data=True)}
    assert roles == {"input", "output"}


def test_empty_foon_exports() -> None:
    assert read_back(Foon()).number_of_nodes() == 0


@settings(max_examples=30, deadline=None)
@given(foons(max_demos=3))
def test_random_foons_export(foon: Foon) -> None:
    check_same_graph(foon)

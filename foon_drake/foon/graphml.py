"""GraphML export of a FOON's networkx view, for graph tools (Gephi, yEd, Cytoscape).

:attr:`Foon.graph` uses Python values as node ids and keeps the unit object on motion nodes;
GraphML holds only strings and numbers, so the export renames nodes and flattens attributes:

* object-state nodes ``O:O1,O2@G5`` - ``kind=object``, ``label``, ``paper_label``,
  ``component`` (bottom to top, comma-separated), ``location``;
* motion nodes ``M:<index>`` - ``kind=motion``, ``label``, ``paper_label``, ``action``,
  ``parts``, ``from``, ``to``, ``onto``, ``manipulation`` (the paper's manipulation class),
  ``sources`` (``demo#step`` list, space-separated), ``observations`` (a count);
* assembly-state nodes ``A:<grid label>`` - ``kind=assembly``, ``label``, ``parts`` (count);
* edges carry ``role`` = ``input`` (into a motion) or ``output`` (out of one).

Every key has one type on every node, so the file reads back with ``networkx.read_graphml``.
"""

from __future__ import annotations

import networkx as nx

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import AssemblyState, ObjectState


def node_id(node: tuple) -> str:
    """The GraphML id of a :attr:`Foon.graph` node (``O:...``, ``M:<i>``, ``A:...``)."""
    kind, value = node
    if isinstance(value, ObjectState | AssemblyState):
        return f"{kind}:{value.label}"
    return f"{kind}:{value}"


def to_string_graph(foon: Foon) -> nx.DiGraph:
    """A copy of :attr:`Foon.graph` with string ids and only string/number attributes."""
    src = foon.graph
    g = nx.DiGraph()
    for node, data in src.nodes(data=True):
        kind = data["kind"]
        attrs: dict[str, str | int] = {"kind": kind, "label": str(data["label"])}
        value = node[1]
        if kind == "object":
            attrs.update(
                paper_label=value.paper_label,
                component=",".join(value.component),
                location=value.location,
            )
        elif kind == "motion":
            unit = data["unit"]
            m = unit.motion
            attrs.update(
                paper_label=m.paper_label.replace("\n", " "),
                action=m.action.value,
                parts=",".join(m.parts),
                onto=",".join(m.onto),
                manipulation=m.kind.value,
                sources=" ".join(foon.sources(unit)),
                observations=len(foon.observations(unit)),
                index=int(value),
            )
            attrs["from"] = m.source
            attrs["to"] = m.target
        else:
            attrs["parts"] = sum(value.part_counts().values())
        g.add_node(node_id(node), **attrs)
    for a, b in src.edges():
        role = "input" if src.nodes[b]["kind"] == "motion" else "output"
        g.add_edge(node_id(a), node_id(b), role=role)
    return g


def dumps_graphml(foon: Foon) -> str:
    """The FOON as a GraphML document (a string ending with a newline)."""
    return "\n".join(nx.generate_graphml(to_string_graph(foon), prettyprint=True)) + "\n"

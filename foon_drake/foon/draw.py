"""Draw a FOON the way the paper's Figs. 3-9 do, to SVG or PNG, without graphviz.

Object-state nodes are green ellipses (``O2O1`` / ``at G5``), motion nodes red boxes
(:attr:`Motion.paper_label`), assembly-state nodes blue boxes holding a 3x3 glyph of the grid
(G1 top left, G9 bottom right); edges point from inputs to motions to outputs.

Layout (a small Sugiyama scheme, pure networkx + matplotlib):

1. break cycles (a universal FOON may have them, e.g. a move there and back) by dropping the
   back edges of a depth-first search started at the sources;
2. longest-path layering of that DAG, then every source (stock parts, the empty grid) is
   pulled down to just above its first consumer, as in the paper's figures;
3. a few barycenter sweeps down and up to reduce crossings;
4. x positions: nodes move toward the mean x of their neighbours while keeping their order
   and a minimum gap, so chains come out straight.

Node sizes follow the label lengths and the figure grows with the widest layer, so labels stay
readable. Rendering uses :class:`matplotlib.figure.Figure` directly (no pyplot, no GUI
backend) and the file is written atomically; SVG text is kept as text (searchable).
"""

from __future__ import annotations

import io
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import networkx as nx
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, FancyArrowPatch, FancyBboxPatch, Rectangle

from foon_drake.errors import InputError
from foon_drake.foon.graph import Foon
from foon_drake.foon.model import CELLS, AssemblyState, FunctionalUnit, paper_name
from foon_drake.outputs import write_output

FORMATS = {".svg": "svg", ".png": "png", ".pdf": "pdf"}
AUTO_ASSEMBLY_MAX_UNITS = 12  # show assembly nodes by default up to this many units

FONT = 8.0  # points
GRID_FONT = 5.5
CHAR_W = 0.62  # average glyph width, in em
LAYER_GAP = 0.55  # inches between the bottom of one layer and the top of the next
NODE_GAP = 0.3  # inches between neighbours in a layer
MARGIN = 0.4

COLORS = {
    "object": ("#c9ebbf", "#2e7d32"),
    "motion": ("#f6b1a8", "#b71c1c"),
    "highlight": ("#ffd54f", "#e65100"),
    "assembly": ("#d6e6f5", "#1f5f99"),
}


@dataclass
class _Box:
    """A node's label and size (inches)."""

    kind: str
    label: str
    width: float
    height: float
    highlight: bool = False


def _text_size(text: str, font: float) -> tuple[float, float]:
    lines = text.split("\n")
    width = max(len(line) for line in lines) * CHAR_W * font / 72
    return width, len(lines) * 1.3 * font / 72


def _grid_cell_size(state: AssemblyState) -> float:
    longest = max((len(paper_name(comp)) for _, comp in state.cells), default=0)
    return max(0.2, longest * CHAR_W * GRID_FONT / 72 + 0.06)


def _boxes(g: nx.DiGraph, highlight: set[FunctionalUnit]) -> dict[tuple, _Box]:
    boxes: dict[tuple, _Box] = {}
    for node, data in g.nodes(data=True):
        kind = data["kind"]
        if kind == "object":
            label = node[1].paper_label.replace(" at ", "\nat ")
            w, h = _text_size(label, FONT)
            boxes[node] = _Box(kind, label, max(0.9, w * 1.35 + 0.2), max(0.5, h * 1.4 + 0.12))
        elif kind == "motion":
            m = data["unit"].motion
            label = m.paper_label.replace(" at ", "\nat ")
            w, h = _text_size(label, FONT)
            boxes[node] = _Box(kind, label, w + 0.25, h + 0.18, data["unit"] in highlight)
        else:
            side = 3 * _grid_cell_size(node[1]) + 0.16
            boxes[node] = _Box(kind, node[1].label, side, side)
    return boxes


def _key(node: tuple) -> tuple[str, str]:
    return node[0], repr(node[1])


def _break_cycles(g: nx.DiGraph) -> tuple[nx.DiGraph, set[tuple[tuple, tuple]]]:
    """The DAG left after dropping DFS back edges (started at the sources), and those edges."""
    state: dict[tuple, int] = {}  # 1: on the DFS stack, 2: done
    back: set[tuple[tuple, tuple]] = set()
    roots = sorted((n for n in g if g.in_degree(n) == 0), key=_key) + sorted(g, key=_key)
    for root in roots:
        if root in state:
            continue
        state[root] = 1
        stack = [(root, iter(sorted(g.successors(root), key=_key)))]
        while stack:
            node, successors = stack[-1]
            for succ in successors:
                if succ not in state:
                    state[succ] = 1
                    stack.append((succ, iter(sorted(g.successors(succ), key=_key))))
                    break
                if state[succ] == 1:
                    back.add((node, succ))
            else:
                state[node] = 2
                stack.pop()
    dag = nx.DiGraph()
    dag.add_nodes_from(g)
    dag.add_edges_from(e for e in g.edges if e not in back)
    return dag, back


def _layering(dag: nx.DiGraph) -> dict[tuple, int]:
    layer: dict[tuple, int] = {}
    for node in nx.lexicographical_topological_sort(dag, key=_key):
        layer[node] = max((layer[p] + 1 for p in dag.predecessors(node)), default=0)
    for node in dag:
        if dag.in_degree(node) == 0 and dag.out_degree(node) > 0:
            layer[node] = min(layer[s] for s in dag.successors(node)) - 1
    low = min(layer.values(), default=0)
    return {n: v - low for n, v in layer.items()}


def _ordering(dag: nx.DiGraph, layer: dict[tuple, int], sweeps: int = 4) -> list[list[tuple]]:
    """Nodes per layer, ordered by a few barycenter sweeps (down, then up)."""
    count = max(layer.values(), default=-1) + 1
    layers: list[list[tuple]] = [[] for _ in range(count)]
    for node in nx.lexicographical_topological_sort(dag, key=_key):
        layers[layer[node]].append(node)
    neighbours = {n: set(dag.predecessors(n)) | set(dag.successors(n)) for n in dag}

    def rank() -> dict[tuple, float]:
        return {n: (i + 0.5) / len(nodes) for nodes in layers for i, n in enumerate(nodes)}

    for _ in range(sweeps):
        for order in (range(1, count), range(count - 2, -1, -1)):
            for index in order:
                pos = rank()
                above = order.step > 0

                def bary(n: tuple, pos=pos, above=above, index=index) -> float:
                    near = [
                        pos[m]
                        for m in neighbours[n]
                        if (layer[m] < index) == above and layer[m] != index
                    ]
                    return sum(near) / len(near) if near else pos[n]

                layers[index].sort(key=bary)
    return layers


def _pack(desired: list[float], widths: list[float]) -> list[float]:
    """Positions closest to ``desired`` keeping order and gaps (mean of two greedy packs)."""
    n = len(desired)
    sep = [(widths[i - 1] + widths[i]) / 2 + NODE_GAP for i in range(1, n)]
    left = list(desired)
    for i in range(1, n):
        left[i] = max(desired[i], left[i - 1] + sep[i - 1])
    right = list(desired)
    for i in range(n - 2, -1, -1):
        right[i] = min(desired[i], right[i + 1] - sep[i])
    return [(a + b) / 2 for a, b in zip(left, right, strict=True)]


def _x_positions(
    dag: nx.DiGraph, layers: list[list[tuple]], boxes: dict[tuple, _Box], rounds: int = 4
) -> dict[tuple, float]:
    x: dict[tuple, float] = {}
    for nodes in layers:
        x.update(
            zip(nodes, _pack([0.0] * len(nodes), [boxes[n].width for n in nodes]), strict=True)
        )
    neighbours = {n: list(dag.predecessors(n)) + list(dag.successors(n)) for n in dag}
    for _ in range(rounds):
        for order in (layers, layers[::-1]):
            for nodes in order:
                desired = [
                    sum(x[m] for m in neighbours[n]) / len(neighbours[n]) if neighbours[n] else x[n]
                    for n in nodes
                ]
                x.update(zip(nodes, _pack(desired, [boxes[n].width for n in nodes]), strict=True))
    return x


def _edge_point(center: tuple[float, float], box: _Box, toward: tuple[float, float]):
    """Where the segment from ``center`` to ``toward`` leaves ``box``'s outline."""
    (cx, cy), (tx, ty) = center, toward
    dx, dy = tx - cx, ty - cy
    hw, hh = box.width / 2, box.height / 2
    if dx == 0 and dy == 0:
        return center
    if box.kind == "object":
        t = 1 / ((dx / hw) ** 2 + (dy / hh) ** 2) ** 0.5
    else:
        t = min(hw / abs(dx) if dx else float("inf"), hh / abs(dy) if dy else float("inf"))
    t = min(t, 1.0)
    return cx + t * dx, cy + t * dy


def _draw_grid_glyph(ax, center: tuple[float, float], box: _Box, state: AssemblyState) -> None:
    cell = (box.width - 0.16) / 3
    x0, y0 = center[0] - 1.5 * cell, center[1] + 1.5 * cell
    grid = state.as_dict()
    for index, name in enumerate(CELLS):
        row, col = divmod(index, 3)
        comp = grid.get(name, ())
        left, top = x0 + col * cell, y0 - row * cell
        ax.add_patch(
            Rectangle(
                (left, top - cell),
                cell,
                cell,
                facecolor="#9cc3e6" if comp else "white",
                edgecolor="#1f5f99",
                linewidth=0.5,
                zorder=3,
            )
        )
        if comp:
            ax.text(
                left + cell / 2,
                top - cell / 2,
                paper_name(comp),
                ha="center",
                va="center",
                fontsize=GRID_FONT,
                zorder=4,
            )


def _render(
    foon: Foon,
    fmt: str,
    title: str | None,
    highlight: set[FunctionalUnit],
    show_assembly: bool,
    dpi: float,
) -> bytes:
    g = foon.graph
    if not show_assembly:
        g = g.subgraph(n for n, d in g.nodes(data=True) if d["kind"] != "assembly")
    boxes = _boxes(g, highlight)
    dag, back = _break_cycles(g)
    layers = _ordering(dag, _layering(dag))
    pos, width, height, title_h = _placed(dag, layers, boxes, title)

    fig = Figure(figsize=(width, height))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_axis_off()
    if title:
        ax.text(
            width / 2,
            height - MARGIN / 2 - title_h / 2,
            title,
            ha="center",
            va="center",
            fontsize=11,
            fontweight="bold",
        )
    if not len(g):
        ax.text(width / 2, height / 2, "empty FOON", ha="center", va="center", fontsize=FONT)
    _draw_edges(ax, g, pos, boxes, back)
    for node, box in boxes.items():
        _draw_node(ax, node, box, pos[node])
    dpi = min(dpi, 30000 / max(width, height))
    buffer = io.BytesIO()
    rc = {"svg.fonttype": "none", "svg.hashsalt": "foon-drake"}
    metadata = {"Date": None} if fmt == "svg" else None
    with matplotlib.rc_context(rc):
        fig.savefig(buffer, format=fmt, dpi=dpi, metadata=metadata)
    return buffer.getvalue()


def _placed(dag, layers, boxes, title):
    """(centre of every node, figure width, height, title height): layers top down, each
    as tall as its tallest box, the figure as wide as the widest layer plus margins."""
    x = _x_positions(dag, layers, boxes)
    heights = [max((boxes[n].height for n in nodes), default=0.5) for nodes in layers]
    title_h = 0.45 if title else 0.0
    height = sum(heights) + LAYER_GAP * max(len(layers) - 1, 0) + 2 * MARGIN + title_h
    lefts = [x[n] - boxes[n].width / 2 for n in x]
    rights = [x[n] + boxes[n].width / 2 for n in x]
    shift = MARGIN - min(lefts, default=0.0)
    width = max(max(rights, default=0.0) + shift + MARGIN, 3.0)
    pos: dict[tuple, tuple[float, float]] = {}
    top = height - MARGIN - title_h
    for nodes, h in zip(layers, heights, strict=True):
        for n in nodes:
            pos[n] = (x[n] + shift, top - h / 2)
        top -= h + LAYER_GAP
    return pos, width, height, title_h


def _draw_edges(ax, g, pos, boxes, back) -> None:
    """Every edge as an arrow between box borders; edges that close a cycle curved, dashed."""
    for a, b in g.edges:
        start = _edge_point(pos[a], boxes[a], pos[b])
        end = _edge_point(pos[b], boxes[b], pos[a])
        hot = boxes[a].highlight or boxes[b].highlight
        is_back = (a, b) in back
        ax.add_patch(
            FancyArrowPatch(
                start,
                end,
                arrowstyle="-|>",
                mutation_scale=9,
                shrinkA=0,
                shrinkB=1,
                connectionstyle="arc3,rad=0.35" if is_back else "arc3",
                linestyle="--" if is_back else "-",
                color="#e65100" if hot else "#555555",
                linewidth=1.6 if hot else 0.8,
                zorder=1,
            )
        )


def _draw_node(ax, node, box, centre) -> None:
    """An object as an ellipse, a motion or assembly node as a rounded box (an assembly
    state with its grid glyph), with its label."""
    cx, cy = centre
    face, edge = COLORS["highlight" if box.highlight else box.kind]
    if box.kind == "object":
        ax.add_patch(
            Ellipse(
                (cx, cy),
                box.width,
                box.height,
                facecolor=face,
                edgecolor=edge,
                linewidth=1.0,
                zorder=2,
            )
        )
    else:
        ax.add_patch(
            FancyBboxPatch(
                (cx - box.width / 2, cy - box.height / 2),
                box.width,
                box.height,
                boxstyle="round,pad=0,rounding_size=0.06",
                facecolor=face,
                edgecolor=edge,
                linewidth=2.0 if box.highlight else 1.0,
                zorder=2,
            )
        )
    if box.kind == "assembly":
        _draw_grid_glyph(ax, (cx, cy), box, node[1])
    else:
        ax.text(
            cx,
            cy,
            box.label,
            ha="center",
            va="center",
            fontsize=FONT,
            zorder=3,
            linespacing=1.2,
        )


def draw_foon(
    foon: Foon,
    path: str | Path,
    title: str | None = None,
    *,
    highlight: Iterable[FunctionalUnit] | None = None,
    show_assembly: bool | None = None,
    dpi: float = 150,
) -> None:
    """Draw ``foon`` to ``path`` (``.svg``, ``.png`` or ``.pdf``, by extension), atomically.

    ``highlight`` units get gold motion nodes and orange edges (e.g. a retrieved plan inside
    the universal FOON). Assembly-state nodes are drawn when ``show_assembly`` is true; by
    default only for FOONs of at most :data:`AUTO_ASSEMBLY_MAX_UNITS` units. Any FOON can be
    drawn, e.g. ``Foon.from_units(plan)`` for a plan.
    """
    target = Path(path)
    fmt = FORMATS.get(target.suffix.lower())
    if fmt is None:
        known = ", ".join(FORMATS)
        raise InputError(
            f"cannot draw to {target.suffix or 'a file without extension'!r} (use {known})",
            str(path),
        )
    if show_assembly is None:
        show_assembly = len(foon) <= AUTO_ASSEMBLY_MAX_UNITS
    data = _render(foon, fmt, title, set(highlight or ()), show_assembly, dpi)
    write_output(target, data)

"""The public FOON text format, written (format and the reader: foon_drake.foon.textformat):
every unit as its input objects, the motion line and its output objects, with the
demonstrations that observed it as ``# observed`` comment lines.
"""

from __future__ import annotations

from collections.abc import Mapping

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import STOCK, FunctionalUnit, ObjectState, paper_name
from foon_drake.foon.textformat import ASSUMED, ENTITY, OBSERVED
from foon_drake.foon.world import rebuild_unit

_ESCAPES = {"\\": "\\\\", "\t": "\\t", "\n": "\\n", "\r": "\\r"}


def _escape(text: str) -> str:
    return "".join(_ESCAPES.get(ch, ch) for ch in text)


def _object_states(node: ObjectState) -> list[tuple[str, str]]:
    where = ("in", f"[{STOCK}]") if node.in_stock else ("at", f"[{node.location}]")
    return [where, ("contains", "{" + ",".join(node.component) + "}")]


def dumps_text(foon: Foon, weights: Mapping[FunctionalUnit, float] | None = None) -> str:
    """Write ``foon`` in the public FOON text format (foon_drake.foon.textformat's docstring).

    ``weights`` (unit -> success rate), if given, are written as ``Robot <rate>`` after the
    motion times. Raises :class:`ValueError` for a unit that is not a consistent
    manipulation, since no reader could take it back.
    """
    object_ids: dict[ObjectState, int] = {}
    state_ids: dict[tuple[str, str], int] = {}
    c = foon.counts()
    lines = [
        "# foon-drake assembly FOON (public FOON text format)",
        f"# functional units: {c['functional_units']}\tobject state nodes: "
        f"{c['object_state_nodes']}\tassembly state nodes: {c['assembly_state_nodes']}",
    ]

    def write_object(node: ObjectState, moved: bool) -> None:
        oid = object_ids.setdefault(node, len(object_ids) + 1)
        lines.append(f"O{oid}\t{paper_name(node.component)}\t{int(moved)}")
        for label, extra in _object_states(node):
            sid = state_ids.setdefault((label, extra), len(state_ids) + 1)
            lines.append(f"S{sid}\t{label}\t{extra}")

    for index, (unit, observations) in enumerate(foon.items(), start=1):
        if rebuild_unit(unit) != unit:
            raise ValueError(f"unit {unit.label!r} is not a consistent manipulation")
        for o in sorted(observations):
            lines.append(
                f"{OBSERVED}\t{_escape(o.demo)}\t{o.step}\t{o.before.label}\t{o.after.label}"
            )
        m = unit.motion
        for node in sorted(unit.inputs):
            write_object(node, node.location == m.source)
        motion = f"M{index}\t{m.label}\t{ASSUMED}\t{ASSUMED}"
        if weights is not None and unit in weights:
            motion += f"\t{ENTITY}\t{float(weights[unit])!r}"
        lines.append(motion)
        for node in sorted(unit.outputs):
            write_object(node, node.location == m.target)
        lines.append("//")
    return "\n".join(lines) + "\n"

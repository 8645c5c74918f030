"""This project's FOON file format, written: version 2, a short header, then one compact
line per unit (format and reader: foon_drake.foon.jsonformat, whose fast path reads exactly
this layout).
"""

from __future__ import annotations

import json
from typing import Any

from foon_drake.foon.graph import Foon, Observations
from foon_drake.foon.jsonformat import FORMAT_NAME, FORMAT_VERSION, grid_label
from foon_drake.foon.model import FunctionalUnit


def unit_to_json(unit: FunctionalUnit) -> dict[str, Any]:
    m = unit.motion
    return {
        "motion": {
            "action": m.action.value,
            "parts": list(m.parts),
            "from": m.source,
            "to": m.target,
            "onto": list(m.onto),
            "kind": m.kind.value,
        },
        "inputs": [n.label for n in sorted(unit.inputs)],
        "outputs": [n.label for n in sorted(unit.outputs)],
    }


def _unit_entry(unit: FunctionalUnit, observations: Observations) -> dict[str, Any]:
    entry = unit_to_json(unit)
    entry["observations"] = [
        [o.demo, o.step, grid_label(o.before), grid_label(o.after)] for o in sorted(observations)
    ]
    return entry


def foon_to_json(foon: Foon) -> dict[str, Any]:
    """The file's content as one JSON value (version 2)."""
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "counts": foon.counts(),
        "units": [_unit_entry(unit, obs) for unit, obs in foon.items()],
    }


def dumps(foon: Foon) -> str:
    """Version 2 text: a short header, then one compact line per unit."""
    head = json.dumps(
        {"format": FORMAT_NAME, "version": FORMAT_VERSION, "counts": foon.counts()}, indent=1
    )
    lines = [json.dumps(_unit_entry(unit, obs)) for unit, obs in foon.items()]
    body = ",\n".join(lines)
    return (
        f'{head[:-2]},\n "units": [\n{body}\n]}}\n' if lines else f'{head[:-2]},\n "units": []}}\n'
    )

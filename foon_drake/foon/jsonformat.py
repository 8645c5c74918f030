"""This project's own FOON file format: JSON, lossless and versioned.

::

    {"format": "foon-drake", "version": 1,
     "units": [{"motion": {"action": "pick_place", "parts": ["O1"], "from": "stock",
                           "to": "G1", "onto": []},
                "inputs": ["O1@stock"], "outputs": ["O1@G1"],
                "observations": [{"demo": "stacking_1", "step": 1,
                                  "before": {}, "after": {"G1": ["O1"]}}]}, ...]}

Object states are written as their labels (``O1,O2@G5``: component bottom to top, location).
Units keep their order; observations are sorted, so equal FOONs give equal files.
"""

from __future__ import annotations

import json
from typing import Any

from foon_drake.errors import InputError
from foon_drake.foon.graph import Foon
from foon_drake.foon.model import (
    CELLS,
    LOCATIONS,
    PARTS,
    Action,
    AssemblyState,
    FunctionalUnit,
    Motion,
    ObjectState,
    Observation,
)
from foon_drake.foon.world import rebuild_unit
from foon_drake.limits import MAX_FOON_UNITS
from foon_drake.readers import parse_json

FORMAT_NAME = "foon-drake"
FORMAT_VERSION = 1


def _grid_json(state: AssemblyState) -> dict[str, list[str]]:
    return {cell: list(comp) for cell, comp in state.cells}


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


def foon_to_json(foon: Foon) -> dict[str, Any]:
    units = []
    for unit, observations in foon.items():
        entry = unit_to_json(unit)
        entry["observations"] = [
            {
                "demo": o.demo,
                "step": o.step,
                "before": _grid_json(o.before),
                "after": _grid_json(o.after),
            }
            for o in sorted(observations)
        ]
        units.append(entry)
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "counts": foon.counts(),
        "units": units,
    }


def dumps(foon: Foon) -> str:
    return json.dumps(foon_to_json(foon), indent=1) + "\n"


class _Reader:
    def __init__(self, source: str):
        self.source = source

    def fail(self, message: str, where: str | None = None) -> InputError:
        return InputError(message, self.source, where)

    def parts(self, value: Any, where: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(p in PARTS for p in value):
            raise self.fail(f"expected a list of parts O1-O5, got {value!r}", where)
        return tuple(value)

    def step(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self.fail(f"an observation's step must be a positive integer: {value!r}", where)
        return value

    def node(self, text: Any, where: str) -> ObjectState:
        try:
            return ObjectState.parse(text)
        except (ValueError, AttributeError, TypeError):
            raise self.fail(f"bad object state {text!r}", where) from None

    def grid(self, value: Any, where: str) -> AssemblyState:
        if not isinstance(value, dict) or any(c not in CELLS for c in value):
            raise self.fail(f"bad assembly state {value!r}", where)
        return AssemblyState.from_mapping({c: self.parts(p, where) for c, p in value.items()})

    def unit(self, entry: Any, where: str) -> tuple[FunctionalUnit, list[Observation]]:
        if not isinstance(entry, dict):
            raise self.fail("a unit must be an object", where)
        try:
            m = entry["motion"]
            motion = Motion(
                Action(m["action"]),
                self.parts(m["parts"], where),
                m["from"],
                m["to"],
                self.parts(m.get("onto", []), where),
            )
            if motion.source not in LOCATIONS or motion.target not in LOCATIONS:
                raise self.fail(f"unknown location in motion {m!r}", where)
            inputs = frozenset(self.node(t, where) for t in entry["inputs"])
            outputs = frozenset(self.node(t, where) for t in entry["outputs"])
            observations = [
                Observation(
                    str(o["demo"]),
                    self.step(o["step"], where),
                    self.grid(o["before"], where),
                    self.grid(o["after"], where),
                )
                for o in entry.get("observations", [])
            ]
        except KeyError as exc:
            raise self.fail(f"missing key {exc.args[0]!r}", where) from None
        except (ValueError, TypeError, AttributeError) as exc:
            raise self.fail(f"bad value ({exc})", where) from None
        unit = FunctionalUnit(inputs, motion, outputs)
        _check_unit_consistent(unit, self.fail, where)
        return unit, observations


def _check_unit_consistent(unit: FunctionalUnit, fail, where: str) -> None:
    """A unit read from a file must be a real manipulation: observing its motion on its own
    inputs must give exactly this unit back."""
    if rebuild_unit(unit) != unit:
        raise fail(f"unit {unit.label!r} is not a consistent manipulation", where)


def loads(text: str, source: str = "<string>") -> Foon:
    reader = _Reader(source)
    data = parse_json(text, source)
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise reader.fail(f'not a {FORMAT_NAME} FOON file (missing "format": "{FORMAT_NAME}")')
    version = data.get("version")
    if version != FORMAT_VERSION:
        raise reader.fail(f"unsupported format version {version!r} (this reads {FORMAT_VERSION})")
    units = data.get("units")
    if not isinstance(units, list):
        raise reader.fail("missing key 'units'")
    if len(units) > MAX_FOON_UNITS:
        raise reader.fail(f"{len(units)} units; a FOON file has at most {MAX_FOON_UNITS}")
    pooled: dict[FunctionalUnit, set[Observation]] = {}
    for index, entry in enumerate(units, start=1):
        unit, observations = reader.unit(entry, f"unit {index}")
        pooled.setdefault(unit, set()).update(observations)
    return Foon(pooled)

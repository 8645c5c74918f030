"""Functional-unit weights: success rate W_SR, efficiency W_e, and W_FU = W_SR x W_e (eq. 1).

A weight table (YAML under ``plans/weights/``) has defaults by *step kind*, per-manipulation
overrides, and optionally per-unit entries (what ``foon-drake measure`` writes)::

    defaults:                         # every step kind must be given
      pick_place_to_empty:   {success_rate: 0.95, efficiency: 0.95}
      ...
    overrides:                        # applied in order; a later match wins per field
      - match: {action: pick_place, part: O3, to: G5}
        efficiency: 0.90
    units:                            # exact units, by their label (highest priority)
      - unit: "O3@stock -[pick_place O3 stock->G5]-> O3@G5"
        success_rate: 1.0
        efficiency: 0.87
        note: "..."                   # optional text
        trials: {...}                 # optional: how measure --trials got W_SR (not read)

Code can add per-unit weights too (:meth:`WeightTable.with_unit_weights`), e.g. measured by
the motion level. Every lookup says where its numbers came from.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import yaml

from foon_drake.errors import InputError
from foon_drake.foon.model import LOCATIONS, PARTS, Action, FunctionalUnit, Motion
from foon_drake.limits import MAX_WEIGHT_ENTRIES
from foon_drake.readers import read_yaml, yaml_child, yaml_line

STEP_KINDS: tuple[str, ...] = (
    "pick_place_to_empty",
    "pick_place_onto_stack",
    "move_part_to_empty",
    "move_part_onto_stack",
    "move_component_to_empty",
    "move_component_onto_stack",
    "move_top_to_empty",
    "move_top_onto_stack",
    "switch",
)

# W_SR of a unit the robot cannot execute (measured: no valid trajectory; or the motion level
# failed on it while planning a retrieved tree, foon_drake.execute.replan)
UNEXECUTABLE_SR = 0.01
MATCH_KEYS = ("action", "part", "parts", "from", "to", "onto", "kind", "step_kind")


def step_kind(motion: Motion) -> str:
    """The row of the weight table a motion falls in."""
    if motion.action is Action.SWITCH:
        return "switch"
    where = "onto_stack" if motion.onto else "to_empty"
    if motion.action is Action.PICK_PLACE:
        return f"pick_place_{where}"
    if motion.action is Action.MOVE_TOP:
        return f"move_top_{where}"
    return f"move_{'component' if len(motion.parts) > 1 else 'part'}_{where}"


@dataclass(frozen=True)
class UnitWeight:
    """The weights of one unit and the origin of each number (for every output)."""

    success_rate: float
    efficiency: float
    source: str = "default"

    @property
    def weight(self) -> float:
        """W_FU = W_SR x W_e (eq. 1)."""
        return self.success_rate * self.efficiency

    @property
    def cost(self) -> float:
        """-log W_FU: products of weights become sums of costs (used by the searches)."""
        return -math.log(self.weight)


@dataclass(frozen=True)
class Override:
    match: tuple[tuple[str, str], ...]
    success_rate: float | None
    efficiency: float | None
    origin: str

    def matches(self, motion: Motion) -> bool:
        values = {
            "action": motion.action.value,
            "part": ",".join(motion.parts),
            "parts": ",".join(motion.parts),
            "from": motion.source,
            "to": motion.target,
            "onto": ",".join(motion.onto),
            "kind": motion.kind.value,
            "step_kind": step_kind(motion),
        }
        return all(values[k] == v for k, v in self.match)


@dataclass(frozen=True)
class WeightTable:
    """Defaults by step kind, ordered overrides, exact per-unit weights."""

    defaults: Mapping[str, tuple[float, float]]
    overrides: tuple[Override, ...] = ()
    unit_weights: Mapping[FunctionalUnit, UnitWeight] = field(default_factory=dict)
    unit_labels: Mapping[str, UnitWeight] = field(default_factory=dict)
    name: str = "weights"
    # defaults + overrides depend only on the motion: computed once per motion
    _by_motion: dict[Motion, UnitWeight] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        missing = [k for k in STEP_KINDS if k not in self.defaults]
        if missing:
            raise ValueError(f"weight table lacks defaults for {', '.join(missing)}")

    def of(self, unit: FunctionalUnit) -> UnitWeight:
        """The weights of ``unit``: per-unit entry, else defaults with overrides applied."""
        exact = self.unit_weights.get(unit)
        if exact is None and self.unit_labels:
            exact = self.unit_labels.get(unit.label)
        if exact is not None:
            return exact
        weight = self._by_motion.get(unit.motion)
        if weight is None:
            weight = self._by_motion[unit.motion] = self._of_motion(unit.motion)
        return weight

    def _of_motion(self, motion: Motion) -> UnitWeight:
        kind = step_kind(motion)
        sr, eff = self.defaults[kind]
        origins = [f"{self.name}:{kind}"]
        for override in self.overrides:
            if override.matches(motion):
                sr = override.success_rate if override.success_rate is not None else sr
                eff = override.efficiency if override.efficiency is not None else eff
                origins.append(override.origin)
        return UnitWeight(sr, eff, " + ".join(origins))

    def with_unit_weights(self, weights: Mapping[FunctionalUnit, UnitWeight]) -> WeightTable:
        """A copy where ``weights`` (e.g. measured by the motion level) take precedence."""
        merged = dict(self.unit_weights)
        merged.update(weights)
        return replace(self, unit_weights=merged)


def _probability(value: Any, source: str, where: str | None, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 1:
        raise InputError(f"{key} must be a number in (0, 1], got {value!r}", source, where)
    return float(value)


def _pair(raw: Any, source: str, where: str | None, key: str) -> tuple[float, float]:
    if not isinstance(raw, Mapping) or set(raw) != {"success_rate", "efficiency"}:
        raise InputError(f"{key} must be {{success_rate: x, efficiency: y}}", source, where)
    return (
        _probability(raw["success_rate"], source, where, f"{key}.success_rate"),
        _probability(raw["efficiency"], source, where, f"{key}.efficiency"),
    )


def parse_weight_table(data: Any, source: str, node=None) -> WeightTable:
    if not isinstance(data, Mapping):
        raise InputError("a weight table is a mapping with 'defaults'", source, "line 1")
    unknown = sorted(set(data) - {"defaults", "overrides", "units", "description"})
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r}", source, yaml_line(yaml_child(node, unknown[0]))
        )
    raw_defaults = data.get("defaults")
    dnode = yaml_child(node, "defaults")
    if not isinstance(raw_defaults, Mapping):
        raise InputError("missing key 'defaults'", source)
    defaults = {}
    for kind, raw in raw_defaults.items():
        where = yaml_line(yaml_child(dnode, str(kind)))
        if kind not in STEP_KINDS:
            raise InputError(
                f"unknown step kind {kind!r} (known: {', '.join(STEP_KINDS)})", source, where
            )
        defaults[kind] = _pair(raw, source, where, f"defaults.{kind}")
    missing = [k for k in STEP_KINDS if k not in defaults]
    if missing:
        raise InputError(f"defaults lack step kind {missing[0]!r}", source, yaml_line(dnode))
    overrides = []
    for raw, where in _entries(data, "overrides", node, source):
        overrides.append(_parse_override(raw, source, where))
    units = {}
    for raw, where in _entries(data, "units", node, source):
        if not isinstance(raw, Mapping) or not isinstance(raw.get("unit"), str):
            raise InputError("a units entry needs 'unit' (a unit label)", source, where)
        extra = sorted(
            map(str, set(raw) - {"unit", "success_rate", "efficiency", "note", "trials"})
        )
        if extra:
            raise InputError(f"a units entry takes no key {extra[0]!r}", source, where)
        if "trials" in raw and not isinstance(raw["trials"], Mapping):
            raise InputError("'trials' must be a mapping (measure --trials)", source, where)
        sr = _probability(raw.get("success_rate"), source, where, "success_rate")
        eff = _probability(raw.get("efficiency"), source, where, "efficiency")
        note = _note(raw, source, where)
        origin = f"{os.path.basename(source)}:{where}" + (f" ({note})" if note else "")
        units[raw["unit"]] = UnitWeight(sr, eff, origin)
    return WeightTable(defaults, tuple(overrides), {}, units, name=os.path.basename(source))


def _entries(data: Mapping, key: str, node, source: str):
    """The items of the list ``key`` (absent or null: none), each with where it is."""
    raw = data.get(key)
    knode = yaml_child(node, key)
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise InputError(
            f"'{key}' must be a list, not {type(raw).__name__}", source, yaml_line(knode)
        )
    if len(raw) > MAX_WEIGHT_ENTRIES:
        raise InputError(
            f"{len(raw)} {key}; a weight table has at most {MAX_WEIGHT_ENTRIES}",
            source,
            yaml_line(knode),
        )
    nodes = knode.value if isinstance(knode, yaml.SequenceNode) else []
    return [
        (item, (yaml_line(nodes[i]) if i < len(nodes) else None) or f"{key} {i + 1}")
        for i, item in enumerate(raw)
    ]


def _note(raw: Mapping, source: str, where: str) -> str | None:
    note = raw.get("note")
    if note is not None and not isinstance(note, str):
        raise InputError(f"'note' must be text, not {type(note).__name__}", source, where)
    return note


def _match_text(key: str, value: Any, source: str, where: str) -> str:
    """A match value: a name, or (for part/parts/onto) a list of names."""
    if isinstance(value, list) and key in ("part", "parts", "onto"):
        if not value or not all(isinstance(v, str) for v in value):
            raise InputError(f"match {key}: expected a list of part names", source, where)
        return ",".join(value)
    if not isinstance(value, str):
        raise InputError(
            f"match {key}: expected a name, not {type(value).__name__} {value!r}", source, where
        )
    return value


def _parse_override(raw: Any, source: str, where: str) -> Override:
    if not isinstance(raw, Mapping) or not isinstance(raw.get("match"), Mapping):
        raise InputError("an override needs 'match' (a mapping)", source, where)
    extra = sorted(set(raw) - {"match", "success_rate", "efficiency", "note"})
    if extra:
        raise InputError(f"override takes no key {extra[0]!r}", source, where)
    match = []
    for key, value in raw["match"].items():
        if key not in MATCH_KEYS:
            raise InputError(
                f"unknown match key {key!r} (known: {', '.join(MATCH_KEYS)})", source, where
            )
        text = _match_text(key, value, source, where)
        if key in ("from", "to") and text not in LOCATIONS:
            raise InputError(f"unknown location {text!r} in match", source, where)
        if key in ("part", "parts") and not all(p in PARTS for p in text.split(",")):
            raise InputError(f"unknown part {text!r} in match", source, where)
        if key == "action" and text not in {a.value for a in Action}:
            raise InputError(f"unknown action {text!r} in match", source, where)
        if key == "step_kind" and text not in STEP_KINDS:
            raise InputError(f"unknown step kind {text!r} in match", source, where)
        match.append((key, text))
    if "success_rate" not in raw and "efficiency" not in raw:
        raise InputError("an override must set success_rate and/or efficiency", source, where)
    sr = (
        _probability(raw["success_rate"], source, where, "success_rate")
        if "success_rate" in raw
        else None
    )
    eff = (
        _probability(raw["efficiency"], source, where, "efficiency")
        if "efficiency" in raw
        else None
    )
    origin = f"{os.path.basename(source)}:{where}"
    note = _note(raw, source, where)
    if note:
        origin += f" ({note})"
    return Override(tuple(match), sr, eff, origin)


def load_weight_table(path: str | os.PathLike[str]) -> WeightTable:
    (data, node), source = read_yaml(path), str(path)
    return parse_weight_table(data, source, node)


def default_table_path() -> str:
    """``plans/weights/paper.yaml`` of the checkout (the table that reproduces the paper)."""
    from foon_drake.paths import plans_dir

    return str(plans_dir() / "weights" / "paper.yaml")


def paper_weights() -> WeightTable:
    return load_weight_table(default_table_path())

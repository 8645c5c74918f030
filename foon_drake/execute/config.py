"""Simulation settings: ``plans/simulation.yaml`` loaded into a frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir
from foon_drake.readers import read_yaml


def default_config_path() -> Path:
    return plans_dir() / "simulation.yaml"


@dataclass(frozen=True)
class SimConfig:
    """Contact, control, recording and outcome settings of a simulation run."""

    time_step: float
    contact_model: str
    discrete_contact_approximation: str
    sap_near_rigid_threshold: float
    relaxation_time: float
    arm_kp: tuple[float, ...]
    arm_kd: tuple[float, ...]
    finger_kp: float
    finger_kd: float
    grip_squeeze: float
    squeeze_ramp: float
    settle_time: float
    publish_rate: float
    camera_position: tuple[float, float, float]
    camera_target: tuple[float, float, float]
    position_tolerance: float
    angle_tolerance: float  # rad
    stock_tolerance: float
    stock_angle_tolerance: float  # rad
    held_tolerance: float


_SECTIONS = {
    "plant": (
        "time_step",
        "contact_model",
        "discrete_contact_approximation",
        "sap_near_rigid_threshold",
        "relaxation_time",
    ),
    "control": (
        "arm_kp",
        "arm_kd",
        "finger_kp",
        "finger_kd",
        "grip_squeeze",
        "squeeze_ramp",
        "settle_time",
    ),
    "recording": ("publish_rate", "camera_position", "camera_target"),
    "outcome": (
        "position_tolerance",
        "angle_tolerance_deg",
        "stock_tolerance",
        "stock_angle_tolerance_deg",
        "held_tolerance",
    ),
}
_STRINGS = {
    "contact_model": ("point", "hydroelastic", "hydroelastic_with_fallback"),
    "discrete_contact_approximation": ("", "tamsi", "sap", "similar", "lagged"),
}
_VECTORS = {"arm_kp": 7, "arm_kd": 7, "camera_position": 3, "camera_target": 3}
# Allowed ranges (low, high); a low bound in _OPEN_LOW excludes itself. Values outside make
# Drake fail without a name, divide by zero or simulate nonsense (docs/inputs.md).
_RANGES: dict[str, tuple[float, float]] = {
    "time_step": (0.0, 0.01),
    "sap_near_rigid_threshold": (0.0, 1.0),
    "relaxation_time": (0.0, 10.0),
    "arm_kp": (0.0, 1e6),
    "arm_kd": (0.0, 1e5),
    "finger_kp": (0.0, 1e6),
    "finger_kd": (0.0, 1e4),
    "grip_squeeze": (0.0, 0.025),
    "squeeze_ramp": (0.0, 1.0),
    "settle_time": (0.0, 60.0),
    "publish_rate": (0.0, 1000.0),
    "camera_position": (-100.0, 100.0),
    "camera_target": (-100.0, 100.0),
    "position_tolerance": (0.0, 0.1),
    "angle_tolerance_deg": (0.0, 180.0),
    "stock_tolerance": (0.0, 0.1),
    "stock_angle_tolerance_deg": (0.0, 180.0),
    "held_tolerance": (0.0, 0.1),
}
_OPEN_LOW = {
    "time_step",
    "arm_kp",
    "finger_kp",
    "squeeze_ramp",
    "publish_rate",
    "position_tolerance",
    "angle_tolerance_deg",
    "stock_tolerance",
    "stock_angle_tolerance_deg",
    "held_tolerance",
}


def load_config(path: str | Path | None = None) -> SimConfig:
    """Read and validate a simulation YAML; errors name the file and the key."""
    path = Path(path) if path else default_config_path()
    source = str(path)
    data, _ = read_yaml(path, "simulation settings file")
    if not isinstance(data, dict):
        raise InputError("expected a mapping of sections", source)
    values: dict[str, Any] = {}
    for section, keys in _SECTIONS.items():
        node = data.get(section)
        if not isinstance(node, dict):
            raise InputError("missing section", source, section)
        unknown = set(node) - set(keys)
        if unknown:
            raise InputError(f"unknown key(s) {sorted(unknown)}", source, section)
        for key in keys:
            if key not in node:
                raise InputError("missing key", source, f"{section}.{key}")
            values[key] = _value(node[key], key, source, f"{section}.{key}")
    unknown = set(data) - set(_SECTIONS)
    if unknown:
        raise InputError(f"unknown section(s) {sorted(unknown)}", source)
    values["angle_tolerance"] = math.radians(values.pop("angle_tolerance_deg"))
    values["stock_angle_tolerance"] = math.radians(values.pop("stock_angle_tolerance_deg"))
    return SimConfig(**values)


def _value(raw: Any, key: str, source: str, where: str) -> Any:
    if key in _STRINGS:
        if raw not in _STRINGS[key]:
            known = ", ".join(repr(v) for v in _STRINGS[key])
            raise InputError(f"expected one of {known}, got {raw!r}", source, where)
        return raw
    if key in _VECTORS:
        n = _VECTORS[key]
        if not (isinstance(raw, list) and len(raw) == n):
            raise InputError(f"expected a list of {n} numbers", source, where)
        return tuple(_number(v, key, source, f"{where}[{i}]") for i, v in enumerate(raw))
    return _number(raw, key, source, where)


def _number(raw: Any, key: str, source: str, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise InputError(f"expected a number, got {raw!r}", source, where)
    value = float(raw)
    low, high = _RANGES[key]
    open_low = key in _OPEN_LOW
    if not (math.isfinite(value) and (low < value if open_low else low <= value) and value <= high):
        bracket = "(" if open_low else "["
        raise InputError(f"must be in {bracket}{low:g}, {high:g}], got {raw!r}", source, where)
    return value

"""Simulation settings: ``plans/simulation.yaml`` loaded into a frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir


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
_STRINGS = {"contact_model", "discrete_contact_approximation"}
_VECTORS = {"arm_kp": 7, "arm_kd": 7, "camera_position": 3, "camera_target": 3}


def load_config(path: str | Path | None = None) -> SimConfig:
    """Read and validate a simulation YAML; errors name the file and the key."""
    path = Path(path) if path else default_config_path()
    source = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source) from None
    except yaml.YAMLError as exc:
        raise InputError(f"malformed YAML: {exc}", source) from None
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
        if not isinstance(raw, str):
            raise InputError("expected a string", source, where)
        return raw
    if key in _VECTORS:
        n = _VECTORS[key]
        if not (isinstance(raw, list) and len(raw) == n):
            raise InputError(f"expected a list of {n} numbers", source, where)
        return tuple(_number(v, source, where) for v in raw)
    value = _number(raw, source, where)
    if value < 0:
        raise InputError("must not be negative", source, where)
    return value


def _number(raw: Any, source: str, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise InputError(f"expected a number, got {raw!r}", source, where)
    return float(raw)

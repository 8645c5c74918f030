"""Motion-level settings from ``plans/motion.yaml`` (tolerances, candidates, safety factors)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir
from foon_drake.readers import read_yaml

DEFAULT_CONFIG = plans_dir() / "motion.yaml"


@dataclass(frozen=True)
class TrajoptConfig:
    control_points: int = 8
    collision_samples: int = 16
    clearance_margin: float = 0.004  # aim at the workcell's clearance + this
    influence_offset: float = 0.02
    major_iterations: int = 100
    max_duration: float = 6.0
    min_duration: float = 0.05
    retries: int = 2
    try_line: bool = True


@dataclass(frozen=True)
class TimingConfig:
    gridpoints: int = 120
    limit_margin: float = 0.97
    friction_safety: float = 0.5
    # Test-only: false plans carries of loose parts without the friction limit, to show in
    # physics what the limit prevents (tests/execute/test_loose_parts.py).
    carry_friction_limit: bool = True
    friction_polygon_sides: int = 8
    gravity: float = 9.81


@dataclass(frozen=True)
class ChecksConfig:
    max_tcp_step: float = 0.005
    limit_tolerance: float = 0.01
    contact_tolerance: float = 0.0005
    endpoint_tolerance: float = 1e-6
    time_step: float = 0.002


@dataclass(frozen=True)
class CandidatesConfig:
    ik_random_seeds: int = 1
    hold_height: float = 0.10
    hold_offset: float = 0.10


@dataclass(frozen=True)
class OutputConfig:
    rate_hz: float = 100.0


@dataclass(frozen=True)
class ContinuousConfig:
    """Continuous motion between gripper events (foon_drake.motion.continuous.fusing)."""

    enabled: bool = False  # plans/motion.yaml turns it on
    corridor_height: float = 0.04  # m above a grasp / place pose where the TCP stays on its
    corridor_tolerance: float = 0.002  # vertical line within this horizontal distance (m)
    blend_radius: float = 0.3  # rad (joint space), the largest corner blend on a free piece
    control_spacing: float = 0.02  # rad (joint space) between the fused B-spline's control points
    link_steps: bool = False  # two-arm schedule: an arm goes from step to step without home
    optimise_runs: bool = False  # one trajectory optimisation per fused run (whole_run.py)
    run_control_points: int = 16  # its B-spline's control points
    run_collision_samples: int = 24  # its clearance constraints between the corridors
    run_tcp_samples: int = 0  # its TCP-limit constraints, 0: none (segment/tcp_constraint.py)
    run_major_iterations: int = 100  # its SNOPT "Major iterations limit"


@dataclass(frozen=True)
class MotionConfig:
    trajopt: TrajoptConfig = TrajoptConfig()
    timing: TimingConfig = TimingConfig()
    checks: ChecksConfig = ChecksConfig()
    candidates: CandidatesConfig = CandidatesConfig()
    output: OutputConfig = OutputConfig()
    continuous: ContinuousConfig = ContinuousConfig()


# Upper bounds (positive and finite hold for every value); docs/inputs.md.
_AT_MOST = {
    "limit_margin": 1.0,
    "friction_safety": 1.0,
    "limit_tolerance": 1.0,
    "max_duration": 600.0,
    "control_points": 100,
    "collision_samples": 1000,
    "major_iterations": 10000,
    "retries": 100,
    "gridpoints": 10000,
    "friction_polygon_sides": 64,
    "clearance_margin": 0.1,
    "ik_random_seeds": 100,
    "rate_hz": 1000.0,
    "corridor_height": 0.5,
    "corridor_tolerance": 0.05,
    "blend_radius": 3.0,
    "control_spacing": 0.5,
    "run_control_points": 100,
    "run_collision_samples": 1000,
    "run_tcp_samples": 1000,
    "run_major_iterations": 10000,
}


# settings where 0 means "none" (every other number must be positive)
_MAY_BE_ZERO = {"run_tcp_samples"}


def _section(cls: type, raw: Any, source: str, key: str):
    if raw is None:
        return cls()
    if not isinstance(raw, dict):
        raise InputError(f"{key}: expected a mapping", source)
    known = {f.name: f for f in fields(cls)}
    values = {}
    for name, value in raw.items():
        if name not in known:
            raise InputError(f"{key}.{name}: unknown key (known: {', '.join(known)})", source)
        default = known[name].default
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise InputError(f"{key}.{name}: expected true or false, got {value!r}", source)
            values[name] = value
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{key}.{name}: expected a number, got {value!r}", source)
        if not math.isfinite(value) or value > _AT_MOST.get(name, math.inf):
            high = _AT_MOST.get(name, math.inf)
            raise InputError(
                f"{key}.{name}: must be finite and at most {high:g}, got {value!r}", source
            )
        if isinstance(default, int) and not isinstance(default, bool):
            if int(value) != value:
                raise InputError(f"{key}.{name}: expected an integer, got {value!r}", source)
            value = int(value)
        if value < 0 or (value == 0 and name not in _MAY_BE_ZERO):
            what = "at least 0" if name in _MAY_BE_ZERO else "positive"
            raise InputError(f"{key}.{name}: must be {what}, got {value!r}", source)
        values[name] = float(value) if isinstance(default, float) else value
    return cls(**values)


def load_config(path: str | Path = DEFAULT_CONFIG) -> MotionConfig:
    """Read and validate the motion settings (one-line InputError on anything wrong)."""
    source = str(path)
    data = read_yaml(path, "motion settings file")[0] or {}
    if not isinstance(data, dict):
        raise InputError("expected a mapping at the top level", source)
    sections = {f.name: f.type for f in fields(MotionConfig)}
    for key in data:
        if key not in sections:
            raise InputError(f"{key}: unknown section (known: {', '.join(sections)})", source)
    classes = {
        "trajopt": TrajoptConfig,
        "timing": TimingConfig,
        "checks": ChecksConfig,
        "candidates": CandidatesConfig,
        "output": OutputConfig,
        "continuous": ContinuousConfig,
    }
    return MotionConfig(**{k: _section(c, data.get(k), source, k) for k, c in classes.items()})

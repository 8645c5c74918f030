"""Motion-level settings (tolerances, candidates, safety factors): the schema of
``plans/motion.yaml``, read by the typed loader of :mod:`foon_drake.settings`.

The defaults here are the one source: the shipped file states the same values, with their
comments (tests/motion/test_bounds_and_config.py checks that they agree), so a library call
without a config plans the same robot as the CLI. Every number is positive and finite; the
upper bounds keep a typo from asking for hours of planning (docs/inputs.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from foon_drake.paths import plans_dir
from foon_drake.settings import load_settings, setting

DEFAULT_CONFIG = plans_dir() / "motion.yaml"


@dataclass(frozen=True)
class TrajoptConfig:
    control_points: int = setting(8, hi=100)
    collision_samples: int = setting(16, hi=1000)
    clearance_margin: float = setting(0.004, hi=0.1)  # aim at the workcell's clearance + this
    influence_offset: float = setting(0.02)
    major_iterations: int = setting(100, hi=10000)
    max_duration: float = setting(6.0, hi=600.0)
    min_duration: float = setting(0.05)
    retries: int = setting(2, hi=100)
    try_line: bool = True


@dataclass(frozen=True)
class TimingConfig:
    gridpoints: int = setting(120, hi=10000)
    limit_margin: float = setting(0.995, hi=1.0)
    friction_safety: float = setting(0.5, hi=1.0)
    # Test-only: false plans carries of loose parts without the friction limit, to show in
    # physics what the limit prevents (tests/execute/test_loose_parts.py).
    carry_friction_limit: bool = True
    friction_polygon_sides: int = setting(8, hi=64)
    gravity: float = setting(9.81)


@dataclass(frozen=True)
class ChecksConfig:
    max_tcp_step: float = setting(0.005)
    limit_tolerance: float = setting(0.01, hi=1.0)
    contact_tolerance: float = setting(0.0005)
    endpoint_tolerance: float = setting(1e-6)
    time_step: float = setting(0.002)


@dataclass(frozen=True)
class CandidatesConfig:
    ik_random_seeds: int = setting(1, hi=100)
    hold_height: float = setting(0.10)
    hold_offset: float = setting(0.10)


@dataclass(frozen=True)
class OutputConfig:
    rate_hz: float = setting(100.0, hi=1000.0)


@dataclass(frozen=True)
class ContinuousConfig:
    """Continuous motion between gripper events (foon_drake.motion.continuous.fusing)."""

    enabled: bool = True  # the arm stops only where the gripper opens or closes
    corridor_height: float = setting(0.04, hi=0.5)  # m above a grasp / place pose where the
    corridor_tolerance: float = setting(0.002, hi=0.05)  # TCP keeps within this of its line
    blend_radius: float = setting(0.3, hi=3.0)  # rad (joint space), largest corner blend
    control_spacing: float = setting(0.02, hi=0.5)  # rad between fused control points
    link_steps: bool = True  # two-arm schedule: an arm goes from step to step without home
    optimise_runs: bool = True  # one trajectory optimisation per fused run (whole_run.py)
    run_control_points: int = setting(16, hi=100)  # its B-spline's control points
    run_collision_samples: int = setting(24, hi=1000)  # its clearance constraints
    # its TCP-limit constraints, 0: none (segment/tcp_constraint.py)
    run_tcp_samples: int = setting(12, hi=1000, open_lo=False)
    run_major_iterations: int = setting(40, hi=10000)  # its SNOPT "Major iterations limit"


@dataclass(frozen=True)
class MotionConfig:
    trajopt: TrajoptConfig = field(default_factory=TrajoptConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    checks: ChecksConfig = field(default_factory=ChecksConfig)
    candidates: CandidatesConfig = field(default_factory=CandidatesConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    continuous: ContinuousConfig = field(default_factory=ContinuousConfig)


def load_motion_config(path: str | Path = DEFAULT_CONFIG) -> MotionConfig:
    """Read and validate motion settings (one-line InputError naming the file and key)."""
    return load_settings(MotionConfig, path, "motion settings file")

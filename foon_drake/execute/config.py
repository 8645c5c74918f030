"""Simulation settings: the schema of ``plans/simulation.yaml`` (foon_drake.settings reads it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from foon_drake.paths import plans_dir
from foon_drake.settings import load_settings, setting

CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
APPROXIMATIONS = ("", "tamsi", "sap", "similar", "lagged")
DEGREE = math.pi / 180.0  # the file states angles in degrees


def default_config_path() -> Path:
    return plans_dir() / "simulation.yaml"


@dataclass(frozen=True)
class SimConfig:
    """Contact, control, recording and outcome settings of a simulation run. The defaults
    are the one source (plans/simulation.yaml states them, with the measurements behind
    them; tests/execute/test_inputs.py checks that they agree). The ranges keep values out
    that make Drake fail without a name, divide by zero or simulate nonsense
    (docs/inputs.md)."""

    time_step: float = setting(0.002, section="plant", hi=0.01)
    contact_model: str = setting(
        "hydroelastic_with_fallback", section="plant", choices=CONTACT_MODELS
    )
    discrete_contact_approximation: str = setting("lagged", section="plant", choices=APPROXIMATIONS)
    sap_near_rigid_threshold: float = setting(0.1, section="plant", hi=1.0, open_lo=False)
    relaxation_time: float = setting(0.01, section="plant", hi=10.0, open_lo=False)
    arm_kp: tuple[float, ...] = setting(
        (4000.0, 4000.0, 2500.0, 2500.0, 800.0, 800.0, 400.0), section="control", hi=1e6, length=7
    )
    arm_kd: tuple[float, ...] = setting(
        (120.0, 120.0, 80.0, 80.0, 20.0, 20.0, 8.0),
        section="control",
        hi=1e5,
        open_lo=False,
        length=7,
    )
    finger_kp: float = setting(2000.0, section="control", hi=1e6)
    finger_kd: float = setting(20.0, section="control", hi=1e4, open_lo=False)
    grip_squeeze: float = setting(0.012, section="control", hi=0.025, open_lo=False)
    squeeze_ramp: float = setting(0.05, section="control", hi=1.0)
    settle_time: float = setting(0.5, section="control", hi=60.0, open_lo=False)
    publish_rate: float = setting(30.0, section="recording", hi=1000.0)
    camera_position: tuple[float, float, float] = setting(
        (1.05, -0.62, 1.28), section="recording", lo=-100.0, hi=100.0, open_lo=False, length=3
    )
    camera_target: tuple[float, float, float] = setting(
        (0.30, 0.0, 0.80), section="recording", lo=-100.0, hi=100.0, open_lo=False, length=3
    )
    position_tolerance: float = setting(0.005, section="outcome", hi=0.1)
    angle_tolerance: float = setting(  # rad
        5.0 * DEGREE, section="outcome", hi=180.0, key="angle_tolerance_deg", scale=DEGREE
    )
    stock_tolerance: float = setting(0.005, section="outcome", hi=0.1)
    stock_angle_tolerance: float = setting(  # rad
        5.0 * DEGREE, section="outcome", hi=180.0, key="stock_angle_tolerance_deg", scale=DEGREE
    )
    held_tolerance: float = setting(0.010, section="outcome", hi=0.1)


def load_sim_config(path: str | Path | None = None) -> SimConfig:
    """Read and validate a simulation YAML; errors name the file and the key."""
    path = Path(path) if path else default_config_path()
    return load_settings(SimConfig, path, "simulation settings file")

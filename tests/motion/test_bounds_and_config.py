"""Pure-Python parts: time bounds, the motion settings, taught via-points."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from foon_drake.errors import InputError
from foon_drake.motion.bounds import (
    rest_to_rest_time,
    segment_lower_bound,
    synchronised_trapezoid_time,
)
from foon_drake.motion.candidates.taught import load_taught, parse_taught
from foon_drake.motion.config import load_motion_config


def test_rest_to_rest_closed_forms() -> None:
    # triangle: d = 0.1, a = 10 -> t = 2 sqrt(d / a) = 0.2; trapezoid: d = 10, v = 1, a = 10
    t = rest_to_rest_time(np.array([0.1, 10.0]), np.array([1.0, 1.0]), np.array([10.0, 10.0]))
    assert t == pytest.approx([0.2, 10.1])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-3, 3), min_size=7, max_size=7),
    st.lists(st.floats(-3, 3), min_size=7, max_size=7),
)
@example([0.0] * 7, [0.0] * 6 + [5e-324])  # found by hypothesis: v / d overflowed to NaN
def test_line_trapezoid_never_beats_the_bound(q0, q1) -> None:
    v, a = np.full(7, 3.14), np.array([15, 15.5, 20.5, 20.5, 46.5, 46.5, 46.5])
    lb = segment_lower_bound(np.array(q0), np.array(q1), v, a)
    assert synchronised_trapezoid_time(np.array(q0), np.array(q1), v, a) >= lb - 1e-9


def test_shipped_config_and_taught_files_load() -> None:
    cfg = load_motion_config()
    assert 0 < cfg.timing.limit_margin <= 1
    taught = load_taught()
    assert taught and taught[0].arm in ("r", "l") and len(taught[0].q) == 7


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("taught: 3", "expected a mapping with one key 'taught'"),
        ("taught:\n  - {name: a, arm: x, joints_deg: [0,0,0,0,0,0,0]}", "taught[0].arm"),
        ("taught:\n  - {name: a, arm: r, joints_deg: [0,0,0]}", "taught[0].joints_deg"),
        (
            "taught:\n  - {name: a, arm: r, joints_deg: [0,0,0,0,0,0,999]}",
            "outside the joint limits",
        ),
        ("taught:\n  - {name: a, arm: r}", "missing key 'joints_deg'"),
        ("taught:\n  - {name: a, arm: r, joints_deg: [0,0,0,0,0,0,0], colour: red}", "unknown key"),
    ],
)
def test_taught_errors_are_one_line(text: str, message: str) -> None:
    with pytest.raises(InputError) as exc:
        parse_taught(text, "t.yaml")
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_config_rejects_unknown_keys(tmp_path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("timing: {gridpoint: 3}\n")
    with pytest.raises(InputError, match=r"timing\.gridpoint: unknown key"):
        load_motion_config(p)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("continuous: {enabled: 1}", r"continuous\.enabled: expected true or false"),
        (
            "continuous: {corridor_height: -0.04}",
            r"continuous\.corridor_height: must be in \(0, 0\.5\], got -0\.04",
        ),
        (
            "continuous: {corridor_tolerance: 0.5}",
            r"continuous\.corridor_tolerance: must be in \(0, 0\.05\]",
        ),
        ("checks: {time_step: .inf}", r"checks\.time_step: must be positive, got inf"),
        ("continuous: {corridor: 0.04}", r"continuous\.corridor: unknown key"),
        (
            "continuous: {run_tcp_samples: -1}",
            r"continuous\.run_tcp_samples: must be in \[0, 1000\]",
        ),
        ("continuous: {run_control_points: 0}", r"run_control_points: must be in \(0, 100\]"),
        ("timing: 3", r"timing: expected a mapping"),
        ("motion: {}", r"motion: unknown key"),
        ("continuous: {run_major_iterations: 2.5}", r"run_major_iterations: expected an integer"),
    ],
)
def test_continuous_settings_are_validated(tmp_path, text: str, message: str) -> None:
    p = tmp_path / "m.yaml"
    p.write_text(text + "\n")
    with pytest.raises(InputError, match=message):
        load_motion_config(p)
    shipped = load_motion_config().continuous
    assert shipped.enabled and shipped.corridor_height == 0.04
    assert shipped.corridor_tolerance == 0.002
    assert shipped.run_tcp_samples == 12 and shipped.run_major_iterations == 40


def test_no_cartesian_constraints_is_a_valid_setting(tmp_path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("continuous: {run_tcp_samples: 0}\n")
    assert load_motion_config(p).continuous.run_tcp_samples == 0


def test_the_shipped_settings_are_the_defaults() -> None:
    """One source: plans/motion.yaml states the dataclass defaults (a library call without
    a config plans the same robot as the CLI)."""
    from foon_drake.motion.config import MotionConfig

    assert load_motion_config() == MotionConfig()

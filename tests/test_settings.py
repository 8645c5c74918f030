"""The typed settings loader (foon_drake/settings.py) on a small schema of its own: defaults,
sections (nested and named by fields), bounds, choices, vectors, units, and one-line errors
naming the file and the key."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import pytest

from foon_drake.errors import InputError
from foon_drake.settings import SettingError, setting, settings_from


@dataclass(frozen=True)
class Inner:
    steps: int = setting(4, hi=10)
    on: bool = True


@dataclass(frozen=True)
class Schema:
    gain: float = setting(section="control", hi=5.0)  # required
    mode: str = setting("fast", section="control", choices=("fast", "slow"))
    at: tuple[float, float] = setting(
        (0.0, 1.0), section="control", lo=-2.0, open_lo=False, length=2
    )
    angle: float = setting(90.0 * math.pi / 180, key="angle_deg", hi=180.0, scale=math.pi / 180)
    inner: Inner = field(default_factory=Inner)


def test_defaults_and_conversions() -> None:
    s = settings_from(Schema, {"control": {"gain": 2}, "angle_deg": 45}, "s.yaml")
    assert s == Schema(gain=2.0, angle=45 * math.pi / 180)
    assert isinstance(s.gain, float) and s.inner == Inner()
    s = settings_from(
        Schema, {"control": {"gain": 1, "at": [-2, 0.5]}, "inner": {"steps": 7.0}}, "s"
    )
    assert s.at == (-2.0, 0.5) and s.inner.steps == 7 and isinstance(s.inner.steps, int)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({}, "s.yaml: control: missing section"),
        ({"control": {}}, "s.yaml: control.gain: missing key"),
        ({"control": {"gain": 0}}, r"s.yaml: control.gain: must be in \(0, 5\], got 0"),
        ({"control": {"gain": float("nan")}}, "control.gain: must be in"),
        ({"control": {"gain": True}}, "control.gain: expected a number, got True"),
        (
            {"control": {"gain": 1, "gian": 1}},
            r"control.gian: unknown key \(known: at, gain, mode\)",
        ),
        ({"control": {"gain": 1, "mode": "x"}}, "control.mode: expected one of 'fast', 'slow'"),
        ({"control": {"gain": 1, "at": [0]}}, "control.at: expected a list of 2 numbers"),
        ({"control": {"gain": 1, "at": [0, -3]}}, r"control.at\[1\]: must be at least -2, got -3"),
        ({"control": {"gain": 1}, "inner": {"steps": 2.5}}, "inner.steps: expected an integer"),
        ({"control": {"gain": 1}, "inner": {"on": 1}}, "inner.on: expected true or false"),
        ({"control": {"gain": 1}, "inner": 3}, "inner: expected a mapping"),
        ({"control": {"gain": 1}, "angle": 1}, "angle: unknown key"),
        ([], "s.yaml: top level: expected a mapping"),
    ],
)
def test_every_error_is_one_line_naming_file_and_key(data, message: str) -> None:
    with pytest.raises(InputError, match=message) as err:
        settings_from(Schema, data, "s.yaml")
    assert "\n" not in str(err.value)


def test_the_camera_file_through_the_same_loader(tmp_path) -> None:
    from foon_drake.paths import plans_dir
    from foon_drake.perceive.calibration import load_camera_settings

    shipped = load_camera_settings()
    assert (shipped.calibration.width, shipped.calibration.height) == (640, 480)
    assert shipped.rate_hz == 30.0 and shipped.depth_range == (0.3, 4.0)
    text = (plans_dir() / "camera.yaml").read_text(encoding="utf-8")
    for old, new, message in [
        ("width: 640", "width: -640", r"camera\.width: must be in \(0, 100000\]"),
        ("rate_hz: 30.0", "rate: 30.0", r"camera\.rate: unknown key"),
        ("blur_sigma_px: 0.5", "blur_sigma_px: -1", r"noise\.blur_sigma_px: must be in \[0"),
        ("depth_range: [0.3, 4.0]", "depth_range: [4.0, 0.3]", r"camera\.depth_range: must be"),
        ("look_at: [0.40, 0.0, 0.75]", "look_at: [0.40, 0.0, 1.75]", "camera pose: the camera"),
    ]:
        assert old in text
        bad = tmp_path / "camera.yaml"
        bad.write_text(text.replace(old, new), encoding="utf-8")
        with pytest.raises(InputError, match=message) as err:
            load_camera_settings(bad)
        assert str(bad) in str(err.value) and "\n" not in str(err.value)


class Side(enum.StrEnum):
    LEFT = "l"
    RIGHT = "r"


@dataclass(frozen=True)
class Slot:
    index: int = setting(key="slot", lo=1, open_lo=False)
    side: Side = setting()
    note: str | None = setting(None)


@dataclass(frozen=True)
class Part:
    name: str = setting(from_key=True)
    mass: float = setting()


@dataclass(frozen=True)
class Layout:
    parts: Mapping[str, Part]
    slots: tuple[Slot, ...]

    def validate(self) -> None:
        for i, slot in enumerate(self.slots):
            if slot.index > len(self.parts):
                raise SettingError(f"slots[{i}].slot", f"no part for slot {slot.index}")


def test_collections_of_sections_and_cross_checks() -> None:
    data = {"parts": {"A": {"mass": 1}, "B": {"mass": 2}}, "slots": [{"slot": 2, "side": "l"}]}
    out = settings_from(Layout, data, "l.yaml")
    assert out.parts["B"] == Part("B", 2.0) and out.slots == (Slot(2, Side.LEFT),)
    assert isinstance(out.slots[0].side, Side) and out.slots[0].note is None
    for bad, message in [
        ({"parts": {"A": {}}, "slots": []}, "l.yaml: parts.A.mass: missing key"),
        ({"parts": {}, "slots": [{"slot": 1, "side": "x"}]}, r"slots\[0\].side: expected one of"),
        ({"parts": {}, "slots": [{"slot": 0, "side": "l"}]}, r"slots\[0\].slot: must be at least"),
        ({"parts": {}, "slots": [{"slot": 1, "side": "l"}]}, r"slots\[0\].slot: no part for"),
        ({"parts": {}, "slots": {"slot": 1}}, "slots: expected a list"),
        ({"parts": [], "slots": []}, "parts: expected a mapping"),
        ({"parts": {}, "slots": [{"slot": 1, "side": "l", "note": 3}]}, "note: expected a non"),
        ({"parts": {}}, "slots: missing key"),
    ]:
        with pytest.raises(InputError, match=message) as err:
            settings_from(Layout, bad, "l.yaml")
        assert "\n" not in str(err.value)

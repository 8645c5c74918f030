"""The randomisation of physics trials: ``plans/trials.yaml`` (docs/trials.md) - the
distributions the blocks' poses, friction and mass and the arms' joint offsets and gains are
drawn from, one :class:`Dist` each - read and validated into a :class:`Randomisation`.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir
from foon_drake.settings import load_settings, setting

DEGREE = math.pi / 180  # the file states angles in degrees


@dataclass(frozen=True)
class Dist:
    """A zero-mean distribution: ``uniform`` on [-scale, scale], ``normal`` with sigma =
    ``scale`` (cut at 3 sigma, so nothing absurd is drawn), or ``none`` (always 0)."""

    kind: str
    scale: float

    @classmethod
    def from_setting(cls, raw: Any, rules, source: str, where: str) -> Dist:
        """``{distribution: uniform, half_width: x}``, ``{distribution: normal, sigma: x}``
        or ``{distribution: none}``; x at most ``rules["hi"]`` (a normal's 3 sigma), in the
        file's unit, times ``rules["scale"]`` to SI (foon_drake.settings calls it)."""
        return _dist(raw, source, where, rules.get("scale", 1.0), rules["hi"])

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        if self.kind == "none" or self.scale == 0.0:
            return np.zeros(size)
        if self.kind == "uniform":
            return rng.uniform(-self.scale, self.scale, size)
        return np.clip(rng.normal(0.0, self.scale, size), -3 * self.scale, 3 * self.scale)


@dataclass(frozen=True, kw_only=True)
class Randomisation:
    """The randomised conditions of a trial (SI units: m, rad; factors relative): the schema
    of plans/trials.yaml (read by foon_drake.settings; the largest scale of each in the
    file's unit)."""

    seed: int = setting(0, hi=2**63 - 1, open_lo=False)  # the default (``--seed`` overrides)
    # each block's x and y offset from its nominal pose (m; mm in the file)
    position: Dist = setting(section="pose", key="position_mm", hi=20.0, scale=1e-3)
    # each block's rotation about z (rad; degrees in the file)
    yaw: Dist = setting(section="pose", key="yaw_deg", hi=45.0, scale=DEGREE)
    friction: Dist = setting(section="blocks", hi=0.9)  # friction coefficient x (1 + draw)
    mass: Dist = setting(section="blocks", hi=0.9)  # each block's mass x (1 + draw)
    # each arm joint's calibration offset (rad; degrees in the file), constant in a trial
    joint_offset: Dist = setting(section="arms", key="joint_offset_deg", hi=2.0, scale=DEGREE)
    gain: Dist = setting(section="arms", hi=0.9)  # each arm's PD gains x (1 + draw)
    description: str = ""  # what the file randomises, for people
    source: str = setting("", internal=True)  # the file it was read from

    def digest(self) -> str:
        """SHA-256 of the distributions as parsed (not the file's comments, name or seed)."""
        body = {k: asdict(v) for k in DIST_FIELDS for v in [getattr(self, k)]}
        text = repr(sorted((k, sorted(v.items())) for k, v in body.items()))
        return hashlib.sha256(text.encode()).hexdigest()


DIST_FIELDS = ("position", "yaw", "friction", "mass", "joint_offset", "gain")


def default_randomisation_path() -> Path:
    return plans_dir() / "trials.yaml"


def load_randomisation(path: str | Path | None = None) -> Randomisation:
    """Read and validate a randomisation YAML (format: plans/trials.yaml, docs/trials.md);
    every error is one InputError naming the file and the key."""
    path = Path(path) if path else default_randomisation_path()
    return replace(load_settings(Randomisation, path, "randomisation file"), source=str(path))


def _dist(raw: Any, source: str, where: str, factor: float, largest: float) -> Dist:
    if raw is None:
        raise InputError("missing key", source, where)
    if not isinstance(raw, dict) or "distribution" not in raw:
        raise InputError(
            "expected {distribution: uniform, half_width: x} or {distribution: normal, "
            "sigma: x} or {distribution: none}",
            source,
            where,
        )
    kind = raw["distribution"]
    keys = {"uniform": "half_width", "normal": "sigma", "none": None}
    if kind not in keys:
        raise InputError(
            f"distribution must be uniform, normal or none, got {kind!r}", source, where
        )
    want = {"distribution"} | ({keys[kind]} if keys[kind] else set())
    if set(raw) != want:
        raise InputError(f"expected the keys {sorted(want)}, got {sorted(raw)}", source, where)
    if kind == "none":
        return Dist("none", 0.0)
    value = raw[keys[kind]]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{keys[kind]} must be a number, got {value!r}", source, where)
    cap = largest / 3 if kind == "normal" else largest  # a normal draw is cut at 3 sigma
    if not 0 <= value <= cap:
        raise InputError(f"{keys[kind]} must be in [0, {cap:g}], got {value!r}", source, where)
    return Dist(kind, float(value) * factor)

"""Part and hand pose tracks: the in-memory form of a recording (docs/recordings.md).

A :class:`Recording` holds one :class:`Track` per part instance (``O3-2``: type ``O3``,
instance 2) and per tracked hand (``left``, ``right``). Each track is a time series of
positions (metres, world frame of plans/workcell.yaml) and unit quaternions ``(w, x, y, z)``;
a hand's orientation may be unknown (NaN). A missing sample means "not seen".

:class:`TrackBuilder` collects samples from a reader in file order and checks what every
format needs: finite numbers, known part names, time that never runs backwards, no part in
two places at the same instant. Every problem is an :class:`~foon_drake.errors.InputError`
naming the file, the line or topic, the part and the time.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.model import PARTS, names_text

HANDS: tuple[str, ...] = ("left", "right")
HAND_PREFIX = "hand_"
PART_NAME_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)-([1-9][0-9]*)$")
# Two samples of one part at the same instant farther apart than this: two places at once.
SAME_INSTANT_DISTANCE = 0.010
# A quaternion whose norm is farther from 1 than this is not a unit quaternion.
QUATERNION_NORM_TOLERANCE = 0.05


def part_type(name: str) -> str:
    """``"O3-2"`` -> ``"O3"`` (the name must be valid)."""
    return name.split("-", 1)[0]


def check_part_name(name: str, when: str = "", types: tuple[str, ...] = PARTS) -> str | None:
    """``None`` if ``name`` is a valid instance name of one of ``types`` (the workcell's part
    types, default the paper's), else what is wrong with it."""
    match = PART_NAME_RE.match(name)
    if match is None:
        return (
            f"unknown part {name!r}{when} (expected <type>-<instance> like O3-2, "
            "or hand_left/hand_right)"
        )
    if match.group(1) not in types:
        known = names_text(types)
        return f"unknown part type {match.group(1)!r} in {name!r}{when} (types are {known})"
    return None


@dataclass(frozen=True, eq=False)
class Track:
    """Samples of one part or hand, sorted by time: ``t`` (n,), ``xyz`` (n, 3), ``quat`` (n, 4)."""

    name: str
    t: np.ndarray
    xyz: np.ndarray
    quat: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def same_as(self, other: Track, tol: float = 0.0) -> bool:
        """Equal names and samples (within ``tol``; NaN equals NaN)."""
        return (
            self.name == other.name
            and self.t.shape == other.t.shape
            and np.allclose(self.t, other.t, atol=tol, rtol=0)
            and np.allclose(self.xyz, other.xyz, atol=tol, rtol=0)
            and np.allclose(self.quat, other.quat, atol=tol, rtol=0, equal_nan=True)
        )


@dataclass(frozen=True, eq=False)
class Recording:
    """Every track of one demonstration; ``source`` names the file or bag directory."""

    source: str
    parts: Mapping[str, Track]
    hands: Mapping[str, Track] = field(default_factory=dict)

    @property
    def start(self) -> float:
        return min(float(tr.t[0]) for tr in self.tracks())

    @property
    def end(self) -> float:
        return max(float(tr.t[-1]) for tr in self.tracks())

    def tracks(self) -> list[Track]:
        return [*self.parts.values(), *self.hands.values()]

    def sample_count(self) -> int:
        return sum(len(tr) for tr in self.tracks())

    def same_as(self, other: Recording, tol: float = 0.0) -> bool:
        return (
            sorted(self.parts) == sorted(other.parts)
            and sorted(self.hands) == sorted(other.hands)
            and all(self.parts[n].same_as(other.parts[n], tol) for n in self.parts)
            and all(self.hands[n].same_as(other.hands[n], tol) for n in self.hands)
        )


def track_label(name: str, is_hand: bool) -> str:
    """The name a format uses for a track: ``O3-2`` or ``hand_left``."""
    return f"{HAND_PREFIX}{name}" if is_hand else name


class TrackBuilder:
    """Collects samples in file order and builds a checked :class:`Recording`.

    ``ordered_globally``: time must not decrease from one sample to the next over the whole
    input (a CSV file); otherwise only within each track (one bag topic per track).
    """

    def __init__(self, source: str, ordered_globally: bool, types: tuple[str, ...] = PARTS):
        self.source = source
        self.ordered_globally = ordered_globally
        self.types = types  # the workcell's part types
        self._samples: dict[tuple[str, bool], list[tuple[float, float, float, float, ...]]] = {}
        self._last_t: float | None = None

    def fail(self, message: str, where: str | None) -> InputError:
        return InputError(message, self.source, where)

    def add(
        self,
        name: str,
        is_hand: bool,
        t: float,
        xyz: tuple[float, float, float],
        quat: tuple[float, float, float, float] | None,
        where: str | None,
    ) -> None:
        """One sample; ``quat`` ``None`` means unknown (hands only); ``where`` is "line 7"."""
        label = track_label(name, is_hand)
        if not is_hand and (problem := check_part_name(name, f" at t={t:.3f}", self.types)):
            raise self.fail(problem, where)
        if not math.isfinite(t):
            raise self.fail(f"{label}: time is not a finite number ({t})", where)
        if not all(math.isfinite(v) for v in xyz):
            raise self.fail(f"{label} at t={t:.3f}: position is not finite {xyz}", where)
        if quat is None:
            if not is_hand:
                raise self.fail(f"{label} at t={t:.3f}: a part needs an orientation", where)
            quat = (math.nan,) * 4
        else:
            if not all(math.isfinite(v) for v in quat):
                raise self.fail(f"{label} at t={t:.3f}: orientation is not finite {quat}", where)
            norm = math.sqrt(sum(v * v for v in quat))
            if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
                raise self.fail(
                    f"{label} at t={t:.3f}: orientation is not a unit quaternion (norm {norm:.3f})",
                    where,
                )
            if abs(norm - 1.0) > 1e-5:  # keep written values exact; normalise real drift
                quat = tuple(v / norm for v in quat)  # type: ignore[assignment]
        key = (name, is_hand)
        samples = self._samples.setdefault(key, [])
        previous = self._last_t if self.ordered_globally else (samples[-1][0] if samples else None)
        if previous is not None and t < previous:
            raise self.fail(
                f"{label}: time runs backwards, t={t:.6f} after t={previous:.6f} "
                "(samples must be sorted by time)",
                where,
            )
        if samples and samples[-1][0] == t:
            last = samples[-1]
            gap = math.dist(last[1:4], xyz)
            if gap > SAME_INSTANT_DISTANCE:
                raise self.fail(
                    f"{label} in two places at once at t={t:.3f}: "
                    f"({_fmt(last[1:4])}) and ({_fmt(xyz)}), {1000 * gap:.0f} mm apart",
                    where,
                )
            self._last_t = t
            return  # a repeated sample of the same pose: keep the first
        samples.append((t, *xyz, *quat))
        self._last_t = t

    def build(self) -> Recording:
        if not self._samples:
            raise self.fail("empty recording: no samples", None)
        parts: dict[str, Track] = {}
        hands: dict[str, Track] = {}
        for (name, is_hand), rows in sorted(self._samples.items()):
            a = np.asarray(rows, dtype=float)
            track = Track(name, a[:, 0].copy(), a[:, 1:4].copy(), a[:, 4:8].copy())
            (hands if is_hand else parts)[name] = track
        if not parts:
            raise self.fail("no part tracks, only hands", None)
        return Recording(self.source, parts, hands)


def _fmt(xyz) -> str:
    return ", ".join(f"{v:.3f}" for v in xyz)

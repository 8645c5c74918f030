"""Segmentation: part pose tracks -> the steps of a demonstration (docs/recordings.md).

The method, per part instance, then for the whole scene:

1. **Clean.** A track that keeps jumping to another place and back is a part in two places
   at once (an error). A sample farther than ``outlier_distance`` from the median of its
   neighbours (two each side, within ``neighbour_time``) is an outlier and dropped.
2. **Rests.** Positions are median-smoothed; a sample is *still* when the smoothed position
   moves less than ``still_distance`` within ``still_window`` either side. Runs of still
   samples (split at gaps longer than ``split_gap``) lasting ``min_rest_duration`` are rests;
   a run during which a tracked hand stays at the part is the part being held, not a rest.
3. **Places.** Each rest is mapped to the nearest stock slot or grid cell (within
   ``place_tolerance`` of its centre, in the layout's geometry); consecutive rests at the same
   place and height are one rest (a nudge, a dropout, or a lift put back: a no-op, reported).
4. **Manipulations.** A change of rest is a transit of that part. Transits that overlap in
   time and go from the same place to the same place are one manipulation (a component
   moved rigidly); two transits that leave and return to the same cell with their levels
   exchanged are a switch.
5. **Replay.** Manipulations, ordered by when they ended, are replayed on the parts: the
   moved parts must be the top of their stack, and each part must arrive at the height of the
   stack it lands on (``level_tolerance`` of a part height), else it was released in mid-air.

Every ambiguity left is an :class:`~foon_drake.errors.InputError` naming the part and time.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.demo import Demonstration, Step
from foon_drake.foon.model import STOCK, Action, AssemblyState
from foon_drake.perceive.tracks import Recording, Track, part_type
from foon_drake.workcell.layout import Workcell, load_layout

# Below this confidence a step is flagged for review.
LOW_CONFIDENCE = 0.5


@dataclass(frozen=True)
class Thresholds:
    """Every tunable of the segmentation, in SI units (documented in docs/recordings.md)."""

    outlier_distance: float = 0.025  # a sample this far from its neighbours' median: dropped
    neighbour_samples: int = 2  # neighbours each side for the median
    neighbour_time: float = 0.3  # ... if within this time
    flicker_distance: float = 0.04  # a sample this far from both neighbours, which agree ...
    flicker_count: int = 5  # ... this often within a second ...
    flicker_fraction: float = 0.3  # ... and for this fraction of the samples: two places

    still_window: float = 0.15  # s each side
    still_distance: float = 0.010  # smoothed motion within the window for "still"
    join_distance: float = 0.015  # consecutive still samples farther apart start a new rest
    split_gap: float = 0.3  # s without samples also starts a new rest
    min_rest_duration: float = 0.2  # s
    min_rest_samples: int = 3
    hold_distance: float = 0.07  # a hand this close to a still part holds it ...
    hold_fraction: float = 0.8  # ... for this fraction of the rest: held, not resting
    hold_margin: float = 0.3  # s: hand samples this long before and after count too
    place_tolerance: float = 0.034  # a rest must be this close to a slot or cell centre
    place_safe: float = 0.020  # closer than this: full confidence
    level_tolerance: float = 0.45  # height error allowed, as a fraction of the part height
    level_safe: float = 0.2  # smaller height error: full confidence
    lift_height: float = 0.015  # a smoothed sample this far above a rest: the part was lifted
    visit_radius: float = 0.015  # a hand this close (horizontally) ...
    visit_height: float = 0.055  # ... and this low above the part holds it (a lift)
    noop_gap: float = 0.5  # s: a lift put back hides the part at least this long
    rest_safe_duration: float = 0.5  # rests observed this long: full confidence
    ride_sync: float = 1.0  # s: a part on a moved stack leaving this close in time rode along


@dataclass(frozen=True)
class Place:
    """A stock slot (``slot`` set) or a grid cell (``cell`` set)."""

    cell: str | None = None
    slot: int | None = None

    @property
    def label(self) -> str:
        return self.cell if self.cell is not None else f"stock slot {self.slot}"

    @property
    def in_stock(self) -> bool:
        return self.slot is not None


@dataclass(frozen=True)
class Rest:
    """A part standing still at one place from ``t_start`` to ``t_end`` (observed samples)."""

    part: str
    t_start: float
    t_end: float
    xyz: tuple[float, float, float]
    samples: int
    place: Place | None = None
    offset: float = 0.0  # horizontal distance to the place's centre (m)
    under: bool = False  # inferred, hidden under the part carried on it (a top-view camera)

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


@dataclass(frozen=True)
class Transit:
    """A part leaving one rest and arriving at the next (the time between is the carry)."""

    part: str
    source: Rest
    target: Rest

    @property
    def t_leave(self) -> float:
        return self.source.t_end

    @property
    def t_arrive(self) -> float:
        return self.target.t_start


@dataclass(frozen=True)
class InferredStep:
    """One inferred manipulation: the step as a demonstration file has it, and its evidence."""

    step: Step
    parts: tuple[str, ...]  # instances moved, bottom to top as they stood before
    transits: tuple[Transit, ...]
    span: tuple[float, float]  # recording time, from the first part leaving to the last arriving
    confidence: float
    doubts: tuple[str, ...]  # what lowered the confidence
    before: Mapping[str, tuple[str, ...]]  # grid of instances (cell -> bottom to top)
    after: Mapping[str, tuple[str, ...]]

    @property
    def low_confidence(self) -> bool:
        return self.confidence < LOW_CONFIDENCE

    @property
    def label(self) -> str:
        s = self.step
        if s.action is Action.PICK_PLACE:
            return f"pick_place {s.part} -> {s.target}"
        if s.action is Action.SWITCH:
            return f"switch at {s.source}"
        return f"{s.action.value} {s.source} -> {s.target}"


@dataclass(frozen=True)
class Segmentation:
    """The result: inferred steps, the final grid as goal, notes, and the evidence."""

    source: str
    task: str
    steps: tuple[InferredStep, ...]
    goal: AssemblyState
    notes: tuple[str, ...]  # no-ops dropped, moves within the stock
    rests: Mapping[str, tuple[Rest, ...]] = field(default_factory=dict)
    start: float = 0.0
    end: float = 0.0

    @property
    def name(self) -> str:
        return Path(self.source).stem if self.source != "<string>" else self.task

    def demonstration(self) -> Demonstration:
        steps = tuple(s.step for s in self.steps)
        return Demonstration(self.task, self.goal, steps, self.source, self.name)


# -- geometry --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Geometry:
    bench_top: float
    heights: Mapping[str, float]  # part type -> block height
    cells: tuple[tuple[str, float, float], ...]
    slots: tuple[tuple[int, float, float], ...]
    grid_centre: tuple[float, float]
    grid_half: float

    @classmethod
    def of(cls, layout: Workcell) -> _Geometry:
        return cls(
            layout.bench_top,
            {n: p.size[2] for n, p in layout.part_types.items()},
            tuple((c.name, *c.xy) for c in layout.grid.cells),
            tuple((s.index, *s.xy) for s in layout.stock),
            layout.grid.centre_xy,
            layout.grid.half_extent(),
        )

    def height(self, part: str) -> float:
        return self.heights[part_type(part)]

    def nearest(self, x: float, y: float) -> list[tuple[float, Place]]:
        places = [(math.hypot(x - cx, y - cy), Place(cell=n)) for n, cx, cy in self.cells]
        places += [(math.hypot(x - sx, y - sy), Place(slot=i)) for i, sx, sy in self.slots]
        places.sort(key=lambda dp: dp[0])
        return places

    def in_grid_area(self, x: float, y: float) -> bool:
        gx, gy = self.grid_centre
        return abs(x - gx) <= self.grid_half and abs(y - gy) <= self.grid_half


# -- step 1: cleaning ------------------------------------------------------------------------


def _windows(t: np.ndarray, values: np.ndarray, k: int, horizon: float) -> np.ndarray:
    """(n, 2k+1, d) neighbour values of each sample within ``horizon`` in time, NaN elsewhere."""
    n, d = values.shape
    out = np.full((n, 2 * k + 1, d), np.nan)
    for j, off in enumerate(range(-k, k + 1)):
        lo, hi = max(0, -off), min(n, n - off)
        if lo >= hi:
            continue
        src = slice(lo + off, hi + off)
        ok = np.abs(t[src] - t[lo:hi]) <= horizon
        block = np.where(ok[:, None], values[src], np.nan)
        out[lo:hi, j] = block
    return out


def _median_filter(t: np.ndarray, p: np.ndarray, th: Thresholds) -> tuple[np.ndarray, np.ndarray]:
    win = _windows(t, p, th.neighbour_samples, th.neighbour_time)
    count = np.sum(~np.isnan(win[:, :, 0]), axis=1)
    med = np.nanmedian(win, axis=1)
    return med, count


def clean_track(
    track: Track, th: Thresholds, source: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outliers dropped: ``(t, xyz, smoothed xyz)``; raises for a part in two places at once."""
    t, p = track.t, track.xyz
    _check_flicker(track, th, source)
    if len(t) >= 3:
        med, count = _median_filter(t, p, th)
        bad = (count >= 3) & (np.linalg.norm(p - med, axis=1) > th.outlier_distance)
        t, p = t[~bad], p[~bad]
    smooth = _median_filter(t, p, th)[0] if len(t) else p
    return t, p, smooth


def _check_flicker(track: Track, th: Thresholds, source: str) -> None:
    """A track that keeps jumping to another place and back: the part is in two places."""
    t, p = track.t, track.xyz
    if len(t) < 3:
        return
    away = np.linalg.norm(p[1:-1] - p[:-2], axis=1) > th.flicker_distance
    back = np.linalg.norm(p[2:] - p[:-2], axis=1) < th.flicker_distance / 4
    spikes = t[1:-1][away & back]
    if len(spikes) < th.flicker_count:
        return
    lo = np.searchsorted(t, spikes, side="left")
    hi = np.searchsorted(t, spikes + 1.0, side="right")
    in_window = np.searchsorted(spikes, spikes + 1.0, side="right") - np.arange(len(spikes))
    dense = np.flatnonzero(
        (in_window >= th.flicker_count) & (in_window >= th.flicker_fraction * (hi - lo))
    )
    if len(dense):
        i = int(np.searchsorted(t, spikes[dense[0]]))
        a, b = p[i - 1], p[i]
        raise InputError(
            f"{track.name} in two places at once around t={t[i]:.3f}: its samples keep "
            f"jumping between ({a[0]:.3f}, {a[1]:.3f}, {a[2]:.3f}) and "
            f"({b[0]:.3f}, {b[1]:.3f}, {b[2]:.3f})",
            source,
        )


# -- step 2: rests ---------------------------------------------------------------------------


def find_rests(
    name: str,
    t: np.ndarray,
    p: np.ndarray,
    s: np.ndarray,
    th: Thresholds,
    hands: Sequence[tuple[np.ndarray, np.ndarray]] = (),
) -> list[Rest]:
    """The still runs of one cleaned track that are not a hand holding the part."""
    n = len(t)
    if n == 0:
        return []
    lo = np.searchsorted(t, t - th.still_window, side="left")
    hi = np.searchsorted(t, t + th.still_window, side="right") - 1
    disp = np.maximum(np.linalg.norm(s[hi] - s, axis=1), np.linalg.norm(s[lo] - s, axis=1))
    still = disp < th.still_distance
    breaks = np.zeros(n, dtype=bool)
    breaks[0] = True
    if n > 1:
        breaks[1:] = (
            (np.diff(t) > th.split_gap)
            | (np.linalg.norm(np.diff(s, axis=0), axis=1) > th.join_distance)
            | (still[1:] != still[:-1])
        )
    starts = np.flatnonzero(breaks)
    ends = np.append(starts[1:], n)
    rests = []
    for a, b in zip(starts, ends, strict=True):
        if not still[a] or b - a < th.min_rest_samples:
            continue
        if t[b - 1] - t[a] < th.min_rest_duration:
            continue
        xyz = np.median(p[a:b], axis=0)
        if _held(t[a], t[b - 1], t, s, hands, th):
            continue
        rests.append(Rest(name, float(t[a]), float(t[b - 1]), tuple(map(float, xyz)), int(b - a)))
    return rests


def _held(t0, t1, t: np.ndarray, s: np.ndarray, hands, th: Thresholds) -> bool:
    """A hand stayed with the part around the still run (the part's own smoothed track at
    the hand's sample times; the window is widened because hand tracks drop out too)."""
    for ht, hp in hands:
        a, b = np.searchsorted(ht, [t0 - th.hold_margin, t1 + th.hold_margin], side="left")
        if b - a < 2:
            continue
        times = ht[a:b]
        part = np.stack([np.interp(times, t, s[:, k]) for k in range(3)], axis=1)
        near = np.linalg.norm(hp[a:b] - part, axis=1) < th.hold_distance
        if near.mean() >= th.hold_fraction:
            return True
    return False


def _hand_visited(t0, t1, xyz, hands, th: Thresholds) -> bool:
    for ht, hp in hands:
        a, b = np.searchsorted(ht, [t0, t1], side="left")
        if b <= a:
            continue
        d = hp[a:b]
        horizontal = np.hypot(d[:, 0] - xyz[0], d[:, 1] - xyz[1])
        above = d[:, 2] - xyz[2]
        if np.any((horizontal < th.visit_radius) & (above < th.visit_height)):
            return True
    return False


# -- step 3: places --------------------------------------------------------------------------


def _locate(rest: Rest, geo: _Geometry, th: Thresholds, source: str) -> Rest:
    x, y, z = rest.xyz
    (d, place), (d2, second) = geo.nearest(x, y)[:2]
    if d <= th.place_tolerance:
        return replace(rest, place=place, offset=d)
    at = f"t={rest.t_start:.3f}"
    on_bench = z < geo.bench_top + geo.height(rest.part) * (0.5 + th.level_tolerance)
    if not on_bench and not geo.in_grid_area(x, y):
        raise InputError(
            f"{rest.part} released in mid-air at {at}: still at ({x:.3f}, {y:.3f}, {z:.3f}), "
            "above no slot or cell",
            source,
        )
    if geo.in_grid_area(x, y):
        raise InputError(
            f"{rest.part} set down between {place.label} and {second.label} at {at}: "
            f"{1000 * d:.0f} mm from {place.label}, {1000 * d2:.0f} mm from {second.label} "
            f"(at most {1000 * th.place_tolerance:.0f} mm from a centre)",
            source,
        )
    raise InputError(
        f"{rest.part} set down outside the grid and the stock at {at}: at ({x:.3f}, {y:.3f}), "
        f"{1000 * d:.0f} mm from the nearest place ({place.label})",
        source,
    )


def _merge_rests(
    rests: list[Rest],
    t: np.ndarray,
    s: np.ndarray,
    geo: _Geometry,
    hands,
    th: Thresholds,
    notes: list[str],
) -> list[Rest]:
    """Consecutive rests at one place and height become one; lifts put back are noted."""
    out: list[Rest] = []
    for rest in rests:
        prev = out[-1] if out else None
        if (
            prev is not None
            and prev.place == rest.place
            and abs(prev.xyz[2] - rest.xyz[2]) < th.level_tolerance * geo.height(rest.part)
        ):
            a, b = np.searchsorted(t, [prev.t_end, rest.t_start], side="right")
            lifted = bool(np.any(s[a : max(a, b - 1), 2] > prev.xyz[2] + th.lift_height))
            hidden = rest.t_start - prev.t_end >= th.noop_gap
            if lifted or (hidden and _hand_visited(prev.t_end, rest.t_start, prev.xyz, hands, th)):
                notes.append(
                    f"{rest.part} lifted at t={prev.t_end:.2f} and put back at "
                    f"{rest.place.label} by t={rest.t_start:.2f} (a no-op)"
                )
            w_prev, w_new = prev.samples, rest.samples
            xyz = tuple(
                (w_prev * a_ + w_new * b_) / (w_prev + w_new)
                for a_, b_ in zip(prev.xyz, rest.xyz, strict=True)
            )
            out[-1] = Rest(
                prev.part,
                prev.t_start,
                rest.t_end,
                xyz,  # type: ignore[arg-type]
                prev.samples + rest.samples,
                prev.place,
                max(prev.offset, rest.offset),
            )
            continue
        out.append(rest)
    return out


# -- steps 4-5: manipulations and replay -----------------------------------------------------


def _group_transits(transits: list[Transit]) -> list[list[Transit]]:
    """Transits overlapping in time between the same two cells: one manipulation."""
    groups: list[list[Transit]] = []
    for tr in sorted(transits, key=lambda x: (x.t_leave, x.part)):
        for g in groups:
            g0 = g[0]
            if (
                not g0.source.place.in_stock
                and g0.source.place == tr.source.place
                and g0.target.place == tr.target.place
                and tr.t_leave < max(x.t_arrive for x in g)
                and tr.t_arrive > min(x.t_leave for x in g)
            ):
                g.append(tr)
                break
        else:
            groups.append([tr])
    return groups


def _score(value: float, safe: float, limit: float) -> float:
    """1 up to ``safe``, falling linearly to 0 at ``limit``."""
    if value <= safe:
        return 1.0
    return max(0.0, 1.0 - (value - safe) / max(limit - safe, 1e-9))


class _Replay:
    """The scene at instance level while the manipulations are replayed."""

    def __init__(self, geo: _Geometry, th: Thresholds, source: str):
        self.geo, self.th, self.source = geo, th, source
        self.grid: dict[str, list[str]] = {}
        self.where: dict[str, Place] = {}
        self.last: dict[str, Rest] = {}  # each part's latest rest
        self.notes: list[str] = []

    def fail(self, message: str) -> InputError:
        return InputError(message, self.source)

    def snapshot(self) -> dict[str, tuple[str, ...]]:
        return {c: tuple(s) for c, s in sorted(self.grid.items()) if s}

    def expected_z(self, stack: Sequence[str], part: str) -> float:
        return (
            self.geo.bench_top + sum(self.geo.height(p) for p in stack) + self.geo.height(part) / 2
        )

    def check_height(self, tr: Transit, below: Sequence[str]) -> float:
        """The height error of ``tr``'s arrival on ``below`` (as a fraction of its height)."""
        z = tr.target.xyz[2]
        want = self.expected_z(below, tr.part)
        h = self.geo.height(tr.part)
        err = (z - want) / h
        cell = tr.target.place.label
        at = f"t={tr.t_arrive:.3f}"
        if err > self.th.level_tolerance:
            raise self.fail(
                f"{tr.part} released in mid-air above {cell} at {at}: still at z={z:.3f} m, "
                f"{1000 * (z - want):.0f} mm above the top of the {len(below)} part(s) there"
            )
        if err < -self.th.level_tolerance:
            raise self.fail(
                f"{tr.part} at {cell} at {at} is {1000 * (want - z):.0f} mm lower than the top "
                f"of the {len(below)} part(s) there (z={z:.3f} m, expected {want:.3f} m)"
            )
        return abs(err)

    def start(self, part: str, rest: Rest) -> None:
        if not rest.place.in_stock:
            raise self.fail(
                f"{part} is first seen at {rest.place.label} at t={rest.t_start:.3f}: a "
                "recording starts with every part in the stock"
            )
        self.check_level_one(part, rest)
        self.where[part] = rest.place
        self.last[part] = rest

    def check_level_one(self, part: str, rest: Rest) -> None:
        z, want = rest.xyz[2], self.expected_z((), part)
        if abs(z - want) > self.th.level_tolerance * self.geo.height(part):
            raise self.fail(
                f"{part} at {rest.place.label} at t={rest.t_start:.3f} is not standing on the "
                f"bench (z={z:.3f} m, expected {want:.3f} m)"
            )

    def apply(
        self, group: list[Transit], pending: Sequence[list[Transit]] = ()
    ) -> InferredStep | None:
        """Replay one manipulation; ``pending`` are the later ones (see :meth:`_ride_along`)."""
        src, dst = group[0].source.place, group[0].target.place
        before = self.snapshot()
        heights: list[float] = []
        for tr in group:
            if self.where.get(tr.part) != tr.source.place:
                raise self.fail(
                    f"{tr.part} left {tr.source.place.label} at t={tr.t_leave:.3f} but it was "
                    f"at {self.where[tr.part].label}"
                )
        if src.in_stock and dst.in_stock:
            (tr,) = group
            self.check_level_one(tr.part, tr.target)
            self.where[tr.part] = dst
            self.notes.append(
                f"{tr.part} moved within the stock ({src.label} -> {dst.label}) at "
                f"t={tr.t_leave:.2f}-{tr.t_arrive:.2f} (not a step)"
            )
            return None
        if dst.in_stock:
            tr = group[0]
            raise self.fail(
                f"{tr.part} put back into the stock ({dst.label}) at t={tr.t_arrive:.3f}: a "
                "demonstration cannot take parts off the grid"
            )
        if src.in_stock:
            (tr,) = group
            under = self.grid.get(dst.cell, [])
            heights.append(self.check_height(tr, under))
            self.grid.setdefault(dst.cell, []).append(tr.part)
            self.where[tr.part] = dst
            step = Step(Action.PICK_PLACE, part=part_type(tr.part), source=STOCK, target=dst.cell)
            parts: tuple[str, ...] = (tr.part,)
        elif src == dst:
            self._switched_under(group, pending)
            step, parts = self._switch(group, heights)
        else:
            self._ride_along(group, pending)
            self._carried_under(group, pending)
            step, parts = self._move(group, heights)
        for tr in group:
            if tr.part not in self.last or not tr.target.under:
                self.last[tr.part] = tr.target
        return self._inferred(step, parts, group, heights, before)

    def _add_unseen(self, group, pending, part: str, unseen: Rest) -> None:
        """Add ``part``'s transit to an unseen rest; a later transit of it from its last rest
        (seen again after being uncovered) now starts there, or is dropped when it ends at
        the same place and level (that is the rest it had there)."""
        source = self.last[part]
        group.append(Transit(part, source, unseen))
        h = self.geo.height(part)
        for g in pending:
            if len(g) == 1 and g[0].part == part and g[0].source is source:
                later = g[0].target
                same = later.place == unseen.place and abs(later.xyz[2] - unseen.xyz[2]) < (
                    self.th.level_tolerance * h
                )
                g[:] = [] if same else [Transit(part, unseen, later)]
                if same:
                    self.last[part] = later
                break

    def _switched_under(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """A switch whose upper part was not seen set down: the part under it rose one level
        in its cell after the upper one was lifted, and the upper one - not seen since - is
        under it now (hidden by it, as a top-view camera sees a switch)."""
        if len(group) != 1:
            return
        (tr,) = group
        cell = tr.source.place.cell
        stack = self.grid.get(cell, [])
        if len(stack) < 2 or stack[-2] != tr.part:
            return
        upper = stack[-1]
        rest = self.last.get(upper)
        if rest is None or rest.place != tr.source.place or rest.t_end > tr.t_leave + 1e-6:
            return
        h_up, h_low = self.geo.height(upper), self.geo.height(tr.part)
        rise = tr.target.xyz[2] - tr.source.xyz[2]
        if abs(rise - h_up) > self.th.level_tolerance * h_up:
            return
        z = tr.source.xyz[2] - h_low / 2 + h_up / 2
        xy = tr.target.xyz[:2]
        unseen = Rest(
            upper,
            tr.t_arrive,
            tr.t_arrive,
            (float(xy[0]), float(xy[1]), float(z)),
            0,
            tr.source.place,
            tr.target.offset,
            under=True,
        )
        self._add_unseen(group, pending, upper, unseen)
        self.notes.append(
            f"{upper} was set down under {tr.part} at {cell} (switch, t={rest.t_end:.2f}), "
            "hidden under it (inferred)"
        )

    def _carried_under(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """Parts under a moved stack that were hidden under it before it left and not seen
        at the source after it left went with it, hidden under it at both ends (a top-view
        camera never sees the bottom of a stack): the moved parts landing that much higher
        than the target stack says how many. Their transits are added; a later one of theirs
        from the source (seen again after being uncovered) now starts at the target."""
        src, dst = group[0].source.place, group[0].target.place
        stack = self.grid.get(src.cell, [])
        moving = {tr.part for tr in group}
        if not stack or not moving <= set(stack):
            return
        ordered = self._stack_order(group, stack)
        bottom = ordered[0]
        below = stack[: stack.index(bottom.part)]
        if not below:
            return
        under_dst = self.grid.get(dst.cell, [])
        rise = bottom.target.xyz[2] - self.expected_z(under_dst, bottom.part)
        leave = min(tr.t_leave for tr in group)
        carried: list[str] = []
        for part in reversed(below):  # from the one just under the moved parts down
            if rise < (1 - self.th.level_tolerance) * self.geo.height(part):
                break
            rest = self.last.get(part)
            if rest is None or rest.place != src or rest.t_end > leave + 1e-6:
                break  # seen at the source after the stack left: it stayed
            carried.append(part)
            rise -= self.geo.height(part)
        if not carried:
            return
        z = self.geo.bench_top + sum(self.geo.height(p) for p in under_dst)
        arrive = max(tr.t_arrive for tr in group)
        for part in reversed(carried):  # bottom first
            rel = np.subtract(self.last[part].xyz, bottom.source.xyz)[:2]
            xy = np.add(bottom.target.xyz[:2], rel)
            h = self.geo.height(part)
            unseen = Rest(
                part,
                arrive,
                arrive,
                (float(xy[0]), float(xy[1]), z + h / 2),
                0,
                dst,
                bottom.target.offset,
                under=True,
            )
            z += h
            self._add_unseen(group, pending, part, unseen)
            self.notes.append(
                f"{part} went along under {bottom.part} ({src.label} -> {dst.label}, "
                f"t={leave:.2f}), hidden under it at both ends (inferred)"
            )

    def _ride_along(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """Parts standing on a moved stack that left with it but were next seen elsewhere rode
        along unseen (their rest at the target hidden by occlusion and dropouts): split their
        transit at the target and carry the rest of it over to a later manipulation."""
        src, dst = group[0].source.place, group[0].target.place
        stack = self.grid.get(src.cell, [])
        moving = {tr.part for tr in group}
        lowest = min((stack.index(p) for p in moving if p in stack), default=len(stack))
        leave = min(tr.t_leave for tr in group)
        arrive = max(tr.t_arrive for tr in group)
        bottom = min(group, key=lambda tr: stack.index(tr.part) if tr.part in stack else 0)
        for part in stack[lowest + 1 :]:
            if part in moving:
                continue
            later = next(
                (
                    g
                    for g in pending
                    if len(g) == 1
                    and g[0].part == part
                    and g[0].source.place == src
                    and abs(g[0].t_leave - leave) <= self.th.ride_sync
                ),
                None,
            )
            if later is None:
                return  # it stayed: _move reports it
            tr = later[0]
            rel = np.subtract(tr.source.xyz, bottom.source.xyz)
            unseen = Rest(
                part,
                arrive,
                arrive,
                tuple(float(v) for v in np.add(bottom.target.xyz, rel)),  # type: ignore[arg-type]
                0,
                dst,
                bottom.target.offset,
            )
            group.append(Transit(part, tr.source, unseen))
            later[:] = [Transit(part, unseen, tr.target)]
            moving.add(part)
            self.notes.append(
                f"{part} rode along on the stack moved {src.label} -> {dst.label} at "
                f"t={leave:.2f} (not seen at {dst.label}; inferred)"
            )

    def _stack_order(self, group: list[Transit], stack: list[str]) -> list[Transit]:
        index = {p: i for i, p in enumerate(stack)}
        return sorted(group, key=lambda tr: index[tr.part])

    def _move(self, group: list[Transit], heights: list[float]) -> tuple[Step, tuple[str, ...]]:
        src, dst = group[0].source.place.cell, group[0].target.place.cell
        stack = self.grid.get(src, [])
        ordered = self._stack_order(group, stack)
        moved = [tr.part for tr in ordered]
        k = len(moved)
        if stack[-k:] != moved:
            tr = ordered[0]
            above = stack[stack.index(tr.part) + 1 :]
            left = [p for p in above if p not in moved]
            raise self.fail(
                f"{tr.part} left {src} at t={tr.t_leave:.3f} from under {', '.join(left)}, "
                "which stayed: only the top part or the whole stack can be moved"
            )
        if 1 < k < len(stack):
            raise self.fail(
                f"{', '.join(moved)} left {src} together at t={ordered[0].t_leave:.3f}: the "
                f"top {k} of {len(stack)} parts; a step moves the top part or the whole stack"
            )
        under = list(self.grid.get(dst, []))
        for tr in ordered:
            heights.append(self.check_height(tr, under))
            under.append(tr.part)
        self.grid[dst] = under
        rest = stack[: len(stack) - k]
        if rest:
            self.grid[src] = rest
        else:
            self.grid.pop(src, None)
        for p in moved:
            self.where[p] = Place(cell=dst)
        action = Action.MOVE if k == len(stack) else Action.MOVE_TOP
        return Step(action, source=src, target=dst), tuple(moved)

    def _switch(self, group: list[Transit], heights: list[float]) -> tuple[Step, tuple[str, ...]]:
        cell = group[0].source.place.cell
        stack = self.grid.get(cell, [])
        t0 = min(tr.t_leave for tr in group)
        names = ", ".join(sorted({tr.part for tr in group}))
        if len(group) == 1:
            tr = group[0]
            raise self.fail(
                f"{tr.part} changed height at {cell} at t={tr.t_leave:.3f}-{tr.t_arrive:.3f} "
                "without another part moving: not a manipulation of the demonstrations"
            )
        ordered = self._stack_order(group, stack)
        if len(group) != 2 or [tr.part for tr in ordered] != stack[-2:]:
            raise self.fail(
                f"{names} left and came back to {cell} at t={t0:.3f}: only the top two parts "
                "of a stack can be switched"
            )
        lower, upper = ordered
        rest = stack[:-2]
        heights.append(self.check_height(upper, rest))
        heights.append(self.check_height(lower, [*rest, upper.part]))
        self.grid[cell] = [*rest, upper.part, lower.part]
        return Step(Action.SWITCH, source=cell, target=cell), (lower.part, upper.part)

    def _inferred(self, step, parts, group, heights, before) -> InferredStep:
        th = self.th
        doubts: list[str] = []
        scores = [1.0]
        for tr in group:
            place = _score(tr.target.offset, th.place_safe, th.place_tolerance)
            if place < 1:
                doubts.append(
                    f"{tr.part} {1000 * tr.target.offset:.0f} mm off {tr.target.place.label}"
                )
            # a part hidden under a moved one is judged by that one (its rests are not seen)
            target = (
                1.0
                if tr.target.under
                else _score(-tr.target.duration, -th.rest_safe_duration, -th.min_rest_duration)
            )
            source = (
                1.0
                if tr.target.under
                else _score(-tr.source.duration, -th.rest_safe_duration, -th.min_rest_duration)
            )
            evidence = target * source
            if evidence < 1:
                doubts.append(f"{tr.part} seen at rest only briefly")
            scores += [place, evidence]
        for err in heights:
            level = _score(err, th.level_safe, th.level_tolerance)
            if level < 1:
                doubts.append(f"height {100 * err:.0f} % of a part off its level")
            scores.append(level)
        seen = [tr for tr in group if not tr.target.under] or group
        span = (min(tr.t_leave for tr in seen), max(tr.t_arrive for tr in group))
        return InferredStep(
            step,
            tuple(parts),
            tuple(group),
            span,
            round(min(scores), 2),
            tuple(doubts),
            before,
            self.snapshot(),
        )


def default_task_name(source: str) -> str:
    """``stacking_1.csv`` -> ``stacking``: the file stem without a trailing ``_<number>``."""
    stem = Path(source).name
    for suffix in (".csv", ".db3", ".mcap"):
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    return re.sub(r"[_-][0-9]+$", "", stem) or stem


def segment(
    recording: Recording,
    layout: Workcell | None = None,
    thresholds: Thresholds | None = None,
    task: str | None = None,
) -> Segmentation:
    """Infer the demonstration a recording shows (see the module docstring)."""
    layout = layout if layout is not None else load_layout()
    th = thresholds or Thresholds()
    geo = _Geometry.of(layout)
    source = recording.source
    for name in recording.parts:
        if part_type(name) not in geo.heights:
            raise InputError(f"part type of {name} is not in the layout {layout.source}", source)
    hands = []
    for hand in recording.hands.values():
        ht, hp, _ = clean_track(hand, th, source)
        hands.append((ht, hp))
    notes: list[str] = []
    rests_of: dict[str, tuple[Rest, ...]] = {}
    transits: list[Transit] = []
    for name, track in sorted(recording.parts.items()):
        t, p, s = clean_track(track, th, source)
        rests = [_locate(r, geo, th, source) for r in find_rests(name, t, p, s, th, hands)]
        if not rests:
            raise InputError(
                f"{name} is never seen at rest ({len(track)} samples from "
                f"t={track.t[0]:.3f} to t={track.t[-1]:.3f})",
                source,
            )
        rests = _merge_rests(rests, t, s, geo, hands, th, notes)
        rests_of[name] = tuple(rests)
        transits += [Transit(name, a, b) for a, b in itertools.pairwise(rests)]
    replay = _Replay(geo, th, source)
    for name, rests in rests_of.items():
        replay.start(name, rests[0])
    groups = _split_reversed(_group_transits(transits))
    groups.sort(key=lambda g: (max(tr.t_arrive for tr in g), min(tr.t_leave for tr in g)))
    steps = []
    for i, g in enumerate(groups):
        if not g:
            continue  # emptied: a transit of a part carried unseen (see _Replay.apply)
        inferred = replay.apply(g, groups[i + 1 :])
        if inferred is not None:
            steps.append(inferred)
    if not steps:
        raise InputError("no manipulation found: every part stays where it started", source)
    goal = AssemblyState.from_mapping(
        {c: tuple(part_type(p) for p in s) for c, s in replay.grid.items()}
    )
    return Segmentation(
        source,
        task or default_task_name(source),
        tuple(steps),
        goal,
        tuple(notes + replay.notes),
        rests_of,
        recording.start,
        recording.end,
    )


def _split_reversed(groups: list[list[Transit]]) -> list[list[Transit]]:
    """A multi-part group whose parts land in the reverse height order was two manipulations."""
    out = []
    for g in groups:
        src, dst = g[0].source.place, g[0].target.place
        if len(g) > 1 and src != dst:
            by_src = sorted(g, key=lambda tr: tr.source.xyz[2])
            by_dst = sorted(g, key=lambda tr: tr.target.xyz[2])
            if [tr.part for tr in by_src] != [tr.part for tr in by_dst]:
                out += [[tr] for tr in g]
                continue
        out.append(g)
    return out

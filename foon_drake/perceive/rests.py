"""Steps 1-3 of segmentation (docs/recordings.md, "Segmentation"): a part's track cleaned, its
still runs found, which are rests decided by physical support first, identity swaps dropped,
each rest placed at a slot or cell and consecutive rests at one place joined."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from foon_drake.errors import InputError
from foon_drake.perceive.evidence import Geometry, Rest, Thresholds
from foon_drake.perceive.tracks import Track
from foon_drake.workcell.layout import MAX_LEVEL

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
    # as many neighbours as ``smooth_time`` holds at the track's rate: at 120 Hz a median of
    # 5 samples spans 33 ms and lets the tracker's noise through as motion
    k = th.neighbour_samples
    if len(t) > 1:
        interval = float(np.median(np.diff(t)))
        if interval > 0:
            k = max(k, min(8, round(th.smooth_time / interval)))
    win = _windows(t, p, k, th.neighbour_time)
    count = np.sum(~np.isnan(win[:, :, 0]), axis=1)
    # np.median where the window is full (most samples), nanmedian only at gaps: the same
    # values, several times faster at 120 Hz
    full = count == win.shape[1]
    med = np.empty((len(t), p.shape[1]))
    if full.any():
        med[full] = np.median(win[full], axis=1)
    if not full.all():
        med[~full] = np.nanmedian(win[~full], axis=1)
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


def find_still_runs(
    name: str,
    t: np.ndarray,
    p: np.ndarray,
    s: np.ndarray,
    th: Thresholds,
    hands: Sequence[tuple[np.ndarray, np.ndarray]] = (),
) -> list[Rest]:
    """The still runs of one cleaned track, each with the evidence that decides later whether
    it is a rest: is a tracked hand at the part all the while, was the part seen moving right
    into or out of it. Physical evidence comes first (:func:`supported_rests`)."""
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
    runs = []
    pieces = _joined_across_gaps(starts, ends, still, t, p, th, hands)
    pieces = _drift_pieces(pieces, s, th)
    for k, (a, b, drifting) in enumerate(pieces):
        lo = pieces[k - 1][1] if k else 0
        hi = pieces[k + 1][0] if k + 1 < len(pieces) else n
        a, b = _settled_ends(a, b, lo, hi, t, s, th)
        if b - a < th.min_rest_samples:
            continue
        if t[b - 1] - t[a] < th.min_rest_duration:
            continue
        xyz = np.median(p[a:b], axis=0)
        runs.append(
            Rest(
                name,
                float(t[a]),
                float(t[b - 1]),
                tuple(map(float, xyz)),
                int(b - a),
                hand_held=_held(t[a], t[b - 1], t, s, hands, th),
                seen_carried=drifting or _seen_carried(t, s, a, b, xyz, th),
            )
        )
    return runs


def _settled_ends(
    a: int, b: int, lo: int, hi: int, t: np.ndarray, s: np.ndarray, th: Thresholds
) -> tuple[int, int]:
    """``[a, b)`` widened over the neighbouring samples (within ``[lo, hi)``, no gap) whose
    smoothed position is within ``settle_distance`` of the run's median: the moments right
    after the part arrived and before it left, which the still test's window either side
    counts as motion."""
    centre = np.median(s[a:b], axis=0)
    while a > lo and t[a] - t[a - 1] <= th.split_gap:
        if np.linalg.norm(s[a - 1] - centre) > th.settle_distance:
            break
        a -= 1
    while b < hi and t[b] - t[b - 1] <= th.split_gap:
        if np.linalg.norm(s[b] - centre) > th.settle_distance:
            break
        b += 1
    return a, b


def _without_drift(s: np.ndarray, a: int, b: int, th: Thresholds) -> list[tuple[int, int]]:
    """``[a, b)`` split where the smoothed position has drifted ``join_distance`` from where
    the piece began: a part lowered slowly is locally still all the way down, but it rests
    only at the bottom. Support decides which piece is a rest (:func:`_drift_pieces`);
    pieces of one rest, split by a nudge, are joined again as one place and height."""
    out, start = [], a
    while True:
        far = np.flatnonzero(np.linalg.norm(s[start:b] - s[start], axis=1) > th.join_distance)
        if not len(far):
            out.append((start, b))
            break
        out.append((start, start + int(far[0])))
        start += int(far[0])
    return out


def _drift_pieces(pieces, s: np.ndarray, th: Thresholds) -> list[tuple[int, int, bool]]:
    """Every piece without drift, and whether the part was seen drifting into or out of it
    (then it is a rest only if supported, as for a part seen carried)."""
    out = []
    for piece in pieces:
        parts = _without_drift(s, *piece, th)
        out += [(a, b, len(parts) > 1) for a, b in parts]
    return out


def _joined_across_gaps(
    starts, ends, still, t: np.ndarray, p: np.ndarray, th: Thresholds, hands=()
) -> list[tuple]:
    """The still pieces ``[a, b)``, a piece too short to be a rest joined to the one before
    it when only a gap (a dropout) and no motion lies between, both are at one place and no
    hand came to the part meanwhile: a rest seen in scraps is still a rest; long pieces, and
    pieces a hand came between, stay apart (the gap may hide a lift put back)."""

    def short(a: int, b: int) -> bool:
        return b - a < th.min_rest_samples or t[b - 1] - t[a] < th.min_rest_duration

    out: list[list[int]] = []
    for a, b in zip(starts, ends, strict=True):
        if not still[a]:
            continue
        if out and out[-1][1] == a and (short(*out[-1]) or short(a, b)):
            pa, pb = out[-1]
            here, there = np.median(p[pa:pb], axis=0), np.median(p[a:b], axis=0)
            if np.linalg.norm(here - there) <= th.join_distance and not _hand_visited(
                t[pb - 1], t[a], here, hands, th
            ):
                out[-1][1] = b
                continue
        out.append([a, b])
    return [(a, b) for a, b in out]


def _seen_carried(t: np.ndarray, s: np.ndarray, a: int, b: int, xyz, th: Thresholds) -> bool:
    """The part was seen moving to or from the run (its track unbroken by gaps from a sample
    ``carry_distance`` away, within ``carry_window``): the tracker sees parts while they are
    carried (motion capture, not a camera that loses them under the hand)."""
    for k, step in ((a - 1, -1), (b, 1)):
        edge = a if step < 0 else b - 1
        prev = edge
        while 0 <= k < len(t) and abs(t[k] - t[edge]) <= th.carry_window:
            if abs(t[k] - t[prev]) > th.split_gap:
                break
            if np.linalg.norm(s[k] - xyz) > th.carry_distance:
                return True
            prev, k = k, k + step
    return False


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


def supported_rests(
    runs: Mapping[str, Sequence[Rest]],
    geo: Geometry,
    th: Thresholds,
    source: str,
    tracks: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> dict[str, list[Rest]]:
    """Which located still runs are rests, by physical evidence first. A run standing on the
    bench, or on a part resting just below it at the time (until that part's next run), is
    a rest wherever the hands are. One in mid-air (above no place, or above nothing known to
    be there) is the part held still if a hand stayed at it or the part was seen being
    carried into or out of it; otherwise it stands on something unseen, which the replay
    infers or reports (docs/recordings.md, "Segmentation"). ``tracks`` (part -> its cleaned
    times and smoothed positions) tell when a part was seen leaving a rest: it supports
    nothing after that."""
    sup = _Support(runs, geo, th, tracks or {})
    left = sup.settle(sup.located)
    unseen_support = [
        (n, r)
        for n, r in left
        if not (r.hand_held or r.seen_carried or r.place.in_stock) and sup.on_unseen_stack(n, r)
    ]
    sup.accepted.update(id(r) for _, r in unseen_support)
    sup.settle([(n, r) for n, r in left if id(r) not in sup.accepted])
    rests = {
        name: [replace(r, support=sup.support.get(id(r))) for r in rs if id(r) in sup.accepted]
        for name, rs in runs.items()
    }
    for name, rs in runs.items():
        if rs and id(rs[-1]) not in sup.accepted:
            last = rs[-1]
            x, y, z = last.xyz
            raise InputError(
                f"{name} is still held in mid-air at ({x:.3f}, {y:.3f}, {z:.3f}) from "
                f"t={last.t_start:.3f} when the recording ends: it was never set down",
                source,
            )
    return rests


class _Support:
    """The fixed point of physical support over the located still runs: which are accepted
    as rests, and what each stands on ("bench" or a part)."""

    def __init__(
        self,
        runs: Mapping[str, Sequence[Rest]],
        geo: Geometry,
        th: Thresholds,
        tracks: Mapping[str, tuple[np.ndarray, np.ndarray]],
    ):
        self.geo, self.th = geo, th
        # id(run) -> when its part may have left: seen leaving, else its next run began
        self.ends: dict[int, float] = {}
        for name, rs in runs.items():
            for r, nxt in itertools.zip_longest(rs, rs[1:]):
                end = nxt.t_start if nxt is not None else math.inf
                if name in tracks:
                    end = min(end, _seen_leaving(*tracks[name], r, th))
                self.ends[id(r)] = end
        self.accepted: set[int] = set()
        # a part stands on at most MAX_LEVEL - 1 others, seen or not: the tops of such stacks
        tops = {0.0}
        for _ in range(MAX_LEVEL - 1):
            tops |= {top + h for top in tops for h in geo.heights.values()}
        self.stack_tops = tops
        self.highest = geo.bench_top + max(tops)
        self.located = [(name, r) for name, rs in runs.items() for r in rs if r.place is not None]
        self.support: dict[int, str] = {}  # id(run) -> what it stands on

    def standing_on(self, name: str, run: Rest) -> str | None:
        """The bench or the accepted part run ``run`` of ``name`` stands on, or None."""
        geo, th = self.geo, self.th
        h = geo.height(name)
        bottom, tol = run.xyz[2] - h / 2, th.level_tolerance * h
        if abs(bottom - geo.bench_top) <= tol:
            return "bench"
        if run.place.in_stock:  # the stock holds parts on the bench only
            return None
        if bottom > self.highest + tol:  # no stack is taller than the layout's levels
            return None
        return next(
            (
                q
                for q, r in self.located
                if id(r) in self.accepted
                and q != name
                and r.place == run.place
                and abs(bottom - (r.xyz[2] + geo.height(q) / 2)) <= tol
                and math.dist(r.xyz[:2], run.xyz[:2]) <= th.support_offset * geo.width(q)
                and r.t_start <= run.t_end
                and self.ends[id(r)] >= run.t_start
            ),
            None,
        )

    def settle(self, candidates: list[tuple[str, Rest]]) -> list[tuple[str, Rest]]:
        """Accept what is supported until nothing more is; return the rest."""
        while True:
            now = {}
            for n, r in candidates:
                below = self.standing_on(n, r)
                if below is not None:
                    now[id(r)] = below
            if not now:
                return candidates
            self.accepted.update(now)
            self.support.update(now)
            candidates = [(n, r) for n, r in candidates if id(r) not in now]

    def on_unseen_stack(self, n: str, r: Rest) -> bool:
        """Its bottom at the top of some stack of at most MAX_LEVEL - 1 parts."""
        above = r.xyz[2] - self.geo.height(n) / 2 - self.geo.bench_top
        tol = self.th.level_tolerance * self.geo.height(n)
        return min(abs(above - top) for top in self.stack_tops) <= tol


def _seen_leaving(t: np.ndarray, s: np.ndarray, run: Rest, th: Thresholds) -> float:
    """When the part was first seen ``join_distance`` away from ``run`` after it (inf if
    never): from then on it is not there to hold up another part, whatever comes next."""
    i = int(np.searchsorted(t, run.t_end, side="right"))
    away = np.flatnonzero(np.linalg.norm(s[i:] - np.asarray(run.xyz), axis=1) > th.join_distance)
    return float(t[i + away[0]]) if len(away) else math.inf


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


def locate(rest: Rest, geo: Geometry, th: Thresholds, source: str) -> Rest:
    x, y, z = rest.xyz
    (d, place), (d2, second) = geo.nearest(x, y)[:2]
    if d <= th.place_tolerance:
        return replace(rest, place=place, offset=d)
    at = f"t={rest.t_start:.3f}"
    on_bench = z < geo.bench_top + geo.height(rest.part) * (0.5 + th.level_tolerance)
    if not on_bench:
        return rest  # still in mid-air above no place: held (supported_rests decides)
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


def merge_rests(
    rests: list[Rest],
    t: np.ndarray,
    s: np.ndarray,
    geo: Geometry,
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
            and (
                abs(prev.xyz[2] - rest.xyz[2]) < th.level_tolerance * geo.height(rest.part)
                or (prev.support is not None and prev.support == rest.support)
            )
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
                support=prev.support,
            )
            continue
        out.append(rest)
    return out

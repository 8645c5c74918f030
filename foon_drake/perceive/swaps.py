"""A tracker's identity swaps (docs/recordings.md, "Segmentation", step 2): a short still run
of a part where another part of its type stands is the tracker giving the other part this
one's name for a moment - two parts cannot be in one place. Dropped before support decides
which runs are rests."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from foon_drake.perceive.evidence import Geometry, Rest, Thresholds
from foon_drake.perceive.tracks import part_type


def drop_swapped(
    runs: Mapping[str, list[Rest]], geo: Geometry, th: Thresholds, notes: list[str]
) -> dict[str, list[Rest]]:
    """Drop the still runs that are a tracker's identity swap: a short run of a part where
    another part of its type stands, seen there right before and right after (two parts
    cannot be in one place; the tracker gave the other part this one's name for a moment).
    Runs are judged in the order they began, passes repeated until none is dropped: a run
    found to be a swap is no evidence that the other part stood somewhere (the parts' true
    rests after a swap are not swaps of the swapped names; it still counts as the twin of a
    run swapped at the same time), and dropping it may uncover the evidence for another."""
    left = {name: list(rs) for name, rs in runs.items()}
    order = sorted(
        ((run.t_start, name, run) for name, rs in runs.items() for run in rs),
        key=lambda x: (x[0], x[1]),
    )
    dropped: list[tuple[str, Rest, str]] = []
    changed = True
    while changed:
        changed = False
        for _, name, run in order:
            if not any(r is run for r in left[name]):
                continue
            other = _swapped_with(name, run, left, runs, geo, th)
            if other is None:
                continue
            left[name] = [r for r in left[name] if r is not run]
            dropped.append((name, run, other))
            changed = True
    for name, run, other in sorted(dropped, key=lambda d: (d[1].t_start, d[0])):
        notes.append(
            f"{name} seen where {other} stands at {run.place.label} from "
            f"t={run.t_start:.2f} to t={run.t_end:.2f}: the tracker swapped their names "
            "for a moment (ignored)"
        )
    return left


def _swapped_with(
    name: str,
    run: Rest,
    runs: Mapping[str, list[Rest]],
    every: Mapping[str, list[Rest]],
    geo: Geometry,
    th: Thresholds,
) -> str | None:
    """The part of ``name``'s type whose place ``run`` is, if ``run`` is a swap: a short run
    where the other part is seen last before and next after it (or last before, at the end
    of the recording), or seen standing at the same time for longer; or where the other was
    last
    or is next seen, this part being back where it was right after; or a short run at the
    other's place while the other is seen at this part's place at the same time. ``runs``
    are the runs not found to be swaps so far, ``every`` all (the twins)."""
    if run.place is None or run.duration > th.swap_max:
        return None
    mine = runs[name]
    before, after = _neighbours(mine, run)
    for other, rs in runs.items():
        if other == name or part_type(other) != part_type(name):
            continue
        prev, nxt = _neighbours(rs, run)
        if _same_spot(prev, run, geo, th) and _same_spot(nxt, run, geo, th):
            return other
        # the other is seen standing right here at the same time, and longer
        if any(
            r.duration > run.duration
            and min(r.t_end, run.t_end) > max(r.t_start, run.t_start)
            and _same_spot(r, run, geo, th)
            for r in rs
        ):
            return other
        # the recording ends in the swap: the other was last seen standing right here
        if run is mine[-1] and rs and prev is rs[-1] and _same_spot(prev, run, geo, th):
            return other
        # away and back within moments, to where the other was or is next seen
        if (
            before is not None
            and after is not None
            and (_same_spot(prev, run, geo, th) or _same_spot(nxt, run, geo, th))
            and _same_spot(before, after, geo, th)
            and not _same_spot(before, run, geo, th)  # away from its own place, not at it
            and after.t_start - before.t_end <= th.swap_max + 2 * th.swap_window
        ):
            return other
        for twin in every[other]:
            overlap = min(twin.t_end, run.t_end) - max(twin.t_start, run.t_start)
            if twin.place is None or twin.duration > th.swap_max or overlap <= 0:
                continue
            if any(_same_spot(r, twin, geo, th) for r in (before, after)) and any(
                _same_spot(r, run, geo, th) for r in _neighbours(rs, twin)
            ):
                return other
    return None


def _neighbours(rs: Sequence[Rest], run: Rest) -> tuple[Rest | None, Rest | None]:
    """The runs of ``rs`` right before and right after ``run`` (in time)."""
    before = [r for r in rs if r.t_end <= run.t_start + 1e-6 and r is not run]
    after = [r for r in rs if r.t_start >= run.t_end - 1e-6 and r is not run]
    return (before[-1] if before else None, after[0] if after else None)


def _same_spot(r: Rest | None, run: Rest, geo: Geometry, th: Thresholds) -> bool:
    """``r`` is at ``run``'s place and height and within ``swap_window`` of it in time."""
    return (
        r is not None
        and r.place == run.place
        and abs(r.xyz[2] - run.xyz[2]) < th.level_tolerance * geo.height(r.part)
        and min(abs(run.t_start - r.t_end), abs(r.t_start - run.t_end)) <= th.swap_window
    )

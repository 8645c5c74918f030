"""Segmentation: part pose tracks -> the steps of a demonstration (docs/recordings.md).

The method, per part instance, then for the whole scene:

1. **Clean.** A track that keeps jumping to another place and back is a part in two places
   at once (an error). A sample farther than ``outlier_distance`` from the median of its
   neighbours (two each side, within ``neighbour_time``) is an outlier and dropped.
2. **Rests, by physical evidence.** Positions are median-smoothed; a sample is *still* when
   the smoothed position moves less than ``still_distance`` within ``still_window`` either
   side. Runs of still samples lasting ``min_rest_duration`` are still runs. A run at a slot
   or cell standing on the bench or on a part resting just below it is a rest, wherever the
   hands are; an unsupported one is the part held in mid-air if a hand stayed at it or the
   part was seen carried into or out of it, else it stands on something unseen (the replay
   decides). A short run where another part of the type stands is an identity swap.
3. **Places.** Each rest is mapped to the nearest stock slot or grid cell (within
   ``place_tolerance`` of its centre, in the layout's geometry); consecutive rests at the same
   place and height are one rest (a nudge, a dropout, or a lift put back: a no-op, reported).
4. **Manipulations.** A change of rest is a transit of that part. Transits that overlap in
   time and go from the same place to the same place are one manipulation (a component
   moved rigidly); two transits that leave and return to the same cell with their levels
   exchanged are a switch.
5. **Replay.** Manipulations, ordered by when they began, are replayed on the parts: the
   moved parts must be the top of their stack, and each part must arrive at the height of the
   stack it lands on (``level_tolerance`` of a part height), else it was released in mid-air.

Every ambiguity left is an :class:`~foon_drake.errors.InputError` naming the part and time.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.foon.model import AssemblyState
from foon_drake.perceive.evidence import (
    LOW_CONFIDENCE,
    Geometry,
    InferredStep,
    Place,
    Rest,
    Segmentation,
    Thresholds,
    Transit,
)
from foon_drake.perceive.replay import Replay, manipulations
from foon_drake.perceive.rests import (
    clean_track,
    find_still_runs,
    locate,
    merge_rests,
    supported_rests,
)
from foon_drake.perceive.swaps import drop_swapped
from foon_drake.perceive.tracks import Recording, part_type
from foon_drake.workcell.layout import Workcell

__all__ = [
    "LOW_CONFIDENCE",
    "InferredStep",
    "Place",
    "Rest",
    "Segmentation",
    "Thresholds",
    "Transit",
    "clean_track",
    "default_task_name",
    "find_still_runs",
    "segment",
    "supported_rests",
]


def default_task_name(source: str) -> str:
    """``stacking_1.csv`` -> ``stacking``: the file stem without a trailing ``_<number>``."""
    stem = Path(source).name
    for suffix in (".csv", ".db3", ".mcap"):
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    return re.sub(r"[_-][0-9]+$", "", stem) or stem


def segment(
    recording: Recording,
    layout: Workcell,
    thresholds: Thresholds | None = None,
    task: str | None = None,
) -> Segmentation:
    """Infer the demonstration a recording shows (see the module docstring)."""
    th = thresholds or Thresholds()
    geo = Geometry.of(layout)
    source = recording.source
    for name in recording.parts:
        if part_type(name) not in geo.heights:
            raise InputError(f"part type of {name} is not in the layout {layout.source}", source)
    hands = []
    for hand in recording.hands.values():
        ht, hp, _ = clean_track(hand, th, source)
        hands.append((ht, hp))
    notes: list[str] = []
    cleaned = {}
    runs = {}
    for name, track in sorted(recording.parts.items()):
        t, p, s = cleaned[name] = clean_track(track, th, source)
        still = find_still_runs(name, t, p, s, th, hands)
        runs[name] = [locate(r, geo, th, source) for r in still]
    rests_of: dict[str, tuple[Rest, ...]] = {}
    transits: list[Transit] = []
    runs = drop_swapped(runs, geo, th, notes)
    tracks = {name: (t, s) for name, (t, _, s) in cleaned.items()}
    for name, rests in supported_rests(runs, geo, th, source, tracks).items():
        track = recording.parts[name]
        if not rests:
            raise InputError(
                f"{name} is never seen at rest ({len(track)} samples from "
                f"t={track.t[0]:.3f} to t={track.t[-1]:.3f})",
                source,
            )
        t, _, s = cleaned[name]
        rests = merge_rests(rests, t, s, geo, hands, th, notes)
        rests_of[name] = tuple(rests)
        transits += [Transit(name, a, b) for a, b in itertools.pairwise(rests)]
    replay = Replay(geo, th, source)
    for name, rests in rests_of.items():
        replay.start(name, rests[0])
    groups = manipulations(transits, th)
    steps = []
    for i, g in enumerate(groups):
        if not g:
            continue  # emptied: a transit of a part carried unseen (see Replay.apply)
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

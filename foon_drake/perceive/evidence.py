"""What segmentation works with (docs/recordings.md, "Segmentation"): its thresholds, the
layout's places and geometry, rests and transits of parts, and the result - inferred steps
with their evidence. The stages are :mod:`foon_drake.perceive.rests` (tracks -> rests) and
:mod:`foon_drake.perceive.replay` (rests -> steps); :func:`foon_drake.perceive.segment.segment`
runs them."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from foon_drake.foon.demo import Demonstration, Step
from foon_drake.foon.model import Action, AssemblyState
from foon_drake.perceive.tracks import part_type
from foon_drake.workcell.layout import Workcell

# Below this confidence a step is flagged for review.
LOW_CONFIDENCE = 0.5


@dataclass(frozen=True)
class Thresholds:
    """Every tunable of the segmentation, in SI units (documented in docs/recordings.md)."""

    outlier_distance: float = 0.025  # a sample this far from its neighbours' median: dropped
    neighbour_samples: int = 2  # neighbours each side for the median, at least ...
    smooth_time: float = 0.035  # ... and as many as this long holds (s) at the track's rate
    neighbour_time: float = 0.3  # ... if within this time
    flicker_distance: float = 0.04  # a sample this far from both neighbours, which agree ...
    flicker_count: int = 5  # ... this often within a second ...
    flicker_fraction: float = 0.3  # ... and for this fraction of the samples: two places

    still_window: float = 0.15  # s each side
    still_distance: float = 0.010  # smoothed motion within the window for "still"
    # a still run takes in the samples right before and after it that are this close to its
    # median: the part arrived there (the window either side makes the first still_window
    # of a rest look like motion; a rest seen 0.3 s after its arrival is still a rest)
    settle_distance: float = 0.005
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
    support_offset: float = 0.6  # a part rests on one below only this close (of its width)
    carry_window: float = 2.0  # s: a part seen without gaps this long before or after ...
    carry_distance: float = 0.02  # ... a still run and this far from it: seen being carried
    ride_sync: float = 1.0  # s: a part on a moved stack leaving this close in time rode along
    swap_max: float = 1.5  # s: a run this short where another part of its type stands ...
    swap_window: float = 3.0  # ... seen there last before and next after, this close: a swap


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
    hand_held: bool = False  # a tracked hand stayed at the part all the while
    seen_carried: bool = False  # the part was seen moving right into or out of it
    support: str | None = None  # what it stands on ("bench" or a part), if seen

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
class Geometry:
    bench_top: float
    heights: Mapping[str, float]  # part type -> block height
    widths: Mapping[str, float]  # part type -> the smaller side of the block's footprint
    cells: tuple[tuple[str, float, float], ...]
    slots: tuple[tuple[int, float, float], ...]
    grid_centre: tuple[float, float]
    grid_half: tuple[float, float]  # along x and y

    @classmethod
    def of(cls, layout: Workcell) -> Geometry:
        return cls(
            layout.bench_top,
            {n: p.size[2] for n, p in layout.part_types.items()},
            {n: min(p.size[:2]) for n, p in layout.part_types.items()},
            tuple((c.name, *c.xy) for c in layout.grid.cells),
            tuple((s.index, *s.xy) for s in layout.stock),
            layout.grid.centre_xy,
            layout.grid.half_extents(),
        )

    def height(self, part: str) -> float:
        return self.heights[part_type(part)]

    def width(self, part: str) -> float:
        return self.widths[part_type(part)]

    def nearest(self, x: float, y: float) -> list[tuple[float, Place]]:
        places = [(math.hypot(x - cx, y - cy), Place(cell=n)) for n, cx, cy in self.cells]
        places += [(math.hypot(x - sx, y - sy), Place(slot=i)) for i, sx, sy in self.slots]
        places.sort(key=lambda dp: dp[0])
        return places

    def in_grid_area(self, x: float, y: float) -> bool:
        gx, gy = self.grid_centre
        return abs(x - gx) <= self.grid_half[0] and abs(y - gy) <= self.grid_half[1]

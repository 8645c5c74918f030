"""Recordings as inputs of ``learn``, ``plan`` and ``run``: segment on the fly and say so."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable

from foon_drake.foon.demo import Demonstration
from foon_drake.foon.graph import Foon
from foon_drake.foon.io import load_and_merge, report_to_stderr
from foon_drake.perceive.formats import load_recording
from foon_drake.perceive.segment import LOW_CONFIDENCE, Segmentation, segment
from foon_drake.perceive.tracks import Recording
from foon_drake.workcell.layout import Workcell


def segment_file(
    path: str | os.PathLike[str], layout: Workcell, task: str | None = None
) -> tuple[Recording, Segmentation]:
    """Read a recording (``.csv`` or bag directory) and infer its demonstration."""
    recording = load_recording(path, layout)
    return recording, segment(recording, layout, task=task)


def describe_inferred(seg: Segmentation) -> list[str]:
    """Lines saying which steps were inferred from a recording, and how sure each is."""
    low = sum(1 for s in seg.steps if s.confidence < LOW_CONFIDENCE)
    head = (
        f"{seg.source}: {len(seg.steps)} step(s) inferred from the recording"
        + (f", {low} with low confidence (review with 'foon-drake segment')" if low else "")
        + (f"; {len(seg.notes)} dropped (no-ops)" if seg.notes else "")
    )
    lines = [head]
    for i, s in enumerate(seg.steps, start=1):
        a, b = s.span
        flag = "  LOW" if s.low_confidence else ""
        lines.append(
            f"  {i}. {s.label:<26} t={a:.2f}-{b:.2f} s  confidence {s.confidence:.2f}{flag}"
        )
    return lines


def read_recording(
    path: str | os.PathLike[str], layout: Workcell
) -> tuple[Demonstration, list[str]]:
    """The task level's reader of recordings (foon_drake.foon.io.RecordingReader)."""
    _, seg = segment_file(path, layout)
    return seg.demonstration(), describe_inferred(seg)


def load_inputs(
    paths: Iterable[str | os.PathLike[str]],
    *,
    layout: Workcell,
    report: Callable[[list[str]], None] | None = report_to_stderr,
) -> Foon:
    """Demonstrations, recordings and FOON files merged (foon_drake.foon.io.load_and_merge
    with this package's reader of recordings)."""
    return load_and_merge(paths, layout=layout, report=report, read_recording=read_recording)

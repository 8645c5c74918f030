"""The inferred demonstration as a file a person reviews and fixes (plans/demos format).

Each step carries ``span`` (recording time in seconds, first part leaving to last arriving)
and ``confidence`` (0-1); a low-confidence step gets a comment saying why. Dropped no-ops
and the recording's facts are comments at the top. ``foon-drake learn`` reads the file as is.
"""

from __future__ import annotations

import json
import re

from foon_drake.foon.model import Action
from foon_drake.perceive.segment import InferredStep, Segmentation
from foon_drake.perceive.tracks import Recording


def _flow(step: InferredStep) -> str:
    s = step.step
    if s.action is Action.PICK_PLACE:
        keys = f"action: pick_place, part: {s.part}, to: {s.target}"
    elif s.action is Action.SWITCH:
        keys = f"action: switch, at: {s.source}"
    else:
        keys = f"action: {s.action.value}, from: {s.source}, to: {s.target}"
    a, b = step.span
    return f"{{{keys}, span: [{a:.2f}, {b:.2f}], confidence: {step.confidence:.2f}}}"


def recording_summary(recording: Recording) -> str:
    duration = recording.end - recording.start
    frames = max(len(tr) for tr in recording.tracks())
    return (
        f"{len(recording.parts)} parts, {len(recording.hands)} hand(s), {duration:.1f} s, "
        f"{recording.sample_count()} samples (~{frames / max(duration, 1e-9):.0f} Hz)"
    )


def format_segmented(seg: Segmentation, recording: Recording | None = None) -> str:
    """The YAML text of the inferred demonstration."""
    lines = [f"# Inferred by foon-drake segment from {seg.source}"]
    if recording is not None:
        lines.append(f"# {recording_summary(recording)}")
    lines += [
        "# Review each step (span: recording time in s; confidence 0-1), fix what is wrong,",
        "# then learn from this file. Steps below confidence 0.5 are marked LOW.",
    ]
    lines += [f"# dropped: {note}" for note in seg.notes]
    goal = ", ".join(f"{cell}: [{', '.join(comp)}]" for cell, comp in seg.goal.cells)
    task = seg.task if re.fullmatch(r"[A-Za-z][A-Za-z0-9_.-]*", seg.task) else json.dumps(seg.task)
    lines += [f"task: {task}", f"goal: {{{goal}}}", "steps:"]
    for step in seg.steps:
        line = f"  - {_flow(step)}"
        if step.low_confidence:
            line += f"  # LOW: {'; '.join(step.doubts)}"
        lines.append(line)
    return "\n".join(lines) + "\n"

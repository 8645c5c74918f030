"""The review page of one segmented recording: a standalone HTML file with embedded plots.

* part heights over time with every detected step shaded (low-confidence steps in red) and
  each rest marked;
* per step, a top view of the grid (and stock) before and after it, the moved parts outlined;
* the step table with spans, confidences and doubts, and the dropped no-ops;
* for every low-confidence step, and for a recording that was refused, the evidence around
  the problem: the heights of the parts involved against the support levels, and the
  distance of the nearest tracked hand (what decides rest or hold, docs/recordings.md).

Rendering uses :class:`matplotlib.figure.Figure` directly (no pyplot, no GUI backend).
"""

from __future__ import annotations

import base64
import html
import io
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from foon_drake.atomic import write_text_atomic
from foon_drake.errors import InputError
from foon_drake.perceive.demofile import recording_summary
from foon_drake.perceive.segment import InferredStep, Segmentation, Thresholds
from foon_drake.perceive.tracks import Recording, part_type
from foon_drake.workcell.layout import Workcell


def _png(fig: Figure) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _colour(layout: Workcell, part: str):
    return layout.part_type(part_type(part)).colour


def heights_figure(recording: Recording, seg: Segmentation | None, layout: Workcell) -> Figure:
    """Height above the bench of every part over time, with the steps and rests (if
    segmented)."""
    fig = Figure(figsize=(11, 4.2))
    ax = fig.add_subplot()
    t0 = recording.start
    bench = layout.bench_top
    rests = seg.rests if seg is not None else {}
    for name, track in sorted(recording.parts.items()):
        if seg is not None:
            moved = len(rests.get(name, ())) > 1
        else:
            moved = bool(len(track)) and float(np.ptp(track.xyz, axis=0).max()) > 0.02
        ax.plot(
            track.t - t0,
            1000 * (track.xyz[:, 2] - bench),
            ".",
            ms=2 if moved else 1,
            color=_colour(layout, name),
            alpha=0.9 if moved else 0.25,
            label=name if moved else None,
        )
        for rest in rests.get(name, ()):
            ax.plot(
                [rest.t_start - t0, rest.t_end - t0],
                [1000 * (rest.xyz[2] - bench)] * 2,
                "-",
                lw=3,
                color=_colour(layout, name),
                alpha=0.5,
            )
    for i, step in enumerate(seg.steps if seg is not None else (), start=1):
        a, b = (v - t0 for v in step.span)
        ax.axvspan(a, b, color="tab:red" if step.low_confidence else "0.6", alpha=0.18, lw=0)
        ax.text(
            (a + b) / 2,
            0.97,
            str(i),
            ha="center",
            va="top",
            fontsize=8,
            transform=ax.get_xaxis_transform(),
        )
    ax.set_xlabel(f"time since the first sample (s; t = {t0:.3f} in the file)")
    ax.set_ylabel("height above the bench (mm)")
    ax.set_title("part heights; shaded: detected steps (red: low confidence); bars: rests")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=8, loc="upper left", markerscale=4)
    return fig


def _draw_scene(ax, layout: Workcell, grid, moved: set[str], title: str) -> None:
    pitch = layout.grid.pitch
    for cell in layout.grid.cells:
        x, y = cell.xy
        # view from above, from the human's side, with the robot at the top: x grows
        # downwards, y to the right (G1 top left), as the parts below are drawn
        ax.add_patch(Rectangle((y - pitch / 2, -x - pitch / 2), pitch, pitch, fill=False, lw=0.6))
        ax.text(y + pitch / 2.3, -x + pitch / 2.3, cell.name, fontsize=6, ha="right", va="top")
        stack = grid.get(cell.name, ())
        for level, part in enumerate(stack):
            s = 0.028 - 0.006 * level
            ax.add_patch(
                Rectangle(
                    (y - s / 2, -x - s / 2),
                    s,
                    s,
                    color=_colour(layout, part),
                    ec="black" if part in moved else "none",
                    lw=1.5,
                )
            )
        if stack:
            ax.text(y, -x - 0.022, ",".join(stack), fontsize=5.5, ha="center", va="top")
    half_x, half_y = layout.grid.half_extents()
    gx, gy = layout.grid.centre_xy
    ax.set_xlim(gy - half_y - 0.01, gy + half_y + 0.01)
    ax.set_ylim(-gx - half_x - 0.01, -gx + half_x + 0.01)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)


def step_figure(step: InferredStep, index: int, layout: Workcell) -> Figure:
    fig = Figure(figsize=(4.6, 2.4))
    moved = set(step.parts)
    before, after = fig.subplots(1, 2)
    _draw_scene(before, layout, step.before, moved, f"before step {index}")
    _draw_scene(after, layout, step.after, moved, f"after: {step.label}")
    return fig


def camera_views(recording: Recording, seg: Segmentation) -> list[str]:
    """Per step, the camera frames at its start and end as inline ``<img>`` tags (half size),
    when the recording was tracked from a folder of PNGs (docs/camera.md); else nothing."""
    from foon_drake.perceive.camformat import is_image_folder, read_camera

    if not is_image_folder(recording.source):
        return []
    import cv2

    camera = read_camera(recording.source)
    out = []
    for step in seg.steps:
        tags = []
        for t, what in ((step.span[0], "start"), (step.span[1], "end")):
            frame = camera.frame_near(t)
            if frame is None:
                continue
            small = cv2.resize(frame.rgb, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
            ok, png = cv2.imencode(".png", cv2.cvtColor(small, cv2.COLOR_RGB2BGR))
            if ok:
                data = base64.b64encode(png.tobytes()).decode("ascii")
                tags.append(
                    f'<img src="data:image/png;base64,{data}" alt="camera at the {what}" '
                    f'title="camera, t={frame.t:.2f} ({what})">'
                )
        out.append("".join(tags))
    return out


def hand_distance(recording: Recording, part: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, d)``: at each sample of ``part``, the distance to the nearest tracked hand
    (interpolated between the hand's samples; NaN where no hand is tracked)."""
    track = recording.parts[part]
    best = np.full(len(track), np.nan)
    for hand in recording.hands.values():
        if len(hand) < 2:
            continue
        at = np.stack([np.interp(track.t, hand.t, hand.xyz[:, k]) for k in range(3)], axis=1)
        d = np.linalg.norm(at - track.xyz, axis=1)
        inside = (track.t >= hand.t[0]) & (track.t <= hand.t[-1])
        d[~inside] = np.nan
        best = np.fmin(best, d)
    return track.t, best


def evidence_figure(
    recording: Recording,
    parts: Sequence[str],
    span: tuple[float, float],
    layout: Workcell,
    title: str,
) -> Figure:
    """Around ``span`` (3 s either side): the heights of ``parts`` above the bench with the
    support levels of the layout's parts, and the distance of the nearest hand to each."""
    th = Thresholds()
    fig = Figure(figsize=(11, 4.6))
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    t0 = recording.start
    lo, hi = span[0] - 3.0, span[1] + 3.0
    bench = layout.bench_top
    for name in parts:
        if name not in recording.parts:
            continue
        track = recording.parts[name]
        m = (track.t >= lo) & (track.t <= hi)
        colour = _colour(layout, name)
        top.plot(
            track.t[m] - t0, 1000 * (track.xyz[m, 2] - bench), ".", ms=3, color=colour, label=name
        )
        t, d = hand_distance(recording, name)
        bottom.plot(t[m] - t0, 1000 * d[m], ".", ms=3, color=colour, label=name)
    h = 1000 * max(p.size[2] for p in layout.part_types.values())
    for k in range(4):
        top.axhline(h * (k + 0.5), color="0.6", lw=0.6, ls=":")
    bottom.axhline(1000 * th.hold_distance, color="0.4", lw=0.8, ls="--")
    for ax in (top, bottom):
        ax.axvspan(span[0] - t0, span[1] - t0, color="#f4c7c3", alpha=0.5, lw=0)
    top.set_ylabel("centre above bench (mm)\n(dotted: resting on k parts)")
    bottom.set_ylabel("nearest hand (mm)\n(dashed: held within)")
    bottom.set_xlabel("time in the recording (s)")
    top.set_title(title, fontsize=9)
    top.legend(loc="upper right", fontsize=7)
    if not recording.hands:
        bottom.text(0.5, 0.5, "no hand tracked", transform=bottom.transAxes, ha="center")
    return fig


_PART = re.compile(r"\b(O[0-9]+-[0-9]+)\b")
_TIME = re.compile(r"\bt=(-?[0-9]+(?:\.[0-9]+)?)")


def problem_of(message: str, recording: Recording) -> tuple[list[str], tuple[float, float]]:
    """The parts a segmentation error names and the time span it points at (the error
    messages name both, docs/recordings.md); the whole recording if it names no time."""
    parts = [p for p in dict.fromkeys(_PART.findall(message)) if p in recording.parts]
    times = [float(x) for x in _TIME.findall(message)]
    span = (min(times), max(times)) if times else (recording.start, recording.end)
    if not parts:
        parts = sorted(recording.parts)
    return parts, span


def refused_html(recording: Recording, error: InputError, layout: Workcell) -> str:
    """The review page of a recording that could not be segmented: why, and the evidence
    around the problem."""
    e = html.escape
    parts, span = problem_of(error.message, recording)
    fig = evidence_figure(recording, parts, span, layout, error.message[:140])
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>refused: {e(Path(recording.source).stem)}</title>
<style>body {{ font-family: sans-serif; margin: 1.5em; max-width: 1200px; }}</style>
</head><body>
<h1>Not segmented: {e(recording.source)}</h1>
<p>{e(recording_summary(recording))}.</p>
<p><b>{e(error.message)}</b></p>
<p>Below: the heights of the parts named (dotted lines: standing on the bench or on 1, 2, 3
parts) and how close the nearest tracked hand was, 3 s either side of the problem (shaded).
A part still at a support height is resting; one still in mid-air is held.</p>
<img src="data:image/png;base64,{_png(fig)}" alt="evidence">
<h2>All part heights</h2>
<img src="data:image/png;base64,{_png(heights_figure(recording, None, layout))}" alt="heights">
</body></html>
"""


def write_refused(
    directory: str | os.PathLike[str],
    recording: Recording,
    error: InputError,
    layout: Workcell | None = None,
) -> Path:
    """Write ``DIR/<recording name>.html`` for a refused recording; returns its path."""
    return _write_page(
        directory, Path(recording.source).stem, refused_html(recording, error, layout)
    )


def _write_page(directory: str | os.PathLike[str], name: str, text: str) -> Path:
    path = Path(directory) / f"{name}.html"
    write_text_atomic(path, text)
    return path


def review_html(recording: Recording, seg: Segmentation, layout: Workcell) -> str:
    """The whole review page as one HTML string (images inline)."""
    e = html.escape
    views = camera_views(recording, seg)
    rows = []
    for i, step in enumerate(seg.steps, start=1):
        a, b = step.span
        cls = ' class="low"' if step.low_confidence else ""
        doubts = "; ".join(step.doubts) or "-"
        rows.append(
            f"<tr{cls}><td>{i}</td><td>{e(step.label)}</td><td>{e(', '.join(step.parts))}</td>"
            f"<td>{a:.2f} - {b:.2f}</td><td>{step.confidence:.2f}</td><td>{e(doubts)}</td></tr>"
        )
    notes = "".join(f"<li>{e(n)}</li>" for n in seg.notes) or "<li>none</li>"
    steps_html = []
    for i, step in enumerate(seg.steps, start=1):
        flag = ' <span class="flag">LOW CONFIDENCE</span>' if step.low_confidence else ""
        steps_html.append(
            f'<div class="step"><img src="data:image/png;base64,'
            f'{_png(step_figure(step, i, layout))}" alt="step {i}"><br>{i}. '
            f"{e(step.label)}{flag}"
            + (f"<br>camera at its start and end:<br>{views[i - 1]}" if views else "")
            + "</div>"
        )
    evidence = []
    for i, step in enumerate(seg.steps, start=1):
        if step.low_confidence:
            title = f"step {i}: {step.label} ({'; '.join(step.doubts) or 'inferred'})"
            fig = evidence_figure(recording, step.parts, step.span, layout, title[:140])
            evidence.append(f'<img src="data:image/png;base64,{_png(fig)}" alt="step {i}">')
    evidence_html = (
        "<h2>Evidence around the low-confidence steps</h2>" + "".join(evidence) if evidence else ""
    )
    goal = e(seg.goal.label)
    low = sum(s.low_confidence for s in seg.steps)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>review: {e(seg.name)}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; max-width: 1200px; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td, th {{ border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: left; }}
tr.low td {{ background: #fdd; }}
.flag {{ color: #b00; font-weight: bold; }}
.step {{ display: inline-block; margin: 0.4em; font-size: 0.85em; vertical-align: top; }}
</style></head><body>
<h1>Segmentation review: {e(seg.name)}</h1>
<p>{e(seg.source)}: {e(recording_summary(recording))}.<br>
Task <b>{e(seg.task)}</b>, {len(seg.steps)} steps inferred ({low} with low confidence),
goal (the final grid): {goal}.</p>
<p>Check every step against the video or your memory of the demonstration; fix the YAML that
<code>foon-drake segment</code> wrote and learn from it.</p>
<table><tr><th>#</th><th>step</th><th>parts</th><th>span (s)</th><th>confidence</th>
<th>doubts</th></tr>
{"".join(rows)}
</table>
<h2>Dropped</h2><ul>{notes}</ul>
<h2>Part heights</h2>
<img src="data:image/png;base64,{_png(heights_figure(recording, seg, layout))}" alt="heights">
{evidence_html}
<h2>The grid before and after each step (seen from the human's side, robot at the top)</h2>
{"".join(steps_html)}
</body></html>
"""


def write_review(
    directory: str | os.PathLike[str],
    recording: Recording,
    seg: Segmentation,
    layout: Workcell | None = None,
) -> Path:
    """Write ``DIR/<recording name>.html``; returns its path."""
    return _write_page(directory, seg.name, review_html(recording, seg, layout))

"""Taught trajectories from demonstrations: the carried part's path as Cartesian via-points.

For every single-arm step (pick_place, move, move_top) the path of the grasped part between
leaving its rest and arriving at the next one is recovered - from the part's own samples
where the tracker saw it, else from the carrying hand's track shifted by the hand-to-part
offset at the grasp and at the release - and simplified (Ramer-Douglas-Peucker,
``tolerance``) to at most ``max_points`` interior via-points. The pick and place poses
themselves are not via-points: the motion level has its own.

The file extends plans/taught (docs/recordings.md)::

    taught:
      - name: stacking_1_step3
        cartesian: [[0.352, -0.041, 0.861], [0.391, -0.004, 0.858]]  # part centre, world, m
        match: {action: move, part: O1, to: G5}
        demonstration: {recording: stacking_1.csv, step: 3, span: [12.31, 14.02], hand: right}

``match`` has the keys of foon_drake/motion/candidates/taught.py (``part``: the grasped
part, the bottom of a carried component). Dual-arm switches have no single carried path and
are skipped.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from foon_drake.foon.model import Action
from foon_drake.perceive.segment import InferredStep, Segmentation, Transit
from foon_drake.perceive.tracks import Recording, part_type

HAND_MATCH_DISTANCE = 0.06  # the carrying hand passes this close to both ends (horizontally)
MIN_PART_SAMPLES = 5  # fewer own samples while carried: use the hand's track


@dataclass(frozen=True)
class TaughtPath:
    """Via-points (world frame, m) of the part carried in one step of a recording."""

    name: str
    points: tuple[tuple[float, float, float], ...]
    action: str
    part: str
    to: str
    recording: str
    step: int
    span: tuple[float, float]
    hand: str | None


def simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the fewest points within ``tolerance`` of the polyline."""
    if len(points) <= 2:
        return points
    a, b = points[0], points[-1]
    ab = b - a
    norm = float(np.linalg.norm(ab))
    rel = points - a
    if norm < 1e-12:
        dist = np.linalg.norm(rel, axis=1)
    else:
        dist = np.linalg.norm(np.cross(rel, ab / norm), axis=1)
    i = int(np.argmax(dist))
    if dist[i] <= tolerance:
        return np.stack([a, b])
    left = simplify(points[: i + 1], tolerance)
    right = simplify(points[i:], tolerance)
    return np.concatenate([left[:-1], right])


def _carrying_hand(recording: Recording, tr: Transit) -> tuple[str, np.ndarray] | None:
    """The hand near the part's rest when it left and near the next when it arrived."""
    best = None
    src, dst = np.array(tr.source.xyz), np.array(tr.target.xyz)
    for name, hand in recording.hands.items():
        a, b = np.searchsorted(hand.t, [tr.t_leave, tr.t_arrive])
        if b - a < 3:
            continue
        xy = hand.xyz[a:b, :2]
        d_src = np.linalg.norm(xy - src[:2], axis=1)
        d_dst = np.linalg.norm(xy - dst[:2], axis=1)
        i, j = int(np.argmin(d_src)), int(np.argmin(d_dst))
        if d_src[i] > HAND_MATCH_DISTANCE or d_dst[j] > HAND_MATCH_DISTANCE or j <= i:
            continue
        score = d_src[i] + d_dst[j]
        if best is None or score < best[0]:
            grasp, release = a + i, a + j
            offset0 = src - hand.xyz[grasp]
            offset1 = dst - hand.xyz[release]
            times = hand.t[grasp : release + 1]
            f = ((times - times[0]) / max(times[-1] - times[0], 1e-9))[:, None]
            path = hand.xyz[grasp : release + 1] + offset0 * (1 - f) + offset1 * f
            best = (score, name, path)
    return None if best is None else (best[1], best[2])


def carried_path(recording: Recording, step: InferredStep) -> tuple[np.ndarray, str | None] | None:
    """The grasped part's path from its rest to its next rest, and the hand that carried it."""
    tr = next(t for t in step.transits if t.part == step.parts[0])
    track = recording.parts[tr.part]
    a, b = np.searchsorted(track.t, [tr.t_leave, tr.t_arrive], side="right")
    own = track.xyz[a : max(a, b - 1)]
    ends = (np.array([tr.source.xyz]), np.array([tr.target.xyz]))
    if len(own) >= MIN_PART_SAMPLES:
        return np.concatenate([ends[0], own, ends[1]]), None
    found = _carrying_hand(recording, tr)
    if found is None:
        return None
    hand, path = found
    return np.concatenate([ends[0], path, ends[1]]), hand


def _smooth(points: np.ndarray, k: int = 2) -> np.ndarray:
    if len(points) < 2 * k + 1:
        return points
    windows = np.lib.stride_tricks.sliding_window_view(points, 2 * k + 1, axis=0)
    inner = np.median(windows, axis=2)
    return np.concatenate([points[:k], inner, points[-k:]])


def taught_paths(
    recording: Recording,
    seg: Segmentation,
    tolerance: float = 0.01,
    max_points: int = 4,
) -> list[TaughtPath]:
    """A taught path per single-arm step of ``seg`` whose carried path could be recovered."""
    out = []
    for index, step in enumerate(seg.steps, start=1):
        if step.step.action is Action.SWITCH:
            continue
        found = carried_path(recording, step)
        if found is None:
            continue
        path, hand = found
        path = _smooth(path)
        tol = tolerance
        simple = simplify(path, tol)
        while len(simple) - 2 > max_points:
            tol *= 1.5
            simple = simplify(path, tol)
        interior = simple[1:-1]
        if not len(interior):
            continue
        s = step.step
        out.append(
            TaughtPath(
                name=f"{seg.name}_step{index}",
                points=tuple(tuple(round(float(v), 4) for v in p) for p in interior),
                action=s.action.value,
                part=part_type(step.parts[0]),
                to=s.target,
                recording=seg.source,
                step=index,
                span=step.span,
                hand=hand,
            )
        )
    return out


def format_taught(paths: Sequence[TaughtPath]) -> str:
    """The taught file (plans/taught format, extended with ``cartesian`` via-points)."""
    lines = [
        "# Taught trajectories from demonstrations (foon-drake segment --taught).",
        "# cartesian: via-points of the carried part's centre, world frame of",
        "# plans/workcell.yaml, metres; match: which steps may use them (docs/recordings.md).",
        "taught:" if paths else "taught: []",
    ]
    for p in paths:
        pts = ", ".join(f"[{x:.4f}, {y:.4f}, {z:.4f}]" for x, y, z in p.points)
        hand = f", hand: {p.hand}" if p.hand else ""
        lines += [
            f"  - name: {p.name}",
            f"    cartesian: [{pts}]",
            f"    match: {{action: {p.action}, part: {p.part}, to: {p.to}}}",
            f"    demonstration: {{recording: {json.dumps(p.recording)}, step: {p.step}, "
            f"span: [{p.span[0]:.2f}, {p.span[1]:.2f}]{hand}}}",
        ]
    return "\n".join(lines) + "\n"

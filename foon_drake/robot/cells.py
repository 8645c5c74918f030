"""Where the two arms hand a cell over, measured from TIMED.json (docs/robot.md, "RAPID").

The two-arm schedule lets one arm at a time into the column above a cell (the TCP within half
a grid pitch of its centre, below :func:`foon_drake.workcell.layout.column_top`: the rule of
docs/motion.md, "Two-arm schedule"). A controller that runs each arm on its own clock must
keep that order however its timing drifts: wherever an arm enters a column the other arm was
in before, the exported programs meet at a **hand-over** - a time ``t`` at which the first
arm has left and the second has not yet entered. The TCP positions are recomputed here by
forward kinematics from the file's joints (the plan's own bookkeeping is not used).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from foon_drake.robot.tracks import ArmTrack
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.workcell.layout import Workcell, column_top, in_column
from foon_drake.workcell.model import ARMS, Arm


@dataclass(frozen=True)
class Visit:
    """An arm's TCP in a cell's column from ``enter`` to ``leave`` (sample times)."""

    arm: Arm
    cell: str
    enter: float
    leave: float


@dataclass(frozen=True)
class HandOver:
    """``first`` leaves ``cell``'s column at ``left``; ``second`` enters it at ``enters``;
    both programs meet at ``t`` (``left <= t <= enters``)."""

    cell: str
    first: Arm
    second: Arm
    left: float
    enters: float
    t: float


def tcp_positions(tracks: dict[Arm, ArmTrack], layout: Workcell) -> dict[Arm, np.ndarray]:
    """(N, 3) world TCP positions of each arm at its samples (Drake's kinematic chain of the
    workcell's YuMi, evaluated for all samples at once)."""
    from foon_drake.motion.segment.arm_kinematics import ArmChain
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(layout)
    home = scene.home_positions()
    out = {}
    for arm in ARMS:
        track = tracks[arm]
        q = np.tile(home, (len(track.t), 1))
        q[:, scene.arm_position_indices(arm)] = track.q
        out[arm] = ArmChain(scene.plant, scene.tcp_frame(arm)).positions(q)[:, 0, :]
    return out


def visits(
    tracks: dict[Arm, ArmTrack], tcp: dict[Arm, np.ndarray], layout: Workcell, cells
) -> list[Visit]:
    """Every stay of a TCP in the column of one of ``cells``, in time order."""
    top = column_top(layout)
    out = []
    for arm in ARMS:
        t = tracks[arm].t
        for cell in cells:
            inside = np.array([in_column(layout, cell, p, top) for p in tcp[arm]])
            edges = np.flatnonzero(np.diff(inside.astype(int)))
            starts = [0] if inside[0] else []
            starts += [int(e) + 1 for e in edges if not inside[e]]
            for s in starts:
                e = s
                while e + 1 < len(inside) and inside[e + 1]:
                    e += 1
                out.append(Visit(arm, cell, float(t[s]), float(t[e])))
    return sorted(out, key=lambda v: (v.enter, v.arm.value))


def served_cells(timed: TimedPlanFile) -> list[str]:
    """The cells the plan's grasps take from or put on (the cells the schedule lets one arm
    at a time serve; an arm passing over another cell is kept clear by the arm-arm checks)."""
    cells = {g.to_cell for g in timed.grasps} | {g.from_cell for g in timed.grasps}
    return sorted(c for c in cells if c is not None)


def hand_overs(
    tracks: dict[Arm, ArmTrack], tcp: dict[Arm, np.ndarray], layout: Workcell, cells
) -> list[HandOver]:
    """Every time the column of one of ``cells`` changes arms, with the meeting time where
    the two arms move the least (the sum of both arms' largest joint speeds, from the
    samples) and neither gripper is closing or opening."""
    speed = {}
    for arm in ARMS:
        tr = tracks[arm]
        v = np.abs(np.diff(tr.q, axis=0)) / np.diff(tr.t)[:, None]
        s = np.zeros(len(tr.t))
        s[:-1] = v.max(axis=1)
        s[1:] = np.maximum(s[1:], v.max(axis=1))  # a sample's speed: of both neighbours
        speed[arm] = s
    t = tracks[ARMS[0]].t
    out = []
    by_cell: dict[str, list[Visit]] = {}
    for v in visits(tracks, tcp, layout, cells):
        by_cell.setdefault(v.cell, []).append(v)
    for cell, stays in by_cell.items():
        stays.sort(key=lambda v: v.enter)
        for a, b in itertools.pairwise(stays):
            if a.arm is b.arm:
                continue
            # the first sample after ``a`` is out .. the last before ``b`` is in
            lo = int(np.searchsorted(t, a.leave + 1e-9))
            hi = max(int(np.searchsorted(t, b.enter - 1e-9)) - 1, lo)
            window = np.arange(lo, min(hi, len(t) - 1) + 1)
            cost = speed[a.arm][window] + speed[b.arm][window]
            # not while a gripper acts: the program's gripper call blocks there
            for arm in (a.arm, b.arm):
                for e in tracks[arm].events:
                    cost[(t[window] > e.t - 1e-9) & (t[window] < e.done + 1e-9)] = np.inf
            k = int(window[int(np.argmin(cost))])
            out.append(HandOver(cell, a.arm, b.arm, a.leave, b.enter, float(t[k])))
    return sorted(out, key=lambda h: h.t)

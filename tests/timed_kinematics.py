"""Kinematics recomputed from a TIMED.json alone (for tests): the TCP frames of both arms by
forward kinematics of an empty planning scene at every sample, and the centre of every block
the grippers carry - placed where the layout stands it when the fingers have closed, then
moved rigidly with its TCP until they open. Nothing is read from the planner's bookkeeping
but the file's samples and grasp events."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foon_drake.workcell.model import Arm


@dataclass
class Track:
    """Positions of one point (a TCP or a carried block's centre) at times ``t``."""

    name: str
    t: np.ndarray
    p: np.ndarray  # (n, 3)

    def peaks(self) -> tuple[float, float]:
        """Largest speed and acceleration by first and second differences (the last
        interval, shorter than the rate's, left out of the accelerations)."""
        if len(self.t) < 4:
            return 0.0, 0.0
        dt = np.diff(self.t)[:, None]
        v = np.diff(self.p, axis=0) / dt
        a = np.diff(v, axis=0) / dt[1:]
        return float(np.linalg.norm(v, axis=1).max()), float(np.linalg.norm(a[:-1], axis=1).max())


def arm_positions(doc: dict) -> tuple[np.ndarray, np.ndarray]:
    """(t, q): the file's times and the 14 arm joints in the planning plant's order."""
    names = doc["trajectory"]["joint_names"]
    order = [f"yumi_joint_{s}_{a}" for a in ("r", "l") for s in ("1", "2", "7", "3", "4", "5", "6")]
    q = np.array(doc["trajectory"]["q"])[:, [names.index(n) for n in order]]
    return np.array(doc["trajectory"]["t"]), q


def tcp_frames(layout, doc: dict) -> dict[Arm, tuple[np.ndarray, np.ndarray]]:
    """arm -> (positions (n, 3), rotations (n, 3, 3)) of its TCP at the file's samples."""
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(layout)
    ctx = scene.plant.CreateDefaultContext()
    _, q = arm_positions(doc)
    out = {}
    for arm in (Arm.RIGHT, Arm.LEFT):
        frame = scene.tcp_frame(arm.value)
        ps, rs = [], []
        for row in q:
            scene.plant.SetPositions(ctx, row)
            pose = frame.CalcPoseInWorld(ctx)
            ps.append(pose.translation())
            rs.append(pose.rotation().matrix())
        out[arm] = (np.array(ps), np.array(rs))
    return out


def tcp_tracks(layout, doc: dict, frames=None) -> list[Track]:
    """Both TCPs over the whole file."""
    t, _ = arm_positions(doc)
    frames = frames or tcp_frames(layout, doc)
    return [Track(f"TCP {arm.word}", t, p) for arm, (p, _) in frames.items()]


def carried_tracks(layout, doc: dict, frames=None) -> list[Track]:
    """Every carried block's centre while it is held (from the fingers closed to the start
    of their opening): its pose when the grasp closed comes from the layout (its stock slot,
    or its level in the stack the events have built), its motion from its TCP's."""
    from foon_drake.workcell.blocks import block_pose_in_cell, block_pose_in_slot

    t, _ = arm_positions(doc)
    frames = frames or tcp_frames(layout, doc)
    grasps = sorted((g for s in doc["steps"] for g in s["grasps"]), key=lambda g: g["t_close"])
    stacks: dict[str, list[str]] = {}
    events = [(g["t_close"], 0, g) for g in grasps] + [(g["t_opened"], 1, g) for g in grasps]
    out = []
    for _, kind, g in sorted(events, key=lambda e: (e[0], e[1])):
        parts = list(g.get("parts") or [g["part"]])
        if kind == 1:
            stacks.setdefault(g["to_cell"], []).extend(parts)
            continue
        if "from_slot" in g:
            centres = [block_pose_in_slot(layout, g["from_slot"]).translation()]
        else:
            stack = stacks[g["from_cell"]]
            base = g["level"] - 1
            centres = [
                block_pose_in_cell(
                    layout, g["from_cell"], base + i + 1, p, stack[: base + i]
                ).translation()
                for i, p in enumerate(parts)
            ]
            del stack[base:]
        arm = Arm.parse(g["arm"])
        p_tcp, r_tcp = frames[arm]
        k0 = int(np.argmin(np.abs(t - g["t_closed"])))
        held = (t >= g["t_closed"] - 1e-9) & (t <= g["t_open"] + 1e-9)
        for part, c in zip(parts, centres, strict=True):
            offset = r_tcp[k0].T @ (np.asarray(c) - p_tcp[k0])
            p = p_tcp[held] + np.einsum("nij,j->ni", r_tcp[held], offset)
            out.append(Track(f"{part} carried by the {arm.word} arm", t[held], p))
    return out

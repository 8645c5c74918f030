"""TEST FIXTURE, not the product: a TIMED.json for pick-and-place steps built from IK.

The motion level (foon_drake/motion/) plans the real time-optimal trajectories.  To test the
simulator on its own, this builds a plausible timed plan: collision-free IK
(``solve_tcp_ik``) at the pre-grasp, grasp, pre-place and place poses, quintic joint
interpolation between them, fingers opening and closing at 25 mm/s.  ``grasp_offset`` moves
the grasp height (a deliberately wrong grasp for failure tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foon_drake.workcell.grasps import cell_grasps, slot_grasps
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import FINGER_STROKE, arm_joint_names, finger_joint_names
from foon_drake.workcell.reach import solve_tcp_ik
from foon_drake.workcell.scene import build_planning_scene

FINGER_SPEED = 0.025  # m/s (ABB)
JOINT_SPEED = 1.5  # rad/s peak of the quintic segments


@dataclass(frozen=True)
class Move:
    """Pick the block in stock ``slot`` with ``arm`` and put it in ``cell`` at ``level``."""

    slot: int
    cell: str
    level: int
    arm: str
    below: tuple[str, ...] = ()
    grasp_offset: float = 0.0  # m added to the grasp height (positive = higher)


TRANSIT_HEIGHT = 0.10  # m above the pre-grasp / pre-place: transit waypoints


def _raised(pose, dz: float):
    from pydrake.math import RigidTransform

    return RigidTransform(pose.rotation(), pose.translation() + np.array([0.0, 0.0, dz]))


def _quintic(q0: np.ndarray, q1: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    h = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0[None, :] + h[:, None] * (q1 - q0)[None, :]


def fixture_timed(layout: Workcell, moves: list[Move], task: str = "fixture") -> dict:
    """A TIMED.json document (dict) for ``moves`` executed one after the other."""
    scene = build_planning_scene(layout)
    ctx = scene.diagram.CreateDefaultContext()
    home = scene.home_positions()
    arm_names = arm_joint_names("r") + arm_joint_names("l")
    fingers = finger_joint_names("r") + finger_joint_names("l")
    names = arm_names + fingers
    idx = {a: scene.arm_position_indices(a) for a in ("r", "l")}
    rows: list[np.ndarray] = []  # full rows in `names` order
    dt = 0.01
    state = {"q": home.copy(), "f": {"r": FINGER_STROKE, "l": FINGER_STROKE}}

    def row(q: np.ndarray, f: dict) -> np.ndarray:
        qa = np.concatenate([q[idx["r"]], q[idx["l"]]])
        return np.concatenate([qa, [f["r"], f["r"], f["l"], f["l"]]])

    def go(q1: np.ndarray, min_time: float = 0.5) -> None:
        q0 = state["q"]
        dur = max(min_time, 1.875 * float(np.max(np.abs(q1 - q0))) / JOINT_SPEED)
        n = max(2, round(dur / dt) + 1)
        for q in _quintic(q0, q1, n)[1 if rows else 0 :]:
            rows.append(row(q, state["f"]))
        state["q"] = q1.copy()

    def finger(arm: str, target: float) -> None:
        f0 = state["f"][arm]
        n = max(2, round(abs(target - f0) / FINGER_SPEED / dt) + 1)
        for v in np.linspace(f0, target, n)[1:]:
            state["f"][arm] = float(v)
            rows.append(row(state["q"], state["f"]))
        state["f"][arm] = target

    def hold(seconds: float) -> None:
        for _ in range(round(seconds / dt)):
            rows.append(row(state["q"], state["f"]))

    def ik(arm: str, pose, seed) -> np.ndarray:
        res = solve_tcp_ik(scene, arm, pose, q_fixed=state["q"], seeds=[seed], context=ctx)
        assert res.success, f"fixture IK failed: {res.message}"
        return res.q

    steps = []
    rows.append(row(home, state["f"]))
    for m in moves:
        start = len(rows) - 1
        part = layout.slot(m.slot).part
        g = slot_grasps(layout, m.slot)[0]
        p = cell_grasps(layout, m.cell, m.level, part, list(m.below))[0]
        seed = home[idx[m.arm]]
        q_high = ik(m.arm, _raised(g.X_WPre, TRANSIT_HEIGHT), seed)
        q_pre = ik(m.arm, g.X_WPre, q_high[idx[m.arm]])
        grasp_pose = g.X_WTcp
        if m.grasp_offset:
            grasp_pose = _raised(g.X_WTcp, m.grasp_offset)
        q_grasp = ik(m.arm, grasp_pose, q_pre[idx[m.arm]])
        q_ppre = ik(m.arm, p.X_WPre, q_pre[idx[m.arm]])
        q_place = ik(m.arm, p.X_WTcp, q_ppre[idx[m.arm]])
        q_phigh = ik(m.arm, _raised(p.X_WPre, TRANSIT_HEIGHT), q_ppre[idx[m.arm]])
        go(q_high, 0.6)
        go(q_pre, 0.4)
        go(q_grasp, 0.6)
        t_close = (len(rows) - 1) * dt
        finger(m.arm, layout.part_type(part).size[0] / 2)
        hold(0.1)
        go(q_pre, 0.6)
        go(q_high, 0.4)
        go(q_phigh, 0.6)
        go(q_ppre, 0.4)
        go(q_place, 0.6)
        hold(0.1)
        t_open = (len(rows) - 1) * dt
        finger(m.arm, FINGER_STROKE)
        go(q_ppre, 0.6)
        go(q_phigh, 0.4)
        go(q_high, 0.6)  # back the way it came: the outbound path is known to be clear
        go(home, 0.6)
        end = len(rows) - 1
        steps.append(
            {
                "action": "pick_place",
                "part": part,
                "from": "stock",
                "to": m.cell,
                "arm": {"r": "right", "l": "left"}[m.arm],
                "start_time": start * dt,
                "duration": (end - start) * dt,
                "candidates": [],
                "checks": {"fixture": True},
                "grasps": [
                    {
                        "arm": m.arm,
                        "part": part,
                        "from_slot": m.slot,
                        "to_cell": m.cell,
                        "to_level": m.level,
                        "t_close": t_close,
                        "t_open": t_open,
                    }
                ],
            }
        )
    q = np.array(rows)
    t = np.arange(len(rows)) * dt
    return {
        "task": task,
        "total_duration": float(t[-1]),
        "planning_seconds": 0.0,
        "layout": "plans/workcell.yaml",
        "initial_stock": {str(s.index): s.part for s in layout.stock},
        "steps": steps,
        "trajectory": {"joint_names": names, "t": t.tolist(), "q": q.tolist()},
    }

"""TIMED.json: the timed plan for the simulator and for people (format in docs/motion.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from foon_drake.motion.segments import Segment

FORMAT_VERSION = 1


def _timeline(plan) -> list[tuple[float, Segment]]:
    out = []
    for step in plan.steps:
        if not step.ok:
            break
        t = step.start_time
        for seg in step.chosen.segments:
            out.append((t, seg))
            t += seg.duration
    return out


def sample_plan(plan, rate_hz: float) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Sample every arm joint and finger (both arms) at ``rate_hz`` over the executable steps."""
    from foon_drake.motion.planner import FINGER_NAMES

    timeline = _timeline(plan)
    total = timeline[-1][0] + timeline[-1][1].duration if timeline else 0.0
    n = int(np.floor(total * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < total - 1e-9:
        t = np.append(t, total)
    q = np.tile(plan.q_home, (len(t), 1))
    open0 = plan.layout.robot.home_finger_opening
    fingers = np.full((len(t), 2), open0)  # r, l
    opening = {"r": open0, "l": open0}
    last_q = plan.q_home.copy()
    for t0, seg in timeline:
        sel = (t >= t0 - 1e-12) & (t <= t0 + seg.duration + 1e-12)
        col = 0 if seg.arm == "r" else 1
        if seg.kind == "grip":
            q[sel] = last_q
            fingers[sel, col] = seg.finger(t[sel] - t0)
            opening[seg.arm] = seg.finger_to
            fingers[t > t0 + seg.duration, col] = seg.finger_to
        else:
            q[sel] = seg.positions(t[sel] - t0)
            last_q = seg.q_end.copy()
            q[t > t0 + seg.duration] = last_q
    names = list(plan.position_names) + FINGER_NAMES
    f = np.column_stack([fingers[:, 0], fingers[:, 0], fingers[:, 1], fingers[:, 1]])
    return names, t, np.hstack([q, f])


def timed_json(plan) -> dict[str, Any]:
    steps = []
    for step in plan.steps:
        s = step.step
        entry: dict[str, Any] = {"index": s.index + 1, "action": s.action}
        if s.action == "pick_place":
            entry.update({"part": s.parts[0], "from": s.source, "to": s.target})
        elif s.action == "switch":
            entry.update({"at": s.target, "parts": list(s.parts), "from": s.target, "to": s.target})
        else:
            entry.update(
                {"parts": list(s.parts), "part": s.parts[0], "from": s.source, "to": s.target}
            )
        ch = step.chosen
        entry.update(
            {
                "onto": step.raw.get("onto", []),
                "before": step.raw.get("before", {}),
                "after": step.raw.get("after", {}),
                "valid": step.ok,
                "reason": step.reason,
                "arm": ({"r": "right", "l": "left"}.get(ch.arm, ch.arm) if ch else None),
                "candidate": ch.name if ch else None,
                "start_time": round(step.start_time, 4),
                "duration": round(step.duration, 4),
                "planning_seconds": round(step.planning_seconds, 3),
                "lower_bound": round(sum(g.lower_bound for g in ch.segments), 4) if ch else None,
                "grasps": step.grasps,
                "candidates": [c.to_json() for c in step.candidates],
                "checks": ch.checks if ch else None,
                "segments": [
                    {
                        "arm": {"r": "right", "l": "left"}[g.arm],
                        "kind": g.kind,
                        "path": g.path_kind or None,
                        "label": g.label,
                        "start_time": round(step.start_time + st, 4),
                        "duration": round(g.duration, 4),
                        "lower_bound": round(g.lower_bound, 4),
                        "trapezoid": round(g.trapezoid, 4),
                        "optimiser_duration": None
                        if g.optimiser_duration is None
                        else round(g.optimiser_duration, 4),
                        "toppra_seconds": round(g.toppra_seconds, 4),
                        "trajopt_seconds": round(g.trajopt_seconds, 4),
                    }
                    for g, st in zip(
                        ch.segments if ch else [],
                        np.concatenate([[0.0], np.cumsum([g.duration for g in ch.segments])])
                        if ch
                        else [],
                        strict=False,
                    )
                ],
            }
        )
        if ch and ch.checks:
            entry["checks"] = {
                "collision_free": bool(ch.checks["collision_free"]),
                "min_clearance_m": round(float(ch.checks["min_clearance_m"]), 6),
                "max_velocity_ratio": round(float(ch.checks["max_velocity_ratio"]), 5),
                "max_acceleration_ratio": round(float(ch.checks["max_acceleration_ratio"]), 5),
            }
        steps.append(entry)
    names, t, q = sample_plan(plan, plan.rate_hz)
    return {
        "format": "foon-drake-timed",
        "version": FORMAT_VERSION,
        "task": plan.task,
        "ok": plan.ok,
        "failure": plan.failure_line(),
        "layout": plan.layout_path,
        "initial_stock": {str(k): v for k, v in sorted(plan.initial_stock.items())},
        "total_duration": round(plan.total_duration, 4),
        "planning_seconds": round(plan.planning_seconds, 3),
        "rate_hz": plan.rate_hz,
        "steps": steps,
        "trajectory": {
            "joint_names": names,
            "t": [round(float(x), 4) for x in t],
            "q": [[round(float(v), 7) for v in row] for row in q],
        },
    }

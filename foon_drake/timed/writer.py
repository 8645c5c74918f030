"""TIMED.json's writer: a planned task -> the document (format in docs/motion.md).

The joint trajectory is sampled from the chosen candidates' segments at the plan's rate;
every figure is rounded as the file states it (times 1e-4 s, positions 1e-7 rad), so the
reader (:mod:`foon_drake.timed.reader`) validates exactly what the simulator will run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from foon_drake.foon.report import grid_json, motion_json
from foon_drake.timed.results import (
    FORMAT,
    FORMAT_VERSION,
    StepResult,
    TimedPlan,
    TimedSegment,
)
from foon_drake.workcell.model import ARMS, all_finger_joint_names, arm_joint_names

TIME_STEP = 1e-4  # s: the file states times to 4 decimals


def _timeline(plan: TimedPlan) -> list[tuple[float, TimedSegment]]:
    out = []
    for step in plan.steps:
        if not step.ok:
            break
        t = step.start_time
        for seg in step.chosen.segments:
            out.append((t, seg))
            t += seg.duration
    return out


def sample_plan(plan: TimedPlan, rate_hz: float) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Sample every arm joint and finger (both arms) at ``rate_hz`` over the executable steps.

    Each arm's columns come from its own segments only, so steps of the two arms may
    overlap in time (a two-arm schedule); an arm keeps its last position between them.
    """
    timeline = _timeline(plan)
    total = max((t0 + seg.duration for t0, seg in timeline), default=0.0)
    n = int(np.floor(total * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < total - 1e-9:
        if total - t[-1] < TIME_STEP:  # the file's times are rounded to TIME_STEP: one
            t[-1] = total  # sample at the end, not two that the file would make equal
        else:
            t = np.append(t, total)
    q = np.tile(plan.q_home, (len(t), 1))
    open0 = plan.layout.robot.home_finger_opening
    fingers = np.full((len(t), len(ARMS)), open0)
    for col, arm in enumerate(ARMS):
        idx = np.array([plan.position_names.index(n) for n in arm_joint_names(arm)])
        last_q = plan.q_home[idx].copy()
        for t0, seg in sorted((x for x in timeline if x[1].arm is arm), key=lambda x: x[0]):
            sel = (t >= t0 - 1e-12) & (t <= t0 + seg.duration + 1e-12)
            later = t > t0 + seg.duration + 1e-12
            if seg.moves_fingers:
                q[np.ix_(sel, idx)] = last_q
                fingers[sel, col] = seg.finger(t[sel] - t0)
                fingers[later, col] = seg.finger_to
            else:
                q[np.ix_(sel, idx)] = seg.positions(t[sel] - t0)[:, idx]
                last_q = seg.q_end[idx].copy()
            q[np.ix_(later, idx)] = last_q
    names = list(plan.position_names) + all_finger_joint_names()
    f = np.repeat(fingers, 2, axis=1)  # master and mimic finger of each arm
    return names, t, np.hstack([q, f])


def _segments_json(step: StepResult) -> list[dict[str, Any]]:
    ch = step.chosen
    if ch is None:
        return []
    out, t = [], step.start_time
    for g in ch.segments:
        out.append(
            {
                "arm": g.arm.word,
                "kind": g.kind.value,
                "path": g.path_kind.value if g.path_kind else None,
                "label": g.label,
                "ops": g.ops,
                "start_time": round(t, 4),
                "duration": round(g.duration, 4),
                "lower_bound": round(g.lower_bound, 4),
                "trapezoid": round(g.trapezoid, 4),
                "optimiser_duration": None
                if g.optimiser_duration is None
                else round(g.optimiser_duration, 4),
                "toppra_seconds": round(g.toppra_seconds, 4),
                "trajopt_seconds": round(g.trajopt_seconds, 4),
            }
        )
        t += g.duration
    return out


def _step_json(step: StepResult) -> dict[str, Any]:
    s = step.step
    ch = step.chosen
    entry: dict[str, Any] = {"index": s.index + 1, **motion_json(s.motion)}
    entry.update(
        {
            "before": grid_json(s.before),
            "after": grid_json(s.after),
            "valid": step.ok,
            "reason": step.reason,
            "failure": None if step.failure is None else step.failure.kind.value,
            "arm": step.arm_label,
            "candidate": ch.name if ch else None,
            "taught": ch.taught if ch else None,
            "start_time": round(step.start_time, 4),
            "duration": round(step.duration, 4),
            "rest_to_rest_duration": None
            if ch is None or ch.rest_to_rest is None
            else round(ch.rest_to_rest, 4),
            "planning_seconds": round(step.planning_seconds, 3),
            "lower_bound": round(sum(g.lower_bound for g in ch.segments), 4) if ch else None,
            "search": step.search(),
            "grasps": [g.to_json() for g in step.grasps],
            "candidates": [c.to_json() for c in step.candidates],
            "checks": ch.checks.to_json() if ch and ch.checks else None,
            "segments": _segments_json(step),
        }
    )
    return entry


def _schedule_json(plan: TimedPlan) -> dict[str, Any]:
    """How the steps were put on the arms: the kind, and for a two-arm schedule the
    sequential figure of the same options, the makespan's lower bound and the search."""
    if plan.schedule is not None:
        return plan.schedule.to_json()
    work = sum(s.duration for s in plan.steps if s.ok)
    return {"kind": "sequential", "sequential_duration": round(work, 4)}


def timed_document(plan: TimedPlan) -> dict[str, Any]:
    """TIMED.json's content for a planned task."""
    names, t, q = sample_plan(plan, plan.rate_hz)
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "task": plan.task,
        "goal": None if plan.goal is None else grid_json(plan.goal),
        "ok": plan.ok,
        "failure": plan.failure_line(),
        "layout": plan.layout_path,
        "initial_stock": {str(k): v for k, v in sorted(plan.initial_stock.items())},
        **(
            {"initial_cells": {c: list(p) for c, p in sorted(plan.initial_cells.items())}}
            if plan.initial_cells
            else {}
        ),
        "total_duration": round(plan.total_duration, 4),
        "makespan": round(plan.total_duration, 4),
        "schedule": _schedule_json(plan),
        "planning_seconds": round(plan.planning_seconds, 3),
        "rate_hz": plan.rate_hz,
        "steps": [_step_json(s) for s in plan.steps],
        "trajectory": {
            "joint_names": names,
            "t": [round(float(x), 4) for x in t],
            "q": [[round(float(v), 7) for v in row] for row in q],
        },
    }

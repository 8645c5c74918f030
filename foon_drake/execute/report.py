"""What ``run`` and ``demo`` report, and how: the typed results (:class:`TaskRun`,
:class:`Report`) and their renderings - :func:`summary_lines` for the terminal,
:func:`report_markdown` for report.md, ``to_json`` for report.json - each from the same
typed result (foon_drake.execute.pipeline fills them).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from foon_drake.atomic import write_text_atomic


@dataclass
class TaskRun:
    """One task executed: its timed plan, what the simulation measured, the files written."""

    task: str
    integrated_weight: float | None
    timed: Any  # foon_drake.timed.reader.TimedPlanFile
    timed_path: Path
    sim: Any  # foon_drake.execute.sim_result.SimResult
    files: Any  # foon_drake.execute.recording.RunFiles
    motion_wall_seconds: float
    planning_seconds: float | None

    @property
    def goal_reached(self) -> bool:
        return self.sim.goal_reached

    @property
    def reason(self) -> str | None:
        return self.sim.outcome.reason

    @property
    def reported_parts(self) -> list:
        """The goal parts, and every part that is not where it should be."""
        return [p for p in self.sim.outcome.parts if p.goal_part or not p.ok]

    @property
    def stock_untouched(self) -> bool:
        return all(p.ok for p in self.sim.outcome.parts if not p.goal_part)

    def to_json(self) -> dict[str, Any]:
        sim = self.sim
        return {
            "task": self.task,
            "goal_reached": self.goal_reached,
            "reason": self.reason,
            "mode": sim.mode,
            "integrated_weight": self.integrated_weight,
            "total_duration": self.timed.total_duration,
            "makespan": self.timed.total_duration,
            "schedule": None if self.timed.schedule is None else asdict(self.timed.schedule),
            "planning_seconds": self.planning_seconds,
            "motion_wall_seconds": round(self.motion_wall_seconds, 2),
            "simulated_seconds": round(sim.simulated_seconds, 3),
            "simulation_wall_seconds": round(sim.wall_seconds, 2),
            "speed_sim_s_per_wall_s": round(sim.speed, 3),
            "timed": self.timed_path.name,
            "html": self.files.html.name if self.files.html else None,
            "png": [p.name for p in self.files.pngs],
            "result": self.files.result_json.name,
            "steps": [
                {
                    "step": s.index + 1,
                    "action": s.action.value,
                    "part": s.part,
                    "from": s.source,
                    "to": s.target,
                    "arm": "both" if len(s.arms) > 1 else (s.arms[0].word if s.arms else None),
                    "start_time": round(s.start_time, 3),
                    "duration": round(s.duration, 3),
                }
                for s in self.timed.steps
            ],
            "parts": [p.to_json() for p in self.reported_parts],
            "stock_untouched": self.stock_untouched,
            "grasps": [
                {
                    "step": g.step,
                    "held": g.held,
                    "offset_mm": g.offset_mm,
                    "finger_forces_n": g.finger_forces_n,
                }
                for g in sim.grasps
            ],
            "carried": [asdict(c) for c in sim.carried],
            "tracking": [
                {
                    "arm": t.arm,
                    "max_joint_error_deg": t.max_joint_error_deg,
                    "rms_joint_error_deg": t.rms_joint_error_deg,
                    "max_tcp_error_mm": t.max_tcp_error_mm,
                }
                for t in sim.tracking
            ],
        }


@dataclass
class Report:
    """What ``run`` or ``demo`` did: the tasks run, and how the plan was found."""

    tasks: list[TaskRun]
    wall_seconds: float
    tables: str | None = None  # Tables I-III as text (demo)
    tables_json: dict | None = None
    tables_seconds: float | None = None
    goal: str | None = None  # run: the goal file and the demonstrations
    demos: list[str] = field(default_factory=list)
    retrieval_rounds: int | None = None
    penalised_units: dict[str, str] = field(default_factory=dict)
    first_plan_integrated_weight: float | None = None

    @property
    def goal_reached(self) -> bool:
        return all(t.goal_reached for t in self.tasks)

    @property
    def reason(self) -> str | None:
        return "; ".join(f"{t.task}: {t.reason}" for t in self.tasks if not t.goal_reached) or None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"goal_reached": self.goal_reached, "reason": self.reason}
        if self.goal is not None:
            out.update(
                {
                    "goal": self.goal,
                    "demos": self.demos,
                    "retrieval_rounds": self.retrieval_rounds,
                    "penalised_units": self.penalised_units,
                    "first_plan_integrated_weight": self.first_plan_integrated_weight,
                }
            )
        out["tasks"] = [t.to_json() for t in self.tasks]
        if self.tables_json is not None:
            out.update({"tables": self.tables_json, "tables_seconds": self.tables_seconds})
        out["wall_seconds"] = self.wall_seconds
        return out


# --------------------------------------------------------------------------------------------
# Rendering


def part_line(p) -> str:
    return (
        f"{'ok  ' if p.ok else 'FAIL'} {p.part} {p.block:<13} {p.where:<12} "
        f"{p.position_error_mm:6.2f} mm {p.angle_error_deg:5.2f} deg"
    )


def grasp_line(g) -> str:
    return (
        f"grasp {g.step}: {'held' if g.held else 'LOST'}, offset {g.offset_mm:.2f} mm, "
        f"finger forces {g.finger_forces_n} N"
    )


def tracking_line(t) -> str:
    return (
        f"tracking arm {t.arm}: max {t.max_joint_error_deg:.3f} deg, rms "
        f"{t.rms_joint_error_deg:.3f} deg, TCP max {t.max_tcp_error_mm:.2f} mm"
    )


def carried_line(c) -> str:
    touch = (
        f"fingers touch it ({c.max_finger_force_n:.1f} N)"
        if c.fingers_touch
        else "loose (no finger contact)"
    )
    fate = "FELL OFF" if c.fell else f"slip {c.slip_mm:.2f} mm"
    return f"carried {c.part} on {c.on} ({c.step}): {touch}, {fate}"


def schedule_sentence(timed) -> str:
    """``6.41 s with both arms at once (the same steps one after another: 9.63 s; lower
    bound 4.83 s)``, or the sequential duration."""
    info = timed.schedule
    if info is None or info.kind not in ("dual", "one-at-a-time"):
        return f"{timed.total_duration:.2f} s, one step at a time"
    bound = f"; lower bound {info.lower_bound:.2f} s" if info.lower_bound is not None else ""
    linked = info.linked
    if linked:
        bound += f"; {linked} step{'s' if linked > 1 else ''} without a return home before it"
    how = "with both arms at once" if info.kind == "dual" else "one arm moving at a time"
    return (
        f"{timed.total_duration:.2f} s {how} (the same steps one after "
        f"another: {info.sequential_duration:.2f} s{bound})"
    )


def summary_lines(result, files=None) -> list[str]:
    """A few lines describing a simulation result (a SimResult and its RunFiles)."""
    lines = [
        f"task {result.task}: {result.mode}, {result.simulated_seconds:.2f} s simulated in "
        f"{result.wall_seconds:.1f} s wall ({result.speed:.2f} sim s / wall s)",
    ]
    lines += [f"  {part_line(p)}" for p in result.outcome.parts if p.goal_part or not p.ok]
    stock = [p for p in result.outcome.parts if not p.goal_part]
    lines.append(f"  stock parts untouched: {sum(p.ok for p in stock)}/{len(stock)}")
    lines += [f"  {grasp_line(g)}" for g in result.grasps]
    lines += [f"  {tracking_line(t)}" for t in result.tracking]
    lines += [f"  {carried_line(c)}" for c in result.carried]
    lines.append(
        "  goal reached" if result.goal_reached else f"  GOAL NOT REACHED: {result.outcome.reason}"
    )
    if files is not None:
        html = files.html.name if files.html else "none"
        lines.append(f"  recording {html}; plots {', '.join(p.name for p in files.pngs)}")
    return lines


def report_markdown(report: Report) -> str:
    """report.md: tables beside the paper, the chosen trajectories, the outcome, links."""
    lines = ["# foon-drake: execution report", "", f"Wall time: {report.wall_seconds:.1f} s.", ""]
    if report.tables is not None:
        lines += ["## Tables I-III (ours beside the paper's)", "", "```", report.tables, "```", ""]
    for run in report.tasks:
        e = run.to_json()
        verdict = "**goal reached**" if run.goal_reached else f"**NOT reached**: {run.reason}"
        weight = f"{run.integrated_weight:.4f}" if run.integrated_weight is not None else "n/a"
        lines += [
            f"## Task {run.task}",
            "",
            f"- outcome ({run.sim.mode}): {verdict}",
            f"- integrated weight of the plan: {weight}",
            f"- makespan: {schedule_sentence(run.timed)} "
            f"(motion planning {run.motion_wall_seconds:.1f} s wall)",
            f"- simulation: {run.sim.simulated_seconds:.2f} s simulated in "
            f"{run.sim.wall_seconds:.1f} s wall ({run.sim.speed:.2f}x)",
            f"- recording: [{e['html']}]({e['html']}) (standalone Meshcat, open in a browser)",
            "- plots: " + ", ".join(f"[{p}]({p})" for p in e["png"]),
            f"- timed plan: [{e['timed']}]({e['timed']}), result: [{e['result']}]({e['result']})",
            "",
            "| step | action | part | from | to | arm | start [s] | duration [s] |",
            "|---:|---|---|---|---|---|---:|---:|",
        ]
        for s in e["steps"]:
            lines.append(
                f"| {s['step']} | {s['action']} | {s['part']} | {s['from']} | {s['to']} | "
                f"{s['arm']} | {s['start_time']:.2f} | {s['duration']:.2f} |"
            )
        lines += [
            "",
            "| block | part | place | error [mm] | error [deg] | ok |",
            "|---|---|---|---:|---:|---|",
        ]
        for p in run.reported_parts:
            lines.append(
                f"| {p.block} | {p.part} | {p.where} | {p.position_error_mm:.2f} | "
                f"{p.angle_error_deg:.2f} | {'yes' if p.ok else 'NO'} |"
            )
        lines.append(f"\nStock parts untouched: {'yes' if run.stock_untouched else 'NO'}.")
        lines += [_sentence(tracking_line(t)) for t in run.sim.tracking]
        lines += [_sentence(grasp_line(g)) for g in run.sim.grasps]
        lines += [_sentence(carried_line(c)) for c in run.sim.carried]
        lines.append("")
    return "\n".join(lines) + "\n"


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:] + "."


def write_report(out: Path, report: Report) -> None:
    write_text_atomic(out / "report.json", json.dumps(report.to_json(), indent=1) + "\n")
    write_text_atomic(out / "report.md", report_markdown(report))

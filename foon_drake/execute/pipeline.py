"""The main job: goal -> learned FOON -> plan -> trajectories -> simulation -> report.

:func:`run_task` executes one retrieved plan (motion level, TIMED.json, simulation, recording)
and returns a typed :class:`TaskRun`; :func:`run_goal` does learn -> retrieve -> re-plan ->
run for one goal, :func:`run_demo` the paper's experiment (three stages, Tables I-III, then
both optimal plans built in the physics simulation, each from a fresh workcell).  Both return
a :class:`Report`.  Rendering is separate: :func:`summary_lines` for the terminal,
:func:`report_markdown` for report.md, ``to_json`` for report.json - each from the same
typed result.  Trajectories come from the motion level; nothing here invents them.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from foon_drake.atomic import write_text_atomic
from foon_drake.errors import NoPlanError
from foon_drake.foon.model import AssemblyState
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.candidates.steps import MotionStep

TASKS = ("stacking", "shape")


@dataclass
class TaskRun:
    """One task executed: its timed plan, what the simulation measured, the files written."""

    task: str
    integrated_weight: float | None
    timed: Any  # foon_drake.timed.reader.TimedPlanFile
    timed_path: Path
    sim: Any  # foon_drake.execute.simulate.SimResult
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
    if info is None or info.kind != "dual":
        return f"{timed.total_duration:.2f} s, one step at a time"
    bound = f"; lower bound {info.lower_bound:.2f} s" if info.lower_bound is not None else ""
    linked = info.linked
    if linked:
        bound += f"; {linked} step{'s' if linked > 1 else ''} without a return home before it"
    return (
        f"{timed.total_duration:.2f} s with both arms at once (the same steps one after "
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


# --------------------------------------------------------------------------------------------
# Running


def _workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def run_task(
    task: str,
    steps: Sequence[MotionStep],
    out: Path,
    *,
    goal: AssemblyState | None = None,
    kinematic: bool = False,
    live=None,
    config: str | None = None,
    progress: bool = True,
    integrated_weight: float | None = None,
    timed_plan=None,
    layout_path: str | None = None,
    schedule: str = "dual",
) -> TaskRun:
    """Trajectories (unless ``timed_plan``, a planned TimedPlan, is given), TIMED.json,
    simulation, recording and plots for one retrieved plan."""
    from foon_drake.execute.config import load_config
    from foon_drake.execute.recording import write_run
    from foon_drake.execute.simulate import run_timed
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.reader import parse_timed
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import load_layout

    layout = load_layout(layout_path) if layout_path else load_layout()
    cfg = load_config(config)
    t0 = time.perf_counter()
    if timed_plan is None:
        timed_plan = plan_motions(
            task,
            steps,
            layout,
            goal=goal,
            workers=_workers(),
            progress=progress,
            schedule=ScheduleKind(schedule),
        )
    if not timed_plan.ok:
        raise NoPlanError(f"motion planning failed for task {task}: {timed_plan.failure_line()}")
    motion_wall = time.perf_counter() - t0
    doc = timed_document(timed_plan)
    timed_path = out / f"{task}_timed.json"
    write_text_atomic(timed_path, json.dumps(doc, allow_nan=False) + "\n")
    timed = parse_timed(doc, str(timed_path))
    sim, meshcat = run_timed(
        layout, timed, cfg, kinematic=kinematic, meshcat=live, progress=progress
    )
    files = write_run(out, timed, sim, meshcat, stem=task)
    sys.stdout.write("\n".join(summary_lines(sim, files)) + "\n")
    return TaskRun(
        task,
        integrated_weight,
        timed,
        timed_path,
        sim,
        files,
        motion_wall,
        doc.get("planning_seconds"),
    )


def _live(live: bool):
    if not live:
        return None
    from foon_drake.execute.simulate import make_meshcat

    meshcat = make_meshcat()
    sys.stdout.write(f"Meshcat (live view): {meshcat.web_url()}\n")
    sys.stdout.flush()
    return meshcat


def run_goal(
    goal_path: str,
    demos: list[str],
    out: Path,
    *,
    weights: str | None = None,
    layout: str | None = None,
    kinematic: bool = False,
    live: bool = False,
    config: str | None = None,
    progress: bool = True,
    schedule: str = "dual",
) -> Report:
    """learn -> retrieve (and order) -> trajectories -> simulate -> check -> report.

    Failure is information: a step the robot cannot execute gets W_SR = 0.01 and retrieval
    runs again (``foon_drake.execute.replan.plan_executable``) until the best plan the robot
    can execute is found; the report lists what was penalised and why.
    """
    from foon_drake.execute.replan import plan_executable
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.report import retrieval_json
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import load_weight_table, paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan
    from foon_drake.perceive.learn import load_inputs
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.workcell.layout import load_layout

    wall0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    goal = load_goal(goal_path)
    table = load_weight_table(weights) if weights else paper_weights()
    cell = load_layout(layout) if layout else load_layout()
    foon = load_inputs(demos, layout=cell)  # recordings are segmented on this workcell
    first = retrieve(foon, goal.state, table, "exact")
    if first.plan is None:
        raise NoPlanError(first.reason or f"no plan for {goal.task}")
    res = plan_executable(
        foon,
        goal.state,
        table,
        cell,
        task=goal.task,
        workers=_workers(),
        progress=progress,
        schedule=ScheduleKind(schedule),
    )
    for label, why in res.penalised.items():
        sys.stdout.write(f"not executable by the robot, W_SR set to 0.01: {label} ({why})\n")
    if res.retrieval is None or not res.ok:
        failed = res.timed.failure_line() if res.timed is not None else "no plan is left"
        raise NoPlanError(f"no plan of {goal.task} the robot can execute: {failed}")
    plan = res.retrieval.plan
    plan_doc = retrieval_json(goal.task, goal.state, foon, res.retrieval)
    write_text_atomic(out / f"{goal.task}_plan.json", json.dumps(plan_doc, indent=1) + "\n")
    run = run_task(
        goal.task,
        steps_from_plan(plan),
        out,
        goal=goal.state,
        kinematic=kinematic,
        live=_live(live),
        config=config,
        progress=progress,
        integrated_weight=plan.integrated_weight,
        timed_plan=res.timed,
        layout_path=layout,
        schedule=schedule,
    )
    report = Report(
        tasks=[run],
        wall_seconds=round(time.perf_counter() - wall0, 2),
        goal=str(goal_path),
        demos=list(demos),
        retrieval_rounds=res.rounds,
        penalised_units=res.penalised,
        first_plan_integrated_weight=first.plan.integrated_weight,
    )
    write_report(out, report)
    return report


def run_demo(
    out: Path,
    *,
    kinematic: bool = False,
    live: bool = False,
    config: str | None = None,
    progress: bool = True,
    schedule: str = "dual",
) -> Report:
    """The paper's experiment end to end, written to ``out/report.md`` and ``report.json``."""
    from foon_drake.foon.experiment import format_tables, run_reproduction
    from foon_drake.foon.report import retrieval_json
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan
    from foon_drake.paths import plans_dir

    wall0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    stages = tqdm(
        total=1 + len(TASKS), desc="demo", unit="stage", file=sys.stderr, disable=not progress
    )
    rep = run_reproduction(plans_dir(), paper_weights())
    tables = format_tables(rep)
    write_text_atomic(out / "tables.txt", tables + "\n")
    sys.stdout.write(tables + "\n")
    stages.update(1)
    t_tables = time.perf_counter() - wall0
    meshcat = _live(live)
    runs = []
    for task in TASKS:
        raise_if_interrupted()
        result = rep.results[(3, task)]
        plan_doc = retrieval_json(task, rep.goals[task], rep.foons[3], result)
        write_text_atomic(out / f"{task}_plan.json", json.dumps(plan_doc, indent=1) + "\n")
        if result.plan is None:
            raise NoPlanError(f"no stage-3 plan for {task}")
        runs.append(
            run_task(
                task,
                steps_from_plan(result.plan),
                out,
                goal=rep.goals[task],
                kinematic=kinematic,
                live=meshcat,
                config=config,
                progress=progress,
                integrated_weight=result.plan.integrated_weight,
                schedule=schedule,
            )
        )
        stages.update(1)
    stages.close()
    report = Report(
        tasks=runs,
        wall_seconds=round(time.perf_counter() - wall0, 2),
        tables=tables,
        tables_json=rep.to_json(),
        tables_seconds=round(t_tables, 2),
    )
    write_report(out, report)
    return report

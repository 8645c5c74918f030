"""The main job: goal -> learned FOON -> plan -> trajectories -> simulation -> report.

``run_goal`` does it for one goal and a set of demonstrations; ``run_demo`` runs the paper's
experiment (three stages, Tables I-III, reused from :mod:`foon_drake.foon.experiment`) and
then builds both optimal plans (stacking, shape constructing) in the physics simulation,
each from a fresh workcell.  Trajectories come from the motion level
(``foon_drake.motion.planner.plan_motions``); nothing here invents them.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from foon_drake.atomic import write_text_atomic
from foon_drake.errors import FoonError, NoPlanError

TASKS = ("stacking", "shape")


def summary_lines(result, files=None) -> list[str]:
    """A few lines describing a simulation result."""
    lines = [
        f"task {result.task}: {result.mode}, {result.simulated_seconds:.2f} s simulated in "
        f"{result.wall_seconds:.1f} s wall ({result.speed:.2f} sim s / wall s)",
    ]
    for p in result.outcome.parts:
        if p.goal_part or not p.ok:
            lines.append(
                f"  {'ok  ' if p.ok else 'FAIL'} {p.part} {p.block:<13} {p.where:<12} "
                f"{p.position_error_mm:6.2f} mm {p.angle_error_deg:5.2f} deg"
            )
    stock_ok = sum(1 for p in result.outcome.parts if not p.goal_part and p.ok)
    stock_all = sum(1 for p in result.outcome.parts if not p.goal_part)
    lines.append(f"  stock parts untouched: {stock_ok}/{stock_all}")
    for g in result.grasps:
        lines.append(
            f"  grasp {g.step}: {'held' if g.held else 'LOST'}, offset {g.offset_mm:.2f} mm, "
            f"finger forces {g.finger_forces_n} N"
        )
    for t in result.tracking:
        lines.append(
            f"  tracking arm {t.arm}: max {t.max_joint_error_deg:.3f} deg, rms "
            f"{t.rms_joint_error_deg:.3f} deg, TCP max {t.max_tcp_error_mm:.2f} mm"
        )
    lines.append(
        "  goal reached" if result.goal_reached else f"  GOAL NOT REACHED: {result.outcome.reason}"
    )
    if files is not None:
        html = files.html.name if files.html else "none"
        lines.append(f"  recording {html}; plots {', '.join(p.name for p in files.pngs)}")
    return lines


def plan_trajectories(plan: dict[str, Any], layout, *, progress: bool = True) -> dict[str, Any]:
    """TIMED.json content for a retrieved plan, from the motion level."""
    try:
        from foon_drake.motion.planner import plan_motions
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("foon_drake.motion"):
            raise FoonError(
                "the motion level (foon_drake.motion.planner.plan_motions) is not available"
            ) from None
        raise
    workers = max(1, min(2, os.cpu_count() or 1))
    timed = plan_motions(plan, layout, workers=workers, progress=progress)
    if not timed.ok:
        raise NoPlanError(f"motion planning failed for task {plan.get('task')}: {timed.failures}")
    return timed.to_json()


def execute_plan(
    plan: dict[str, Any],
    out: Path,
    *,
    kinematic: bool = False,
    live=None,
    config: str | None = None,
    progress: bool = True,
    integrated_weight: float | None = None,
    timed_doc: dict[str, Any] | None = None,
    layout_path: str | None = None,
) -> dict[str, Any]:
    """Trajectories (unless ``timed_doc`` already holds them), simulation, recording and
    plots for one retrieved plan; returns the task's report entry."""
    from foon_drake.execute.config import load_config
    from foon_drake.execute.recording import write_run
    from foon_drake.execute.simulate import run_timed
    from foon_drake.execute.timed import parse_timed
    from foon_drake.workcell.layout import load_layout

    task = plan["task"]
    layout = load_layout(layout_path) if layout_path else load_layout()
    cfg = load_config(config)
    t0 = time.perf_counter()
    if timed_doc is None:
        timed_doc = plan_trajectories(plan, layout, progress=progress)
    motion_wall = time.perf_counter() - t0
    timed_path = out / f"{task}_timed.json"
    write_text_atomic(timed_path, json.dumps(timed_doc) + "\n")
    timed = parse_timed(timed_doc, str(timed_path))
    result, meshcat = run_timed(
        layout, timed, cfg, kinematic=kinematic, meshcat=live, progress=progress
    )
    files = write_run(out, timed, result, meshcat, stem=task)
    sys.stdout.write("\n".join(summary_lines(result, files)) + "\n")
    weight = integrated_weight
    if weight is None and plan.get("plan"):
        weight = plan["plan"].get("integrated_weight")
    return {
        "task": task,
        "goal_reached": result.goal_reached,
        "reason": result.outcome.reason,
        "mode": result.mode,
        "integrated_weight": weight,
        "total_duration": timed.total_duration,
        "planning_seconds": timed_doc.get("planning_seconds"),
        "motion_wall_seconds": round(motion_wall, 2),
        "simulated_seconds": round(result.simulated_seconds, 3),
        "simulation_wall_seconds": round(result.wall_seconds, 2),
        "speed_sim_s_per_wall_s": round(result.speed, 3),
        "timed": timed_path.name,
        "html": files.html.name if files.html else None,
        "png": [p.name for p in files.pngs],
        "result": files.result_json.name,
        "steps": [
            {
                "step": s.index + 1,
                "action": s.action,
                "part": s.part,
                "from": s.source,
                "to": s.target,
                "arm": s.arm,
                "start_time": round(s.start_time, 3),
                "duration": round(s.duration, 3),
            }
            for s in timed.steps
        ],
        "parts": [p.to_json() for p in result.outcome.parts if p.goal_part or not p.ok],
        "stock_untouched": all(p.ok for p in result.outcome.parts if not p.goal_part),
        "grasps": [
            {
                "step": g.step,
                "held": g.held,
                "offset_mm": g.offset_mm,
                "finger_forces_n": g.finger_forces_n,
            }
            for g in result.grasps
        ],
        "tracking": [
            {
                "arm": t.arm,
                "max_joint_error_deg": t.max_joint_error_deg,
                "rms_joint_error_deg": t.rms_joint_error_deg,
                "max_tcp_error_mm": t.max_tcp_error_mm,
            }
            for t in result.tracking
        ],
    }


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
) -> dict[str, Any]:
    """learn -> retrieve (and order) -> trajectories -> simulate -> check -> report.

    Failure is information: a step the robot cannot execute gets W_SR = 0.01 and retrieval
    runs again (``foon_drake.motion.replan.plan_executable``) until the best plan the robot
    can execute is found; the report lists what was penalised and why.
    """
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import load_weight_table, paper_weights
    from foon_drake.motion.replan import plan_executable
    from foon_drake.workcell.layout import load_layout

    wall0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    goal = load_goal(goal_path)
    table = load_weight_table(weights) if weights else paper_weights()
    foon = load_and_merge(demos)
    first = retrieve(foon, goal.state, table, "exact")
    if first.plan is None:
        raise NoPlanError(first.reason or f"no plan for {goal.task}")
    workers = max(1, min(2, os.cpu_count() or 1))
    cell = load_layout(layout) if layout else load_layout()
    res = plan_executable(
        foon, goal.state, table, cell, task=goal.task, workers=workers, progress=progress
    )
    for label, why in res.penalised.items():
        sys.stdout.write(f"not executable by the robot, W_SR set to 0.01: {label} ({why})\n")
    if res.plan_json is None or not res.ok:
        failed = res.timed.failure_line() if res.timed is not None else "no plan is left"
        raise NoPlanError(f"no plan of {goal.task} the robot can execute: {failed}")
    plan = res.plan_json
    write_text_atomic(out / f"{goal.task}_plan.json", json.dumps(plan, indent=1) + "\n")
    entry = execute_plan(
        plan,
        out,
        kinematic=kinematic,
        live=_live(live),
        config=config,
        progress=progress,
        timed_doc=res.timed.to_json(),
        layout_path=layout,
    )
    report = {
        "goal": str(goal_path),
        "demos": list(demos),
        "goal_reached": entry["goal_reached"],
        "reason": entry["reason"],
        "retrieval_rounds": res.rounds,
        "penalised_units": res.penalised,
        "first_plan_integrated_weight": first.plan.integrated_weight,
        "tasks": [entry],
        "wall_seconds": round(time.perf_counter() - wall0, 2),
    }
    write_text_atomic(out / "report.json", json.dumps(report, indent=1) + "\n")
    write_text_atomic(out / "report.md", report_markdown(report, None))
    return report


def run_demo(
    out: Path,
    *,
    kinematic: bool = False,
    live: bool = False,
    config: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """The paper's experiment end to end, written to ``out/report.md`` and ``report.json``."""
    from foon_drake.foon.experiment import format_tables, run_reproduction
    from foon_drake.foon.report import retrieval_json
    from foon_drake.foon.weights import paper_weights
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
    entries = []
    for task in TASKS:
        result = rep.results[(3, task)]
        plan = retrieval_json(task, rep.goals[task], rep.foons[3], result)
        write_text_atomic(out / f"{task}_plan.json", json.dumps(plan, indent=1) + "\n")
        if result.plan is None:
            raise NoPlanError(f"no stage-3 plan for {task}")
        entries.append(
            execute_plan(
                plan,
                out,
                kinematic=kinematic,
                live=meshcat,
                config=config,
                progress=progress,
                integrated_weight=result.plan.integrated_weight,
            )
        )
        stages.update(1)
    stages.close()
    report = {
        "goal_reached": all(e["goal_reached"] for e in entries),
        "tasks": entries,
        "tables": rep.to_json(),
        "tables_seconds": round(t_tables, 2),
        "wall_seconds": round(time.perf_counter() - wall0, 2),
    }
    write_text_atomic(out / "report.json", json.dumps(report, indent=1) + "\n")
    write_text_atomic(out / "report.md", report_markdown(report, tables))
    return report


def report_markdown(report: dict[str, Any], tables: str | None) -> str:
    """report.md: tables beside the paper, the chosen trajectories, the outcome, links."""
    lines = ["# foon-drake: execution report", ""]
    lines.append(f"Wall time: {report['wall_seconds']:.1f} s.")
    lines.append("")
    if tables is not None:
        lines += ["## Tables I-III (ours beside the paper's)", "", "```", tables, "```", ""]
    for e in report["tasks"]:
        lines += [f"## Task {e['task']}", ""]
        verdict = "**goal reached**" if e["goal_reached"] else f"**NOT reached**: {e['reason']}"
        lines += [
            f"- outcome ({e['mode']}): {verdict}",
            f"- integrated weight of the plan: {e['integrated_weight']:.4f}"
            if e["integrated_weight"] is not None
            else "- integrated weight: n/a",
            f"- trajectory duration: {e['total_duration']:.2f} s "
            f"(motion planning {e['motion_wall_seconds']:.1f} s wall)",
            f"- simulation: {e['simulated_seconds']:.2f} s simulated in "
            f"{e['simulation_wall_seconds']:.1f} s wall ({e['speed_sim_s_per_wall_s']:.2f}x)",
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
        for p in e["parts"]:
            lines.append(
                f"| {p['block']} | {p['part']} | {p['where']} | {p['position_error_mm']:.2f} | "
                f"{p['angle_error_deg']:.2f} | {'yes' if p['ok'] else 'NO'} |"
            )
        lines.append(f"\nStock parts untouched: {'yes' if e['stock_untouched'] else 'NO'}.")
        for t in e["tracking"]:
            lines.append(
                f"Tracking arm {t['arm']}: max {t['max_joint_error_deg']:.3f} deg, rms "
                f"{t['rms_joint_error_deg']:.3f} deg, TCP {t['max_tcp_error_mm']:.2f} mm."
            )
        for g in e["grasps"]:
            lines.append(
                f"Grasp, {g['step']}: {'held' if g['held'] else 'LOST'}, "
                f"offset {g['offset_mm']:.2f} mm, finger forces {g['finger_forces_n']} N."
            )
        lines.append("")
    return "\n".join(lines) + "\n"

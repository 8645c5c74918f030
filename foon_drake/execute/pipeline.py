"""The main job: goal -> learned FOON -> plan -> trajectories -> simulation -> report.

:func:`run_task` executes one retrieved plan (motion level, TIMED.json, simulation, recording)
and returns a typed :class:`TaskRun`; :func:`run_goal` does learn -> retrieve -> re-plan ->
run for one goal, :func:`run_demo` the paper's experiment (three stages, Tables I-III, then
both optimal plans built in the physics simulation, each from a fresh workcell).  Both return
a :class:`Report`; foon_drake.execute.report renders it.  Trajectories come from the motion
level; nothing here invents them.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from foon_drake.atomic import write_text_atomic
from foon_drake.errors import NoPlanError
from foon_drake.execute.config import SimConfig
from foon_drake.execute.report import Report, TaskRun, summary_lines, write_report
from foon_drake.foon.model import AssemblyState
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.options import default_workers
from foon_drake.workcell.layout import Workcell

if TYPE_CHECKING:
    from foon_drake.motion.segment.store import TrajectoryStore

TASKS = ("stacking", "shape")


# --------------------------------------------------------------------------------------------
# Running


def run_task(
    task: str,
    steps: Sequence[MotionStep],
    out: Path,
    *,
    goal: AssemblyState | None = None,
    kinematic: bool = False,
    live=None,
    sim: SimConfig | None = None,
    progress: bool = True,
    integrated_weight: float | None = None,
    timed_plan=None,
    layout: Workcell,
    taught: Sequence[TaughtVia] = (),
    store: TrajectoryStore | None = None,
    schedule: str = "dual",
    workers: int | None = None,
) -> TaskRun:
    """Trajectories (unless ``timed_plan``, a planned TimedPlan, is given), TIMED.json,
    simulation, recording and plots for one retrieved plan in ``layout`` (``sim``: the
    simulation settings, default the shipped ones; ``taught``: via-points of the workcell;
    ``store``: the trajectory store; ``workers``: planning processes, default up to 2)."""
    from foon_drake.execute.recording import write_run
    from foon_drake.execute.simulate import run_timed
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.reader import parse_timed
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.timed.writer import timed_document

    cfg = sim or SimConfig()
    t0 = time.perf_counter()
    if timed_plan is None:
        timed_plan = plan_motions(
            task,
            steps,
            layout,
            goal=goal,
            workers=workers or default_workers(),
            progress=progress,
            taught=taught,
            store=store,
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
    layout: Workcell,
    taught: Sequence[TaughtVia] = (),
    store: TrajectoryStore | None = None,
    kinematic: bool = False,
    live: bool = False,
    sim: SimConfig | None = None,
    progress: bool = True,
    schedule: str = "dual",
    workers: int | None = None,
) -> Report:
    """learn -> retrieve (and order) -> trajectories -> simulate -> check -> report.

    Failure is information: a step the robot cannot execute gets W_SR = 0.01 and retrieval
    runs again (``foon_drake.execute.replan.plan_executable``) until the best plan the robot
    can execute is found; the report lists what was penalised and why.
    """
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.report import retrieval_json
    from foon_drake.foon.weights import load_weight_table, paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan
    from foon_drake.perceive.learn import load_inputs

    wall0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    goal = load_goal(goal_path, layout.vocabulary)
    table = load_weight_table(weights) if weights else paper_weights()
    foon = load_inputs(demos, layout=layout)  # recordings are segmented on this workcell
    first, res = _executable_plan(
        foon, goal, table, layout, (taught, store), workers, progress, schedule
    )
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
        sim=sim,
        progress=progress,
        integrated_weight=plan.integrated_weight,
        timed_plan=res.timed,
        layout=layout,
        taught=taught,
        store=store,
        schedule=schedule,
        workers=workers,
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


def _executable_plan(foon, goal, table, cell, taught_and_store, workers, progress, schedule):
    """(the first retrieval, the plan the robot can execute): re-planned with W_SR 0.01 on
    every unit the motion level cannot execute (foon_drake.execute.replan), or NoPlanError."""
    from foon_drake.execute.replan import plan_executable
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.timed.results import ScheduleKind

    first = retrieve(foon, goal.state, table, "exact")
    if first.plan is None:
        raise NoPlanError(first.reason or f"no plan for {goal.task}")
    res = plan_executable(
        foon,
        goal.state,
        table,
        cell,
        task=goal.task,
        workers=workers or default_workers(),
        progress=progress,
        taught=taught_and_store[0],
        store=taught_and_store[1],
        schedule=ScheduleKind(schedule),
    )
    for label, why in res.penalised.items():
        sys.stdout.write(f"not executable by the robot, W_SR set to 0.01: {label} ({why})\n")
    if res.retrieval is None or not res.ok:
        failed = res.timed.failure_line() if res.timed is not None else "no plan is left"
        raise NoPlanError(f"no plan of {goal.task} the robot can execute: {failed}")
    return first, res


def run_demo(
    out: Path,
    *,
    layout: Workcell,
    taught: Sequence[TaughtVia] = (),
    store: TrajectoryStore | None = None,
    kinematic: bool = False,
    live: bool = False,
    sim: SimConfig | None = None,
    progress: bool = True,
    schedule: str = "dual",
    workers: int | None = None,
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
                sim=sim,
                progress=progress,
                integrated_weight=result.plan.integrated_weight,
                layout=layout,
                taught=taught,
                store=store,
                schedule=schedule,
                workers=workers,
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

"""Execution sub-commands: ``simulate`` (a TIMED.json), ``clearance`` (a TIMED.json's
samples against the workcell's clearance), ``run`` (a goal) and ``demo``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.options import (
    add_schedule_option,
    add_sim_config_option,
    add_store_options,
    add_taught_option,
    add_workers_option,
    checked_workers,
    load_taught_option,
    open_store,
)

EXIT_OK, EXIT_FAILED = 0, 1
MAX_CHECK_RATE_HZ = 1000.0  # clearance --rate at most (like the motion level's rate_hz)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="execute a timed plan in the Drake physics simulation and check the outcome",
        description=(
            "Simulate TIMED.json (from 'foon-drake motion') with contact: blocks are free "
            "bodies held by friction. Writes DIR/<task>.html (standalone Meshcat replay), "
            "joint and timeline PNGs and DIR/<task>_result.json. Exit 0 only when every goal "
            "part is within tolerance of its place and no stock part moved."
        ),
    )
    p.add_argument("timed", metavar="TIMED.json")
    p.add_argument("-o", "--output-dir", help="output folder (default: <TIMED stem>_sim/)")
    p.add_argument(
        "--kinematic",
        action="store_true",
        help="playback only: no physics, held parts follow the gripper (preview)",
    )
    p.add_argument(
        "--meshcat",
        action="store_true",
        help="serve a live Meshcat view on localhost and print its URL",
    )
    p.add_argument("--layout", help="workcell YAML (default: the file's layout or plans/)")
    add_sim_config_option(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)

    p = subparsers.add_parser(
        "clearance",
        help="check every sample of a timed plan against the workcell's clearance",
        description=(
            "Replay TIMED.json kinematically (both arms and fingers from the file, blocks in "
            "their slots, in the gripper while a grasp holds them, then at their place) and "
            "compute the signed distances at every sample: arm-arm, arm-environment and "
            "self pairs must keep more than the workcell's clearance.check, pairs in contact "
            "by design at most the contact tolerance. Exit 0 clear, 1 a violation (one line "
            "naming the time and the bodies), 2 bad input."
        ),
    )
    p.add_argument("timed", metavar="TIMED.json")
    p.add_argument("--layout", help="workcell YAML (default: the file's layout or plans/)")
    p.add_argument(
        "--rate",
        metavar="HZ",
        help="also check between the file's samples at HZ (joints linear in time)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=cmd_clearance)
    _register_run_and_demo(subparsers)


def _register_run_and_demo(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="goal to simulated assembly: learn, retrieve, plan trajectories, simulate",
    )
    p.add_argument("goal", metavar="GOAL.yaml")
    p.add_argument("--demos", nargs="+", required=True, metavar="DEMO")
    p.add_argument("-o", "--output-dir", default="run_out")
    p.add_argument("--weights", help="weight table (default plans/weights/paper.yaml)")
    p.add_argument("--layout", help="workcell YAML (default plans/workcell.yaml)")
    p.add_argument("--kinematic", action="store_true", help="playback instead of physics")
    p.add_argument("--meshcat", action="store_true", help="live Meshcat view on localhost")
    add_sim_config_option(p)
    add_taught_option(p)
    add_store_options(p)
    add_schedule_option(p)
    add_workers_option(p, default=None, help="planning processes (default up to 2)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_run)

    p = subparsers.add_parser(
        "demo",
        help="the paper's experiment end to end: Tables I-III, both tasks simulated",
    )
    p.add_argument("-o", "--output-dir", default="demo_out")
    p.add_argument("--kinematic", action="store_true", help="playback instead of physics")
    p.add_argument("--meshcat", action="store_true", help="live Meshcat view on localhost")
    add_sim_config_option(p)
    add_taught_option(p)
    add_store_options(p)
    add_schedule_option(p)
    add_workers_option(p, default=None, help="planning processes (default up to 2)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_demo)


def resolve_layout(explicit: str | None, from_file: str | None, timed_path: Path):
    """The workcell: ``--layout``, else the file's ``layout`` (relative to the file, the
    current folder or the repository), else plans/workcell.yaml."""
    from foon_drake.paths import repo_root
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    if explicit:
        return load_layout(explicit)
    if from_file:
        for base in (timed_path.parent, Path.cwd(), repo_root()):
            candidate = base / from_file
            if candidate.is_file():
                return load_layout(candidate)
    return load_layout(DEFAULT_LAYOUT)


def print_result(result, files=None, out=None) -> None:
    """A short human summary of a run, on ``out`` (default: ``sys.stdout`` as it is now, not
    as it was when this module was imported - the CLI also runs in-process, tests/cli.py)."""
    from foon_drake.execute.report import summary_lines

    (out or sys.stdout).write("\n".join(summary_lines(result, files)) + "\n")


def _written(out: Path, names: list[str]) -> None:
    sys.stdout.write(f"written to {out}: {', '.join(names)}\n")


def cmd_simulate(args: argparse.Namespace) -> int:
    from foon_drake.execute.config import load_sim_config
    from foon_drake.outputs import check_output_dir, staged_dir
    from foon_drake.timed.reader import load_timed

    path = Path(args.timed)
    out = Path(args.output_dir) if args.output_dir else path.with_name(f"{path.stem}_sim")
    check_output_dir(out)
    timed = load_timed(path)
    layout = resolve_layout(args.layout, timed.layout, path)
    cfg = load_sim_config(args.sim_config)

    from foon_drake.drakelog import route_drake_logging

    route_drake_logging()
    from foon_drake.execute.recording import write_run
    from foon_drake.execute.simulate import make_meshcat, run_timed

    meshcat = None
    if args.meshcat:
        meshcat = make_meshcat()
        print(f"Meshcat (live view): {meshcat.web_url()}", flush=True)
    result, meshcat = run_timed(
        layout,
        timed,
        cfg,
        kinematic=args.kinematic,
        meshcat=meshcat,
        progress=not args.no_progress,
    )
    with staged_dir(out) as stage:
        files = write_run(stage, timed, result, meshcat)
    files = files.moved_to(out)
    print_result(result, files)
    _written(out, [p.name for p in (files.html, *files.pngs, files.result_json) if p])
    if not result.goal_reached:
        sys.stderr.write(f"foon-drake: goal not reached: {result.outcome.reason}\n")
        return EXIT_FAILED
    return EXIT_OK


def _check_rate(text: str | None) -> float | None:
    """``--rate``: a number of Hz in (0, MAX_CHECK_RATE_HZ] (InputError otherwise)."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= MAX_CHECK_RATE_HZ):
        raise InputError(
            f"--rate must be a number of Hz in (0, {MAX_CHECK_RATE_HZ:g}], got {text!r}"
        )
    return value


def cmd_clearance(args: argparse.Namespace) -> int:
    from foon_drake.timed.reader import load_timed

    rate = _check_rate(args.rate)
    path = Path(args.timed)
    timed = load_timed(path)
    layout = resolve_layout(args.layout, timed.layout, path)

    from foon_drake.drakelog import route_drake_logging

    route_drake_logging()
    from foon_drake.execute.clearance import check_clearance

    report = check_clearance(layout, timed, rate_hz=rate)
    if args.json:
        sys.stdout.write(json.dumps(report.to_json(), indent=1) + "\n")
    else:
        sys.stdout.write("\n".join(report.summary_lines()) + "\n")
    if not report.ok:
        sys.stderr.write(f"foon-drake: clearance violated: {report.first_violation_line()}\n")
        return EXIT_FAILED
    return EXIT_OK


def _check_run_inputs(args: argparse.Namespace, goal: str | None, demos: list[str]):
    """Read every input of ``run``/``demo`` before anything is created (the pipeline reads
    the goal, weights and demonstrations again) and check the output folder: (the folder,
    the simulation settings, the planning workers, the workcell, the taught via-points, the
    trajectory store)."""
    from foon_drake.execute.config import load_sim_config
    from foon_drake.outputs import check_output_dir
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    out = Path(args.output_dir)
    check_output_dir(out)

    layout = load_layout(getattr(args, "layout", None) or DEFAULT_LAYOUT)
    if goal is not None:
        from foon_drake.foon.demo import load_goal
        from foon_drake.foon.weights import load_weight_table
        from foon_drake.perceive.learn import load_inputs

        load_goal(goal, layout.vocabulary)
        if args.weights:
            load_weight_table(args.weights)
        load_inputs(demos, layout=layout, report=None)  # reported when run learns them
    sim = load_sim_config(args.sim_config)
    workers = checked_workers(args.workers)
    from foon_drake.drakelog import route_drake_logging

    taught = load_taught_option(args.taught)
    from foon_drake.motion.config import MotionConfig

    store = open_store(args.cache, args.no_cache, layout, MotionConfig())  # what run plans with
    route_drake_logging()
    return out, sim, workers, layout, taught, store


def cmd_run(args: argparse.Namespace) -> int:
    out, sim, workers, layout, taught, store = _check_run_inputs(args, args.goal, args.demos)
    from foon_drake.execute.pipeline import run_goal
    from foon_drake.outputs import staged_dir

    with staged_dir(out) as stage:
        report = run_goal(
            args.goal,
            args.demos,
            stage,
            weights=args.weights,
            layout=layout,
            taught=taught,
            store=store,
            kinematic=args.kinematic,
            live=args.meshcat,
            sim=sim,
            progress=not args.no_progress,
            schedule=args.schedule,
            workers=workers,
        )
        names = sorted(p.name for p in stage.iterdir())
    return _outcome(out, names, report)


def _outcome(out: Path, names: list[str], report) -> int:
    """Say what was written; exit 0 only when every task's goal was reached."""
    _written(out, names)
    if not report.goal_reached:
        sys.stderr.write(f"foon-drake: goal not reached: {report.reason}\n")
        return EXIT_FAILED
    return EXIT_OK


def cmd_demo(args: argparse.Namespace) -> int:
    out, sim, workers, layout, taught, store = _check_run_inputs(args, None, [])
    from foon_drake.execute.pipeline import run_demo
    from foon_drake.outputs import staged_dir

    with staged_dir(out) as stage:
        report = run_demo(
            stage,
            layout=layout,
            taught=taught,
            store=store,
            kinematic=args.kinematic,
            live=args.meshcat,
            sim=sim,
            progress=not args.no_progress,
            schedule=args.schedule,
            workers=workers,
        )
        names = sorted(p.name for p in stage.iterdir())
    return _outcome(out, names, report)

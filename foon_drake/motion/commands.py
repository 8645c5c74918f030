"""CLI: ``foon-drake motion PLAN.json -o TIMED.json`` and ``foon-drake measure FOON -o W.yaml``.

pydrake is imported lazily inside the commands so the task-level commands start fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from typing import Any

from foon_drake.drakelog import route_drake_logging
from foon_drake.errors import InputError
from foon_drake.foon.model import AssemblyState
from foon_drake.limits import MAX_PLAN_STEPS, MAX_WORKERS
from foon_drake.outputs import check_output, check_output_dir, write_output
from foon_drake.readers import read_json, read_yaml


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "motion", help="time-optimal collision-checked trajectories for a task plan (TIMED.json)"
    )
    p.add_argument("plan", help="PLAN.json: the output of `foon-drake plan ... --json`")
    p.add_argument("-o", "--output", required=True, help="TIMED.json to write")
    p.add_argument("--workers", type=int, default=1, help="processes for candidates (default 1)")
    p.add_argument("--layout", default=None, help="workcell YAML (default plans/workcell.yaml)")
    p.add_argument("--config", default=None, help="motion settings (default plans/motion.yaml)")
    p.add_argument("--taught", default=None, help="folder of taught via-points (plans/taught)")
    p.add_argument(
        "--schedule",
        choices=("dual", "sequential"),
        default="dual",
        help="dual: both arms at once, least makespan (default); sequential: one step at a "
        "time in plan order",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=cmd_motion)

    p = subparsers.add_parser(
        "measure", help="plan every unit of a FOON on the robot and write measured weights"
    )
    p.add_argument("foon", nargs="+", help="a FOON file, or demonstrations to merge")
    p.add_argument("-o", "--output", required=True, help="weight table YAML to write")
    p.add_argument("--layout", default=None)
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local processes, each planning whole units (default 1); with --ray: the "
        "number of Ray actors (default one per CPU of the cluster)",
    )
    p.add_argument(
        "--ray",
        default=None,
        metavar="auto|ADDRESS",
        help="plan the units on a Ray cluster (pip install 'foon-drake[ray]'): auto = the one "
        "started on this machine by `ray start --head` (else a local instance for this run), "
        "or its ADDRESS (docs/motion.md)",
    )
    p.add_argument("--base", default=None, help="table whose defaults are copied (paper.yaml)")
    p.add_argument(
        "--mapping",
        choices=("exp", "ratio"),
        default="exp",
        help="W_e from the duration T: exp(-T/tau) (default) or T_ref/T (docs/motion.md)",
    )
    p.add_argument(
        "--cache",
        default=None,
        metavar="DIR",
        help="measurement cache: units measured before under the same key are not planned "
        "again, and an interrupted run continues (default $XDG_CACHE_HOME/foon-drake/measure "
        "or ~/.cache/foon-drake/measure)",
    )
    p.add_argument("--no-cache", action="store_true", help="plan every unit, store nothing")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_measure)


def _layout(path: str | None):
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    return load_layout(path or DEFAULT_LAYOUT), str(path or "plans/workcell.yaml")


def _workers(n: int) -> int:
    if not 1 <= n <= MAX_WORKERS:
        raise InputError(f"--workers must be 1..{MAX_WORKERS}, not {n}")
    return n


def _grid(value: Any, where: str, source: str) -> AssemblyState:
    from foon_drake.foon.report import grid_from_json

    if value is None:
        return AssemblyState()
    try:
        return grid_from_json(value)
    except ValueError as exc:
        raise InputError(f"{where}: {exc}", source) from None


def read_plan(plan: Any, source: str):
    """PLAN.json (``plan --json``) -> (task, goal, motion steps); InputError naming the key."""
    from foon_drake.foon.report import motion_from_json
    from foon_drake.motion.steps import MotionStep

    if not isinstance(plan, Mapping):
        raise InputError("expected a JSON object (the output of `plan --json`)", source)
    body = plan.get("plan")
    if body is None:
        raise InputError("no plan in this file (the task level found none)", source)
    if not isinstance(body, Mapping) or not isinstance(body.get("steps"), list):
        raise InputError("plan.steps: expected a list of steps", source)
    steps = []
    for i, raw in enumerate(body["steps"]):
        where = f"plan.steps[{i}]"
        if not isinstance(raw, Mapping):
            raise InputError(f"{where}: expected an object", source)
        try:
            motion = motion_from_json(raw)
        except KeyError as exc:
            raise InputError(f"{where}: missing key {exc.args[0]!r}", source) from None
        except ValueError as exc:
            raise InputError(f"{where}: {exc}", source) from None
        except (TypeError, AttributeError):
            raise InputError(f"{where}: malformed step", source) from None
        before = _grid(raw.get("before"), f"{where}.before", source)
        after = _grid(raw.get("after"), f"{where}.after", source)
        steps.append(MotionStep(i, motion, before, after))
    goal = plan.get("goal")
    return str(plan.get("task", "task")), _grid(goal, "goal", source) if goal else None, steps


def cmd_motion(args: argparse.Namespace) -> int:
    workers = _workers(args.workers)
    check_output(args.output)  # before the planning, not after
    plan = read_json(args.plan, "plan file")
    raw_steps = (plan.get("plan") or {}).get("steps") if isinstance(plan, dict) else None
    if isinstance(raw_steps, list) and len(raw_steps) > MAX_PLAN_STEPS:
        raise InputError(f"{len(raw_steps)} steps; a plan has at most {MAX_PLAN_STEPS}", args.plan)
    task, goal, steps = read_plan(plan, args.plan)
    route_drake_logging()
    from foon_drake.motion.config import DEFAULT_CONFIG, load_config
    from foon_drake.motion.planner import ScheduleKind, plan_motions
    from foon_drake.motion.taught import load_taught
    from foon_drake.motion.timed_json import timed_document

    layout, layout_path = _layout(args.layout)
    config = load_config(args.config or DEFAULT_CONFIG)
    timed = plan_motions(
        task,
        steps,
        layout,
        goal=goal,
        workers=workers,
        progress=not args.no_progress,
        config=config,
        taught=load_taught(args.taught),
        layout_path=layout_path,
        source=args.plan,
        schedule=ScheduleKind(args.schedule),
    )
    write_output(args.output, json.dumps(timed_document(timed), allow_nan=False) + "\n", keep=True)
    for s in timed.steps:
        status = f"{s.start_time:6.3f} +{s.duration:6.3f} s" if s.ok else "FAILED"
        sys.stderr.write(
            f"  {s.label():<44} {status}  ({s.chosen.name if s.chosen else s.reason}; "
            f"planned in {s.planning_seconds:.2f} s)\n"
        )
    if not timed.ok:
        sys.stderr.write(f"foon-drake: {timed.failure_line()}\n")
        return 1
    sys.stderr.write(
        f"motion: {len(timed.steps)} steps, {schedule_line(timed)}, planned in "
        f"{timed.planning_seconds:.1f} s -> {args.output}\n"
    )
    return 0


def schedule_line(timed) -> str:
    """``makespan 6.12 s (dual; sequential 9.62 s, lower bound 5.01 s)``."""
    info = timed.schedule
    if info is None:
        return f"{timed.total_duration:.3f} s of motion (sequential)"
    bound = f", lower bound {info.lower_bound:.3f} s" if info.lower_bound is not None else ""
    return (
        f"makespan {timed.total_duration:.3f} s ({info.kind.value}; the same steps one "
        f"after another {info.sequential_duration:.3f} s{bound})"
    )


def cache_note(cache) -> str:
    """`` (3 units from the cache DIR, 2 planned)`` for the summary line."""
    if cache is None:
        return " (no cache)"
    failed = f"; {cache.write_failures} could not be stored" if cache.write_failures else ""
    return f" ({cache.hits} units from the cache {cache.directory}, {cache.misses} planned{failed})"


def measure_inputs(args: argparse.Namespace) -> tuple[Any, Any, Any, Any, dict]:
    """The checked inputs of ``measure``: (the runner's backend, cache or None, FOON, layout,
    base table).  Everything that can be wrong is found here, before any planning."""
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.weights import default_table_path, parse_weight_table
    from foon_drake.motion.measure_cache import MeasureCache, default_cache_dir
    from foon_drake.runner import LocalPool, RayCluster, Serial, require_ray

    workers = None if args.workers is None else _workers(args.workers)
    if args.ray is not None:
        require_ray()
        backend = RayCluster(args.ray or "auto", actors=workers)
    else:
        backend = LocalPool(workers) if workers and workers > 1 else Serial()
    check_output(args.output)  # before the measuring, not after
    if args.no_cache and args.cache is not None:
        raise InputError("--cache and --no-cache together: choose one")
    cache = None
    if not args.no_cache:
        cache_dir = args.cache if args.cache is not None else default_cache_dir()
        cache = MeasureCache(check_output_dir(cache_dir))  # writable, before the measuring
    foon = load_and_merge(args.foon)
    layout, _ = _layout(args.layout)
    base_path = args.base or default_table_path()
    base, node = read_yaml(base_path, "base weight table")
    parse_weight_table(base, str(base_path), node)  # its defaults are copied: must be valid
    return backend, cache, foon, layout, base


def write_weight_table(path: str, doc: Mapping[str, Any], header: str) -> None:
    import yaml

    write_output(path, header + yaml.safe_dump(dict(doc), sort_keys=False, width=200), keep=True)


def cmd_measure(args: argparse.Namespace) -> int:
    from foon_drake.motion.measure import (
        measure_units,
        weight_table_yaml,
        weights_from_measurements,
    )

    backend, cache, foon, layout, base = measure_inputs(args)
    route_drake_logging()
    ms = measure_units(foon, layout, backend=backend, progress=not args.no_progress, cache=cache)
    t_ref, weights = weights_from_measurements(ms, args.mapping)
    doc = weight_table_yaml(base, ms, t_ref, weights, args.mapping)
    header = (
        "# Measured weights (foon-drake measure): every unit planned alone on the YuMi.\n"
        "# W_SR = 1 with a valid trajectory, 0.01 without; W_e from the time-optimal duration\n"
        "# (docs/motion.md, foon_drake/motion/measure.py).\n"
    )
    write_weight_table(args.output, doc, header)
    bad = sum(1 for m in ms if not m.ok)
    sys.stderr.write(
        f"measure: {len(ms)} units, {len(ms) - bad} executable, {bad} not; T_ref = "
        f"{t_ref if t_ref is None else round(t_ref, 3)} s -> {args.output}{cache_note(cache)}\n"
    )
    return 0

"""CLI: ``foon-drake motion PLAN.json -o TIMED.json`` (``measure``: foon_drake/measure/commands.py).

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
from foon_drake.limits import MAX_PLAN_STEPS
from foon_drake.options import (
    add_layout_option,
    add_motion_config_option,
    add_schedule_option,
    add_store_options,
    add_taught_option,
    add_workers_option,
    checked_workers,
    load_layout_option,
    load_taught_option,
    open_store,
)
from foon_drake.outputs import check_output, write_output
from foon_drake.readers import read_json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "motion", help="time-optimal collision-checked trajectories for a task plan (TIMED.json)"
    )
    p.add_argument("plan", help="PLAN.json: the output of `foon-drake plan ... --json`")
    p.add_argument("-o", "--output", required=True, help="TIMED.json to write")
    add_workers_option(p, default=1, help="processes for candidates (default 1)")
    add_layout_option(p)
    add_motion_config_option(p)
    add_taught_option(p)
    add_store_options(p)
    add_schedule_option(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=cmd_motion)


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
    from foon_drake.motion.candidates.steps import MotionStep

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
    workers = checked_workers(args.workers)
    check_output(args.output)  # before the planning, not after
    plan = read_json(args.plan, "plan file")
    raw_steps = (plan.get("plan") or {}).get("steps") if isinstance(plan, dict) else None
    if isinstance(raw_steps, list) and len(raw_steps) > MAX_PLAN_STEPS:
        raise InputError(f"{len(raw_steps)} steps; a plan has at most {MAX_PLAN_STEPS}", args.plan)
    task, goal, steps = read_plan(plan, args.plan)
    route_drake_logging()
    from foon_drake.motion.config import DEFAULT_CONFIG, load_motion_config
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.timed.writer import timed_document

    layout, layout_path = load_layout_option(args.layout)
    config = load_motion_config(args.motion_config or DEFAULT_CONFIG)
    taught = load_taught_option(args.taught)
    store = open_store(args.cache, args.no_cache, layout, config)
    stored_before = store.entries() if store is not None else 0
    timed = plan_motions(
        task,
        steps,
        layout,
        goal=goal,
        workers=workers,
        progress=not args.no_progress,
        config=config,
        taught=taught,
        layout_path=layout_path,
        source=args.plan,
        schedule=ScheduleKind(args.schedule),
        store=store,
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
        f"{timed.planning_seconds:.1f} s -> {args.output}{store_note(store, stored_before)}\n"
    )
    return 0


def store_note(store, before: int) -> str:
    """`` (trajectory store DIR: 12 new pieces, 40 in all)`` for the summary line."""
    if store is None:
        return " (no trajectory store)"
    now = store.entries()
    failed = f"; {store.write_failures} could not be stored" if store.write_failures else ""
    return f" (trajectory store {store.directory}: {now - before} new pieces, {now} in all{failed})"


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

"""The command-line options several commands share, each defined once.

``--schedule`` (motion, run, demo), ``--workers`` (motion, measure, run, demo), the workcell
``--layout``, the taught via-points ``--taught`` (motion, measure, run, demo), the trajectory
store ``--cache DIR | --no-cache`` (motion, run, demo; measure has its own) and one flag per
settings file (``--motion-config`` plans/motion.yaml,
``--sim-config`` plans/simulation.yaml): the commands modules of every layer add them from
here, so a flag means the same everywhere (docs/inputs.md).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.limits import MAX_WORKERS

SCHEDULES = ("dual", "one-at-a-time", "sequential")
DEFAULT_LAYOUT_NAME = "plans/workcell.yaml"


def add_schedule_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--schedule",
        choices=SCHEDULES,
        default="dual",
        help="dual: both arms at once, least makespan (default); one-at-a-time: one arm moves "
        "at a time, an arm's consecutive steps linked (a baseline); sequential: one step at a "
        "time in plan order",
    )


def add_workers_option(p: argparse.ArgumentParser, *, default: int | None, help: str) -> None:
    p.add_argument("--workers", type=int, default=default, help=help)


def checked_workers(n: int | None) -> int | None:
    """``--workers`` within 1..MAX_WORKERS (None: the command's default)."""
    if n is not None and not 1 <= n <= MAX_WORKERS:
        raise InputError(f"--workers must be 1..{MAX_WORKERS}, not {n}")
    return n


def add_layout_option(p: argparse.ArgumentParser, help: str | None = None) -> None:
    p.add_argument(
        "--layout", default=None, help=help or f"workcell YAML (default {DEFAULT_LAYOUT_NAME})"
    )


def load_layout_option(path: str | None):
    """(the workcell of ``--layout``, the name it is reported by)."""
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    return load_layout(path or DEFAULT_LAYOUT), str(path or DEFAULT_LAYOUT_NAME)


def add_taught_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--taught",
        default=None,
        metavar="DIR",
        help="folder of taught via-points (default plans/taught)",
    )


def load_taught_option(path: str | None) -> tuple:
    """The taught via-points of ``--taught`` (default plans/taught; docs/motion.md)."""
    from foon_drake.motion.candidates.taught import load_taught

    return tuple(load_taught(path))


def add_store_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--cache",
        default=None,
        metavar="DIR",
        help="the trajectory store: pieces of motion planned before, by any plan in this "
        "workcell, are reused and new ones kept (default $XDG_CACHE_HOME/foon-drake/"
        "trajectories or ~/.cache/foon-drake/trajectories; docs/motion.md)",
    )
    p.add_argument("--no-cache", action="store_true", help="plan every piece, store nothing")


def open_store(cache: str | None, no_cache: bool, layout, config):
    """The trajectory store of ``--cache DIR`` (default folder without it), None with
    ``--no-cache``; the folder must be writable (checked now, before any planning)."""
    if no_cache and cache is not None:
        raise InputError("--cache and --no-cache together: choose one")
    if no_cache:
        return None
    from foon_drake.motion.segment.store import TrajectoryStore, default_store_dir
    from foon_drake.outputs import check_output_dir

    directory = Path(cache) if cache is not None else default_store_dir()
    check_output_dir(directory)
    return TrajectoryStore(directory, layout, config)


def add_motion_config_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--motion-config",
        default=None,
        metavar="YAML",
        help="motion settings (default plans/motion.yaml)",
    )


def add_sim_config_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--sim-config",
        default=None,
        metavar="YAML",
        help="simulation settings (default plans/simulation.yaml)",
    )


def default_workers() -> int:
    """Planning processes when ``--workers`` is not given to run / demo: up to 2."""
    return max(1, min(2, os.cpu_count() or 1))

"""CLI: ``foon-drake measure FOON -o W.yaml [--trials N]``: measured weights for the task level.

Every unit of the FOON is planned alone on the YuMi (:mod:`foon_drake.measure.units`); with
``--trials`` its trajectory is also executed in randomised physics
(:mod:`foon_drake.measure.with_trials`, docs/trials.md). pydrake is imported inside the command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any

from foon_drake.drakelog import route_drake_logging
from foon_drake.errors import InputError
from foon_drake.options import (
    add_layout_option,
    add_sim_config_option,
    add_taught_option,
    add_workers_option,
    checked_workers,
    load_layout_option,
    load_taught_option,
)
from foon_drake.outputs import check_output, check_output_dir, write_output
from foon_drake.readers import read_yaml


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "measure", help="plan every unit of a FOON on the robot and write measured weights"
    )
    p.add_argument("foon", nargs="+", help="a FOON file, or demonstrations to merge")
    p.add_argument("-o", "--output", required=True, help="weight table YAML to write")
    add_layout_option(p)
    add_taught_option(p)
    add_workers_option(
        p,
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
    p.add_argument(
        "--trials",
        type=int,
        default=None,
        metavar="N",
        help="execute each executable unit's trajectory N times in physics under randomised "
        "conditions; W_SR = (k + 1) / (N + 2) (docs/trials.md)",
    )
    p.add_argument(
        "--randomisation",
        default=None,
        metavar="YAML",
        help="the trials' randomised conditions (default plans/trials.yaml)",
    )
    p.add_argument(
        "--seed", type=int, default=None, help="seed of the trials (default: the file's)"
    )
    add_sim_config_option(p)
    p.set_defaults(func=cmd_measure)


def cmd_measure(args: argparse.Namespace) -> int:
    """``measure``: by planning alone, or with ``--trials N`` by physics trials too."""
    if args.trials is None:
        for opt in ("randomisation", "seed", "sim_config"):
            if getattr(args, opt) is not None:
                raise InputError(f"--{opt.replace('_', '-')} needs --trials N")
        return _measure_by_planning(args)
    from foon_drake.drakelog import route_drake_logging
    from foon_drake.execute.config import load_sim_config
    from foon_drake.measure.randomisation import load_randomisation
    from foon_drake.measure.trials import MAX_TRIALS
    from foon_drake.measure.with_trials import measure_with_trials, trials_table

    if not 1 <= args.trials <= MAX_TRIALS:
        raise InputError(f"--trials must be 1..{MAX_TRIALS}, not {args.trials}")
    if args.seed is not None and not 0 <= args.seed < 2**63:
        raise InputError(f"--seed must be a whole number >= 0, not {args.seed}")
    spec = load_randomisation(args.randomisation)
    sim = load_sim_config(args.sim_config)
    backend, cache, foon, layout, base = measure_inputs(args)
    seed = spec.seed if args.seed is None else args.seed
    route_drake_logging()
    results = measure_with_trials(
        foon,
        layout,
        spec=spec,
        trials=args.trials,
        seed=seed,
        sim=sim,
        taught=load_taught_option(args.taught),
        cache=cache,
        store=trajectory_store(args, layout),
        backend=backend,
        progress=not args.no_progress,
    )
    doc, t_ref = trials_table(base, results, args.mapping, spec, seed)
    header = (
        "# Measured weights (foon-drake measure --trials): every unit planned alone on the\n"
        f"# YuMi, its trajectory executed {args.trials} times in physics ({spec.source}, seed "
        f"{seed});\n# W_SR = (k + 1) / (N + 2), Wilson 95 % interval; W_e from the duration\n"
        "# (docs/trials.md, docs/motion.md).\n"
    )
    write_weight_table(args.output, doc, header)
    bad = sum(1 for r in results if r.outcome is None)
    ran = sum(1 for r in results if r.outcome is not None and not r.cached)
    stored = sum(1 for r in results if r.cached)
    k = sum(r.outcome.successes for r in results if r.outcome is not None)
    n = sum(len(r.outcome.trials) for r in results if r.outcome is not None)
    sys.stderr.write(
        f"measure: {len(results)} units, {len(results) - bad} executable, {bad} not; "
        f"{k}/{n} trials succeeded ({ran} units simulated, {stored} from the cache); T_ref = "
        f"{t_ref if t_ref is None else round(t_ref, 3)} s -> {args.output}{cache_note(cache)}\n"
    )
    return 0


def _measure_by_planning(args: argparse.Namespace) -> int:
    """W_SR 1 or 0.01 by whether the unit can be planned, W_e from its duration."""
    from foon_drake.measure.units import measure_units, weight_table_yaml, weights_from_measurements

    backend, cache, foon, layout, base = measure_inputs(args)
    route_drake_logging()
    ms = measure_units(
        foon,
        layout,
        taught=load_taught_option(args.taught),
        backend=backend,
        progress=not args.no_progress,
        cache=cache,
        store=trajectory_store(args, layout),
    )
    t_ref, weights = weights_from_measurements(ms, args.mapping)
    doc = weight_table_yaml(base, ms, t_ref, weights, args.mapping)
    header = (
        "# Measured weights (foon-drake measure): every unit planned alone on the YuMi.\n"
        "# W_SR = 1 with a valid trajectory, 0.01 without; W_e from the time-optimal duration\n"
        "# (docs/motion.md, foon_drake/measure/units.py).\n"
    )
    write_weight_table(args.output, doc, header)
    bad = sum(1 for m in ms if not m.ok)
    sys.stderr.write(
        f"measure: {len(ms)} units, {len(ms) - bad} executable, {bad} not; T_ref = "
        f"{t_ref if t_ref is None else round(t_ref, 3)} s -> {args.output}{cache_note(cache)}\n"
    )
    return 0


def measure_inputs(args: argparse.Namespace) -> tuple[Any, Any, Any, Any, dict]:
    """The checked inputs of ``measure``: (the runner's backend, cache or None, FOON, layout,
    base table).  Everything that can be wrong is found here, before any planning."""
    from foon_drake.foon.weights import default_table_path, parse_weight_table
    from foon_drake.measure.cache import MeasureCache, default_cache_dir
    from foon_drake.perceive.learn import load_inputs
    from foon_drake.runner import LocalPool, RayCluster, Serial, require_ray

    workers = checked_workers(args.workers)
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
    layout, _ = load_layout_option(args.layout)
    foon = load_inputs(args.foon, layout=layout)  # recordings segmented on this workcell
    base_path = args.base or default_table_path()
    base, node = read_yaml(base_path, "base weight table")
    parse_weight_table(base, str(base_path), node)  # its defaults are copied: must be valid
    return backend, cache, foon, layout, base


def trajectory_store(args: argparse.Namespace, layout):
    """The trajectory store the units are planned with: ``DIR/trajectories`` of ``--cache
    DIR``, else the default store that ``motion``, ``run`` and ``demo`` share; none with
    ``--no-cache`` (docs/motion.md, "The trajectory store")."""
    if args.no_cache:
        return None
    from pathlib import Path

    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.segment.store import TrajectoryStore, default_store_dir

    folder = Path(args.cache) / "trajectories" if args.cache is not None else default_store_dir()
    return TrajectoryStore(folder, layout, MotionConfig())  # what measure plans with


def cache_note(cache) -> str:
    """`` (3 units from the cache DIR, 2 planned)`` for the summary line."""
    if cache is None:
        return " (no cache)"
    failed = f"; {cache.write_failures} could not be stored" if cache.write_failures else ""
    return f" ({cache.hits} units from the cache {cache.directory}, {cache.misses} planned{failed})"


def write_weight_table(path: str, doc: Mapping[str, Any], header: str) -> None:
    import yaml

    write_output(path, header + yaml.safe_dump(dict(doc), sort_keys=False, width=200), keep=True)

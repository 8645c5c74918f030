"""Measure benchmark: `foon-drake measure` on the paper's universal FOON (the 6 demonstrations
of plans/demos, 23 units) with 1 and 2 local workers and with Ray; Ray's overhead per unit;
re-measuring after one more demonstration (benchmarks/data/stacking_4.yaml, 2 new units).

    python benchmarks/measure.py [--write]

Configurations, each into its own fresh state (no cache unless said), one after another:

* serial: the units one after another in this process (into an empty cache);
* per-candidate x2: the units one after another, each unit's candidates in a pool of 2
  processes (``foon-drake motion --workers 2``; what ``measure --workers 2`` did before the
  unit runner);
* per-unit pool x2: 2 long-lived processes, each plans whole units (``measure --workers 2``);
* Ray x2: 2 actors on a local Ray instance with 2 CPUs (``measure --ray auto``), Ray already
  started (its start-up is reported apart);
* re-measure: the FOON with the extra demonstration merged, serial, from the serial run's
  cache (only the new units are planned).

Every configuration's table must be byte for byte the serial one (the script stops if not).
Prints a Markdown section; ``--write`` replaces the "## Measure" section of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import glob
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.motion import write_section  # noqa: E402

SECTION = "## Measure"
EXTRA_DEMO = REPO / "benchmarks" / "data" / "stacking_4.yaml"
NOOP_ITEMS = 400


@dataclass(frozen=True)
class NoOp:
    """A job factory whose job does nothing: what is left is the runner's own cost."""

    def __call__(self):
        return lambda item: item


def table(ms) -> str:
    import yaml

    from foon_drake.measure.units import weight_table_yaml, weights_from_measurements

    base = yaml.safe_load((REPO / "plans" / "weights" / "paper.yaml").read_text())
    t_ref, weights = weights_from_measurements(ms)
    return yaml.safe_dump(weight_table_yaml(base, ms, t_ref, weights), sort_keys=False, width=200)


def run() -> str:
    import ray

    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.units import UnitPlanning, measure_units
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import load_motion_config
    from foon_drake.runner import LocalPool, RayCluster, Serial, run_items, start_local_ray
    from foon_drake.workcell.layout import load_layout

    demos = sorted(glob.glob(str(REPO / "plans" / "demos" / "*.yaml")))
    foon = load_and_merge(demos, report=None)
    layout, config, taught = load_layout(), load_motion_config(), load_taught()
    n = len(foon.units)
    tmp = Path(tempfile.mkdtemp(prefix="measure-bench-"))
    rows, walls, tables, loads = [], {}, {}, {}

    def measure(name: str, **kw) -> None:
        t0 = time.perf_counter()
        ms = measure_units(foon, layout, config=config, taught=taught, **kw)
        walls[name] = time.perf_counter() - t0
        loads[name] = os.getloadavg()[0]  # the other jobs on the machine: say how busy it was
        tables[name] = table(ms)
        assert all(not m.cached for m in ms)
        bad = sum(not m.ok for m in ms)
        print(f"{name}: {walls[name]:.1f} s, {bad} not executable", file=sys.stderr, flush=True)

    measure("serial", backend=Serial(), cache=MeasureCache(tmp / "cache"))
    per_candidate = UnitPlanning(layout, config, tuple(taught), candidate_workers=2)
    measure("per-candidate x2", backend=Serial(), job=per_candidate)
    measure("per-unit pool x2", backend=LocalPool(2))
    t0 = time.perf_counter()
    start_local_ray(num_cpus=2)
    ray_start = time.perf_counter() - t0
    measure("Ray x2", backend=RayCluster(actors=2))

    # the runner's own cost per item: a job that does nothing, through Ray and the pool
    noop = {}
    for name, backend in (("Ray x2", RayCluster(actors=2)), ("pool x2", LocalPool(2))):
        t0 = time.perf_counter()
        assert len(list(run_items(NoOp(), list(range(NOOP_ITEMS)), backend))) == NOOP_ITEMS
        noop[name] = time.perf_counter() - t0
    ray.shutdown()

    different = [k for k, v in tables.items() if v != tables["serial"]]
    assert not different, f"tables differ from the serial one: {different}"

    # re-measure after one more demonstration, from the serial run's cache
    merged = load_and_merge([*demos, str(EXTRA_DEMO)], report=None)
    cache = MeasureCache(tmp / "cache")
    t0 = time.perf_counter()
    ms = measure_units(merged, layout, config=config, taught=taught, cache=cache)
    re_wall = time.perf_counter() - t0
    planned = [m for m in ms if not m.cached]
    assert (cache.hits, cache.misses) == (n, len(merged.units) - n), (cache.hits, cache.misses)
    plan_s = sum(m.planning_seconds for m in planned)

    for name, wall in walls.items():
        rows.append(
            f"| {name} | {wall:.1f} | {wall / n:.2f} | {60 * n / wall:.1f} | "
            f"{walls['serial'] / wall:.2f} | {loads[name]:.2f} |"
        )
    per_unit_cpu = walls["serial"] / n
    ray_over = (walls["Ray x2"] - walls["per-unit pool x2"]) / n
    noop_ray = noop["Ray x2"] / NOOP_ITEMS * 1000
    noop_pool = noop["pool x2"] / NOOP_ITEMS * 1000
    pool_unit = walls["per-unit pool x2"] / n

    def cluster(machines: int, cores: int = 2) -> str:
        hours = 10_000 * per_unit_cpu / (machines * cores) / 3600
        return f"{hours:.1f} h" if hours >= 1 else f"{60 * hours:.0f} min"

    cpu = platform.processor() or platform.machine()
    lines = [
        SECTION,
        "",
        f"Command: `python benchmarks/measure.py --write` ({cpu}, {os.cpu_count()} cores, "
        f"{time.strftime('%Y-%m-%d')}; a shared machine: the load average at the end of each "
        "configuration is in the table, and ratios within one run are what to compare). "
        "The paper's universal FOON (the 6 "
        f"demonstrations of plans/demos, {n} units), `foon_drake.measure.units.measure_units`, "
        "each configuration from nothing (no cache, new processes), one after another. The "
        "tables of all configurations are byte for byte the serial one (checked by the script).",
        "",
        "| configuration | wall [s] | s / unit | units / min | speed-up | load at the end |",
        "|---|---:|---:|---:|---:|---:|",
        *rows,
        "",
        "*serial*: `measure FOON -o W.yaml` (`--workers 1`). *per-candidate x2*: each unit's "
        "candidates in a pool of 2 processes started for that unit (`motion --workers 2`; "
        "what `measure --workers 2` did before). *per-unit pool x2*: `measure --workers 2`, 2 "
        "long-lived processes that build their scenes once and plan whole units. *Ray x2*: "
        "`measure --ray auto`, 2 actors on a local Ray instance with 2 CPUs (started before, "
        f"in {ray_start:.1f} s: `ray.init`; not in the wall time). *load at the end*: the "
        "1-minute load average when the configuration finished (2 cores: above 2 the "
        "configurations share the CPU with other jobs, and their walls are not comparable).",
        "",
        f"Ray's overhead: {ray_over:+.2f} s per unit measured (Ray x2 wall minus per-unit pool "
        f"x2 wall, over {n} units: actor processes started fresh, not forked, and Ray's own "
        f"processes on the same 2 cores); a job that does nothing, {NOOP_ITEMS} items, 2 "
        f"workers: {noop_ray:.2f} ms per item through Ray (actor start included), "
        f"{noop_pool:.2f} ms through the local pool (process start included). Against "
        f"{pool_unit:.1f} s per unit of planning on the pool, Ray's per-item cost is "
        f"{100 * noop_ray / 1000 / pool_unit:.2f} % of a unit.",
        "",
        f"Re-measure after one more demonstration (benchmarks/data/stacking_4.yaml: 2 units "
        f"not in the paper's FOON, {len(merged.units)} units merged), serial, from the serial "
        f"run's cache: {re_wall:.1f} s, {len(planned)} units planned ("
        + ", ".join(f"`{m.unit.motion.label}`" for m in planned)
        + f"; {plan_s:.1f} s of planning), {cache.hits} from the cache.",
        "",
        f"10,000 units: {per_unit_cpu:.1f} s per unit on one core (the serial run) makes "
        f"{10_000 * per_unit_cpu / 3600:.1f} core-hours; on N machines of 2 such cores "
        f"through Ray about 10,000 x {per_unit_cpu:.1f} s / (2 N): {cluster(1)} for N = 1, "
        f"{cluster(10)} for N = 10, {cluster(50)} for N = 50, plus the start-up (Ray, one "
        "scene per actor: seconds) and the last units' tail. The driver's share per unit (a "
        f"few ms: the no-op figure, one cache entry written) allows about "
        f"{1000 / max(noop_ray, 0.01):.0f} units a second, far above what 100 machines "
        "return. These extrapolate this machine's serial per-unit cost (the planner of "
        "this release: exhaustive candidate search and continuous motion, docs/motion.md).",
        "",
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    text = run()
    print(text)
    if args.write:
        write_section(text, heading=SECTION)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

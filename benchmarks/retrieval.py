"""Retrieval benchmark: a universal FOON by size - merge, JSON load, ``learn``, exact A* vs
the paper's Algorithm 2.

Each FOON merges goal-directed non-expert demonstrations (foon_drake.foon.synthetic) of
``--goals`` random goals (up to 5 parts, up to 3 stacks) with random-walk demonstrations of
``--walk-steps`` steps (kind ``mixed``), or random walks only (kind ``walks``: the goals are
where the first walks stood after ``--goal-steps`` steps), until it has the wanted number of
units. Per size it measures:

* merge: Algorithm 1 over all the demonstrations' subgraphs (in this process);
* load: ``load_foon`` of the FOON's JSON file in a fresh Python process, with that process's
  peak resident memory (what ``foon-drake plan --foon U.json`` pays before retrieving), the
  fastest and the median of ``--load-repeats`` runs; beside it the reader's general path
  (any layout of the file; the writer's own layout takes a fast path) in the same way;
* learn: ``foon-drake learn U.json -o U2.json`` as a command (load, merge, print every unit
  with its weights and sources, write);
* retrieval: exact A* on ``--queries`` goals (time, relevant units, expansions) and the
  paper's method, stopped at ``--paper-seconds`` per goal or ``--max-trees`` trees; both
  methods' best weights are compared wherever the paper's finishes (they must agree, or
  exact must be higher).

    python benchmarks/retrieval.py [--sizes 100 1000 10000 100000] [--kind walks]
        [--walk-steps 24] [--seed 0]

Prints a Markdown table (used in docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from foon_drake.errors import SearchLimitError
from foon_drake.foon.demo import demonstrated_process, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.io import save_foon
from foon_drake.foon.model import AssemblyState
from foon_drake.foon.retrieval import retrieve_exact, retrieve_paper
from foon_drake.foon.synthetic import random_demonstration, random_goal, random_walk_demonstration
from foon_drake.foon.weights import paper_weights
from foon_drake.foon.world import apply_unit


def _after(demo, steps: int) -> AssemblyState:
    """The grid after the first ``steps`` steps of ``demo``."""
    grid: dict = {}
    for unit in demonstrated_process(demo)[:steps]:
        grid = apply_unit(grid, unit)
    return AssemblyState.from_mapping(grid)


def build(
    size: int, goals: int, rng: random.Random, kind: str, walk_steps: int = 8, goal_steps: int = 8
) -> tuple[list[Foon], list[AssemblyState]]:
    """The subgraphs of a universal FOON of at least ``size`` units, and its query goals.

    ``mixed``: goal-directed non-expert demos of ``goals`` goals interleaved with random
    walks; ``walks``: random walks only, the goals being where walks stood after
    ``goal_steps`` steps (adversarial: up to that many parts, thousands of relevant units).
    """
    targets = [random_goal(rng) for _ in range(goals)]
    subs, units, i = [], set(), 0
    walk_goals = []
    while len(units) < size:
        if kind == "mixed" and i % 2 == 0:
            demo = random_demonstration(rng, targets[(i // 2) % goals], f"d{i}", rng.random())
        else:
            demo = random_walk_demonstration(rng, walk_steps, f"w{i}")
            if len(walk_goals) < goals:
                walk_goals.append(_after(demo, goal_steps))
        sub = subgraph(demo)
        subs.append(sub)
        units.update(sub.units)
        i += 1
    return subs, (targets if kind == "mixed" else walk_goals)


_LOAD = """
import json, re, sys, time
from foon_drake.foon import jsonformat
from foon_drake.foon.gcpause import paused_gc
from foon_drake.foon.io import load_foon
t = time.perf_counter()
if sys.argv[2] == "general":  # the reader's general path, which any layout takes
    with paused_gc():
        text = open(sys.argv[1], encoding="utf-8").read()
        units = len(jsonformat._general_units(text, jsonformat._Reader(sys.argv[1])))
else:
    units = len(load_foon(sys.argv[1]))
seconds = time.perf_counter() - t
# peak resident memory of this process (VmHWM: ru_maxrss would include the parent's, on Linux)
with open("/proc/self/status") as status:
    peak = int(re.search(r"VmHWM:\\s+(\\d+) kB", status.read()).group(1)) / 1024
print(json.dumps({"seconds": seconds, "peak_mb": peak, "units": units}))
"""


def measure_load(path: Path, repeats: int = 1, path_kind: str = "load_foon") -> dict:
    """``load_foon(path)`` (or the reader's general path) in ``repeats`` fresh interpreters,
    one after another: the fastest and the median seconds, the peak RSS (MiB, Linux).  The
    minimum is the figure least disturbed by other work on a shared machine."""
    runs = []
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", _LOAD, str(path), path_kind],
            capture_output=True,
            text=True,
            check=True,
        )
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    seconds = [r["seconds"] for r in runs]
    return {
        "seconds": min(seconds),
        "median": statistics.median(seconds),
        "peak_mb": max(r["peak_mb"] for r in runs),
        "units": runs[0]["units"],
    }


def measure_learn(path: Path, out: Path) -> float:
    """Wall time of ``foon-drake learn path -o out`` (its listing discarded)."""
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "foon_drake", "learn", str(path), "-o", str(out)],
        stdout=subprocess.DEVNULL,
        check=True,
    )
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000, 3000, 10000, 20000])
    ap.add_argument("--goals", type=int, default=40)
    ap.add_argument("--queries", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--paper-seconds", type=float, default=20.0, help="0: do not run it")
    ap.add_argument("--max-trees", type=int, default=2_000_000)
    ap.add_argument("--kind", choices=("mixed", "walks"), default="mixed")
    ap.add_argument("--walk-steps", type=int, default=8, help="steps per random walk")
    ap.add_argument("--goal-steps", type=int, default=8, help="walks: goal after this many")
    ap.add_argument("--no-files", action="store_true", help="skip the load and learn columns")
    ap.add_argument(
        "--load-repeats", type=int, default=3, help="fresh-process loads per size (min, median)"
    )
    args = ap.parse_args()
    weights = paper_weights()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; FOONs of kind {args.kind!r}, walks of "
        f"{args.walk_steps} steps; {args.queries} goals per size; the paper's method "
        f"capped at {args.paper_seconds:g} s per goal"
    )
    print(
        "| units | observations | JSON MB | merge (s) | load min / median (s) "
        "| general path min (s) | load peak RSS (MB) "
        "| learn (s) | exact median (s) | exact max (s) | relevant units median "
        "| A* expansions median / max | paper finished | median paper/exact time "
        "| same optimum |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    paper_alive = args.paper_seconds > 0
    med = statistics.median
    for size in args.sizes:
        rng = random.Random(args.seed + size)
        subs, targets = build(size, args.goals, rng, args.kind, args.walk_steps, args.goal_steps)
        t = time.perf_counter()
        foon = merge(*subs)
        t_merge = time.perf_counter() - t
        del subs
        observations = sum(len(obs) for _, obs in foon.items())
        mb_cell, file_cells = "-", "- | - | - | -"
        if not args.no_files:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "U.json"
                save_foon(foon, path)
                mb = path.stat().st_size / 1e6
                load = measure_load(path, args.load_repeats)
                general = measure_load(path, args.load_repeats, "general")
                assert load["units"] == general["units"] == len(foon)
                t_learn = measure_learn(path, Path(tmp) / "U2.json")
            mb_cell = f"{mb:.1f}"
            file_cells = (
                f"{load['seconds']:.2f} / {load['median']:.2f} | {general['seconds']:.2f} "
                f"| {load['peak_mb']:.0f} | {t_learn:.1f}"
            )
        exact_t, exps, relevant, paper_t, ratios = [], [], [], [], []
        same, finished = 0, 0
        for goal in targets[: args.queries]:
            t = time.perf_counter()
            exact = retrieve_exact(foon, goal, weights)
            exact_t.append(time.perf_counter() - t)
            exps.append(exact.expansions)
            relevant.append(exact.stats["relevant_units"])
            if not paper_alive:
                continue
            try:
                t = time.perf_counter()
                paper = retrieve_paper(
                    foon, goal, weights, max_trees=args.max_trees, max_seconds=args.paper_seconds
                )
                elapsed = time.perf_counter() - t
            except SearchLimitError:
                continue
            finished += 1
            paper_t.append(elapsed)
            ratios.append(elapsed / exact_t[-1])
            pw = paper.plan.integrated_weight if paper.plan else 0.0
            ew = exact.plan.integrated_weight if exact.plan else 0.0
            assert ew >= pw * (1 - 1e-9), (ew, pw)
            same += abs(ew - pw) <= 1e-12 * max(ew, 1e-300)
        finished_cell = f"{finished}/{len(exact_t)}" if paper_alive else "not run"
        paper_alive = paper_alive and finished > 0  # past that, larger FOONs are hopeless
        paper_cells = f"{med(ratios):.1f}x | {same}/{finished}" if paper_t else "- | -"
        print(
            f"| {len(foon)} | {observations} | {mb_cell} | {t_merge:.2f} | {file_cells} "
            f"| {med(exact_t):.3f} | {max(exact_t):.3f} | {med(relevant):.0f} "
            f"| {med(exps):.0f} / {max(exps)} | {finished_cell} | {paper_cells} |",
            flush=True,
        )
    print("\nThe paper's method is not run past the first size where it finished no goal.")


if __name__ == "__main__":
    main()

"""Motion benchmark: plan the paper's optimal stacking and shape plans on the YuMi.

Reports planning time per motion node (median, p90), TOPPRA time per segment, and the
duration of the chosen trajectories against three references, summed over each step's
segments: the bang-bang lower bound (per joint, rest to rest), the optimiser's own duration
(KinematicTrajectoryOptimization, free segments only) and the joint-space straight line timed
by one common trapezoid per segment (the classic point-to-point move).

    python benchmarks/motion.py [--workers 1 2] [--write]

The detailed table is from the first ``--workers`` value; planning times are given for each.

Prints a Markdown section; ``--write`` replaces the "## Motion" section of docs/benchmarks.md
(and nothing else in that file).
"""

from __future__ import annotations

import argparse
import glob
import os
import platform
import re
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TASKS = ("stacking", "shape")


def task_plan(task: str):
    """(goal, motion steps) of the stage-3 optimum of ``task``."""
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan

    foon = load_and_merge(sorted(glob.glob(str(REPO / "plans" / "demos" / "*.yaml"))))
    goal = load_goal(REPO / f"plans/tasks/{task}.yaml").state
    return goal, steps_from_plan(retrieve(foon, goal, paper_weights()).plan)


def run(workers_list: list[int]) -> str:
    from foon_drake.motion.planner import plan_motions
    from foon_drake.workcell.layout import load_layout

    layout = load_layout()
    rows, plan_times, toppra_times = [], [], []
    totals = []
    timing_rows = []
    plans = {task: task_plan(task) for task in TASKS}
    for workers in workers_list:
        node_times, walls = [], {}
        for task in TASKS:
            start = time.perf_counter()
            goal, steps = plans[task]
            timed = plan_motions(task, steps, layout, goal=goal, workers=workers, progress=False)
            walls[task] = time.perf_counter() - start
            node_times += [s.planning_seconds for s in timed.steps]
            if workers == workers_list[0]:
                totals.append((task, walls[task], timed.total_duration, timed.ok, timed))
        nt = np.array(node_times)
        timing_rows.append(
            f"| {workers} | {np.median(nt):.2f} | {np.percentile(nt, 90):.2f} | "
            + " | ".join(f"{walls[t]:.1f}" for t in TASKS)
            + " |"
        )
    workers = workers_list[0]
    for task, _wall, _dur, _ok, timed in totals:
        for s in timed.steps:
            plan_times.append(s.planning_seconds)
            if not s.ok:
                rows.append(f"| {task} | {s.label()} | failed: {s.reason} | | | | | | |")
                continue
            segs = s.chosen.segments
            search = s.search()
            toppra_times += [g.toppra_seconds for g in segs if g.kind != "grip"]
            lb = sum(g.lower_bound for g in segs)
            trap = sum(g.trapezoid for g in segs)
            free = [g for g in segs if g.kind == "free" and g.optimiser_duration is not None]
            ours_free = sum(g.duration for g in free)
            opt_free = sum(g.optimiser_duration for g in free)
            free_cell = f"{ours_free:.3f} vs {opt_free:.3f}" if free else "n/a (all fused)"
            rows.append(
                f"| {task} | {s.step.index + 1}: {s.step.action} {','.join(s.step.parts)} "
                f"{s.step.source}->{s.step.target} ({s.chosen.name}) | {s.duration:.3f} | "
                f"{lb:.3f} ({s.duration / lb:.3f}x) | {free_cell} | "
                f"{trap:.3f} ({s.duration / trap:.3f}x) | "
                f"{s.chosen.checks.max_tcp_speed_m_s:.3f} / "
                f"{s.chosen.checks.max_tcp_acceleration_m_s2:.2f} | "
                f"{search['planned']} of {search['candidates']} | {s.planning_seconds:.2f} |"
            )
    pt = np.array(plan_times)
    tt = np.array(toppra_times) * 1000
    lines = [
        "## Motion",
        "",
        f"`python benchmarks/motion.py --workers {' '.join(map(str, workers_list))} --write` "
        f"({platform.machine()}, {os.cpu_count()} cores shared with other work, "
        f"{time.strftime('%Y-%m-%d')}).",
        "",
        "Duration of the chosen trajectory of each motion node vs: the sum of its segments'"
        " bang-bang lower bounds; on the free (optimised) segments, TOPPRA's time-optimal"
        " duration vs the optimiser's own duration (KinematicTrajectoryOptimization's"
        " duration variable, not rest-to-rest); the joint-space line with one common"
        " trapezoid per segment (the same waypoints). With continuous motion (the default)"
        " the moves between two gripper events are one fused segment: its bound is the"
        " bang-bang bound between its rest configurations (looser than the per-op sum of"
        " rest-to-rest segments), it has no optimiser duration, and below 1x in the line"
        " column means faster than stopping at every via configuration.",
        "",
        "| task | motion node (chosen candidate) | duration s | bang-bang bound s |"
        " free segments: TOPPRA vs optimiser s | line + trapezoid s |"
        " max TCP m/s / m/s^2 | candidates planned | planning s |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Planning time per motion node (table above, {workers} worker(s)): median "
        f"{np.median(pt):.2f} s, p90 {np.percentile(pt, 90):.2f} s ({len(pt)} nodes). TOPPRA "
        f"per segment: median {np.median(tt):.1f} ms, p90 {np.percentile(tt, 90):.1f} ms.",
        "",
        "| workers | median s per node | p90 s per node | "
        + " | ".join(f"{t} plan s" for t in TASKS)
        + " |",
        "|---|---|---|" + "---|" * len(TASKS),
        *timing_rows,
        "",
        *[
            f"- {task}: planned in {wall:.1f} s, {dur:.3f} s of motion, "
            f"{'all steps valid' if ok else 'NOT all steps valid'}"
            for task, wall, dur, ok, _timed in totals
        ],
        "",
    ]
    return "\n".join(lines)


def write_section(
    text: str, path: Path = REPO / "docs" / "benchmarks.md", heading: str = "## Motion"
) -> None:
    """Replace (or append) the ``heading`` section, leaving the rest of the file alone."""
    from foon_drake.atomic import write_text_atomic

    old = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n\n"
    pattern = re.compile(rf"^{re.escape(heading)}\n.*?(?=^## |\Z)", re.S | re.M)
    new = pattern.sub(lambda _m: text, old) if pattern.search(old) else old.rstrip() + "\n\n" + text
    write_text_atomic(path, new)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    text = run(args.workers)
    print(text)
    if args.write:
        write_section(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

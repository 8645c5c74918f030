"""Schedule benchmark: the paper's optimal stacking and shape plans with one step at a time
(``--schedule sequential``), with one arm moving at a time and an arm's steps linked
(``--schedule one-at-a-time``) and with both arms at once (``--schedule dual``), same run,
same limits, against the lower bound of the makespan; then random pick-and-place tasks
within the stock (:func:`random_tasks`: seeded, 2-4 cells, a neighbouring pair in each) with
one-at-a-time and dual.

    python benchmarks/schedule.py [--workers 2] [--random 20] [--seed 26] [--write]

Prints a Markdown section; ``--write`` replaces the "## Two-arm schedule" section of
docs/benchmarks.md (and nothing else in that file).  Targets (issue 26): the paper plans'
two-arm makespans within 1.15x of the bound; on the random tasks the median within 1.3x,
none above 1.5x, none slower than one at a time with links.  Nothing was tuned on the
random tasks (the seed was fixed before their first run).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.motion import TASKS, task_plan, write_section  # noqa: E402

SECTION = "## Two-arm schedule"
TARGETS = {"stacking": 0.75, "shape": 0.55}


def run(workers: int, n_random: int, seed: int) -> str:
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.workcell.layout import load_layout

    layout = load_layout()
    rows, weights = [], []
    moves: dict[str, list[float]] = {}  # kind of move -> [duration, joint bang-bang bound]
    for task in TASKS:
        goal, steps = task_plan(task)
        plans = {}
        for kind in (ScheduleKind.SEQUENTIAL, ScheduleKind.ONE_AT_A_TIME, ScheduleKind.DUAL):
            t0 = time.perf_counter()
            timed = plan_motions(
                task, steps, layout, goal=goal, workers=workers, progress=False, schedule=kind
            )
            plans[kind] = (timed, time.perf_counter() - t0)
            assert timed.ok, timed.failure_line()
        seq, seq_wall = plans[ScheduleKind.SEQUENTIAL]
        one, _ = plans[ScheduleKind.ONE_AT_A_TIME]
        dual, dual_wall = plans[ScheduleKind.DUAL]
        info = dual.schedule
        ratio = dual.total_duration / seq.total_duration
        gap = dual.total_duration / info.lower_bound
        arms = ", ".join(
            f"{s.step.index + 1}:{s.arm_label[0]}@{s.start_time:.2f}" for s in dual.steps
        )
        weights.append(_weights_row(task, seq, dual))
        for step in dual.steps:
            for seg in step.chosen.segments:
                if seg.lower_bound > 0:
                    acc = moves.setdefault(_move_kind(seg.label), [0.0, 0.0])
                    acc[0] += seg.duration
                    acc[1] += seg.lower_bound
        rows.append(
            f"| {task} | {seq.total_duration:.3f} | {one.total_duration:.3f} "
            f"({one.total_duration / info.lower_bound:.3f}) | {dual.total_duration:.3f} | "
            f"{ratio:.3f} (target <= {TARGETS[task]}) | {info.lower_bound:.3f} | "
            f"{gap:.3f} (target <= 1.15) | {seq_wall:.1f} | {dual_wall:.1f} | "
            f"{info.options} ({info.late_slot_groups} late) | {len(info.delays)} | "
            f"{info.linked} of {info.links_planned} | "
            f"{info.nodes} | {arms} |"
        )
    lines = [
        SECTION,
        "",
        f"Command: `python benchmarks/schedule.py --workers {workers} --write` "
        f"({platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{time.strftime('%Y-%m-%d')}). One run, the same limits for both schedules.",
        "",
        "| task | sequential [s] | one at a time, linked [s] (/ bound) | dual makespan [s] | "
        "dual / sequential | lower bound [s] | dual / bound | planning seq. [s] | "
        "planning dual [s] | options (late slots) | arm-arm delays | "
        "linked steps (of links planned) | search nodes | step:arm@start |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        *rows,
        "",
        "*sequential*: `--schedule sequential`, one step at a time in plan order, each step's "
        "fastest candidate in the world the plan leaves, home between steps (the behaviour "
        "before the two-arm schedule). *one at a time, linked*: `--schedule one-at-a-time`, "
        "the two-arm planner with one arm moving at a time - the gain of linking steps alone "
        '(docs/motion.md, "Baselines"). *dual*: `--schedule dual` (docs/motion.md, "Two-arm '
        'schedule"). *lower bound*: on the makespan of any execution of the steps through '
        "the rest configurations of any of their candidates, in any schedule, linked or not "
        '(docs/motion.md, "Lower bound", which says exactly what it covers). '
        "*options*: (step, arm, stock slot) planned, each arm's fastest slot up front, others "
        'only when a schedule used them (*late slots*; docs/motion.md, "Two-arm schedule"). '
        "*linked steps*: steps that go on from their arm's previous step without home "
        '(docs/motion.md, "Linked steps").',
        "",
        "How far the dual plans' moves are from their bounds (sum of the durations over the "
        "sum of each segment's joint bang-bang bound, rest to rest, both plans): the bound "
        "of the makespan is built from such bounds, so its gap follows these ratios.",
        "",
        "| move | segments' time [s] | their bang-bang bounds [s] | ratio |",
        "|---|---:|---:|---:|",
        *(
            f"| {kind} | {d:.3f} | {b:.3f} | {d / b:.2f} |"
            for kind, (d, b) in sorted(moves.items())
        ),
        "",
        'Weights and time (docs/motion.md, "Weights and a two-arm schedule"): the product '
        "of the plan's efficiency weights, from the paper's table and from the measured one "
        "(plans/weights/measured.yaml, W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95), "
        "T_ref = 2.978 s), beside exp(-T / tau) of the sequential total and of the two-arm "
        "makespan. The product follows the sum of the durations; the makespan is not a "
        "function of it.",
        "",
        "| task | prod W_e (paper) | prod W_e (measured) | sum T, sequential [s] | "
        "exp(-sum T / tau) | makespan [s] | exp(-makespan / tau) |",
        "|---|---:|---:|---:|---:|---:|---:|",
        *weights,
        "",
        *random_section(layout, workers, n_random, seed),
    ]
    return "\n".join(lines)


def random_tasks(layout, n: int, seed: int) -> list[tuple[str, list]]:
    """``n`` random pick-and-place tasks within the stock: 2-4 cells of the 3 x 3 grid, the
    first two neighbours (sharing a side), stacks of 1-2 parts (at most 5 parts), parts drawn
    from the stock without replacement, the steps a random order that builds each stack
    bottom first. (name, motion steps)."""
    import random

    from foon_drake.foon.model import Action, AssemblyState, Motion
    from foon_drake.motion.candidates.steps import MotionStep

    rng = random.Random(seed)
    grid = layout.grid.cells
    out = []
    for k in range(n):
        first = rng.choice(grid)
        neighbours = [c for c in grid if abs(c.row - first.row) + abs(c.col - first.col) == 1]
        chosen = [first.name, rng.choice(neighbours).name]
        chosen += rng.sample([c.name for c in grid if c.name not in chosen], rng.randint(0, 2))
        stock = [s.part for s in layout.stock]
        rng.shuffle(stock)
        stacks: dict[str, list[str]] = {}
        for i, c in enumerate(chosen):
            room = 5 - sum(map(len, stacks.values())) - (len(chosen) - i - 1)
            stacks[c] = [stock.pop() for _ in range(rng.randint(1, min(2, room)))]
        todo = {c: list(p) for c, p in stacks.items()}
        built: dict[str, list[str]] = {}
        steps = []
        while any(todo.values()):
            cell = rng.choice([c for c, p in todo.items() if p])
            part = todo[cell].pop(0)
            before = AssemblyState.from_mapping(built)
            onto = tuple(built.get(cell, ()))
            built.setdefault(cell, []).append(part)
            motion = Motion(Action.PICK_PLACE, (part,), "stock", cell, onto)
            steps.append(MotionStep(len(steps), motion, before, AssemblyState.from_mapping(built)))
        name = f"random {k + 1}: " + ", ".join(f"{c} {'+'.join(p)}" for c, p in stacks.items())
        out.append((name, steps))
    return out


def random_section(layout, workers: int, n: int, seed: int, only=()) -> list[str]:
    """The random tasks with one arm at a time (linked) and both arms, against the bound."""
    import statistics
    import tempfile

    from foon_drake.motion.config import load_motion_config
    from foon_drake.motion.planner import plan_motions
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.timed.results import ScheduleKind

    if n <= 0:
        return []
    print(f"random tasks: {n} (seed {seed})", file=sys.stderr)
    rows, gaps, worse, failed = [], [], 0, []
    with tempfile.TemporaryDirectory() as folder:  # the second schedule reuses the first's
        store = TrajectoryStore(folder, layout, load_motion_config())
        for k, (name, steps) in enumerate(random_tasks(layout, n, seed)):
            if only and k + 1 not in only:
                continue
            got = {}
            for kind in (ScheduleKind.ONE_AT_A_TIME, ScheduleKind.DUAL):
                t0 = time.perf_counter()
                timed = plan_motions(
                    name,
                    steps,
                    layout,
                    workers=workers,
                    progress=False,
                    schedule=kind,
                    store=store,
                )
                got[kind] = (timed, time.perf_counter() - t0)
            one, dual = got[ScheduleKind.ONE_AT_A_TIME][0], got[ScheduleKind.DUAL][0]
            line = f"{name}: {one.total_duration:.3f} / {dual.total_duration:.3f} s"
            print(line, file=sys.stderr)
            if not (one.ok and dual.ok):
                failed.append(f"{name}: {(dual if not dual.ok else one).failure_line()}")
                continue
            bound = dual.schedule.lower_bound
            gap = dual.total_duration / bound
            gaps.append(gap)
            worse += dual.total_duration > one.total_duration + 1e-6
            rows.append(
                f"| {name} | {len(steps)} | {one.total_duration:.3f} | "
                f"{dual.total_duration:.3f} | {bound:.3f} | {gap:.3f} | "
                f"{dual.total_duration / one.total_duration:.3f} | {len(dual.schedule.delays)} | "
                f"{got[ScheduleKind.DUAL][1]:.1f} |"
            )
    summary = (
        f"dual / bound: median {statistics.median(gaps):.3f} (target <= 1.3), "
        f"max {max(gaps):.3f} (target <= 1.5); dual slower than one at a time: {worse} "
        f"(target 0); not planned: {len(failed)} of {len(gaps) + len(failed)}."
        if gaps
        else f"none of the {n} tasks planned."
    )
    return [
        f"Random pick-and-place tasks within the stock (`--random {n} --seed {seed}`: "
        "2-4 cells, the first two neighbours, stacks of 1-2 parts; benchmarks/schedule.py, "
        "`random_tasks`). Nothing was tuned on them. " + summary,
        "",
        "| task | steps | one at a time, linked [s] | dual makespan [s] | lower bound [s] | "
        "dual / bound | dual / one at a time | arm-arm delays | planning dual [s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        *(["", "Not planned: " + "; ".join(failed)] if failed else []),
        "",
    ]


def _move_kind(label: str) -> str:
    """What a segment does, from its label."""
    if "link" in label:
        return "from one step's release to the next grasp (link)"
    if label.startswith("approach"):
        return "from home to the first grasp"
    if "return" in label:
        return "from the last release back home"
    if "transfer" in label:
        return "from grasp to place, carrying"
    return label


T_REF = 2.978  # s, plans/weights/measured.yaml: the fastest single-part pick-and-place
TAU = T_REF / math.log(1 / 0.95)


def _weights_row(task: str, seq, dual) -> str:
    from foon_drake.foon.weights import load_weight_table, paper_weights

    units = plan_units(task)
    measured = load_weight_table(REPO / "plans" / "weights" / "measured.yaml")
    paper = paper_weights()
    prod_paper = math.prod(paper.of(u).efficiency for u in units)
    prod_measured = math.prod(measured.of(u).efficiency for u in units)
    work = seq.total_duration
    return (
        f"| {task} | {prod_paper:.4f} | {prod_measured:.4f} | {work:.3f} | "
        f"{math.exp(-work / TAU):.4f} | {dual.total_duration:.3f} | "
        f"{math.exp(-dual.total_duration / TAU):.4f} |"
    )


def plan_units(task: str):
    """The functional units of the stage-3 optimum of ``task``."""
    import glob

    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights

    foon = load_and_merge(sorted(glob.glob(str(REPO / "plans" / "demos" / "*.yaml"))))
    goal = load_goal(REPO / f"plans/tasks/{task}.yaml").state
    return [s.unit for s in retrieve(foon, goal, paper_weights()).plan.steps]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--random", type=int, default=20, help="random tasks (0: none)")
    parser.add_argument("--seed", type=int, default=26, help="of the random tasks")
    parser.add_argument(
        "--only", default="", help="only these random tasks (1-based, comma list), no paper plans"
    )
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    if args.only:
        from foon_drake.workcell.layout import load_layout

        only = {int(x) for x in args.only.split(",")}
        print("\n".join(random_section(load_layout(), args.workers, args.random, args.seed, only)))
        return 0
    text = run(args.workers, args.random, args.seed)
    print(text)
    if args.write:
        write_section(text, heading=SECTION)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

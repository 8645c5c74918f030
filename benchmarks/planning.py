"""Planning time of the paper plans: the code before issue 24, this code cold (an empty
trajectory store) and warm (the store filled before), in one run (docs/benchmarks.md,
"Planning time and the trajectory store").

    git worktree add /tmp/before <commit before the change>
    python benchmarks/planning.py --before /tmp/before [--workers 2] [--write]

Each plan is planned in a fresh process (imports and scenes included, as `foon-drake motion`
pays them), the stage-3 optima of stacking and shape (tests/motion/reference) with the
two-arm schedule and one step at a time. Configurations, in this order:

* *before*: the checkout given by ``--before`` (PYTHONPATH), no store (it had none);
* *cold*: this checkout, an empty store;
* *warm, same plan*: the store the cold run filled, the same plan again;
* *warm, other plans*: a store filled by the *other* paper plan only (shape's store holds
  stacking's pieces and the other way round): what a new plan of the same workcell finds.

Every configuration's TIMED.json must equal the cold one's (wall-clock figures aside; with
more than one worker also each step's candidate list and search statistics, which depend on
the order the workers finish in): checked, and the run stops if not.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from benchmarks.motion import write_section  # noqa: E402

SECTION = "## Planning time and the trajectory store"
PLANS = ("stacking", "shape")
SCHEDULES = ("dual", "sequential")

CHILD = r"""
import inspect, json, sys, time
sys.path.insert(0, sys.argv[1] + "/tests/motion/reference")
sys.path.insert(0, sys.argv[1] + "/benchmarks")
from make_reference import cases
from foon_drake.motion.planner import plan_motions
from foon_drake.timed.results import ScheduleKind
from foon_drake.timed.writer import timed_document
from foon_drake.workcell.layout import load_layout
from foon_drake.motion.candidates.taught import load_taught
task, schedule, workers, store_dir, out = sys.argv[2:7]
layout = load_layout()
kw = {}
if store_dir != "none":
    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.segment.store import TrajectoryStore
    kw["store"] = TrajectoryStore(store_dir, layout, MotionConfig())
if "taught" in inspect.signature(plan_motions).parameters:
    kw["taught"] = load_taught()
goal, steps = next((g, s) for name, t, g, s in cases() if name == task)
t0 = time.perf_counter()
timed = plan_motions(task, steps, layout, goal=goal, workers=int(workers), progress=False,
                     schedule=ScheduleKind(schedule), **kw)
wall = time.perf_counter() - t0
doc = timed_document(timed)
json.dump(doc, open(out, "w"))
import foon_drake
print(json.dumps({"wall": wall, "makespan": timed.total_duration, "code": foon_drake.__file__,
                  "nodes": [s.planning_seconds for s in timed.steps]}))
"""


def plan(code: Path, task: str, schedule: str, workers: int, store: Path | None, out: Path):
    env = dict(os.environ, PYTHONPATH=str(code))
    # run in the checkout: ``python -c`` puts the working folder first on sys.path, so from
    # anywhere else that folder's foon_drake would be imported, not ``code``'s
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            CHILD,
            str(REPO),
            task,
            schedule,
            str(workers),
            str(store) if store else "none",
            str(out),
        ],
        env=env,
        cwd=code,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise SystemExit(f"planning {task} {schedule} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def plan_only(doc, workers: int):
    """The document without wall-clock figures; with a pool of workers also without each
    step's list of candidates and its search statistics: which candidates are pruned beside
    the chosen one depends on the order the workers finish in (benchmarks/same_plans.py
    plans on one worker for that reason), the chosen ones, their trajectories and the
    schedule do not."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    from same_plans import _plan_only

    out = _plan_only(doc)
    if workers > 1:
        for step in out["steps"]:
            step.pop("candidates", None)
            step.pop("search", None)
    return out


def measure(before: Path, workers: int, tmp: Path) -> list[dict]:
    rows = []
    for schedule in SCHEDULES:
        for task in PLANS:
            other = PLANS[1 - PLANS.index(task)]
            row = {"plan": f"{task} {schedule}"}
            cold_store, other_store = (
                tmp / f"cold_{task}_{schedule}",
                tmp / f"other_{task}_{schedule}",
            )
            runs = [
                ("before", before, None, None),
                ("cold", REPO, cold_store, None),
                ("warm_same", REPO, cold_store, None),
                ("warm_other", REPO, other_store, other),
            ]
            docs = {}
            for name, code, store, fill in runs:
                if fill is not None:  # the other plan fills this store first
                    plan(REPO, fill, schedule, workers, store, tmp / "fill.json")
                out = tmp / f"{name}.json"
                row[name] = plan(code, task, schedule, workers, store, out)
                if not row[name]["code"].startswith(str(code)):  # the right checkout ran
                    raise SystemExit(f"{name} ran {row[name]['code']}, not {code}")
                docs[name] = plan_only(json.loads(out.read_text()), workers)
                print(f"{row['plan']} {name}: {row[name]['wall']:.1f} s", file=sys.stderr)
            for name in ("warm_same", "warm_other"):
                if docs[name] != docs["cold"]:
                    raise SystemExit(f"{row['plan']}: the {name} plan differs from the cold one")
            row["same_as_before"] = docs["before"] == docs["cold"]
            rows.append(row)
            for store in (cold_store, other_store):
                shutil.rmtree(store, ignore_errors=True)
    return rows


def table(rows: list[dict]) -> str:
    head = [
        "plan",
        "makespan before / now s",
        "before s",
        "cold s",
        "cold / before",
        "warm, same plan s",
        "warm, other plans s",
        "warm other / before",
        "median s per node: before / cold / warm other",
    ]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for r in rows:
        b, c, ws, wo = r["before"], r["cold"], r["warm_same"], r["warm_other"]
        med = " / ".join(f"{statistics.median(x['nodes']):.2f}" for x in (b, c, wo))
        lines.append(
            f"| {r['plan']} | {b['makespan']:.4f} / {c['makespan']:.4f} | {b['wall']:.1f} | "
            f"{c['wall']:.1f} | {c['wall'] / b['wall']:.2f} | {ws['wall']:.1f} | "
            f"{wo['wall']:.1f} | {wo['wall'] / b['wall']:.2f} | {med} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", required=True, type=Path, help="checkout of the code before")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--write", action="store_true", help="write the table into the docs")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = measure(args.before.resolve(), args.workers, Path(tmp))
    text = (
        f"{SECTION}\n\n"
        f"`python benchmarks/planning.py --before {args.before} --workers {args.workers} "
        f"--write` ({platform.machine()}, {os.cpu_count()} cores, "
        f"{time.strftime('%Y-%m-%d')}). Planning wall time of each plan in a fresh process; "
        "*before*: the code before the trajectory store; *cold*: an empty store; *warm, same "
        "plan*: the store the cold run filled; *warm, other plans*: a store filled by the other "
        "paper plan only. The warm plans' TIMED.json equal the cold ones' (checked). "
        "Makespans differ from before where the limits' carried-block points changed "
        "(docs/motion.md, \"ABB's Cartesian limits\") and the optimisers' numerics moved "
        "with the batched kinematics (docs/motion.md, \"ABB's Cartesian limits in the "
        'optimiser"); same TIMED.json as before: '
        + ", ".join(f"{r['plan']} {'yes' if r['same_as_before'] else 'no'}" for r in rows)
        + ".\n\n"
        f"{table(rows)}\n"
    )
    print(text)
    if args.write:
        write_section(text, heading=SECTION)


if __name__ == "__main__":
    main()

"""Record, or compare, the full TIMED.json of the regression cases: behaviour unchanged?

A refactor of the motion level must leave every plan as it was: durations, makespans and
every sample (issue 23). This plans the cases of tests/motion/reference/make_reference.py
(the stage-3 optima of stacking and shape and the stage-1 component move, one step at a
time) and the two paper plans with the CLI's two-arm schedule, all on one worker, and
writes each case's TIMED.json document to DIR; ``compare`` asks for every figure to be
equal (durations, makespans, every trajectory sample, candidates, checks, schedule) except
the wall-clock ones (planning, solver and TOPPRA seconds):

    python benchmarks/same_plans.py record DIR          # before the change
    python benchmarks/same_plans.py record DIR2         # after it
    python benchmarks/same_plans.py compare DIR DIR2    # exit 1 on any difference

Run both records on one machine: the last digits of a plan depend on its numerics
(tests/motion/reference/make_reference.py).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "motion" / "reference"))


def record(out: Path) -> None:
    from make_reference import cases

    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import load_layout

    out.mkdir(parents=True, exist_ok=True)
    layout, taught = load_layout(), load_taught()  # what the CLI loads
    runs = []
    for name, task, goal, steps in cases():
        runs.append((f"{name}_sequential", task, goal, steps, 1, ScheduleKind.SEQUENTIAL))
        if name != "component_move":
            # one worker: with a pool the candidates pruned beside the chosen one depend on
            # the order the workers finish in (the chosen ones do not)
            runs.append((f"{name}_dual", task, goal, steps, 1, ScheduleKind.DUAL))
    for name, task, goal, steps, workers, schedule in runs:
        t0 = time.perf_counter()
        timed = plan_motions(
            task,
            steps,
            layout,
            goal=goal,
            workers=workers,
            progress=False,
            taught=taught,
            schedule=schedule,
        )
        doc = timed_document(timed)
        (out / f"{name}.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        print(f"{name}: {timed.total_duration:.4f} s, planned in {time.perf_counter() - t0:.0f} s")


# Wall-clock figures: they differ between any two runs and say nothing of the plan.
CLOCK_KEYS = {"planning_seconds", "solve_seconds", "toppra_seconds", "trajopt_seconds"}


def _plan_only(node):
    """The document without its wall-clock figures, the layout named relative to its repo."""
    if isinstance(node, dict):
        out = {k: _plan_only(v) for k, v in node.items() if k not in CLOCK_KEYS}
        if isinstance(out.get("layout"), str):
            out["layout"] = Path(out["layout"]).name
        return out
    if isinstance(node, list):
        return [_plan_only(v) for v in node]
    return node


def compare(a: Path, b: Path) -> int:
    names = sorted({p.name for p in a.glob("*.json")} | {p.name for p in b.glob("*.json")})
    differ = 0
    for name in names:
        pa, pb = a / name, b / name
        if not (pa.exists() and pb.exists()):
            print(f"{name}: only in {a if pa.exists() else b}")
            differ += 1
            continue
        da, db = (_plan_only(json.loads(p.read_text())) for p in (pa, pb))
        same = da == db
        where = "" if same else " in " + ", ".join(k for k in da if da.get(k) != db.get(k))
        print(f"{name}: {'identical' if same else 'DIFFERENT' + where}")
        differ += not same
    return 1 if differ or not names else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("record").add_argument("dir", type=Path)
    cmp = sub.add_parser("compare")
    cmp.add_argument("a", type=Path)
    cmp.add_argument("b", type=Path)
    args = parser.parse_args()
    if args.command == "record":
        record(args.dir)
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())

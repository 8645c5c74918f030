"""Where the motion level's planning time goes, on the paper plans (issue 24).

Plans the stage-3 optima of stacking and shape (tests/motion/reference/make_reference.py, as
`foon-drake motion` does: the shipped workcell, settings and taught via-points) in both
schedules, on one worker, and prints the exclusive wall time of each stage of
foon_drake/motion/stage_clock.py (IK, the optimiser, TOPPRA, the dense checks, blending,
the whole-run optimisation, the two-arm search, links, scene building; the rest is
"other"), per plan and per motion node:

    python benchmarks/profile.py [--write]        # --write: the table into docs/benchmarks.md

One worker, so that every stage runs in this process and is counted (with more workers the
candidates are planned in other processes).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "motion" / "reference"))
from benchmarks.motion import write_section  # noqa: E402

SECTION = "## Where planning time goes"
# what the table says, rewritten when the picture changes (docs/benchmarks.md keeps it)
READ = (
    "Read: since cde3350 batched the whole-run optimiser's Cartesian-limit constraint and "
    "TOPPRA's path terms (docs/motion.md, \"ABB's Cartesian limits in the optimiser\"; the "
    "whole-run stage was 25-35 % of planning on 235aa75), no stage dominates: TOPPRA (most of "
    "it on the fused runs' grids of up to 3,500 points after the 4x re-time), the dense checks "
    "(signed distances every <= 5 mm of TCP travel), the whole-run optimisation (SNOPT with "
    "collision constraints), the rest-to-rest segments' optimiser and IK (both arms, every "
    "slot and yaw) each take 10-27 %."
)


def measure() -> list[dict]:
    from make_reference import cases

    from foon_drake.motion import stage_clock
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.results import ScheduleKind
    from foon_drake.workcell.layout import load_layout

    layout, taught = load_layout(), load_taught()  # what the CLI loads
    rows = []
    for name, task, goal, steps in cases():
        if name == "component_move":
            continue
        for schedule in (ScheduleKind.SEQUENTIAL, ScheduleKind.DUAL):
            stage_clock.reset()
            t0 = time.perf_counter()
            timed = plan_motions(
                task,
                steps,
                layout,
                goal=goal,
                workers=1,
                progress=False,
                taught=taught,
                schedule=schedule,
            )
            wall = time.perf_counter() - t0
            stages = stage_clock.totals()
            rows.append(
                {
                    "plan": f"{task} {schedule.value}",
                    "nodes": len(steps),
                    "wall": wall,
                    "stages": stages,
                    "other": wall - sum(stages.values()),
                    "makespan": timed.total_duration,
                }
            )
            print(f"{rows[-1]['plan']}: {wall:.1f} s", file=sys.stderr)
    return rows


def table(rows: list[dict]) -> str:
    from foon_drake.motion.stage_clock import STAGES

    head = ["plan", "nodes", "planning s", "per node s", *STAGES, "other"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for r in rows:
        cells = [r["plan"], str(r["nodes"]), f"{r['wall']:.1f}", f"{r['wall'] / r['nodes']:.1f}"]
        for s in (*STAGES, "other"):
            t = r["stages"][s] if s != "other" else r["other"]
            cells.append(f"{t:.1f} ({100 * t / r['wall']:.0f} %)")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="write the table into the docs")
    args = ap.parse_args()
    rows = measure()
    text = (
        f"{SECTION}\n\n"
        f"`python benchmarks/profile.py --write` ({platform.machine()}, "
        f"{time.strftime('%Y-%m-%d')}, one worker). Exclusive wall seconds per stage of "
        "foon_drake/motion/stage_clock.py (a stage nested in another is counted in the inner "
        "one only: the TOPPRA and checks inside the fusing are under toppra and checks), and "
        "their share of the plan's planning time.\n\n"
        f"{table(rows)}\n\n"
        f"{READ}\n\n"
    )
    print(text)
    if args.write:
        write_section(text, heading=SECTION)


if __name__ == "__main__":
    main()

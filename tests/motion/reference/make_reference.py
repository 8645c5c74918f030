"""Record the motion level's results on the paper plans as the regression reference.

    python tests/motion/reference/make_reference.py tests/motion/reference/paper_plans.json

tests/motion/test_reference.py plans the same cases and compares: chosen candidates,
durations (1e-6 s), lower bounds, validity and failure kind of every candidate, checks.
Re-record only when a change is *meant* to change results, and say why in the commit.

The last digits of a plan depend on the machine's numerics: the same code planned step 1 of
the component move in 2.4211 s with OpenBLAS's Haswell kernels and 2.4273 s with its
generic ones (``OPENBLAS_CORETYPE=Prescott``, one AMD EPYC, 2026-12-19), and SNOPT and the
branch and bound amplify such differences into another local optimum. So the file holds one
recording per :func:`numerics` (``{"recordings": [{"numerics", "cases"}]}``); running this
script replaces this machine's recording and keeps the others.
"""

from __future__ import annotations

import ctypes
import glob
import json
import os
import platform
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
REFERENCE_FILE = Path(__file__).with_name("paper_plans.json")


def numerics() -> str:
    """What decides a plan's last digits here: CPU architecture, numpy and its OpenBLAS
    kernel (chosen at run time per CPU), numpy's SIMD level, Drake and toppra versions."""
    from importlib.metadata import version

    import numpy as np

    core = "?"
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs", "*"))
    for lib in (p for p in libs if "openblas" in os.path.basename(p)):
        try:
            dll = ctypes.CDLL(lib)
            name = next(
                n
                for n in ("scipy_openblas_get_corename64_", "openblas_get_corename")
                if hasattr(dll, n)
            )
        except (OSError, StopIteration):
            continue
        getter = getattr(dll, name)
        getter.restype = ctypes.c_char_p
        core = getter().decode()
    from numpy._core._multiarray_umath import __cpu_features__

    simd = max(
        (f for f in ("X86_V2", "X86_V3", "X86_V4", "ASIMD", "SVE") if __cpu_features__.get(f)),
        default="baseline",
    )
    return (
        f"{platform.machine()}, numpy {np.__version__} (OpenBLAS {core}, {simd}), "
        f"drake {version('drake')}, toppra {version('toppra')}"
    )


def recordings(path: Path = REFERENCE_FILE) -> list[dict]:
    return json.loads(path.read_text(encoding="utf-8"))["recordings"]


def reference_cases() -> tuple[dict, bool]:
    """(cases, exact): this machine's recording, or the first one with ``exact`` False."""
    all_ = recordings()
    here = numerics()
    mine = next((r for r in all_ if r["numerics"] == here), None)
    return (mine or all_[0])["cases"], mine is not None


def cases():
    """(name, task, goal, motion steps): the stage-3 optima and the stage-1 component move."""
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.candidates.steps import steps_from_plan

    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    foon = load_and_merge(demos)
    for task in ("stacking", "shape"):
        goal = load_goal(REPO / "plans" / "tasks" / f"{task}.yaml")
        plan = retrieve(foon, goal.state, paper_weights()).plan
        yield task, task, goal.state, steps_from_plan(plan)
    foon1 = load_and_merge([REPO / "plans" / "demos" / "stacking_1.yaml"])
    goal = load_goal(REPO / "plans" / "tasks" / "stacking.yaml")
    plan = retrieve(foon1, goal.state, paper_weights()).plan
    yield "component_move", "stacking", None, steps_from_plan(plan)[:3]


def summarise(timed) -> dict:
    steps = []
    for s in timed.steps:
        ch = s.chosen
        steps.append(
            {
                "label": s.label(),
                "start_time": s.start_time,
                "duration": s.duration,
                "chosen": ch.name if ch else None,
                "reason": s.reason,
                "checks": ch.checks.to_json() if ch else None,
                "segments": [
                    {
                        "label": g.label,
                        "kind": str(g.kind),
                        "path": str(g.path_kind) if g.path_kind else "",
                        "duration": g.duration,
                        "lower_bound": g.lower_bound,
                    }
                    for g in (ch.segments if ch else [])
                ],
                "candidates": [
                    {
                        "name": c.name,
                        "valid": c.valid,
                        "duration": c.duration,
                        "lower_bound": c.lower_bound,
                        "reason": c.reason,
                    }
                    for c in s.candidates
                ],
                "grasps": [g.to_json() for g in s.grasps],
            }
        )
    return {"total_duration": timed.total_duration, "steps": steps}


def plan_case(task, goal, steps):
    """One case planned as the CLI plans it: the shipped workcell and taught via-points."""
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.planner import plan_motions
    from foon_drake.workcell.layout import load_layout

    return plan_motions(
        task, steps, load_layout(), goal=goal, workers=1, progress=False, taught=load_taught()
    )


def main(out: str) -> None:
    cases_ = {name: summarise(plan_case(task, goal, steps)) for name, task, goal, steps in cases()}
    here = numerics()
    path = Path(out)
    others = [r for r in (recordings(path) if path.exists() else []) if r["numerics"] != here]
    doc = {"recordings": [*others, {"numerics": here, "cases": cases_}]}
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1])

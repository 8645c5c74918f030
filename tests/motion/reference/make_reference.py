"""Record the motion level's results on the paper plans as the regression reference.

    python tests/motion/reference/make_reference.py tests/motion/reference/paper_plans.json

tests/motion/test_reference.py plans the same cases and compares: chosen candidates,
durations (1e-6 s), lower bounds, validity and failure kind of every candidate, checks.
Re-record only when a change is *meant* to change results, and say why in the commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def cases():
    """(name, task, goal, motion steps): the stage-3 optima and the stage-1 component move."""
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights
    from foon_drake.motion.steps import steps_from_plan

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
    from foon_drake.motion.planner import plan_motions
    from foon_drake.workcell.layout import load_layout

    return plan_motions(task, steps, load_layout(), goal=goal, workers=1, progress=False)


def main(out: str) -> None:
    doc = {name: summarise(plan_case(task, goal, steps)) for name, task, goal, steps in cases()}
    Path(out).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1])

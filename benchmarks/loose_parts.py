"""The loose part on a carried component, in physics: stage-1 stacking up to the move of
O1,O2 from G1 to G5, planned with and without the friction limit, on the shipped workcell
and on a slippery variant (every block's friction replaced).

    python benchmarks/loose_parts.py [--friction 0.8 0.15]

Prints, per case: the transfer's duration, whether any finger touched O2, its slip on O1
(from the simulation's contact results and poses) and whether the goal was reached.
tests/execute/test_loose_parts.py asserts the same in CI.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.execute.test_loose_parts import _slippery, _stage1_move_steps  # noqa: E402


def run(layout, friction_limit: bool) -> str:
    from foon_drake.execute.config import load_sim_config as sim_config
    from foon_drake.execute.simulate import run_timed
    from foon_drake.motion.config import load_motion_config
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.reader import parse_timed
    from foon_drake.timed.writer import timed_document

    cfg = load_motion_config()
    cfg = replace(cfg, timing=replace(cfg.timing, carry_friction_limit=friction_limit))
    timed = plan_motions(
        "stacking", _stage1_move_steps(), layout, config=cfg, workers=2, progress=False
    )
    doc = timed_document(timed)
    move = doc["steps"][2]
    transfer = next(s for s in move["segments"] if s["label"] == "transfer")
    result, _ = run_timed(
        layout, parse_timed(doc, "move"), sim_config(), record=False, progress=False
    )
    (o2,) = result.carried
    touch = f"fingers touch ({o2.max_finger_force_n:.1f} N)" if o2.fingers_touch else "loose"
    goal = "goal reached" if result.goal_reached else f"NOT reached: {result.outcome.reason}"
    return (
        f"{move['arm']} arm, transfer {transfer['duration']:.3f} s; O2 {touch}, slip "
        f"{o2.slip_mm:.3f} mm{', fell' if o2.fell else ''}; {goal}"
    )


def main() -> None:
    from foon_drake.workcell.layout import load_layout

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--friction", type=float, nargs="+", default=[0.8, 0.15])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for mu in args.friction:
            layout = load_layout() if mu == 0.8 else load_layout(_slippery(Path(tmp), mu))
            for limit in (True, False):
                what = "with" if limit else "without"
                print(f"friction {mu}, {what} the friction limit: {run(layout, limit)}")


if __name__ == "__main__":
    main()

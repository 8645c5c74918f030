"""Taught trajectories from demonstrations: Cartesian via-points of the carried part become
candidates (IK at the grasp's orientation) like any other; TIMED.json says which won."""

from __future__ import annotations

import pytest

from foon_drake.errors import InputError
from foon_drake.motion.candidates.taught import parse_taught

CARTESIAN = """
taught:
  - name: over_g4
    cartesian: [[0.40, -0.12, 0.86], [0.40, -0.06, 0.86]]
    match: {action: pick_place, part: O1, to: G5}
    demonstration: {recording: stacking_1.csv, step: 1}
"""


def test_cartesian_paths_parse_and_bad_ones_name_the_key() -> None:
    (via,) = parse_taught(CARTESIAN, "t.yaml")
    assert via.cartesian and via.arm is None and via.q is None
    assert via.points == ((0.40, -0.12, 0.86), (0.40, -0.06, 0.86))
    assert via.applies("pick_place", "O1", "G5") and not via.applies("move", "O1", "G5")
    for bad, where in (
        (CARTESIAN.replace("[0.40, -0.06, 0.86]", "[0.40, -0.06]"), r"cartesian\[1\]"),
        (CARTESIAN.replace("0.86]]", "860]]"), r"cartesian\[1\]"),
        (CARTESIAN.replace("    cartesian", "    arm: r\n    cartesian"), "no 'arm'"),
    ):
        with pytest.raises(InputError, match=where):
            parse_taught(bad, "t.yaml")


@pytest.mark.slow
@pytest.mark.drake
def test_a_taught_path_is_a_candidate_and_timed_json_names_a_winner() -> None:
    from foon_drake.foon.model import Action, Motion
    from foon_drake.motion.candidates.steps import MotionStep
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import load_layout

    (via,) = parse_taught(CARTESIAN, "t.yaml")
    step = MotionStep(0, Motion(Action.PICK_PLACE, ("O1",), "stock", "G5"))
    timed = plan_motions("taught", [step], load_layout(), taught=[via], progress=False)
    assert timed.ok, timed.failure_line()
    doc = timed_document(timed)["steps"][0]
    built = [c for c in doc["candidates"] if c["lower_bound"] is not None]  # had IK
    with_via = [c for c in built if c["name"].endswith("via over_g4")]
    assert with_via, [c["name"] for c in doc["candidates"]]
    # a via rests at each point: its lower bound is above the direct transfer's
    direct = min(c["lower_bound"] for c in built if "via" not in c["name"])
    assert min(c["lower_bound"] for c in with_via) > direct
    assert doc["taught"] == ("over_g4" if doc["candidate"].endswith("via over_g4") else None)


@pytest.mark.slow
@pytest.mark.drake
def test_a_taught_path_wins_when_it_is_the_only_way() -> None:
    """Only taught candidates offered (the direct ones filtered out): the chosen one passes
    through the taught points and TIMED.json says so."""
    from foon_drake.foon.model import Action, Motion
    from foon_drake.motion.candidates.candidate import IkSolver
    from foon_drake.motion.candidates.primitives import step_candidates
    from foon_drake.motion.candidates.situation import SceneCache, WorldState
    from foon_drake.motion.candidates.steps import MotionStep
    from foon_drake.motion.choice.evaluate import CandidatePlanner, evaluate_candidates
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import load_layout

    (via,) = parse_taught(CARTESIAN, "t.yaml")
    layout, cfg = load_layout(), load_motion_config()
    cache = SceneCache(layout)
    state = WorldState.initial(layout, cache.get([]).scene.home_positions())
    step = MotionStep(0, Motion(Action.PICK_PLACE, ("O1",), "stock", "G5"))
    cands, _ = step_candidates(step, state, layout, IkSolver(layout, cache, cfg), cfg, [via])
    taught = [c for c in cands if c.name.endswith("via over_g4")][:3]
    assert taught
    results = evaluate_candidates(taught, CandidatePlanner(layout, cfg))
    best = min((r for r in results if r.valid), key=lambda r: r.duration)
    labels = [s.label for s in best.segments]
    assert "via over_g4 1/2" in labels and "via over_g4 2/2" in labels

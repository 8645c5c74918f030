"""The independent clearance check of a TIMED.json (foon_drake/execute/clearance.py), on the
first two steps of the stacking task as the motion level plans them (the session fixture
``timed_two_steps`` of tests/conftest.py, shared with the motion tests: nothing is planned
here), and on copies edited so that the arms meet or a block stands where an arm passes."""

from __future__ import annotations

import copy
import json
import re

import numpy as np
import pytest

from foon_drake.cli import main
from foon_drake.timed.reader import parse_timed
from foon_drake.workcell.model import arm_joint_names

pytestmark = [pytest.mark.drake, pytest.mark.slow]

# TIMED.json rounds joint positions to 1e-7 rad: with links under 1 m that moves a body by
# well under 1e-6 m, the tolerance on the measured minima.
ROUNDING = 1e-6
# The left arm's joints that mirror the right arm's across the robot's centre plane y = 0
# (URDF order 1, 2, 7, 3, 4, 5, 6): found by forward kinematics, the home poses agree.
MIRROR = np.array([-1, 1, -1, 1, -1, 1, -1])


@pytest.fixture(scope="module")
def doc(timed_two_steps) -> dict:
    _plan, timed, _rc = timed_two_steps
    return timed


def _check(layout, doc, name, **kwargs):
    from foon_drake.execute.clearance import check_clearance

    return check_clearance(layout, parse_timed(copy.deepcopy(doc), name), **kwargs)


def mirrored_left_arm(doc: dict) -> dict:
    """The left arm follows the right arm's joints mirrored (its fingers stay as they are):
    where the right arm carries O1 to G5, on the centre plane, the left arm comes too."""
    out = copy.deepcopy(doc)
    names = out["trajectory"]["joint_names"]
    right = [names.index(n) for n in arm_joint_names("r")]
    left = [names.index(n) for n in arm_joint_names("l")]
    q = np.array(out["trajectory"]["q"])
    q[:, left] = q[:, right] * MIRROR
    out["trajectory"]["q"] = q.round(7).tolist()
    return out


def test_planned_stacking_steps_are_clear(layout, doc):
    report = _check(layout, doc, "stacking_2_steps")
    assert report.ok, report.first_violation_line()
    assert report.samples == len(doc["trajectory"]["t"])
    check = layout.clearance.check
    for kind in ("arm-arm", "arm-environment", "self"):
        m = report.minima[kind]
        assert m.measured, kind
        assert m.distance >= check - ROUNDING, (kind, m)
    # Placing O2 on O1 and both on the bench are contacts by design, within the tolerance.
    contact = report.minima["contact"]
    assert contact.measured and contact.distance >= -report.contact_tolerance
    assert report.to_json()["ok"] is True


def test_arms_driven_into_each_other_are_flagged_when_they_meet(layout, doc):
    edited = mirrored_left_arm(doc)
    g = parse_timed(copy.deepcopy(doc), "orig").grasps[0]
    report = _check(layout, edited, "mirrored", window=(0.0, g.t_opened))
    assert not report.ok
    first = report.first_violation
    assert first.kind == "arm-arm"
    assert {first.body_a[-2:], first.body_b[-2:]} == {"_r", "_l"}  # one body of each arm
    # The arms meet while the right arm carries O1 to G5 (before its fingers open) ...
    assert g.t_closed < first.t < g.t_open, first
    # ... and really overlap there: the check is not fooled by a near miss.
    assert report.minima["arm-arm"].distance < -0.01
    # Before the meeting the same samples are clear: the flag is the edit's.
    before = _check(layout, edited, "mirrored", window=(0.0, first.t - 0.005))
    assert before.ok, before.first_violation_line()
    line = report.first_violation_line()
    assert f"t={first.t:.3f} s" in line and first.body_a in line and first.body_b in line


def test_block_left_standing_where_the_fingers_close_is_flagged(layout, doc):
    """The first grasp says it takes the O1 of slot 7 (the left arm's side): the replay
    lifts that one, so the O1 of slot 1, where the right arm's fingers close, stays."""
    edited = copy.deepcopy(doc)
    grasp = edited["steps"][0]["grasps"][0]
    assert grasp["from_slot"] == 1 and layout.slot(7).part == "O1"
    grasp["from_slot"] = 7
    g = parse_timed(copy.deepcopy(doc), "orig").grasps[0]
    report = _check(layout, edited, "slot7", window=(0.0, g.t_open))
    assert not report.ok
    first = report.first_violation
    assert first.kind == "arm-environment"
    assert {first.body_a, first.body_b} & {"gripper_r_finger_r", "gripper_r_finger_l"}
    assert "block_01_O1" in (first.body_a, first.body_b)
    assert g.t_close < first.t <= g.t_closed, first
    assert report.minima["arm-environment"].distance < 0  # the closed fingers are in it


def test_contact_with_the_bench_is_by_design_only_at_the_grasps_rest_poses(layout, doc):
    """Both grasps say they put their block in G4 while the arm puts O1 down in G5: O1
    meets the bench 80 mm from the place the file names (farther than the approach height),
    so that contact is not by design and must keep the clearance."""
    edited = copy.deepcopy(doc)
    for step in edited["steps"]:
        for grasp in step["grasps"]:
            assert grasp["to_cell"] == "G5"
            grasp["to_cell"] = "G4"
    g = parse_timed(copy.deepcopy(doc), "orig").grasps[0]
    report = _check(layout, edited, "g4", window=(0.0, g.t_open))
    first = report.first_violation
    assert first is not None and first.kind == "arm-environment"
    assert {first.body_a, first.body_b} == {"workbench", "block_01_O1"}
    assert g.t_open - 0.25 < first.t < g.t_open, first  # while O1 is put down
    # Lifting O1 from its slot, the same contact is by design (within the approach height).
    assert report.minima["contact"].measured
    assert report.minima["contact"].t < g.t_open - 0.25


def test_cli_exit_codes_and_json(doc, tmp_path, capsys):
    good = tmp_path / "timed.json"
    good.write_text(json.dumps(doc), encoding="utf-8")
    assert main(["clearance", str(good), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] and out["samples"] == len(doc["trajectory"]["t"])
    assert set(out["minima"]) == {"arm-arm", "arm-environment", "self", "contact"}
    bad = tmp_path / "mirrored.json"
    bad.write_text(json.dumps(mirrored_left_arm(doc)), encoding="utf-8")
    assert main(["clearance", str(bad)]) == 1
    captured = capsys.readouterr()
    (line,) = captured.err.strip().splitlines()
    assert re.match(r"foon-drake: clearance violated: t=\d+\.\d{3} s: \S+_[rl] / \S+_[rl] ", line)
    assert "arm-arm" in line and "VIOLATED" in captured.out

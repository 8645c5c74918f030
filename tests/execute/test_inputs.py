"""TIMED.json and simulation YAML validation: bad input is an InputError naming file and key."""

from __future__ import annotations

import copy
import json

import pytest

from foon_drake.errors import InputError
from foon_drake.execute.config import load_sim_config
from foon_drake.timed.reader import load_timed, parse_timed
from foon_drake.workcell.model import arm_joint_names, finger_joint_names

NAMES = [
    *arm_joint_names("r"),
    *arm_joint_names("l"),
    *finger_joint_names("r"),
    *finger_joint_names("l"),
]


def minimal() -> dict:
    return {
        "task": "t",
        "total_duration": 1.0,
        "initial_stock": {"1": "O1"},
        "steps": [
            {
                "action": "pick_place",
                "part": "O1",
                "from": "stock",
                "to": "G5",
                "arm": "right",
                "start_time": 0.0,
                "duration": 1.0,
                "grasps": [
                    {
                        "arm": "r",
                        "part": "O1",
                        "from_slot": 1,
                        "to_cell": "G5",
                        "to_level": 1,
                        "t_close": 0.2,
                        "t_open": 0.8,
                    }
                ],
            }
        ],
        "trajectory": {"joint_names": NAMES, "t": [0.0, 0.5, 1.0], "q": [[0.0] * 18] * 3},
    }


def test_minimal_document_parses():
    timed = parse_timed(minimal())
    assert timed.arm_q("r").shape == (3, 7)
    (g,) = timed.grasps
    assert (g.arm, g.part, g.from_slot, g.to_cell, g.to_level) == ("r", "O1", 1, "G5", 1)
    assert g.riders == ()
    assert timed.steps[0].label() == "step 1 (pick_place O1 stock->G5)"


def test_multi_part_grasp_lists_riders():
    doc = minimal()
    g = doc["steps"][0]["grasps"][0]
    del g["part"], g["from_slot"]
    g.update(parts=["O1", "O2"], from_cell="G1", level=1)
    (grasp,) = parse_timed(doc).grasps
    assert grasp.part == "O1" and grasp.riders == ("O2",) and grasp.from_cell == "G1"


@pytest.mark.parametrize(
    ("edit", "where"),
    [
        (lambda d: d.pop("trajectory"), "trajectory"),
        (lambda d: d.update(format="something-else"), "format"),
        (lambda d: d["trajectory"]["joint_names"].remove("yumi_joint_4_l"), "joint_names"),
        (lambda d: d["trajectory"]["q"].pop(), "trajectory.q"),
        (lambda d: d["trajectory"].update(t=[0.0, 0.0, 1.0]), "trajectory.t"),
        (lambda d: d["steps"][0]["grasps"][0].update(arm="x"), "grasps[0].arm"),
        (lambda d: d["steps"][0]["grasps"][0].update(t_open=0.1), "grasps[0]"),
        (lambda d: d["steps"][0]["grasps"][0].update(to_level=4), "to_level"),
        (lambda d: d["steps"][0]["grasps"][0].pop("from_slot"), "grasps[0]"),
        (lambda d: d["steps"][0].update(start_time="soon"), "start_time"),
    ],
)
def test_bad_timed_is_input_error(edit, where):
    doc = copy.deepcopy(minimal())
    edit(doc)
    with pytest.raises(InputError) as exc:
        parse_timed(doc, "x.json")
    assert "x.json" in str(exc.value) and where in str(exc.value)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_timed(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{\n  'no': json", encoding="utf-8")
    with pytest.raises(InputError, match="malformed JSON"):
        load_timed(bad)


def test_default_config_loads_and_bad_config_is_named(tmp_path):
    from foon_drake.execute.config import SimConfig

    cfg = load_sim_config()
    assert cfg == SimConfig()  # one source: the shipped file states the defaults
    assert 0 < cfg.time_step <= 0.002 and cfg.discrete_contact_approximation == "lagged"
    assert cfg.position_tolerance == pytest.approx(0.005)
    text = tmp_path / "s.yaml"
    raw = load_sim_config.__globals__["default_config_path"]().read_text(encoding="utf-8")
    text.write_text(raw.replace("finger_kp: 2000.0", "finger_kp: lots"), encoding="utf-8")
    with pytest.raises(InputError, match=r"control\.finger_kp"):
        load_sim_config(text)
    text.write_text(raw.replace("relaxation_time:", "relaxation_tme:"), encoding="utf-8")
    with pytest.raises(InputError, match="unknown key"):
        load_sim_config(text)


def test_cli_bad_input_exits_2(tmp_path):
    from foon_drake.cli import main

    path = tmp_path / "t.json"
    doc = minimal()
    doc["trajectory"]["q"] = [[0.0] * 17] * 3
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert main(["simulate", str(path), "-o", str(tmp_path / "o"), "--no-progress"]) == 2


def test_a_task_plan_instead_of_a_timed_plan_says_so():
    plan = {"task": "stacking", "goal": {"G5": ["O1"]}, "plan": {"steps": []}}
    with pytest.raises(InputError, match=r"not a TIMED\.json: run 'foon-drake motion"):
        parse_timed(plan, "plan.json")

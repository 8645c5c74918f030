"""The TIMED.json module on its own: what the writer writes the reader reads back, typed."""

from __future__ import annotations

import json

import pytest

from foon_drake.errors import InputError
from foon_drake.foon.model import Action
from foon_drake.timed.reader import parse_timed
from foon_drake.timed.results import FORMAT
from foon_drake.timed.writer import timed_document
from foon_drake.workcell.model import Arm

pytestmark = [pytest.mark.drake, pytest.mark.slow]  # the reference plans


def test_written_plans_read_back_with_motions_grasps_and_goal(reference_plans) -> None:
    plan = reference_plans["component_move"]
    doc = json.loads(json.dumps(timed_document(plan)))
    assert doc["format"] == FORMAT and doc["goal"] is None
    read = parse_timed(doc, "component_move.json")
    assert [s.motion for s in read.steps] == [s.step.motion for s in plan.steps]
    assert [s.arms for s in read.steps] == [(Arm.RIGHT,)] * 3
    move = read.steps[2]
    assert move.action is Action.MOVE and move.part == "O1,O2"
    (grasp,) = move.grasps
    assert grasp.parts == ("O1", "O2") and grasp.riders == ("O2",)
    assert (grasp.from_cell, grasp.from_level, grasp.to_cell) == ("G1", 1, "G5")
    assert grasp.t_close < grasp.t_closed < grasp.t_open < grasp.t_opened
    assert read.total_duration == pytest.approx(plan.total_duration, abs=1e-4)
    for step, written in zip(plan.steps, doc["steps"], strict=True):
        assert written["search"] == step.search()
        assert written["search"]["planned"] >= 1 and written["taught"] is None
    stacking = parse_timed(timed_document(reference_plans["stacking"]), "stacking.json")
    assert stacking.goal.as_dict() == {"G5": ("O1", "O2", "O3")}


def test_the_reader_names_the_key_of_a_bad_grasp(reference_plans) -> None:
    doc = json.loads(json.dumps(timed_document(reference_plans["stacking"])))
    doc["steps"][1]["grasps"][0]["arm"] = "middle"
    with pytest.raises(InputError, match=r"steps\[1\]\.grasps\[0\]\.arm"):
        parse_timed(doc, "bad.json")

"""Hand-made retrieval cases: repeated units, diagnostics, limits, the plan CLI."""

from __future__ import annotations

import json

import pytest

from foon_drake.cli import main
from foon_drake.errors import SearchLimitError
from foon_drake.foon.demo import demonstration_from_yaml, subgraph
from foon_drake.foon.graph import merge
from foon_drake.foon.model import AssemblyState
from foon_drake.foon.retrieval import retrieve_exact, retrieve_paper
from foon_drake.foon.synthetic import synthetic_foon

from .conftest import PLANS

REPEATED = """task: repeat
goal: {G8: [O3], G6: [O3, O1]}
steps:
  - {action: pick_place, part: O3, to: G6}
  - {action: move, from: G6, to: G8}
  - {action: pick_place, part: O3, to: G6}
  - {action: pick_place, part: O1, to: G6}
"""


def test_a_unit_executed_twice_counts_twice(weights):
    """One "O3 from stock to G6" unit feeds two consumers: the paper's product over distinct
    units (3) looks better than what a robot must execute (4 executions)."""
    foon = subgraph(demonstration_from_yaml(REPEATED))
    goal = AssemblyState.from_mapping({"G8": ["O3"], "G6": ["O3", "O1"]})
    exact = retrieve_exact(foon, goal, weights)
    assert len(exact.plan) == 4 and exact.plan.distinct_units == 3
    assert exact.plan.units[0] == exact.plan.units[2]
    w = [weights.of(u).weight for u in exact.plan.units]
    assert exact.plan.integrated_weight == pytest.approx(w[0] * w[1] * w[2] * w[3])
    paper = retrieve_paper(foon, goal, weights)
    assert paper.plan is None and paper.best_tree_executable is False
    assert paper.trees_enumerated == 1


def test_paper_method_limit_stops_with_a_clear_message(weights):
    foon, goals = synthetic_foon(3, demos=400, goals=4)
    with pytest.raises(SearchLimitError, match="more than 10 task trees"):
        for goal in goals:
            retrieve_paper(foon, goal, weights, max_trees=10)


def test_unreachable_goal_names_what_nothing_produces(weights, stage_foons):
    goal = AssemblyState.from_mapping({"G2": ["O4", "O5"]})
    result = retrieve_exact(stage_foons[3], goal, weights)
    assert result.plan is None and "O4,O5@G2" in result.reason


def test_plan_cli_json_schema(capsys):
    code = main(
        [
            "plan",
            str(PLANS / "tasks" / "stacking.yaml"),
            "--demos",
            *[
                str(PLANS / "demos" / f"{n}.yaml")
                for n in ("stacking_1", "stacking_2", "stacking_3", "shape_1")
            ],
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["task"] == "stacking" and data["goal"] == {"G5": ["O1", "O2", "O3"]}
    assert data["foon"]["functional_units"] == 16 and data["method"] == "exact"
    assert data["trees_enumerated"] is None and "seconds" not in data  # no wall times
    plan = data["plan"]
    assert plan["functional_units"] == 3
    assert plan["integrated_weight"] == pytest.approx(0.625, abs=1e-3)
    first = plan["steps"][0]
    assert first["action"] == "pick_place" and first["part"] == "O1"
    assert first["from"] == "stock" and first["to"] == "G5"
    assert first["inputs"] == ["O1@stock"] and first["outputs"] == ["O1@G5"]
    assert "shape_1#3" in first["sources"] and first["weight_source"]


def test_plan_cli_paper_method_and_move_keys(capsys):
    code = main(
        [
            "plan",
            str(PLANS / "tasks" / "stacking.yaml"),
            "--demos",
            str(PLANS / "demos" / "stacking_1.yaml"),
            "--method",
            "paper",
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["method"] == "paper" and data["trees_enumerated"] == 1
    move = data["plan"]["steps"][2]
    assert move == {**move, "action": "move", "from": "G1", "to": "G5", "parts": ["O1", "O2"]}


def test_plan_cli_no_plan_is_exit_1(capsys):
    code = main(
        [
            "plan",
            str(PLANS / "tasks" / "shape.yaml"),
            "--demos",
            str(PLANS / "demos" / "stacking_1.yaml"),
            "--json",
        ]
    )
    captured = capsys.readouterr()
    assert code == 1
    assert json.loads(captured.out)["plan"] is None
    assert "O3@G1" in captured.err and len(captured.err.strip().splitlines()) == 1


def test_learn_json_counts(capsys, tmp_path):
    out = tmp_path / "u.json"
    code = main(
        [
            "learn",
            *[str(PLANS / "demos" / f"stacking_{i}.yaml") for i in (1, 2, 3)],
            str(PLANS / "demos" / "shape_1.yaml"),
            "--json",
            "-o",
            str(out),
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["object_state_nodes"], data["motion_nodes"], data["functional_units"]) == (
        16,
        16,
        16,
    )
    assert isinstance(data["assembly_state_nodes"], int)
    # the written FOON plans the same as the demonstrations
    assert main(["plan", str(PLANS / "tasks" / "stacking.yaml"), "--foon", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plan"]["functional_units"] == 3


def test_merging_two_stage_foons_is_the_next_stage(stage_foons):
    assert merge(stage_foons[1], stage_foons[2]) == stage_foons[2]

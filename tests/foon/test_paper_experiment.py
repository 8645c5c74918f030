"""The paper's experiment at the task level: Table I counts and the weights of Tables I-III."""

from __future__ import annotations

import json

import pytest

from foon_drake.cli import main
from foon_drake.foon.experiment import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE3,
    run_reproduction,
    weight_differences,
)
from foon_drake.foon.model import ManipulationKind
from foon_drake.foon.retrieval import retrieve

from .conftest import PLANS


@pytest.fixture(scope="module")
def reproduction(weights):
    return run_reproduction(PLANS, weights)


@pytest.mark.parametrize(
    ("stage", "counts"), [(1, (13, 12, 12)), (2, (16, 16, 16)), (3, (19, 23, 23))]
)
def test_table1_counts(stage_foons, stage, counts):
    c = stage_foons[stage].counts()
    assert (c["object_state_nodes"], c["motion_nodes"], c["functional_units"]) == counts
    if stage < 3:  # stage 3 differs from the paper's 18/24/24: see README
        assert counts == PAPER_TABLE1[stage]["counts"]


def test_every_process_weight_within_paper_rounding(reproduction):
    worst = weight_differences(reproduction)
    assert worst["processes"] <= 0.001
    # The paper's Table III average efficiency (0.280) is not the mean of its own column
    # (0.690, 0.081, 0.061 -> 0.277); everything else in the averages matches.
    assert worst["averages"] == pytest.approx(0.0025, abs=3e-4)


def test_unit_counts_of_every_process(reproduction):
    table1 = reproduction.table1()
    for row in table1:
        for task in ("stacking", "shape"):
            paper = PAPER_TABLE1[row["stage"]][task]
            ours = row[task]
            assert (ours is None) == (paper is None)
            if ours is not None:
                assert ours["functional_units"] == paper[0]
    for table, paper in (
        (reproduction.table2(), PAPER_TABLE2),
        (reproduction.table3(), PAPER_TABLE3),
    ):
        assert [d["functional_units"] for d in table["demos"]] == [p[0] for p in paper["demos"]]
        assert table["optimized"]["functional_units"] == paper["optimized"][0]


def test_optimal_plans_are_the_papers(stage_foons, goals, weights):
    stacking = retrieve(stage_foons[3], goals["stacking"], weights).plan
    assert [u.motion.label for u in stacking.units] == [
        "pick_place O1 stock->G5",
        "pick_place O2 stock->G5 onto O1",
        "pick_place O3 stock->G5 onto O1,O2",
    ]
    shape = retrieve(stage_foons[3], goals["shape"], weights).plan
    assert len(shape) == 4
    assert all(u.motion.kind is ManipulationKind.SINGLE_ARM_SINGLE_PART for u in shape.units)
    # stage 1 repeats the first demonstration
    stage1 = retrieve(stage_foons[1], goals["stacking"], weights).plan
    assert [u.motion.label for u in stage1.units][2] == "move O1,O2 G1->G5"


def test_stage1_shape_has_no_plan_and_says_why(stage_foons, goals, weights):
    for method in ("exact", "paper"):
        result = retrieve(stage_foons[1], goals["shape"], weights, method)
        assert result.plan is None
        assert "O3@G1" in result.reason and "O3@G7" in result.reason


@pytest.mark.parametrize("stage", [1, 2, 3])
@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_exact_equals_paper_method_on_the_experiment(stage_foons, goals, weights, stage, task):
    exact = retrieve(stage_foons[stage], goals[task], weights, "exact")
    paper = retrieve(stage_foons[stage], goals[task], weights, "paper")
    assert (exact.plan is None) == (paper.plan is None)
    if exact.plan is not None:
        assert exact.plan.integrated_weight == pytest.approx(paper.plan.integrated_weight)
        assert exact.plan.units == paper.plan.units
        assert paper.best_tree_executable is True
        assert paper.trees_enumerated >= 1


def test_reproduce_cli_json(capsys):
    assert main(["reproduce", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["stage"] for r in data["table1"]] == [1, 2, 3]
    assert data["table1"][0]["shape"] is None
    assert data["table1"][1]["stacking"]["integrated_weight"] == pytest.approx(0.625, abs=1e-3)
    assert len(data["table2"]["demos"]) == 3 and len(data["table3"]["demos"]) == 3
    assert data["table2"]["optimized"]["integrated_weight"] == pytest.approx(0.595, abs=1e-3)
    for key in ("object_state_nodes", "motion_nodes", "functional_units"):
        assert isinstance(data["table1"][2][key], int)


def test_reproduce_cli_text_is_side_by_side(capsys):
    assert main(["reproduce"]) == 0
    out = capsys.readouterr().out
    assert "Table I" in out and "Table II" in out and "Table III" in out
    assert "0.625 (0.625" in out and "19 (18, +1 !)" in out


def test_reproduce_writes_tables_and_figures(tmp_path, capsys):
    assert main(["reproduce", "-o", str(tmp_path)]) == 0
    capsys.readouterr()
    names = {p.name for p in tmp_path.iterdir()}
    assert {
        "tables.txt",
        "reproduce.json",
        "fig11_optimal_stacking.svg",
        "fig13_optimal_shape.svg",
        "fig9_stage1_universal_foon.svg",
    } <= names
    fig11 = (tmp_path / "fig11_optimal_stacking.svg").read_text()
    assert "<svg" in fig11 and "O3O2O1" in fig11  # the goal component is labelled
    data = json.loads((tmp_path / "reproduce.json").read_text())
    assert data["table3"]["optimized"]["functional_units"] == 3

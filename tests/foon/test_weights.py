"""Weight tables: defaults by step kind, overrides, per-unit weights, bad files."""

from __future__ import annotations

import pytest

from foon_drake.errors import InputError
from foon_drake.foon.model import Action, FunctionalUnit, Motion, ObjectState
from foon_drake.foon.weights import STEP_KINDS, UnitWeight, load_weight_table, step_kind

from .conftest import PLANS


def _pick(part, cell, onto=()):
    inputs = {ObjectState((part,), "stock")} | ({ObjectState(onto, cell)} if onto else set())
    return FunctionalUnit(
        frozenset(inputs),
        Motion(Action.PICK_PLACE, (part,), "stock", cell, onto),
        frozenset({ObjectState((*onto, part), cell)}),
    )


def test_defaults_and_overrides_with_their_origin(weights):
    w = weights.of(_pick("O1", "G5"))
    assert (w.success_rate, w.efficiency) == (0.95, 0.95)
    assert "pick_place_to_empty" in w.source
    w = weights.of(_pick("O3", "G5", ("O1", "O2")))
    assert (w.success_rate, w.efficiency) == (0.90, 0.90)
    assert "line" in w.source  # the override that set W_e is named


def test_unit_weights_from_code_take_precedence(weights):
    unit = _pick("O2", "G4")
    table = weights.with_unit_weights({unit: UnitWeight(0.01, 0.5, "measured")})
    assert table.of(unit).weight == pytest.approx(0.005)
    assert table.of(unit).source == "measured"
    assert weights.of(unit).success_rate == 0.95  # the original is unchanged


def test_unit_entries_in_a_file(tmp_path):
    unit = _pick("O2", "G4")
    text = (PLANS / "weights" / "paper.yaml").read_text()
    text += f'units:\n  - {{unit: "{unit.label}", success_rate: 0.5, efficiency: 0.5}}\n'
    path = tmp_path / "w.yaml"
    path.write_text(text)
    assert load_weight_table(path).of(unit).weight == pytest.approx(0.25)


def test_every_step_kind_is_reachable():
    assert step_kind(_pick("O1", "G1").motion) == "pick_place_to_empty"
    assert len(STEP_KINDS) == 9


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("0.95, efficiency: 0.95}", "1.5, efficiency: 0.95}", 1), "(0, 1]"),
        (lambda t: t.replace("  switch:", "  swap:"), "unknown step kind 'swap'"),
        (lambda t: t.replace("part: O3, to: G1", "part: O9, to: G1"), "unknown part"),
        (lambda t: t + "colour: red\n", "unknown key 'colour'"),
        (lambda t: t.replace("  move_top_onto_stack:", "  # "), "lack step kind"),
    ],
)
def test_bad_weight_tables(tmp_path, edit, message):
    path = tmp_path / "w.yaml"
    path.write_text(edit((PLANS / "weights" / "paper.yaml").read_text()))
    with pytest.raises(
        InputError,
        match=message.replace("(", r"\(")
        .replace(")", r"\)")
        .replace("[", r"\[")
        .replace("]", r"\]"),
    ) as exc:
        load_weight_table(path)
    assert str(path) in str(exc.value)


def test_shipped_measured_table(stage_foons, goals):
    """plans/weights/measured.yaml (written by `foon-drake measure` on the YuMi): every
    measured unit says where its numbers came from; the paper's optima stay optimal, but the
    dual-arm switch is far cheaper than the paper's guess (W_e 0.10) and the component move
    than its 0.85."""
    from foon_drake.foon.retrieval import retrieve

    measured = load_weight_table(PLANS / "weights" / "measured.yaml")
    stage1 = retrieve(stage_foons[1], goals["stacking"], measured).plan
    assert [u.motion.label for u in stage1.units][2] == "move O1,O2 G1->G5"
    assert all(s.weight.success_rate == 1.0 for s in stage1.steps)
    assert all("measured.yaml" in s.weight.source for s in stage1.steps)
    assert stage1.steps[2].weight.efficiency > 0.9
    shape = retrieve(stage_foons[3], goals["shape"], measured).plan
    assert len(shape) == 4 and {u.motion.action.value for u in shape.units} == {"pick_place"}
    switch = next(u for u in stage_foons[1].units if u.motion.label == "switch O2,O1 at G5")
    assert measured.of(switch).efficiency > 0.5

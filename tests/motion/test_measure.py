"""Measured weights: plan units alone, write a complete weight table, use it for retrieval."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.drake, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def test_measured_table_loads_and_penalises_the_unexecutable(big_block_layout_path) -> None:
    from foon_drake.foon.graph import Foon
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.weights import parse_weight_table
    from foon_drake.measure.units import measure_units, weight_table_yaml, weights_from_measurements
    from foon_drake.workcell.layout import load_layout

    foon = load_and_merge([REPO / "plans" / "demos" / "stacking_1.yaml"])
    wanted = {"pick_place O1 stock->G1", "move O1,O2 G1->G5"}
    units = [u for u in foon.units if u.motion.label in wanted]
    assert len(units) == 2
    ms = measure_units(Foon.from_units(units), load_layout(big_block_layout_path))
    by_label = {m.unit.motion.label: m for m in ms}
    assert by_label["pick_place O1 stock->G1"].ok
    assert not by_label["move O1,O2 G1->G5"].ok
    assert by_label["move O1,O2 G1->G5"].reason.startswith("unreachable")
    t_ref, weights = weights_from_measurements(ms)
    assert t_ref == pytest.approx(by_label["pick_place O1 stock->G1"].duration)
    base = yaml.safe_load((REPO / "plans" / "weights" / "paper.yaml").read_text())
    doc = yaml.safe_load(yaml.safe_dump(weight_table_yaml(base, ms, t_ref, weights)))
    table = parse_weight_table(doc, "measured.yaml")
    pick = next(u for u in units if u.motion.label == "pick_place O1 stock->G1")
    move = next(u for u in units if u.motion.label == "move O1,O2 G1->G5")
    assert table.of(pick).success_rate == 1.0
    assert table.of(pick).efficiency == pytest.approx(0.95, abs=1e-4)  # exp mapping at T_ref
    assert table.of(move).success_rate == 0.01
    # the exp mapping: the product of W_e is exp(-total time / tau)
    tau = t_ref / math.log(1 / 0.95)
    _, w2 = weights_from_measurements(ms, "exp")
    assert w2[pick.label][1] == pytest.approx(math.exp(-t_ref / tau))

"""plans/workcell.yaml and its validation (no Drake)."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pytest
import yaml

from foon_drake.errors import InputError
from foon_drake.workcell.layout import DEFAULT_LAYOUT, MAX_BLOCK_WIDTH, load_layout


def test_default_layout_matches_the_paper(layout):
    assert len(layout.stock) == 12
    counts = Counter(s.part for s in layout.stock)
    assert set(counts) == {"O1", "O2", "O3", "O4", "O5"}
    assert counts["O3"] >= 2 and counts["O1"] >= 1 and counts["O2"] >= 1  # shape task
    assert [c.name for c in layout.grid.cells] == [f"G{i}" for i in range(1, 10)]
    for part in layout.part_types.values():
        assert max(part.size[:2]) <= MAX_BLOCK_WIDTH


def test_grid_numbering(layout):
    g = {c.name: c for c in layout.grid.cells}
    assert g["G5"].xy == layout.grid.centre_xy and g["G5"].xy[1] == 0.0
    for name in ("G2", "G5", "G8"):
        assert g[name].xy[1] == pytest.approx(0.0)
    # Row 1 (G1..G3) is the one nearest the robot; G1 on the robot's right (-y).
    assert g["G1"].xy[0] < g["G4"].xy[0] < g["G7"].xy[0]
    assert g["G1"].xy[1] < g["G2"].xy[1] < g["G3"].xy[1]
    assert g["G1"].row == 1 and g["G9"].row == 3 and g["G3"].col == 3
    assert math.isclose(g["G6"].xy[1] - g["G5"].xy[1], layout.grid.pitch)


def test_each_side_holds_the_task_parts(layout):
    for arm in ("r", "l"):
        counts = Counter(s.part for s in layout.stock if s.arm == arm)
        assert counts["O1"] >= 1 and counts["O2"] >= 1 and counts["O3"] >= 2
        for s in layout.stock:
            if s.arm == arm:
                assert (s.xy[1] < 0) == (arm == "r")


def test_level_height(layout):
    assert layout.level_height(1, []) == 0.0
    h = layout.part_type("O1").size[2]
    assert layout.level_height(3, ["O1", "O2"]) == pytest.approx(2 * h)
    with pytest.raises(ValueError):
        layout.level_height(4, ["O1"] * 3)


# --------------------------------------------------------------------------------------------
# Bad files: each fails with a one-line InputError naming the file and the key.


def _tree() -> dict:
    return yaml.safe_load(DEFAULT_LAYOUT.read_text())


def _write(tmp_path: Path, tree_or_text) -> Path:
    path = tmp_path / "workcell.yaml"
    text = tree_or_text if isinstance(tree_or_text, str) else yaml.safe_dump(tree_or_text)
    path.write_text(text)
    return path


def _fails(path: Path, key: str, words: str) -> InputError:
    with pytest.raises(InputError) as info:
        load_layout(path)
    err = info.value
    text = str(err)
    assert "\n" not in text
    assert err.source == str(path) and str(path) in text
    assert err.location == key and key in text
    assert words in err.message
    return err


def test_unknown_part_type(tmp_path):
    tree = _tree()
    tree["stock"][3]["part"] = "O9"
    _fails(_write(tmp_path, tree), "stock[3].part", "unknown part type 'O9'")


def test_slot_outside_the_bench(tmp_path):
    tree = _tree()
    tree["stock"][5]["xy"] = [0.40, -0.59]
    _fails(_write(tmp_path, tree), "stock[5].xy", "outside the bench")


def test_overlapping_slots(tmp_path):
    tree = _tree()
    tree["stock"][1]["xy"] = [0.35, -0.21]  # 20 mm from slot 1: 36 mm blocks overlap
    _fails(_write(tmp_path, tree), "stock[1].xy", "overlaps slot 1")


def test_slot_on_the_grid(tmp_path):
    tree = _tree()
    tree["stock"][0]["xy"] = [0.40, -0.10]
    _fails(_write(tmp_path, tree), "stock[0].xy", "overlaps the assembly grid")


def test_block_too_wide_for_the_gripper(tmp_path):
    tree = _tree()
    tree["part_types"]["O4"]["size"] = [0.045, 0.045, 0.036]
    _fails(_write(tmp_path, tree), "part_types.O4.size", "too wide for the gripper")


@pytest.mark.parametrize(
    ("path", "key"),
    [
        (("grid", "pitch"), "grid.pitch"),
        (("workbench", "top_height"), "workbench.top_height"),
        (("part_types", "O2", "mass"), "part_types.O2.mass"),
        (("robot", "home_deg", "l"), "robot.home_deg.l"),
        (("grasp",), "grasp"),
    ],
)
def test_missing_keys(tmp_path, path, key):
    tree = _tree()
    node = tree
    for name in path[:-1]:
        node = node[name]
    del node[path[-1]]
    _fails(_write(tmp_path, tree), key, "missing key")


def test_missing_key_in_a_slot(tmp_path):
    tree = _tree()
    del tree["stock"][7]["xy"]
    _fails(_write(tmp_path, tree), "stock[7].xy", "missing key")


def test_unknown_key(tmp_path):
    tree = _tree()
    tree["grid"]["pich"] = 0.08
    _fails(_write(tmp_path, tree), "grid.pich", "unknown key")


def test_wrong_type(tmp_path):
    tree = _tree()
    tree["workbench"]["size"] = [1.0, "wide", 0.04]
    _fails(_write(tmp_path, tree), "workbench.size[1]", "expected a number")


def test_malformed_yaml(tmp_path):
    text = DEFAULT_LAYOUT.read_text().replace("pitch: 0.08", "pitch: [0.08")
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_layout(path)
    assert "malformed YAML" in str(info.value) and str(path) in str(info.value)
    assert info.value.location is not None and info.value.location.startswith("line ")
    assert "\n" not in str(info.value)


def test_not_a_mapping(tmp_path):
    _fails(_write(tmp_path, "- just\n- a list\n"), "top level", "expected a mapping")


def test_missing_file(tmp_path):
    with pytest.raises(InputError) as info:
        load_layout(tmp_path / "nope.yaml")
    assert "nope.yaml" in str(info.value)


def test_cli_reports_a_bad_file_in_one_line(tmp_path, capsys):
    from foon_drake.cli import main

    tree = _tree()
    tree["stock"][0]["part"] = "O7"
    path = _write(tmp_path, tree)
    assert main(["workcell", "--layout", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "stock[0].part" in err and str(path) in err


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (lambda t: t["stock"][4].update(slot=2), "stock[4].slot", "slot 2 defined twice"),
        (lambda t: t["stock"][2].update(arm="x"), "stock[2].arm", "expected one of 'r', 'l'"),
        (lambda t: t["grid"]["line_colour"].__setitem__(1, 1.5), "grid.line_colour[1]", "[0, 1]"),
        (
            lambda t: t["robot"].update(home_finger_opening=0.03),
            "robot.home_finger_opening",
            "0.025",
        ),
        (lambda t: t["robot"].update(model="file:///x.urdf"), "robot.model", "foon_drake_yumi"),
        (lambda t: t["grasp"].update(yaws_deg=[]), "grasp.yaws_deg", "non-empty list"),
        (lambda t: t.update(units="imperial"), "units", "expected one of 'SI'"),
        (
            lambda t: t["part_types"]["O1"].update(pips=10),
            "part_types.O1.pips",
            "must be in [0, 9]",
        ),
    ],
)
def test_rules_of_the_schema(tmp_path, edit, key, words):
    tree = _tree()
    edit(tree)
    _fails(_write(tmp_path, tree), key, words)

"""The JSON FOON format at scale: version 1 still read, lazily built observations, fast unit
consistency check equal to the reference, corrupt large files rejected in one line."""

from __future__ import annotations

import gc
import json
import pickle
import random
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from foon_drake.cli import main
from foon_drake.errors import InputError
from foon_drake.foon import jsonformat, jsonwriter
from foon_drake.foon.demo import subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.io import load_and_merge, load_foon
from foon_drake.foon.model import (
    CELLS,
    PARTS,
    STOCK,
    Action,
    FunctionalUnit,
    Motion,
    ObjectState,
    make_motion,
    make_unit,
)
from foon_drake.foon.synthetic import random_walk_demonstration
from foon_drake.foon.world import is_consistent, rebuild_unit

from .conftest import PLANS
from .strategies import foons

DATA = Path(__file__).parent / "data"


def test_version_1_file_still_loads():
    """A file written before version 2 (the six demonstrations, format version 1)."""
    old = load_foon(DATA / "universal_v1.json")
    assert old == load_and_merge(sorted((PLANS / "demos").glob("*.yaml")))
    again = jsonformat.loads(jsonwriter.dumps(old))
    assert again == old and again.units == old.units


def test_written_files_are_version_2_one_unit_per_line(stage_foons):
    text = jsonwriter.dumps(stage_foons[3])
    data = json.loads(text)
    assert data["version"] == jsonformat.FORMAT_VERSION == 2
    unit_lines = [line for line in text.splitlines() if line.startswith('{"motion"')]
    assert len(unit_lines) == len(stage_foons[3])
    assert data["units"][0]["observations"][0] == ["stacking_1", 1, "", "G1:O1"]


@settings(max_examples=80, deadline=None)
@given(foons(max_demos=5))
def test_loaded_observations_are_built_on_use_and_merge_passes_them_on(foon):
    loaded = jsonformat.loads(jsonwriter.dumps(foon))
    assert not any(isinstance(s, frozenset) for s in loaded._units.values())
    merged = merge(loaded, foon)
    assert merged == foon == loaded
    assert [loaded.observations(u) for u in loaded.units] == [
        foon.observations(u) for u in foon.units
    ]


# -- the fast path of the reader -----------------------------------------------------------


@pytest.fixture
def foon(stage_foons):
    return stage_foons[3]


def _general(text: str):
    return Foon._stored(jsonformat._general_units(text, jsonformat._Reader("<test>")))


@settings(max_examples=80, deadline=None)
@given(foons(max_demos=5))
def test_the_fast_path_reads_written_files_as_the_general_path_does(foon):
    text = jsonwriter.dumps(foon)
    fast = jsonformat._fast_units(text, jsonformat._Reader("<test>"))
    assert fast is not None or len(foon) == 0  # the writer's own layout takes the fast path
    loaded = jsonformat.loads(text)
    assert loaded == _general(text) == foon
    assert loaded.units == foon.units  # the file's order
    assert loaded.counts() == foon.counts()


def test_other_layouts_of_version_2_take_the_general_path(foon):
    text = jsonwriter.dumps(foon)
    indented = json.dumps(jsonwriter.foon_to_json(foon), indent=2)
    shuffled = text.replace('"inputs": ', '"inputs" : ', 1)
    reordered = json.dumps(
        {"version": 2, "format": "foon-drake", "units": json.loads(text)["units"]}
    )
    for other in (indented, shuffled, reordered):
        assert jsonformat._fast_units(other, jsonformat._Reader("<test>")) is None
        assert jsonformat.loads(other) == foon


def test_a_newline_in_a_units_head_takes_the_general_path_and_is_refused(foon):
    """A line's head is read on its line: a raw newline inside a string is bad JSON."""
    text = jsonwriter.dumps(foon).replace('"kind": "single-arm-', '"kind": "single-arm-\n', 1)
    assert jsonformat._fast_units(text, jsonformat._Reader("<test>")) is None
    with pytest.raises(InputError, match="malformed JSON"):
        jsonformat.loads(text)


def test_a_unit_listed_twice_is_merged_by_the_general_path(foon):
    lines = jsonwriter.dumps(foon).split("\n")
    first = next(i for i, line in enumerate(lines) if line.startswith('{"motion"'))
    twice = "\n".join([*lines[: first + 1], lines[first].rstrip(",") + ",", *lines[first + 1 :]])
    assert jsonformat._fast_units(twice, jsonformat._Reader("<test>")) is None
    assert jsonformat.loads(twice) == foon


def test_broken_observation_json_is_reported_when_used(tmp_path, capsys, large_text):
    lines = large_text.split("\n")
    at = [i for i, line in enumerate(lines) if line.startswith('{"motion"')][776]
    lines[at] = lines[at].replace('"observations": [[', '"observations": [[[', 1)  # unit 777
    path = tmp_path / "big.json"
    path.write_text("\n".join(lines))
    foon = load_foon(path)  # the units are fine; their observations are read when used
    with pytest.raises(InputError, match="malformed JSON") as exc:
        foon.counts()
    assert exc.value.location == "unit 777" and exc.value.source == str(path)
    assert main(["convert", str(path), str(tmp_path / "out.txt")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "unit 777" in err
    assert not (tmp_path / "out.txt").exists()


def test_text_after_the_units_takes_the_general_path_and_is_refused(foon, tmp_path):
    text = jsonwriter.dumps(foon)
    for bad in (text[:-3] + "\nxyz\n]}\n", text + "{}", text.replace("\n]}", "\n}", 1)):
        assert jsonformat._fast_units(bad, jsonformat._Reader("<test>")) is None
        with pytest.raises(InputError, match="malformed JSON"):
            jsonformat.loads(bad)


# -- the fast consistency check --------------------------------------------------------------

_nodes = st.builds(
    ObjectState,
    st.lists(st.sampled_from(PARTS[:3]), min_size=1, max_size=3).map(tuple),
    st.sampled_from((STOCK, *CELLS[:3])),
)


@st.composite
def corrupted_units(draw) -> FunctionalUnit:
    """Units of random demonstrations, some with a field replaced at random."""
    foon = draw(foons(max_demos=2))
    unit = draw(st.sampled_from(foon.units))
    m = unit.motion
    edit = draw(st.sampled_from(("none", "inputs", "outputs", "action", "parts", "to", "onto")))
    if edit == "inputs":
        return replace(unit, inputs=frozenset(draw(st.lists(_nodes, max_size=3))))
    if edit == "outputs":
        return replace(unit, outputs=frozenset(draw(st.lists(_nodes, max_size=3))))
    parts = st.lists(st.sampled_from(PARTS[:3]), max_size=3).map(tuple)
    if edit == "action":
        m = replace(m, action=draw(st.sampled_from(list(Action))))
    elif edit == "parts":
        m = replace(m, parts=draw(parts))
    elif edit == "to":
        m = replace(m, target=draw(st.sampled_from((STOCK, *CELLS[:3]))))
    elif edit == "onto":
        m = replace(m, onto=draw(parts))
    return replace(unit, motion=m)


@settings(max_examples=400, deadline=None)
@given(corrupted_units())
def test_fast_consistency_check_equals_rebuilding_the_unit(unit):
    assert is_consistent(unit) == (rebuild_unit(unit) == unit)


def _checked_by_its_text(unit: FunctionalUnit) -> bool:
    """The fast path's check of ``unit`` as the writer writes it."""
    entry = jsonwriter.unit_to_json(unit)
    inputs, outputs = (", ".join(json.dumps(s) for s in entry[k]) for k in ("inputs", "outputs"))
    m = unit.motion
    moved, onto = (m.parts, ",".join(m.parts)), (m.onto, ",".join(m.onto))
    return jsonformat._written_consistent(
        m.action, moved, onto, m.source, m.target, unit.inputs, inputs, outputs
    )


@settings(max_examples=400, deadline=None)
@given(corrupted_units())
def test_the_check_by_text_is_the_consistency_check_but_for_moves_to_the_stock(unit):
    """A unit passes the fast path's text check iff it is consistent (implied: the check
    alone lets a unit in), except that a move to the stock is left to ``is_consistent``."""
    if unit.motion.target == STOCK:
        assert not _checked_by_its_text(unit)
    else:
        assert _checked_by_its_text(unit) == is_consistent(unit)


_locations = st.sampled_from((STOCK, *CELLS[:3]))
_stacks = st.lists(st.sampled_from(PARTS[:3]), max_size=3).map(tuple)


@st.composite
def units_shaped_as_the_check_expects(draw) -> FunctionalUnit:
    """Any motion (valid or not), with the inputs and outputs the text check would want
    for it: a unit that passes the check must be consistent, whatever rule it bends."""
    action = draw(st.sampled_from(list(Action)))
    parts, onto, rest = draw(_stacks), draw(_stacks), draw(_stacks)
    source, target = draw(_locations), draw(_locations)
    if source == target:
        inputs = {(onto + parts, source)}
        outputs = {(onto + parts[::-1], source)}
    else:
        held_at = STOCK if action is Action.PICK_PLACE else source
        held = rest + parts[:1] if action is Action.MOVE_TOP else parts  # the check's view
        inputs = {(held, held_at), (onto, target)} if onto else {(held, held_at)}
        outputs = {(onto + parts, target), (rest, source)} if rest else {(onto + parts, target)}
    assume(all(comp for comp, _ in inputs | outputs))
    return FunctionalUnit(
        frozenset(ObjectState(*n) for n in inputs),
        Motion(action, parts, source, target, onto),
        frozenset(ObjectState(*n) for n in outputs),
    )


@settings(max_examples=600, deadline=None)
@given(units_shaped_as_the_check_expects())
def test_a_unit_let_in_by_the_check_by_text_is_consistent(unit):
    assert not _checked_by_its_text(unit) or is_consistent(unit)


def test_a_consistent_move_to_the_stock_takes_the_fast_path():
    unit = FunctionalUnit(
        frozenset([ObjectState(("O1",), "G1")]),
        Motion(Action.MOVE, ("O1",), "G1", STOCK),
        frozenset([ObjectState(("O1",), STOCK)]),
    )
    assert is_consistent(unit) and not _checked_by_its_text(unit)
    text = jsonwriter.dumps(Foon.from_units([unit]))
    assert jsonformat._fast_units(text, jsonformat._Reader("<test>")) is not None
    assert jsonformat.loads(text) == _general(text) == Foon.from_units([unit])


@settings(max_examples=60, deadline=None)
@given(foons(max_demos=3))
def test_units_built_through_their_slots_equal_the_constructed_ones(foon):
    for unit in foon.units:
        m = unit.motion
        motion = make_motion(m.action, m.parts, m.source, m.target, m.onto)
        built = make_unit(unit.inputs, motion, unit.outputs)
        assert motion == m and hash(motion) == hash(m) and repr(motion) == repr(m)
        assert built == unit and hash(built) == hash(unit) and repr(built) == repr(unit)
        assert built.key == unit.key and pickle.loads(pickle.dumps(built)) == unit


# -- corrupt large files ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def large_text() -> str:
    rng = random.Random(5)
    walks = [subgraph(random_walk_demonstration(rng, 24, f"w{i}")) for i in range(200)]
    return jsonwriter.dumps(merge(*walks))


def _edit_unit(text: str, index: int, edit) -> str:
    lines = text.split("\n")
    at = [i for i, line in enumerate(lines) if line.startswith('{"motion"')][index - 1]
    line = lines[at]
    comma = line.endswith(",")
    entry = json.loads(line.rstrip(","))
    edit(entry)
    lines[at] = json.dumps(entry) + ("," if comma else "")
    return "\n".join(lines)


def test_every_unit_of_random_walks_passes_the_check_by_text(large_text):
    """The writer's own units (all four actions, stacks left behind) need no other check."""
    units = _general(large_text).units
    assert {u.motion.action for u in units} == set(Action)
    assert all(_checked_by_its_text(u) for u in units)


def test_a_large_file_is_loaded_long_lived_a_small_or_bad_one_not(monkeypatch, large_text):
    """At LONG_LIVED_TEXT characters the loaded objects are frozen out of later collections
    (foon_drake.foon.gcpause); below it, or when the file is refused, nothing is."""
    monkeypatch.setattr(jsonformat, "LONG_LIVED_TEXT", len(large_text))
    before = gc.get_freeze_count()
    try:
        jsonformat.loads(large_text.replace('", "', '","', 1))  # one character shorter
        assert gc.get_freeze_count() == before
        with pytest.raises(InputError):
            jsonformat.loads(large_text + "x")
        assert gc.get_freeze_count() == before
        foon = jsonformat.loads(large_text)
        assert gc.get_freeze_count() >= before + 3 * len(foon)  # units, motions, decoders
    finally:
        gc.unfreeze()


def _wrong_output(entry):
    entry["outputs"] = ["O5@G9"]


def _bad_grid(entry):
    entry["observations"][0][3] = "G1:O1 G1:O2"


def test_inconsistent_unit_in_a_large_file_is_one_line(tmp_path, capsys, large_text):
    assert len(json.loads(large_text)["units"]) > 1500
    path = tmp_path / "big.json"
    path.write_text(_edit_unit(large_text, 1234, _wrong_output))
    with pytest.raises(InputError, match="not a consistent manipulation") as exc:
        load_foon(path)
    assert exc.value.location == "unit 1234"
    assert main(["convert", str(path), str(tmp_path / "out.txt")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "unit 1234" in err and str(path) in err
    assert not (tmp_path / "out.txt").exists()


def test_bad_observation_is_reported_when_used(tmp_path, capsys, large_text):
    path = tmp_path / "big.json"
    path.write_text(_edit_unit(large_text, 777, _bad_grid))
    foon = load_foon(path)  # units are fine: loading (and retrieval) need no observations
    with pytest.raises(InputError, match="bad assembly state 'G1:O1 G1:O2'") as exc:
        foon.counts()
    assert exc.value.location == "unit 777"
    assert main(["convert", str(path), str(tmp_path / "out.txt")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "unit 777" in err
    assert not (tmp_path / "out.txt").exists()


@pytest.mark.parametrize(
    ("observation", "message"),
    [
        (["d", 1, "", "G1:O1"], None),
        (["d", 0, "", "G1:O1"], "bad demonstration or step"),
        (["d", 1, ""], "an observation is"),
        (["d", 1, "", "G1:O1,"], "bad assembly state"),
        (["d", 1, "", "G2:O1 G1:O2"], "bad assembly state"),
        (["d", 1, "", "G1:O9"], "bad assembly state"),
        (["d", 1, "", "G1:O1 "], "bad assembly state"),
    ],
)
def test_observation_checks(observation, message):
    entry = {
        "motion": {"action": "pick_place", "parts": ["O1"], "from": "stock", "to": "G1"},
        "inputs": ["O1@stock"],
        "outputs": ["O1@G1"],
        "observations": [observation],
    }
    text = json.dumps({"format": "foon-drake", "version": 2, "units": [entry]})
    foon = jsonformat.loads(text)
    if message is None:
        assert len(foon.observations(foon.units[0])) == 1
    else:
        with pytest.raises(InputError, match=message):
            foon.observations(foon.units[0])


def test_empty_foon_round_trip():
    from foon_drake.foon.graph import Foon

    assert jsonformat.loads(jsonwriter.dumps(Foon())) == Foon()

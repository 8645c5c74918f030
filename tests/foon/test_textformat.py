"""The public FOON text format: lossless round trips, the public variants, bad input."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from foon_drake.errors import InputError
from foon_drake.foon.demo import load_demonstration, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import Action, FunctionalUnit, Motion, ObjectState
from foon_drake.foon.textformat import loads_text, read_text_weights
from foon_drake.foon.textwriter import dumps_text

from .strategies import demonstrations, foons

DEMOS = sorted((Path(__file__).resolve().parents[2] / "plans" / "demos").glob("*.yaml"))
PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def demo_foons() -> dict[str, Foon]:
    return {p.stem: subgraph(load_demonstration(p)) for p in DEMOS}


def test_there_are_six_demos() -> None:
    assert len(DEMOS) == 6


@pytest.mark.parametrize("path", DEMOS, ids=lambda p: p.stem)
def test_paper_demos_round_trip(path: Path) -> None:
    foon = subgraph(load_demonstration(path))
    text = dumps_text(foon)
    assert loads_text(text) == foon
    assert text.count("\n//\n") == len(foon)


def test_universal_foon_round_trips_and_keeps_provenance() -> None:
    universal = merge(*demo_foons().values())
    back = loads_text(dumps_text(universal))
    assert back == universal
    for unit in universal:
        assert back.observations(unit) == universal.observations(unit)
        assert back.sources(unit) == universal.sources(unit)


def test_written_lines_are_public_format() -> None:
    text = dumps_text(merge(*demo_foons().values()))
    for line in text.splitlines():
        assert line.startswith("#") or line == "//" or re.match(r"^[OSM][0-9]+\t", line), line
        if line.startswith("O"):
            assert re.fullmatch(r"O[0-9]+\t(O[1-5])+\t[01]", line), line
        if line.startswith("M"):
            assert line.endswith("\t<Assumed>\t<Assumed>")


def test_moved_flags() -> None:
    text = dumps_text(demo_foons()["shape_1"])
    unit = text.split("//\n")[4]  # move_top O3 G1->G7
    assert "M5\tmove_top O3 G1->G7" in unit
    flags = re.findall(r"^O[0-9]+\t(\S+)\t([01])$", unit, re.M)
    assert flags == [("O3O3", "1"), ("O3", "0"), ("O3", "1")]


@PROPERTY
@given(foons())
def test_text_round_trip_is_lossless(foon: Foon) -> None:
    assert loads_text(dumps_text(foon)) == foon


@PROPERTY
@given(foons(max_demos=3), st.data())
def test_weights_round_trip(foon: Foon, data: st.DataObject) -> None:
    rates = st.floats(0.0, 1.0, allow_nan=False)
    weights = {u: data.draw(rates) for u in foon.units if data.draw(st.booleans())}
    text = dumps_text(foon, weights)
    assert loads_text(text) == foon
    assert read_text_weights(text) == weights


@settings(max_examples=50, deadline=None)
@given(demonstrations(max_steps=4, names=st.text(max_size=12)))
def test_any_demo_name_round_trips(demo) -> None:
    foon = subgraph(demo)
    assert loads_text(dumps_text(foon)) == foon


@PROPERTY
@given(foons(max_demos=2))
def test_bare_action_labels_are_inferred(foon: Foon) -> None:
    """A file from another tool names only the action: parts and cells come from objects."""
    text = dumps_text(foon)
    bare = re.sub(r"^(M[0-9]+)\t(\w+) [^\t]*", r"\1\t\2", text, flags=re.M)
    assert bare != text
    assert loads_text(bare) == foon


@settings(max_examples=200, deadline=None)
@given(foons(max_demos=2, max_steps=4), st.data())
def test_damaged_files_give_input_error_or_a_foon(foon: Foon, data: st.DataObject) -> None:
    lines = dumps_text(foon).split("\n")
    index = data.draw(st.integers(0, len(lines) - 1))
    junk = data.draw(
        st.sampled_from(
            [
                "",
                "//",
                "O",
                "S\tat",
                "M\tmove",
                "O1\tO9\t1",
                "S1\tat\t[G0]",
                "#",
                "\t",
                "O\t!",
                "S\tcontains\t{}",
            ]
        )
    )
    how = data.draw(st.sampled_from(["delete", "replace", "insert"]))
    if how == "delete":
        del lines[index]
    elif how == "replace":
        lines[index] = junk
    else:
        lines.insert(index, junk)
    try:
        loads_text("\n".join(lines), "damaged.foon")
    except InputError as exc:
        assert str(exc).startswith("damaged.foon: line ")
        assert "\n" not in str(exc)


# -- the public variants --------------------------------------------------------------------

PICK = """O1\tO1\t1
S1\tin\t[stock]
S2\tcontains\t{O1}
M1\tpick_place O1 stock->G1\t<Assumed>\t<Assumed>
O2\tO1\t1
S3\tat\t[G1]
S2\tcontains\t{O1}
//
"""
PICK_UNIT = FunctionalUnit(
    frozenset({ObjectState(("O1",), "stock")}),
    Motion(Action.PICK_PLACE, ("O1",), "stock", "G1"),
    frozenset({ObjectState(("O1",), "G1")}),
)


def only_unit(text: str) -> FunctionalUnit:
    foon = loads_text(text)
    assert len(foon) == 1
    return foon.units[0]


@pytest.mark.parametrize(
    "variant",
    [
        "# Source:\thttps://example.org/foon\n# another header\n" + PICK,
        PICK.replace("O1\tO1\t1", "O\tO1\t1").replace("O2\t", "O\t").replace("M1", "M"),
        PICK.replace("S1\t", "S\t").replace("S2\t", "S\t").replace("S3\t", "S\t"),
        PICK.replace("O1\tO1\t1", "O1\tO1\t1\t3"),
        PICK.replace("O2\tO1\t1", "O1\tO1\t1"),  # the same id for two different objects
        PICK.replace("S3\t", "S1\t"),
        PICK.replace("\n", "\n\n"),
        PICK.replace("\n", "\r\n"),
        PICK.replace("<Assumed>\t<Assumed>", "1:06\t1:12"),
        PICK.replace("<Assumed>\t<Assumed>", "1:06 1:12"),
        PICK.replace("<Assumed>\t<Assumed>", "<1:06,1:12>"),
        PICK.replace("<Assumed>\t<Assumed>", "<1:06-1:12>"),
        PICK.replace("\t<Assumed>\t<Assumed>", "\t<Assumed>"),
        PICK.replace("\t<Assumed>\t<Assumed>", ""),
        PICK.replace("<Assumed>\t<Assumed>", "<1:06,1:12>\tRobot\t0.8"),
        PICK.replace("<Assumed>\t<Assumed>", "0:00\t0:05\tRobot 0.8"),
        PICK.replace("<Assumed>\t<Assumed>", "<Assumed>\tHuman"),
        PICK.replace("O2\tO1\t1", "O2\tO1\t1\t!"),
        PICK.replace("O2\tO1\t1", "!O2\tO1!\t1"),
        PICK.replace("O1\tO1\t1", "O1\tblock\t1"),  # a generic label: parts from contains
        PICK.replace("S2\tcontains\t{O1}\nM", "M"),  # no contains: parts from the label
        PICK.replace("S2\tcontains\t{O1}\nM", "M").replace("O1\tO1", "O1\tblock"),  # inferred
        PICK.replace("\tcontains\t{O1}", "\tcontains {O1}"),
        PICK.replace("{O1}", "{ O1 }"),
        PICK.replace("S3\tat\t[G1]", "S3\tat\t[G1]\nS4\tclean\nS5\tnear\t[G4]"),
        PICK.replace("S1\tin\t[stock]", "S1\tat\t[stock]"),
        PICK.replace("pick_place O1 stock->G1", "pick_place"),
        PICK.replace("pick_place O1 stock->G1", "pick_and_place"),
        PICK.replace("pick_place O1 stock->G1", "Pick-Place"),
        PICK.replace("\t", " "),  # space-separated (not the format, but tolerated)
        PICK + "//\n",  # an empty unit is skipped
    ],
)
def test_variants_parse(variant: str) -> None:
    assert only_unit(variant) == PICK_UNIT


def test_the_format_notes_example_parses_with_its_success_rate() -> None:
    text = (
        "O12\tblock\t1\nS3\tin\t[stock]\nO20\tstack\t0\nS7\tat\t[G5]\nS8\tcontains\t{O1,O2}\n"
        "M4\tpick_and_place\t0:00\t0:05\tRobot\t0.9\n"
        "O20\tstack\t0\nS7\tat\t[G5]\nS8\tcontains\t{O1,O2,O3}\n//\n"
    )
    unit = only_unit(text)
    assert unit.motion == Motion(Action.PICK_PLACE, ("O3",), "stock", "G5", ("O1", "O2"))
    assert unit.inputs == {ObjectState(("O3",), "stock"), ObjectState(("O1", "O2"), "G5")}
    assert read_text_weights(text) == {unit: 0.9}


@pytest.mark.parametrize("action", ["move", "move_top", "switch"])
def test_bare_action_names_of_every_kind(action: str) -> None:
    units = {u.motion.action.value: u for u in merge(*demo_foons().values())}
    foon = Foon.from_units([units[action]])
    text = re.sub(r"^(M[0-9]+)\t\w+ [^\t]*", rf"\1\t{action}", dumps_text(foon), flags=re.M)
    assert loads_text(text) == foon


def test_repeated_unit_pools_observations() -> None:
    foons = demo_foons()
    a, b = foons["shape_1"], foons["shape_2"]
    assert loads_text(dumps_text(a) + dumps_text(b)) == merge(a, b)


def test_empty_foon() -> None:
    assert loads_text(dumps_text(Foon())) == Foon()
    assert loads_text("") == Foon()


def test_writer_rejects_an_inconsistent_unit() -> None:
    bad = FunctionalUnit(
        PICK_UNIT.inputs, PICK_UNIT.motion, frozenset({ObjectState(("O1",), "G2")})
    )
    with pytest.raises(ValueError, match="not a consistent manipulation"):
        dumps_text(Foon.from_units([bad]))


# -- bad input ------------------------------------------------------------------------------

BAD = [
    ("truncated", PICK.removesuffix("//\n"), 7, "not ended by '//'"),
    (
        "truncated after observations",
        PICK + "# observed\td\t1\tempty grid\tG1:O1\n",
        9,
        "not ended",
    ),
    ("garbled line", PICK.replace("S3\tat", "X3\tat"), 6, "garbled line"),
    ("unknown part", PICK.replace("{O1}", "{O9}", 1), 3, "unknown part 'O9'"),
    ("unknown cell", PICK.replace("[G1]", "[G10]"), 6, "unknown cell 'G10'"),
    ("unknown motion part", PICK.replace("pick_place O1", "pick_place O7"), 4, "unknown part"),
    ("unknown motion cell", PICK.replace("stock->G1", "stock->G0"), 4, "unknown cell 'G0'"),
    (
        "no motion",
        PICK.replace("M1\tpick_place O1 stock->G1\t<Assumed>\t<Assumed>\n", ""),
        7,
        "no motion line",
    ),
    ("state before object", "S1\tat\t[G1]\n" + PICK, 1, "state line before any object"),
    ("state before object 2", PICK + "S1\tat\t[G1]\n//\n", 9, "state line before any object"),
    ("inconsistent", PICK.replace("[G1]", "[G2]"), 4, "not a consistent manipulation"),
    (
        "inconsistent bare",
        PICK.replace("pick_place O1 stock->G1", "switch"),
        4,
        "not a consistent manipulation",
    ),
    (
        "inconsistent bare 2",  # a pick that adds two parts at once
        PICK.replace("{O1}\n//", "{O1,O1}\n//")
        .replace("O2\tO1", "O2\tO1O1")
        .replace(" O1 stock->G1", ""),
        4,
        "not a consistent manipulation",
    ),
    ("wrong action", PICK.replace("pick_place O1", "move O1"), 4, "not a consistent"),
    ("unknown motion", PICK.replace("pick_place O1 stock->G1", "chop"), 4, "unknown motion"),
    (
        "garbled times",
        PICK.replace("<Assumed>\t<Assumed>", "soon\tlater\tor\tnever"),
        4,
        "garbled motion line",
    ),
    (
        "rate out of range",
        PICK.replace("<Assumed>\t<Assumed>", "<Assumed>\tRobot\t1.5"),
        4,
        "not in [0, 1]",
    ),
    ("two motions", PICK.replace("O2\tO1\t1", "M2\tmove\nO2\tO1\t1"), 5, "second motion line"),
    ("no location", PICK.replace("S3\tat\t[G1]\n", ""), 5, "has no grid location"),
    (
        "two locations",
        PICK.replace("S3\tat\t[G1]", "S3\tat\t[G1]\nS4\tat\t[G2]"),
        7,
        "both at G1 and at G2",
    ),
    ("label disagrees", PICK.replace("O2\tO1\t1", "O2\tO2\t1"), 7, "but contains {O1}"),
    (
        "no parts",
        PICK.replace("O2\tO1\t1", "O2\tblock\t1").replace("S2\tcontains\t{O1}\n//", "//"),
        5,
        "cannot tell",
    ),
    ("empty contains", PICK.replace("{O1}", "{}", 1), 3, "no parts listed"),
    ("bad extra", PICK.replace("[G1]", "[G1"), 6, "garbled state extra"),
    ("bad object column", PICK.replace("O2\tO1\t1", "O2\tO1\tyes"), 5, "unexpected column"),
    ("object without label", PICK.replace("O2\tO1\t1", "O2"), 5, "without a label"),
    (
        "garbled observed",
        "# observed\tdemo\tone\tempty grid\tG1:O1\n" + PICK,
        1,
        "garbled observed",
    ),
    (
        "observed bad cell",
        "# observed\tdemo\t1\tempty grid\tG0:O1\n" + PICK,
        1,
        "unknown cell 'G0'",
    ),
    ("observed short", "# observed\tdemo\t1\n" + PICK, 1, "garbled observed"),
]


@pytest.mark.parametrize(("text", "line", "message"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_names_file_and_line(text: str, line: int, message: str) -> None:
    with pytest.raises(InputError) as info:
        loads_text(text, "bad.foon")
    text_of = str(info.value)
    assert text_of.startswith(f"bad.foon: line {line}: "), text_of
    assert message in text_of
    assert "\n" not in text_of
    with pytest.raises(InputError):
        read_text_weights(text, "bad.foon")


def test_observations_inside_a_unit_and_crlf_files() -> None:
    universal = merge(*demo_foons().values())
    text = dumps_text(universal)
    # move each unit's observed lines to just before its '//' (still inside the unit)
    units = []
    for chunk in text.split("//\n")[:-1]:
        lines = chunk.splitlines()
        observed = [line for line in lines if line.startswith("# observed")]
        units.append("\n".join([*(x for x in lines if x not in observed), *observed]) + "\n")
    moved = "//\n".join(units) + "//\n"
    assert moved != text
    assert loads_text(moved) == universal
    assert loads_text(text.replace("\n", "\r\n")) == universal

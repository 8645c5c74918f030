"""The task level takes its names from the workcell (issue 28, point 2): another workcell's
part types and a grid of another size are learned, planned and written; a FOON, goal or
demonstration naming a part or cell the workcell lacks is refused in one line naming it."""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foon_drake.errors import InputError
from foon_drake.foon import jsonformat, jsonwriter
from foon_drake.foon.demo import demonstration_from_yaml, subgraph
from foon_drake.foon.graph import merge
from foon_drake.foon.model import PAPER, Vocabulary, names_text
from foon_drake.foon.retrieval import retrieve
from foon_drake.foon.synthetic import random_walk_demonstration
from foon_drake.foon.textformat import loads_text
from foon_drake.foon.textwriter import dumps_text
from foon_drake.foon.weights import paper_weights
from foon_drake.workcell.layout import parse_layout

from ..cli import cli
from .conftest import PLANS

COLOURS = {"O1": "red", "O2": "blue", "O3": "green", "O4": "orange", "O5": "purple"}


@pytest.fixture(scope="module")
def bricks(tmp_path_factory) -> Path:
    """The paper's workcell with its part types renamed and a 4x4 grid (G1 .. G16)."""
    text = (PLANS / "workcell.yaml").read_text()
    for old, new in COLOURS.items():
        text = re.sub(rf"\b{old}\b", new, text)
    text = text.replace("  pitch: 0.08", "  pitch: 0.07\n  rows: 4\n  columns: 4")
    path = tmp_path_factory.mktemp("bricks") / "workcell_bricks.yaml"
    path.write_text(text)
    return path


DEMO = """task: tower
goal: {G16: [red, blue], G13: [green]}
steps:
  - {action: pick_place, part: green, to: G16}
  - {action: move, from: G16, to: G13}
  - {action: pick_place, part: red, to: G12}
  - {action: pick_place, part: blue, to: G12}
  - {action: move, from: G12, to: G16}
"""
GOAL = "task: tower\ngoal: {G16: [red, blue], G13: [green]}\n"


def test_the_layout_gives_the_names(bricks):
    layout = parse_layout(bricks.read_text(), str(bricks))
    vocab = layout.vocabulary
    assert vocab.parts == tuple(COLOURS.values())
    assert vocab.cells == tuple(f"G{i}" for i in range(1, 17))
    assert vocab != PAPER and PAPER.where() == "" and str(bricks) in vocab.where()
    cells = {c.name: c for c in layout.grid.cells}
    assert (cells["G1"].row, cells["G1"].col, cells["G4"].col, cells["G16"].row) == (1, 1, 4, 4)
    # the grid is centred where the paper's G5 is, 70 mm apart
    assert cells["G1"].xy == pytest.approx((0.40 - 1.5 * 0.07, -1.5 * 0.07))
    assert cells["G16"].xy == pytest.approx((0.40 + 1.5 * 0.07, 1.5 * 0.07))
    assert names_text(vocab.cells) == "G1-G16" and names_text(PAPER.parts) == "O1-O5"


def test_learn_and_plan_in_another_workcell(bricks, tmp_path):
    demo = tmp_path / "tower_1.yaml"
    demo.write_text(DEMO)
    goal = tmp_path / "tower.yaml"
    goal.write_text(GOAL)
    foon = tmp_path / "tower.json"
    learned = cli("learn", str(demo), "-o", str(foon), "--layout", str(bricks))
    assert learned.returncode == 0, learned.stderr
    plan = tmp_path / "plan.json"
    planned = cli("plan", str(goal), "--foon", str(foon), "--layout", str(bricks), "-o", str(plan))
    assert planned.returncode == 0, planned.stderr
    text = plan.read_text()
    assert '"G16"' in text and '"red"' in text
    vocab = parse_layout(bricks.read_text(), str(bricks)).vocabulary
    demonstration = demonstration_from_yaml(DEMO, "tower_1.yaml", vocab)
    result = retrieve(subgraph(demonstration), demonstration.goal, paper_weights())
    assert result.plan is not None and len(result.plan.units) == 5


@pytest.mark.parametrize("suffix", [".json", ".txt"])
def test_a_foon_of_another_workcell_is_refused_by_name(bricks, tmp_path, suffix):
    demo = tmp_path / "tower_1.yaml"
    demo.write_text(DEMO)
    foon = tmp_path / f"tower{suffix}"
    assert cli("learn", str(demo), "-o", str(foon), "--layout", str(bricks)).returncode == 0
    goal = tmp_path / "goal.yaml"
    goal.write_text("task: t\ngoal: {G5: [O1]}\n")
    out = cli("plan", str(goal), "--foon", str(foon))  # the paper's workcell
    assert out.returncode == 2
    line = out.stderr.strip()
    assert len(line.splitlines()) == 1 and str(foon) in line and "Traceback" not in line
    assert re.search(r"'(green|red|blue|G1[0-6])'", line), line


def test_names_the_workcell_lacks_are_refused(bricks, tmp_path):
    paper_demo = PLANS / "demos" / "stacking_1.yaml"
    out = cli("learn", str(paper_demo), "--layout", str(bricks))
    assert out.returncode == 2
    assert "unknown part 'O1'" in out.stderr and "red, blue, green" in out.stderr
    assert str(bricks) in out.stderr and len(out.stderr.strip().splitlines()) == 1
    goal = tmp_path / "goal.yaml"
    goal.write_text("task: t\ngoal: {G17: [red]}\n")
    demo = tmp_path / "tower_1.yaml"
    demo.write_text(DEMO)
    out = cli("plan", str(goal), "--demos", str(demo), "--layout", str(bricks))
    assert out.returncode == 2 and "unknown cell 'G17' (cells are G1-G16" in out.stderr


def test_a_bad_layout_name_is_one_line(tmp_path):
    text = (PLANS / "workcell.yaml").read_text().replace("  O5: {", "  O-5: {")
    text = text.replace("part: O5,", "part: O-5,")
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match="'O-5': a name is letters, digits and '_'"):
        parse_layout(text, str(path))


@st.composite
def vocabularies(draw) -> Vocabulary:
    cells = draw(st.integers(2, 25))  # a move needs another cell
    names = draw(
        st.lists(st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True), min_size=1, max_size=6)
    )
    parts = tuple(dict.fromkeys(n for n in names if n != "stock")) or ("p",)
    return Vocabulary(parts, tuple(f"G{i}" for i in range(1, cells + 1)), 3, "random.yaml")


@settings(max_examples=40, deadline=None)
@given(vocab=vocabularies(), seed=st.integers(0, 10**6))
def test_any_workcells_foons_round_trip_and_plan(vocab, seed):
    """Random walks over a random workcell's names: both file formats give the same FOON
    back in that workcell, and the goal of each walk is planned."""
    rng = random.Random(seed)
    demos = [
        random_walk_demonstration(rng, rng.randint(1, 8), f"w{i}", vocab.parts, vocab.cells)
        for i in range(2)
    ]
    foon = merge(*(subgraph(d) for d in demos))
    again = jsonformat.loads(jsonwriter.dumps(foon), "random.json", vocab)
    assert again.units == foon.units
    assert loads_text(dumps_text(foon), "random.txt", vocab).units == foon.units
    for demo in demos:
        result = retrieve(foon, demo.goal, paper_weights())
        assert demo.goal.cells == () or result.plan is not None

"""Drawing FOONs: valid SVG/PNG files, labels present, any FOON (cycles, plans, empty)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings

from foon_drake.errors import InputError
from foon_drake.foon.demo import load_demonstration, subgraph
from foon_drake.foon.draw import draw_foon
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import paper_name

from .strategies import foons

DEMOS = sorted((Path(__file__).resolve().parents[2] / "plans" / "demos").glob("*.yaml"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def demo(name: str) -> Foon:
    return subgraph(load_demonstration(next(p for p in DEMOS if p.stem == name)))


def test_demo_svg_has_every_object_state_label(tmp_path: Path) -> None:
    foon = demo("stacking_3")
    out = tmp_path / "stacking_3.svg"
    draw_foon(foon, out, title="stacking, demonstration 3")
    svg = out.read_text(encoding="utf-8")
    assert svg.startswith("<?xml") and "<svg" in svg
    assert "stacking, demonstration 3" in svg
    for node in foon.object_states:
        assert paper_name(node.component) in svg
        assert f"at {node.location}" in svg
    assert "switch O2O3" in svg
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically, nothing left behind


def test_universal_foon_png_with_highlight(tmp_path: Path) -> None:
    foons_ = [subgraph(load_demonstration(p)) for p in DEMOS]
    universal = merge(*foons_)
    out = tmp_path / "universal.png"
    draw_foon(
        universal, out, title="universal FOON", highlight=set(foons_[0].units), show_assembly=True
    )
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000


def test_plan_and_hidden_assembly_nodes(tmp_path: Path) -> None:
    plan = Foon.from_units(demo("stacking_1").units[:2])
    out = tmp_path / "plan.svg"
    draw_foon(plan, out, show_assembly=False)
    assert "<svg" in out.read_text(encoding="utf-8")


def test_empty_foon_draws(tmp_path: Path) -> None:
    out = tmp_path / "empty.png"
    draw_foon(Foon(), out)
    assert out.read_bytes().startswith(PNG_MAGIC)


def test_unknown_extension_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"use \.svg"):
        draw_foon(demo("shape_1"), tmp_path / "out.bmp")
    assert not list(tmp_path.iterdir())


@settings(max_examples=5, deadline=None)
@given(foons(max_demos=3, max_steps=6))
def test_random_foons_draw(tmp_path_factory: pytest.TempPathFactory, foon: Foon) -> None:
    out = tmp_path_factory.mktemp("draw") / "random.svg"
    draw_foon(foon, out)
    assert "<svg" in out.read_text(encoding="utf-8")

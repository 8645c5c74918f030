"""Recordings in the second workcell (issue 28): plans/workcell_bricks.yaml's part types by
name, 15 mm plates under 25 mm bricks, a 4x4 grid - recorded by the wide people and trackers,
written and read back as CSV and as a bag, and segmented to the demonstrated steps."""

from __future__ import annotations

import pytest

from foon_drake.foon.demo import load_demonstration
from foon_drake.perceive.formats import load_recording, save_recording
from foon_drake.perceive.recorder import Noise, record
from foon_drake.perceive.segment import segment
from foon_drake.workcell.layout import load_layout

from ..cli import REPO, cli

BRICKS = REPO / "plans" / "workcell_bricks.yaml"
DEMO = REPO / "plans" / "bricks" / "bricks_1.yaml"


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("suffix", [".csv", "_bag"])
def test_recorded_bricks_segment_to_the_demonstration(tmp_path, seed, suffix):
    layout = load_layout(BRICKS)
    demo = load_demonstration(DEMO, layout.vocabulary)
    recording, _ = record(demo, layout, Noise.preset("wide"), seed=seed)
    path = tmp_path / f"bricks_{seed}{suffix}"
    save_recording(recording, path)
    seg = segment(load_recording(path, layout), layout)
    assert [s.step.as_dict() for s in seg.steps] == [s.as_dict() for s in demo.steps]
    assert seg.goal == demo.goal


def test_a_recording_of_another_workcell_is_refused_by_name(tmp_path):
    layout = load_layout(BRICKS)
    recording, _ = record(load_demonstration(DEMO, layout.vocabulary), layout, Noise(), seed=0)
    path = tmp_path / "bricks.csv"
    save_recording(recording, path)
    out = cli("segment", str(path), "-o", str(tmp_path / "seg.yaml"))  # the paper's workcell
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "unknown part type" in out.stderr and "(types are O1-O5)" in out.stderr
    assert str(path) in out.stderr and not (tmp_path / "seg.yaml").exists()

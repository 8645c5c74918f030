"""The second workcell end to end (issue 28): plans/workcell_bricks.yaml - a 4x4 grid of
65 mm cells, bricks and plates of two sizes, part types with their own names - learned from
plans/bricks/bricks_1.yaml, planned with both arms, built in physics; what the robot does is
recomputed from the files the run wrote, as for the paper's workcell (test_two_arms.py)."""

from __future__ import annotations

import json

import pytest

from foon_drake.execute.clearance_report import ARM_ARM
from foon_drake.timed.reader import parse_timed
from foon_drake.workcell.layout import load_layout
from foon_drake.workcell.model import tcp_limits

from ..cli import REPO, cli
from ..timed_kinematics import carried_tracks, tcp_frames, tcp_tracks

pytestmark = [pytest.mark.drake, pytest.mark.slow]

BRICKS = REPO / "plans" / "workcell_bricks.yaml"


@pytest.fixture(scope="module")
def bricks_run(tmp_path_factory) -> dict:
    """The run's outputs: report, physics result, TIMED.json (document and parsed)."""
    out = tmp_path_factory.mktemp("bricks")
    proc = cli(
        "run",
        "plans/bricks/bricks.yaml",
        *("--demos", "plans/bricks/bricks_1.yaml"),
        *("--layout", str(BRICKS)),
        *("-o", str(out), "--workers", "2", "--no-progress"),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    timed_path = out / "bricks_timed.json"
    doc = json.loads(timed_path.read_text())
    return {
        "report": json.loads((out / "report.json").read_text()),
        "result": json.loads((out / "bricks_result.json").read_text()),
        "doc": doc,
        "timed": parse_timed(doc, str(timed_path)),
    }


def test_the_goal_is_built_in_physics_with_two_arms(bricks_run):
    assert bricks_run["report"]["goal_reached"], bricks_run["report"]["reason"]
    doc = bricks_run["doc"]
    assert doc["schedule"]["kind"] == "dual"
    assert doc["makespan"] < doc["schedule"]["sequential_duration"]
    arms = {g["arm"] for s in doc["steps"] for g in s["grasps"]}
    assert arms == {"left", "right"}
    parts = bricks_run["result"]["parts"]
    placed = {(p["part"], p["where"]) for p in parts if p.get("goal_part")}
    assert placed == {
        ("green_plate", "G6 level 1"),
        ("red", "G6 level 2"),
        ("yellow_plate", "G11 level 1"),
        ("blue", "G11 level 2"),
    }
    assert all(p["position_error_mm"] < 5.0 for p in parts if p.get("goal_part"))


def test_no_sample_collides_recomputed_from_the_file(bricks_run):
    from foon_drake.execute.clearance import check_clearance

    layout = load_layout(BRICKS)
    report = check_clearance(layout, bricks_run["timed"])
    assert report.ok, report.first_violation_line()
    assert report.minima[ARM_ARM].distance > layout.clearance.check


def test_tcps_and_carried_parts_keep_abbs_limits_recomputed_from_the_file(bricks_run):
    """ABB's 1.5 m/s and 11 m/s^2 for both TCPs and every brick and plate they carry (forward
    kinematics of the file's samples, within 2 % as in test_two_arms)."""
    doc = bricks_run["doc"]
    layout = load_layout(BRICKS)
    frames = tcp_frames(layout, doc)
    tracks = tcp_tracks(layout, doc, frames) + carried_tracks(layout, doc, frames)
    assert len(tracks) > 2
    tcp = tcp_limits()
    for track in tracks:
        speed, acc = track.peaks()
        assert speed <= tcp.max_speed * 1.02, (track.name, speed)
        assert acc <= tcp.max_acceleration * 1.02, (track.name, acc)

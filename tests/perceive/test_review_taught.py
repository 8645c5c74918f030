"""The review page, the inferred YAML, taught paths, and the layering (no pydrake)."""

from __future__ import annotations

import base64
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from foon_drake.cli import main
from foon_drake.errors import InputError
from foon_drake.foon.demo import demonstration_from_yaml
from foon_drake.perceive.segment import segment
from foon_drake.perceive.taught_paths import simplify, taught_paths

from .conftest import PLANS, REPO

TAUGHT_MATCH_KEYS = {"action", "part", "to"}  # foon_drake/motion/candidates/taught.py MATCH_KEYS


def test_segment_cli_writes_yaml_review_and_taught(tmp_path, capsys):
    rec, out = tmp_path / "shape_2.csv", tmp_path / "shape_2.yaml"
    main(["record", str(PLANS / "demos" / "shape_2.yaml"), "-o", str(rec), "--seed", "2"])
    taught = tmp_path / "taught.yaml"
    code = main(
        [
            "segment",
            str(rec),
            "-o",
            str(out),
            "--review",
            str(tmp_path / "rev"),
            "--taught",
            str(taught),
        ]
    )
    stdout = capsys.readouterr().out
    assert code == 0
    assert "5 step(s) inferred" in stdout and "review page:" in stdout
    data = yaml.safe_load(out.read_text())
    reference = yaml.safe_load((PLANS / "demos" / "shape_2.yaml").read_text())
    assert data["task"] == "shape" and data["goal"] == reference["goal"]
    for got, want in zip(data["steps"], reference["steps"], strict=True):
        assert {k: v for k, v in got.items() if k not in ("span", "confidence")} == want
        assert got["span"][0] < got["span"][1] and 0 <= got["confidence"] <= 1
    spans = [s["span"] for s in data["steps"]]
    assert spans == sorted(spans)
    page = (tmp_path / "rev" / "shape_2.html").read_text()
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == 1 + 5  # heights, one per step
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in images)
    assert page.count("<tr") == 1 + 5 and "move G4 -&gt; G5" in page
    # taught paths: plans/taught keys plus cartesian via-points between the two rests
    entries = yaml.safe_load(taught.read_text())["taught"]
    assert entries, taught.read_text()
    for entry in entries:
        assert set(entry["match"]) == TAUGHT_MATCH_KEYS
        assert 1 <= len(entry["cartesian"]) <= 4
        for x, y, z in entry["cartesian"]:
            assert 0.2 < x < 0.8 and -0.35 < y < 0.35 and 0.76 < z < 1.0
    move = next(e for e in entries if e["match"]["action"] == "move")
    assert move["match"] == {"action": "move", "part": "O1", "to": "G5"}
    # the carried part is lifted above the stack it leaves (O2 on O1: 50 mm) on its way
    assert max(p[2] for p in move["cartesian"]) > 0.75 + 0.05


def test_carried_path_follows_the_hand_when_the_part_is_occluded(recorded, layout):
    recording, _ = recorded[("stacking_1", 0)]
    seg = segment(recording, layout)
    paths = taught_paths(recording, seg)
    assert {p.step for p in paths} <= {1, 2, 3, 4}
    first = next(p for p in paths if p.step == 1)
    assert first.hand in ("left", "right")  # O1 was occluded while carried
    src = np.array(seg.steps[0].transits[0].source.xyz)
    dst = np.array(seg.steps[0].transits[0].target.xyz)
    for point in first.points:  # via-points lie between the two ends, above the bench
        assert np.linalg.norm(np.array(point[:2]) - src[:2]) < np.linalg.norm(dst[:2] - src[:2])
        assert point[2] > min(src[2], dst[2])


def test_simplify_keeps_corners_and_drops_collinear_points():
    line = np.linspace([0, 0, 0], [1, 0, 0], 20)
    assert len(simplify(line, 0.01)) == 2
    corner = np.concatenate([line, np.linspace([1, 0, 0], [1, 1, 0], 20)[1:]])
    kept = simplify(corner, 0.01)
    assert len(kept) == 3 and np.allclose(kept[1], [1, 0, 0])


def test_step_annotations_are_checked():
    base = "task: t\ngoal: {G5: [O1]}\nsteps:\n  - {action: pick_place, part: O1, to: G5%s}\n"
    demonstration_from_yaml(base % ", span: [1.5, 2.5], confidence: 0.7")
    for bad, message in (
        (", span: [2.5, 1.5]", "'span'"),
        (", span: 3", "'span'"),
        (", confidence: 1.5", "'confidence'"),
        (", confidence: yes", "'confidence'"),
    ):
        with pytest.raises(InputError, match=message):
            demonstration_from_yaml(base % bad)


CHECK = """
import sys
from foon_drake.perceive import bagformat, csvformat, recorder, review, segment, taught_paths
from foon_drake.cli import main
assert main(["record", sys.argv[1], "-o", sys.argv[2] + "/r.csv"]) == 0
assert main(["record", sys.argv[1], "-o", sys.argv[2] + "/bag", "--storage", "mcap"]) == 0
assert main(["segment", sys.argv[2] + "/bag", "-o", sys.argv[2] + "/d.yaml",
             "--review", sys.argv[2], "--taught", sys.argv[2] + "/t.yaml"]) == 0
assert main(["plan", sys.argv[3], "--demos", sys.argv[2] + "/r.csv", "--json"]) == 0
leaked = sorted(m for m in sys.modules if m.split(".")[0] in ("pydrake", "toppra"))
assert not leaked, leaked
"""


def test_perceive_imports_no_drake(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            CHECK,
            str(PLANS / "demos" / "stacking_1.yaml"),
            str(tmp_path),
            str(PLANS / "tasks" / "stacking.yaml"),
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert '"plan"' in proc.stdout or "plan" in proc.stdout

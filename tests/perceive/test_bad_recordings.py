"""Bad recordings end in one line on stderr naming the file, the part and the time; exit 2,
no traceback, no output written - through the real command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from foon_drake.cli import main

HEADER = "t,part,x,y,z,qw,qx,qy,qz\n"
SLOT1 = (0.33, -0.20, 0.7625)  # O1-1's stock slot, standing on the bench
G5 = (0.40, 0.0, 0.7625)
BETWEEN_G4_G5 = (0.40, -0.04, 0.7625)


def rows(part: str, t0: float, t1: float, xyz, rate: float = 30.0) -> list[str]:
    n = int((t1 - t0) * rate)
    return [f"{t0 + i / rate:.4f},{part},{xyz[0]},{xyz[1]},{xyz[2]},1,0,0,0" for i in range(n)]


def moved_to(xyz) -> str:
    """O1-1 rests in its slot, disappears (carried, occluded), rests at ``xyz``."""
    return HEADER + "\n".join(rows("O1-1", 10.0, 11.0, SLOT1) + rows("O1-1", 12.0, 13.0, xyz))


GOOD = moved_to(G5)
GOOD_LINES = GOOD.splitlines()


def _with_line(index: int, line: str) -> str:
    lines = list(GOOD_LINES)
    lines.insert(index, line)
    return "\n".join(lines) + "\n"


CASES = {
    # name: (file text, words that must appear in the message)
    "empty_file": ("", ["empty recording"]),
    "header_only": (HEADER, ["empty recording", "no samples"]),
    "bad_header": ("time,part,x,y,z\n1,O1-1,0,0,0\n", ["line 1", "expected the header"]),
    "unsorted_time": (
        _with_line(20, "10.1000,O1-1,0.33,-0.2,0.7625,1,0,0,0"),
        ["line 21", "O1-1", "time runs backwards", "t=10.100000"],
    ),
    "nan_position": (
        _with_line(5, "10.1400,O1-1,0.33,nan,0.7625,1,0,0,0"),
        ["line 6", "O1-1 at t=10.140", "not finite"],
    ),
    "nan_time": (_with_line(5, "nan,O1-1,0.33,-0.2,0.7625,1,0,0,0"), ["line 6", "O1-1", "t"]),
    "unknown_part": (
        _with_line(3, "10.0700,X7,0.33,-0.2,0.7625,1,0,0,0"),
        ["line 4", "unknown part 'X7' at t=10.070"],
    ),
    "unknown_part_type": (
        _with_line(3, "10.0700,O9-1,0.5,0.3,0.7625,1,0,0,0"),
        ["line 4", "unknown part type 'O9' in 'O9-1' at t=10.070"],
    ),
    "unknown_hand": (
        _with_line(3, "10.0700,hand_third,0.5,0.3,0.9,,,,"),
        ["line 4", "unknown hand 'hand_third'"],
    ),
    "not_unit_quaternion": (
        _with_line(3, "10.0700,O1-1,0.33,-0.2,0.7625,0.5,0,0,0"),
        ["line 4", "O1-1 at t=10.070", "not a unit quaternion"],
    ),
    "two_places_same_instant": (
        _with_line(4, f"{10 + 2 / 30:.4f},O1-1,0.40,0.0,0.7625,1,0,0,0"),
        ["line 5", "O1-1 in two places at once at t=10.067", "mm apart"],
    ),
    "two_places_flicker": (
        HEADER
        + "\n".join(
            f"{10 + i / 30:.4f},O1-1,{0.33 if i % 2 else 0.40},{-0.2 if i % 2 else 0.0},0.7625,"
            "1,0,0,0"
            for i in range(60)
        ),
        ["O1-1 in two places at once around t=", "jumping between"],
    ),
    "released_mid_air": (
        moved_to((0.40, 0.0, 0.81)),
        ["O1-1 released in mid-air above G5 at t=12.000", "above the top of the 0 part(s)"],
    ),
    "set_down_between_cells": (
        moved_to(BETWEEN_G4_G5),
        ["O1-1 set down between", "G4", "G5", "t=12.000"],
    ),
    "set_down_off_the_bench_places": (
        moved_to((0.0, 0.45, 0.7625)),
        ["O1-1 set down outside the grid and the stock at t=12.000"],
    ),
    "starts_on_the_grid": (
        HEADER + "\n".join(rows("O1-1", 10.0, 11.0, G5)),
        ["O1-1 is first seen at G5 at t=10.000", "starts with every part in the stock"],
    ),
    "never_moves": (
        HEADER + "\n".join(rows("O1-1", 10.0, 11.0, SLOT1)),
        ["no manipulation found"],
    ),
}


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _check(code, err, path, words):
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert str(path) in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_csv(tmp_path, capsys, case):
    text, words = CASES[case]
    rec = tmp_path / f"{case}.csv"
    rec.write_text(text)
    out = tmp_path / "demo.yaml"
    code, _, err = _run(capsys, ["segment", str(rec), "-o", str(out)])
    _check(code, err, rec, words)
    assert not out.exists()
    code, _, err = _run(capsys, ["learn", str(rec)])
    _check(code, err, rec, words)


def test_the_good_base_case_segments(tmp_path, capsys):
    rec = tmp_path / "good.csv"
    rec.write_text(GOOD)
    out = tmp_path / "demo.yaml"
    code, _, _ = _run(capsys, ["segment", str(rec), "-o", str(out)])
    assert code == 0
    assert "{action: pick_place, part: O1, to: G5" in out.read_text()


def _bag(tmp_path: Path, storage: str, recorded) -> Path:
    from foon_drake.perceive.bagformat import write_bag

    recording, _ = recorded[("stacking_1", 0)]
    bag = tmp_path / f"bag_{storage}"
    write_bag(recording, bag, storage)
    return bag


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_truncated_bag(tmp_path, capsys, recorded, storage):
    bag = _bag(tmp_path, storage, recorded)
    data = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    with open(data, "r+b") as handle:
        handle.truncate(data.stat().st_size // 2)
    code, _, err = _run(capsys, ["learn", str(bag)])
    _check(code, err, bag, ["truncated bag"])


def test_bag_with_wrong_frame(tmp_path, capsys, recorded):
    from foon_drake.perceive import bagformat

    recording, _ = recorded[("stacking_1", 0)]
    bag = tmp_path / "bag"
    old = bagformat.FRAME_ID
    bagformat.FRAME_ID = "camera"
    try:
        bagformat.write_bag(recording, bag)
    finally:
        bagformat.FRAME_ID = old
    code, _, err = _run(capsys, ["learn", str(bag)])
    _check(code, err, bag, ["frame_id 'camera'", "t=", "topic /demo/"])


def test_directory_that_is_not_a_bag(tmp_path, capsys):
    code, _, err = _run(capsys, ["learn", str(tmp_path)])
    _check(code, err, tmp_path, ["not a ROS 2 bag"])


def test_bad_noise_option(tmp_path, capsys):
    demo = Path(__file__).resolve().parents[2] / "plans" / "demos" / "stacking_1.yaml"
    code, _, err = _run(
        capsys, ["record", str(demo), "-o", str(tmp_path / "r.csv"), "--noise", "limit,fog=1"]
    )
    _check(code, err, "--noise", ["unknown noise setting 'fog=1'"])
    assert not (tmp_path / "r.csv").exists()


def test_unrecordable_demo(tmp_path, capsys):
    demo = tmp_path / "four_o1.yaml"
    steps = "\n".join(f"  - {{action: pick_place, part: O1, to: G{i + 1}}}" for i in range(4))
    demo.write_text(f"task: t\ngoal: {{G1: [O1], G2: [O1], G3: [O1], G4: [O1]}}\nsteps:\n{steps}\n")
    code, _, err = _run(capsys, ["record", str(demo), "-o", str(tmp_path / "r.csv")])
    _check(code, err, demo, ["step 4", "the stock holds 3 O1"])


def test_real_process_one_line_no_traceback(tmp_path):
    rec = tmp_path / "unsorted.csv"
    rec.write_text(CASES["unsorted_time"][0])
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "foon_drake",
            "plan",
            "plans/tasks/stacking.yaml",
            "--demos",
            str(rec),
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert f"{rec}: line 21: O1-1: time runs backwards" in proc.stderr

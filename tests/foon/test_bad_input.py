"""Bad input never gives a traceback: one line on stderr naming the file and the line or
step, exit status 2, and no output file (an old one stays untouched)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from foon_drake.cli import main

from .conftest import PLANS

GOOD_STEPS = """task: stacking
goal: {G5: [O1, O2, O3]}
steps:
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
  - {action: pick_place, part: O3, to: G5}
"""

BAD_DEMOS = {
    "malformed_yaml": ("task: stacking\ngoal: {G5: [O1, O2\nsteps: []\n", "malformed YAML", "line"),
    "not_a_mapping": ("- just\n- a list\n", "mapping", "line 1"),
    "missing_goal": (
        "task: stacking\nsteps:\n  - {action: pick_place, part: O1, to: G5}\n",
        "missing key 'goal'",
        None,
    ),
    "missing_steps": ("task: stacking\ngoal: {G5: [O1]}\n", "missing key 'steps'", None),
    "missing_key_in_step": (
        GOOD_STEPS.replace("part: O2, ", ""),
        "needs key 'part'",
        "line 5, step 2",
    ),
    "unknown_action": (
        GOOD_STEPS.replace("action: pick_place, part: O2", "action: throw, part: O2"),
        "unknown action 'throw'",
        "line 5, step 2",
    ),
    "unknown_part": (
        GOOD_STEPS.replace("part: O3", "part: O9"),
        "unknown part 'O9'",
        "line 6, step 3",
    ),
    "unknown_cell": (
        GOOD_STEPS.replace("part: O1, to: G5", "part: O1, to: G10"),
        "unknown cell 'G10'",
        "line 4, step 1",
    ),
    "unknown_goal_cell": (
        GOOD_STEPS.replace("{G5: [O1, O2, O3]}", "{X1: [O1]}"),
        "unknown cell 'X1'",
        "line 2",
    ),
    "move_from_empty": (
        GOOD_STEPS + "  - {action: move, from: G2, to: G3}\n",
        "cell G2 is empty",
        "line 7, step 4",
    ),
    "switch_one_part": (
        "task: t\ngoal: {G5: [O1]}\nsteps:\n  - {action: pick_place, part: O1,"
        " to: G5}\n  - {action: switch, at: G5}\n",
        "holds only O1",
        "line 5, step 2",
    ),
    "goal_not_reached": (
        GOOD_STEPS.replace("{G5: [O1, O2, O3]}", "{G5: [O1, O2]}"),
        "not in its goal",
        "step 3",
    ),
    "extra_key": (
        GOOD_STEPS.replace("part: O3, to: G5", "part: O3, to: G5, speed: 3"),
        "takes no key 'speed'",
        "line 6, step 3",
    ),
}


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("case", sorted(BAD_DEMOS))
def test_bad_demonstration(tmp_path, capsys, case):
    text, message, where = BAD_DEMOS[case]
    demo = tmp_path / f"{case}.yaml"
    demo.write_text(text)
    out = tmp_path / "foon.json"
    out.write_text("old content")
    code, _, err = _run(capsys, ["learn", str(demo), "-o", str(out)])
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(demo) in lines[0] and message in lines[0]
    if where:
        assert where in lines[0]
    assert "Traceback" not in err
    assert out.read_text() == "old content"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


BAD_GOALS = {
    "unknown_cell": ("task: x\ngoal: {G0: [O1]}\n", "unknown cell 'G0'"),
    "unknown_part": ("task: x\ngoal: {G5: [O1, Q2]}\n", "unknown part 'Q2'"),
    "empty_goal": ("task: x\ngoal: {}\n", "non-empty mapping"),
    "malformed": ("task: x\ngoal: [\n", "malformed YAML"),
    "no_goal": ("task: x\n", "missing key 'goal'"),
    "no_task": ("goal: {G5: [O1]}\n", "missing key 'task'"),
}


@pytest.mark.parametrize("case", sorted(BAD_GOALS))
def test_bad_goal(tmp_path, capsys, case):
    text, message = BAD_GOALS[case]
    goal = tmp_path / "goal.yaml"
    goal.write_text(text)
    code, out, err = _run(
        capsys, ["plan", str(goal), "--demos", str(PLANS / "demos" / "stacking_1.yaml"), "--json"]
    )
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert str(goal) in err and message in err


BAD_JSON = {
    "truncated": ('{"format": "foon-drake", "version": 1, "units": [', "malformed JSON"),
    "wrong_format": ('{"format": "other"}', "not a foon-drake FOON file"),
    "bad_version": ('{"format": "foon-drake", "version": 7, "units": []}', "version 7"),
    "bad_node": (
        '{"format": "foon-drake", "version": 1, "units": [{"motion": {"action": '
        '"pick_place", "parts": ["O1"], "from": "stock", "to": "G1", "onto": []}, '
        '"inputs": ["O1@stock"], "outputs": ["O1@G99"]}]}',
        "bad object state",
    ),
    "inconsistent": (
        '{"format": "foon-drake", "version": 1, "units": [{"motion": {"action": '
        '"pick_place", "parts": ["O1"], "from": "stock", "to": "G1", "onto": []},'
        ' "inputs": ["O1@stock"], "outputs": ["O2@G1"]}]}',
        "not a consistent",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_JSON))
def test_bad_foon_json(tmp_path, capsys, case):
    text, message = BAD_JSON[case]
    path = tmp_path / "foon.json"
    path.write_text(text)
    code, _, err = _run(capsys, ["convert", str(path), str(tmp_path / "out.txt")])
    assert code == 2
    assert str(path) in err and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out.txt").exists()


def test_missing_file_and_bad_suffix(tmp_path, capsys):
    code, _, err = _run(capsys, ["learn", str(tmp_path / "nope.yaml")])
    assert code == 2 and "file not found" in err
    code, _, err = _run(
        capsys, ["learn", str(PLANS / "demos" / "stacking_1.yaml"), "-o", str(tmp_path / "x.docx")]
    )
    assert code == 2 and "unknown output type" in err
    assert not (tmp_path / "x.docx").exists()


def test_usage_error_is_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan"])
    assert exc.value.code == 2


def test_no_traceback_from_the_real_command(tmp_path):
    demo = tmp_path / "bad.yaml"
    demo.write_text(BAD_DEMOS["move_from_empty"][0])
    proc = subprocess.run(
        [sys.executable, "-m", "foon_drake", "learn", str(demo)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert Path(demo).name in proc.stderr


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.rstrip().rsplit("//", 1)[0], "line"),  # truncated: last unit lacks //
        (lambda t: t.replace("M1\t", "M1 garbage\t", 1).replace("pick_place", "juggle", 1), "line"),
        (lambda t: t.replace("[G1]", "[G42]", 1), "line"),
    ],
    ids=["truncated", "garbled_motion", "unknown_cell"],
)
def test_bad_foon_text_via_cli(tmp_path, capsys, edit, message):
    good = tmp_path / "good.txt"
    assert (
        main(
            ["learn", *[str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))], "-o", str(good)]
        )
        == 0
    )
    capsys.readouterr()
    bad = tmp_path / "bad.txt"
    bad.write_text(edit(good.read_text()))
    out = tmp_path / "out.json"
    code, _, err = _run(capsys, ["convert", str(bad), str(out)])
    assert code == 2
    assert str(bad) in err and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()

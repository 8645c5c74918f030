"""The main job with the real motion level: goal -> plan -> trajectories -> physics -> report."""

from __future__ import annotations

import importlib.util
import json

import pytest

from .conftest import REPO, run_cli

pytestmark = pytest.mark.drake

HAVE_MOTION = importlib.util.find_spec("foon_drake.motion.planner") is not None


@pytest.mark.skipif(
    not HAVE_MOTION, reason="the motion level (foon_drake.motion.planner) is missing"
)
@pytest.mark.slow
def test_run_goal_end_to_end_kinematic_preview(tmp_path):
    """`run` wiring: learn, retrieve, motion level, playback (fast), report files."""
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    proc = run_cli(
        "run",
        str(REPO / "plans" / "tasks" / "stacking.yaml"),
        "--demos",
        *demos,
        "-o",
        str(tmp_path),
        "--kinematic",
        "--no-progress",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))
    (task,) = report["tasks"]
    assert task["task"] == "stacking" and task["goal_reached"]
    assert task["mode"] == "kinematic (playback, no physics)"
    assert task["integrated_weight"] == pytest.approx(0.625, abs=0.001)  # Table I, stage 3
    assert [s["part"] for s in task["steps"]] == ["O1", "O2", "O3"]
    placed = sorted((p["where"], p["part"]) for p in task["parts"] if p["goal_part"])
    assert placed == [("G5 level 1", "O1"), ("G5 level 2", "O2"), ("G5 level 3", "O3")]
    assert all(p["position_error_mm"] < 5 for p in task["parts"]) and task["stock_untouched"]
    assert all(g["held"] for g in task["grasps"])
    timed = json.loads((tmp_path / task["timed"]).read_text(encoding="utf-8"))
    assert timed["total_duration"] == pytest.approx(task["total_duration"])
    for name in [task["html"], *task["png"]]:
        assert (tmp_path / name).is_file()
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "goal reached" in md and task["html"] in md


@pytest.mark.slow
def test_run_replans_around_a_motion_the_robot_cannot_execute(tmp_path):
    """Stage 1 (the stacking demos only) on a workcell with 36 mm blocks: the best plan
    repeats demonstration 1, whose component move the fingers cannot reach under; its W_SR
    becomes 0.01, retrieval runs again and the robot executes demonstration 2 (with the
    dual-arm switch) instead."""
    from tests.motion.conftest import write_big_block_layout

    layout = write_big_block_layout(tmp_path)
    demos = [str(REPO / "plans" / "demos" / f"stacking_{i}.yaml") for i in (1, 2, 3)]
    proc = run_cli(
        "run",
        str(REPO / "plans" / "tasks" / "stacking.yaml"),
        "--demos",
        *demos,
        "--layout",
        str(layout),
        "-o",
        str(tmp_path / "out"),
        "--kinematic",
        "--no-progress",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "W_SR set to 0.01: O1,O2@G1 -[move O1,O2 G1->G5]->" in proc.stdout
    report = json.loads((tmp_path / "out" / "report.json").read_text(encoding="utf-8"))
    assert report["first_plan_integrated_weight"] == pytest.approx(0.478, abs=0.001)
    assert report["retrieval_rounds"] == 2
    assert list(report["penalised_units"]) == ["O1,O2@G1 -[move O1,O2 G1->G5]-> O1,O2@G5"]
    (task,) = report["tasks"]
    assert task["goal_reached"]
    assert [s["action"] for s in task["steps"]] == [
        "pick_place",
        "pick_place",
        "switch",
        "pick_place",
    ]
    assert task["integrated_weight"] == pytest.approx(0.050, abs=0.001)  # Table III, 2nd


@pytest.mark.slow
def test_component_move_in_physics(tmp_path):
    """Stage 1 on the shipped workcell: demonstration 1 as the paper's robot executed it
    (Fig. 10) - O2 on O1 built at G1, the component moved to G5 with O2 loose on top (held
    only by friction on O1), then O3 - simulated with contact, goal checked."""
    demos = [str(REPO / "plans" / "demos" / f"stacking_{i}.yaml") for i in (1, 2, 3)]
    proc = run_cli(
        "run",
        str(REPO / "plans" / "tasks" / "stacking.yaml"),
        "--demos",
        *demos,
        "-o",
        str(tmp_path),
        "--no-progress",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))
    assert report["retrieval_rounds"] == 1 and not report["penalised_units"]
    (task,) = report["tasks"]
    assert task["mode"].startswith("physics") and task["goal_reached"]
    assert [s["action"] for s in task["steps"]][2] == "move"
    assert all(g["held"] for g in task["grasps"])
    placed = sorted((p["where"], p["part"]) for p in task["parts"] if p["goal_part"])
    assert placed == [("G5 level 1", "O1"), ("G5 level 2", "O2"), ("G5 level 3", "O3")]
    assert all(p["position_error_mm"] < 5 for p in task["parts"] if p["goal_part"])


@pytest.mark.skipif(
    not HAVE_MOTION, reason="the motion level (foon_drake.motion.planner) is missing"
)
@pytest.mark.slow
def test_demo_builds_both_paper_tasks_in_physics(tmp_path):
    """The acceptance run: Tables I-III, then both optimal plans simulated with contact."""
    proc = run_cli("demo", "-o", str(tmp_path), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))
    tasks = {t["task"]: t for t in report["tasks"]}
    assert set(tasks) == {"stacking", "shape"} and report["goal_reached"]
    assert tasks["stacking"]["integrated_weight"] == pytest.approx(0.625, abs=0.001)
    assert tasks["shape"]["integrated_weight"] == pytest.approx(0.595, abs=0.001)
    shape = sorted((p["where"], p["part"]) for p in tasks["shape"]["parts"] if p["goal_part"])
    assert shape == [
        ("G1 level 1", "O3"),
        ("G5 level 1", "O1"),
        ("G5 level 2", "O2"),
        ("G7 level 1", "O3"),
    ]
    for t in tasks.values():
        assert t["mode"] == "physics" and t["goal_reached"] and t["stock_untouched"]
        assert all(p["ok"] and p["position_error_mm"] < 5 for p in t["parts"])
        assert t["total_duration"] > 0 and t["simulated_seconds"] >= t["total_duration"]
        for name in [t["html"], *t["png"]]:
            assert (tmp_path / name).stat().st_size > 10_000
    assert report["tables"]["table1"][2]["stacking"]["functional_units"] == 3
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "Table I" in md and "## Task shape" in md and "shape.html" in md


def test_report_markdown_lists_outcome_and_links(tmp_path):
    """report.md renders the typed result: a failed task names its reason and links its
    files (a failing physics run of a real plan is built by test_simulate; here the
    rendering alone, from a result whose parts are made up)."""
    from types import SimpleNamespace

    from foon_drake.execute.report import Report, TaskRun, report_markdown

    sim = SimpleNamespace(
        goal_reached=False,
        mode="physics",
        outcome=SimpleNamespace(
            reason="step 2 (pick_place O2 stock->G5): O2 (block_08_O2) not held by gripper l",
            parts=[],
        ),
        simulated_seconds=10.2,
        wall_seconds=12.0,
        speed=0.85,
        grasps=[],
        tracking=[],
        carried=[],
    )
    files = SimpleNamespace(
        html=tmp_path / "stacking.html",
        pngs=[tmp_path / "a.png"],
        result_json=tmp_path / "stacking_result.json",
    )
    timed = SimpleNamespace(total_duration=9.7, steps=[], schedule=None)
    run = TaskRun("stacking", 0.625, timed, tmp_path / "stacking_timed.json", sim, files, 11.0, 3)
    md = report_markdown(Report([run], 30.0, tables="TABLES"))
    assert "**NOT reached**: step 2 (pick_place O2 stock->G5)" in md
    assert "[stacking.html](stacking.html)" in md and "TABLES" in md


def test_the_report_says_how_many_steps_had_no_return_home():
    """schedule_sentence: the makespan beside the same steps one after another, the bound,
    and the linked steps (only when there are any)."""
    from types import SimpleNamespace

    from foon_drake.execute.report import schedule_sentence
    from foon_drake.timed.reader import ScheduleSummary

    def sentence(linked: int) -> str:
        summary = ScheduleSummary("dual", 8.95, 3.79, linked)
        return schedule_sentence(SimpleNamespace(schedule=summary, total_duration=5.162))

    assert sentence(0) == (
        "5.16 s with both arms at once (the same steps one after another: 8.95 s; "
        "lower bound 3.79 s)"
    )
    assert sentence(1).endswith("; 1 step without a return home before it)")
    assert sentence(2).endswith("; 2 steps without a return home before it)")


def test_the_report_and_the_reader_know_one_arm_at_a_time():
    """A TIMED.json of `--schedule one-at-a-time` reads back with its kind, and the report
    says one arm moved at a time; an unknown kind is refused naming the three."""
    from types import SimpleNamespace

    from foon_drake.errors import InputError
    from foon_drake.execute.report import schedule_sentence
    from foon_drake.timed.reader import ScheduleSummary, _schedule

    node = {"kind": "one-at-a-time", "sequential_duration": 8.058, "lower_bound": 3.829}
    summary = _schedule({"schedule": node}, "t.json")
    assert summary.kind == "one-at-a-time"
    text = schedule_sentence(SimpleNamespace(schedule=summary, total_duration=6.421))
    assert text.startswith("6.42 s one arm moving at a time (the same steps one after another")
    dual = ScheduleSummary("dual", 8.058, 3.829, 0)
    assert "both arms at once" in schedule_sentence(
        SimpleNamespace(schedule=dual, total_duration=4.585)
    )
    with pytest.raises(InputError, match="'dual', 'one-at-a-time' or 'sequential', got 'both'"):
        _schedule({"schedule": dict(node, kind="both")}, "t.json")

"""The motion level end to end with real Drake: plans, TIMED.json, independent re-checks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from foon_drake.workcell.model import Arm

from ..cli import cli
from ..timed_kinematics import carried_tracks

pytestmark = pytest.mark.drake
REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_timed_json_format(timed_two_steps) -> None:
    _plan, timed, rc = timed_two_steps
    assert rc == 0 and timed["ok"] and timed["failure"] is None
    for key in (
        "task",
        "total_duration",
        "planning_seconds",
        "steps",
        "trajectory",
        "layout",
        "initial_stock",
    ):
        assert key in timed
    assert timed["initial_stock"]["1"] == "O1"
    steps = timed["steps"]
    assert [s["part"] for s in steps] == ["O1", "O2"]
    assert steps[1]["start_time"] == pytest.approx(
        steps[0]["start_time"] + steps[0]["duration"], abs=1e-3
    )
    assert timed["total_duration"] == pytest.approx(sum(s["duration"] for s in steps), abs=1e-3)
    for s in steps:
        assert s["arm"] in ("left", "right") and s["checks"]["collision_free"]
        assert (
            s["checks"]["max_velocity_ratio"] <= 1.01
            and s["checks"]["max_acceleration_ratio"] <= 1.01
        )
        (g,) = s["grasps"]
        assert g["to_cell"] == "G5" and g["part"] == s["part"] and "from_slot" in g
        assert s["start_time"] < g["t_close"] < g["t_closed"] < g["t_open"] < g["t_opened"]
    assert steps[1]["grasps"][0]["to_level"] == 2
    names = timed["trajectory"]["joint_names"]
    assert len(names) == 18 and {"gripper_r_joint", "gripper_l_joint_m", "yumi_joint_7_l"} <= set(
        names
    )
    t = np.array(timed["trajectory"]["t"])
    assert np.allclose(np.diff(t)[:-1], 0.01, atol=1e-6) and t[-1] == pytest.approx(
        timed["total_duration"], abs=1e-3
    )


@pytest.mark.slow
def test_chosen_is_the_minimum_valid_candidate(timed_two_steps) -> None:
    _plan, timed, _ = timed_two_steps
    for s in timed["steps"]:
        valid = [c for c in s["candidates"] if c["valid"]]
        # branch and bound chooses by rest-to-rest duration; the chosen one is then fused
        # (continuous.py), never slower
        rest = s["rest_to_rest_duration"] or s["duration"]
        assert valid and rest == pytest.approx(min(c["duration"] for c in valid), abs=1e-3)
        assert s["duration"] <= rest + 1e-9
        for c in valid:  # the bound really is a lower bound
            assert c["lower_bound"] <= c["duration"] + 1e-6
        for c in s["candidates"]:
            if (c["reason"] or "").startswith("pruned: lower bound"):
                assert c["lower_bound"] >= s["duration"] - 1e-3


@pytest.mark.slow
def test_branch_and_bound_equals_exhaustive_evaluation(two_step_plan) -> None:
    """Every right-arm candidate of the first step (>= 16: slots x grasp yaws x placement
    yaws), planned exhaustively without pruning and by branch and bound: the same choice."""
    from foon_drake.motion.candidates.candidate import IkSolver
    from foon_drake.motion.candidates.situation import SceneCache, WorldState
    from foon_drake.motion.candidates.transfer import transfer_candidates
    from foon_drake.motion.choice.evaluate import CandidatePlanner, evaluate_candidates
    from foon_drake.motion.commands import read_plan
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import load_layout

    cfg = load_motion_config()
    layout = load_layout()
    cache = SceneCache(layout)
    state = WorldState.initial(layout, cache.get([]).scene.home_positions())
    _task, _goal, steps = read_plan(two_step_plan, "p")
    ik = IkSolver(layout, cache, cfg)
    cands, _bad = transfer_candidates(steps[0], state, layout, ik, cfg, arms=[Arm.RIGHT])
    assert len(cands) >= 16
    planner = CandidatePlanner(layout, cfg)
    full = evaluate_candidates(cands, planner, prune=False)
    pruned = evaluate_candidates(cands, planner, prune=True)
    assert all(r.planned for r in full), [(r.name, r.reason) for r in full if not r.planned]
    assert not any(r.pruned for r in full)
    best_full = min((r for r in full if r.valid), key=lambda r: r.duration)
    best_pruned = min((r for r in pruned if r.valid), key=lambda r: r.duration)
    assert best_pruned.name == best_full.name
    assert best_pruned.duration == pytest.approx(best_full.duration, abs=1e-9)
    assert sum(r.pruned for r in pruned) >= len(cands) // 2  # the bound does the work
    for r in full:  # the bound is a bound
        if r.valid:
            assert r.lower_bound <= r.duration + 1e-9


def _phase_world(layout, stock, cells, held, fingers):
    from foon_drake.workcell.blocks import PlacedBlock, block_pose_in_cell, block_pose_in_slot
    from foon_drake.workcell.scene import build_planning_scene

    blocks = [PlacedBlock(f"s{k}", p, block_pose_in_slot(layout, k)) for k, p in stock.items()]
    for c, parts in cells.items():
        for i, p in enumerate(parts):
            blocks.append(
                PlacedBlock(f"c{c}{i}", p, block_pose_in_cell(layout, c, i + 1, p, below=parts[:i]))
            )
    scene = build_planning_scene(
        layout, obstacles=blocks, held=held or None, finger_opening=fingers
    )
    ctx = scene.diagram.CreateDefaultContext()
    return scene, scene.plant.GetMyMutableContextFromRoot(ctx)


def _world_at(timed: dict, ti: float):
    """(stock, cells, held, in_grip_transition) at time ``ti``, replayed from the grasp events
    alone: a grasp takes its parts from a slot or from the top of a cell's stack when the
    fingers start closing, and puts them on the target stack when they have opened."""
    stock = {int(k): p for k, p in timed["initial_stock"].items()}
    cells: dict[str, list[str]] = {}
    held: dict[str, list[str]] = {}
    transition = False
    events = []
    for s in timed["steps"]:
        for g in s["grasps"]:
            events += [(g["t_close"], 0, g), (g["t_opened"], 1, g)]
            if g["t_close"] <= ti < g["t_closed"] or g["t_open"] <= ti < g["t_opened"]:
                transition = True  # fingers closing on / opening from the block: contact
    for time, kind, g in sorted(events, key=lambda e: (e[0], e[1])):
        if time > ti:
            break
        parts = list(g.get("parts") or [g["part"]])
        arm = Arm.parse(g["arm"]).value
        if kind == 0:
            if "from_slot" in g:
                assert stock.pop(g["from_slot"]) == parts[0]
            else:
                stack = cells[g["from_cell"]]
                assert stack[g["level"] - 1 :] == parts, (stack, g)
                del stack[g["level"] - 1 :]
            held[arm] = parts
        else:
            stack = cells.setdefault(g["to_cell"], [])
            assert len(stack) + 1 == g["to_level"], (stack, g)
            stack += parts
            del held[arm]
    return stock, {c: p for c, p in cells.items() if p}, held, transition


def tcp_by_finite_differences(layout, t: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """Largest TCP speed and acceleration of either arm from the 100 Hz samples alone:
    forward kinematics of an empty planning scene, then first and second differences."""
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(layout)
    ctx = scene.plant.CreateDefaultContext()
    speed = acc = 0.0
    for arm in ("r", "l"):
        frame = scene.tcp_frame(arm)
        p = []
        for row in q:
            scene.plant.SetPositions(ctx, row)
            p.append(frame.CalcPoseInWorld(ctx).translation())
        p = np.array(p)
        dt = np.diff(t)[:, None]
        v = np.diff(p, axis=0) / dt
        a = np.diff(v, axis=0) / dt[1:]
        speed = max(speed, float(np.max(np.linalg.norm(v, axis=1))))
        acc = max(acc, float(np.max(np.linalg.norm(a[:-1], axis=1))))
    return speed, acc


def recheck_timed(timed: dict) -> int:
    """Re-check a TIMED.json alone: limits by finite differences, collisions in scenes rebuilt
    from the grasp events (not the planner's scenes or checker). Returns samples checked."""
    from foon_drake.workcell.layout import load_layout
    from foon_drake.workcell.model import arm_limits

    layout = load_layout(REPO / timed["layout"])
    names = timed["trajectory"]["joint_names"]
    t = np.array(timed["trajectory"]["t"])
    q = np.array(timed["trajectory"]["q"])
    lim = {a: arm_limits(a) for a in ("r", "l")}
    lo = np.concatenate([lim["r"]["q_lower"], lim["l"]["q_lower"], [0] * 4])
    hi = np.concatenate([lim["r"]["q_upper"], lim["l"]["q_upper"], [0.025] * 4])
    vmax = np.concatenate([lim["r"]["v_upper"], lim["l"]["v_upper"], [0.025] * 4])
    amax = np.concatenate([lim["r"]["a_upper"], lim["l"]["a_upper"], [0.5] * 4])
    order = [f"yumi_joint_{s}_{a}" for a in ("r", "l") for s in ("1", "2", "7", "3", "4", "5", "6")]
    order += ["gripper_r_joint", "gripper_r_joint_m", "gripper_l_joint", "gripper_l_joint_m"]
    q = q[:, [names.index(n) for n in order]]
    assert np.all(q >= lo - 1e-7) and np.all(q <= hi + 1e-7)
    dt = np.diff(t)[:, None]
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt[1:]
    assert np.max(np.abs(v) / vmax) <= 1.01
    assert np.max(np.abs(a[:-1]) / amax) <= 1.01  # the last interval is shorter than 10 ms
    tcp_speed, tcp_acc = tcp_by_finite_differences(layout, t, q[:, :14])
    assert tcp_speed <= 1.5 * 1.02, tcp_speed  # ABB: 1.5 m/s
    assert tcp_acc <= 11.0 * 1.02, tcp_acc  # ABB: 11 m/s^2
    for track in carried_tracks(layout, timed):  # and every block the grippers carry
        speed, acc = track.peaks()
        assert speed <= 1.5 * 1.02 and acc <= 11.0 * 1.02, (track.name, speed, acc)
    worlds = {}
    checked = 0
    for i, ti in enumerate(t):
        st, ce, held, transition = _world_at(timed, float(ti))
        if transition:
            continue
        fingers = {"r": float(q[i, 14]), "l": float(q[i, 16])}
        key = (
            tuple(sorted(st.items())),
            tuple((c, tuple(p)) for c, p in sorted(ce.items())),
            tuple(sorted((k, tuple(v)) for k, v in held.items())),
            tuple(round(f, 5) for f in fingers.values()),
        )
        if key not in worlds:
            worlds[key] = _phase_world(
                layout, st, ce, held, {a: f for a, f in fingers.items() if a not in held}
            )
        scene, ctx = worlds[key]
        scene.plant.SetPositions(ctx, q[i, :14])
        query = scene.plant.get_geometry_query_input_port().Eval(ctx)
        inspector = query.inspector()
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.001):
            na = scene.plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A)).name()
            nb = scene.plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B)).name()
            touching_support = ("held" in na) != ("held" in nb) and not any(
                x.startswith(("yumi", "gripper")) for x in (na, nb)
            )
            limit = -0.0005 if touching_support else 0.0
            assert pair.distance > limit, (ti, na, nb, pair.distance)
        checked += 1
    assert checked > 0.7 * len(t)  # the rest: fingers closing on / opening from a block
    return checked


@pytest.mark.slow
def test_independent_recheck_of_timed_json(timed_two_steps) -> None:
    _plan, timed, _ = timed_two_steps
    assert recheck_timed(timed) > 0


@pytest.mark.slow
def test_independent_recheck_of_component_and_switch_plans(tmp_path) -> None:
    """Stage 1's demonstration 1 (a component move) and 2 (a dual-arm switch), planned by the
    CLI and re-checked the same way: the held component and the part held aside are in the
    rebuilt scenes."""
    for demo in ("stacking_1", "stacking_2"):
        plan = _run(
            [
                "plan",
                str(REPO / "plans/tasks/stacking.yaml"),
                "--demos",
                str(REPO / "plans/demos" / f"{demo}.yaml"),
                "-o",
                str(tmp_path / "p.json"),
            ]
        )
        assert plan.returncode == 0, plan.stderr
        out = tmp_path / f"{demo}_timed.json"
        proc = _run(
            [
                *("motion", str(tmp_path / "p.json"), "-o", str(out), "--workers", "2"),
                *("--no-progress", "--schedule", "sequential"),  # recheck_timed: step by step
            ]
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        timed = json.loads(out.read_text())
        kinds = {s["action"] for s in timed["steps"]}
        assert ("move" if demo == "stacking_1" else "switch") in kinds
        assert recheck_timed(timed) > 0


def _run(args, cwd=REPO):
    return cli(*args, cwd=cwd)  # in-process (tests/cli.py)


def test_bad_input_exit_2(tmp_path, two_step_plan) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    r = _run(["motion", str(bad), "-o", str(tmp_path / "o.json"), "--no-progress"])
    assert r.returncode == 2 and "malformed JSON" in r.stderr and "Traceback" not in r.stderr
    plan = json.loads(json.dumps(two_step_plan))
    plan["plan"]["steps"][0]["part"] = "O9"
    p = tmp_path / "unknown.json"
    p.write_text(json.dumps(plan))
    r = _run(["motion", str(p), "-o", str(tmp_path / "o.json"), "--no-progress"])
    assert (
        r.returncode == 2
        and "unknown part 'O9'" in r.stderr
        and len(r.stderr.strip().splitlines()) == 1
    )
    assert not (tmp_path / "o.json").exists()


@pytest.mark.slow
def test_cell_out_of_reach_is_reported(tmp_path, two_step_plan) -> None:
    text = (REPO / "plans" / "workcell.yaml").read_text()
    text = text.replace("size: [1.00, 1.20, 0.04]", "size: [2.00, 1.20, 0.04]")
    text = text.replace("centre_xy: [0.20, 0.0]", "centre_xy: [0.70, 0.0]")
    text = text.replace("centre_xy: [0.40, 0.0]        # G5", "centre_xy: [1.30, 0.0]        # G5")
    layout = tmp_path / "far.yaml"
    layout.write_text(text)
    plan = tmp_path / "plan.json"
    one = json.loads(json.dumps(two_step_plan))
    one["plan"]["steps"] = one["plan"]["steps"][:1]
    plan.write_text(json.dumps(one))
    out = tmp_path / "timed.json"
    r = _run(["motion", str(plan), "-o", str(out), "--layout", str(layout), "--no-progress"])
    assert r.returncode == 1, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "step 1 (pick_place O1 stock->G5) cannot be executed: unreachable" in last
    assert "Traceback" not in r.stderr
    data = json.loads(out.read_text())
    assert not data["ok"] and not data["steps"][0]["valid"]
    assert all(not c["valid"] for c in data["steps"][0]["candidates"])
    assert math.isclose(data["total_duration"], 0.0)


@pytest.mark.slow
def test_dual_arm_switch() -> None:
    """Build O2,O1 in G5, then swap them with both arms: A holds O1 aside, B lifts O2, A puts
    O1 down, B puts O2 on top."""
    from foon_drake.foon.model import Action, AssemblyState, Motion
    from foon_drake.motion.candidates.steps import MotionStep
    from foon_drake.motion.planner import plan_motions
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import load_layout

    steps = [
        MotionStep(0, Motion(Action.PICK_PLACE, ("O2",), "stock", "G5")),
        MotionStep(1, Motion(Action.PICK_PLACE, ("O1",), "stock", "G5", ("O2",))),
        MotionStep(2, Motion(Action.SWITCH, ("O2", "O1"), "G5", "G5")),
    ]
    # the same call as tests/execute/test_switch_physics.py, so the session plans it once
    goal = AssemblyState.from_mapping({"G5": ("O1", "O2")})
    timed = plan_motions("switch", steps, load_layout(), goal=goal, workers=2, progress=False)
    assert timed.ok, timed.failure_line()
    data = timed_document(timed)
    sw = data["steps"][2]
    assert sw["arm"] == "both" and sw["at"] == "G5"
    first, second = sw["grasps"]
    assert {first["arm"], second["arm"]} == {"right", "left"}
    assert (first["part"], first["level"], first["to_level"]) == ("O1", 2, 1)
    assert (second["part"], second["level"], second["to_level"]) == ("O2", 1, 2)
    assert first["t_closed"] < second["t_close"] < second["t_closed"] < first["t_open"]
    assert first["t_opened"] < second["t_open"]
    arms = {s["arm"] for s in sw["segments"]}
    assert arms == {"right", "left"}
    assert sw["duration"] == pytest.approx(sum(s["duration"] for s in sw["segments"]), abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stacking", "shape", "component_move"])
def test_independent_recheck_of_the_paper_plans(reference_plans, name) -> None:
    """The stage-3 optima and the stage-1 component move: every 100 Hz sample within joint
    limits (velocity, acceleration 1 %) and ABB's TCP limits (2 %), no collision - recomputed
    from TIMED.json alone."""
    from foon_drake.timed.writer import timed_document

    timed = timed_document(reference_plans[name])
    assert timed["ok"]
    assert recheck_timed(json.loads(json.dumps(timed))) > 0
    for step in timed["steps"]:
        assert step["checks"]["max_tcp_speed_m_s"] <= 1.5 * 1.01
        assert step["checks"]["max_tcp_acceleration_m_s2"] <= 11.0 * 1.01


@pytest.mark.slow
def test_two_workers_build_the_same_candidates_and_choice(two_step_plan) -> None:
    """With a pool the left arm's IK runs in a worker: the same candidates (names and lower
    bounds) and the same chosen trajectory as one process."""
    from foon_drake.motion.commands import read_plan
    from foon_drake.motion.planner import plan_motions
    from foon_drake.workcell.layout import load_layout

    task, _goal, steps = read_plan(two_step_plan, "p")
    layout = load_layout()
    one, two = (plan_motions(task, steps[:1], layout, workers=w, progress=False) for w in (1, 2))
    (a,), (b,) = one.steps, two.steps
    assert sorted((c.name, c.lower_bound) for c in a.candidates) == sorted(
        (c.name, c.lower_bound) for c in b.candidates
    )
    assert a.chosen.name == b.chosen.name
    assert a.duration == pytest.approx(b.duration, abs=1e-9)

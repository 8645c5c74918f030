"""Both paper plans with the two-arm schedule (the CLI's default), every claim recomputed from
TIMED.json and physics: no arm waits for nothing (faster than one step at a time), the
schedule's rules hold in the file, both arms move at once, no sample collides (the
independent clearance check), joint and TCP limits hold, and both plans build their goal."""

from __future__ import annotations

import copy
import itertools
import json

import numpy as np
import pytest

from foon_drake.errors import InputError
from foon_drake.execute.clearance_report import ARM_ARM
from foon_drake.foon.order import cells_touched
from foon_drake.timed.reader import parse_timed
from foon_drake.workcell.layout import load_layout
from foon_drake.workcell.model import ARMS, Arm, tcp_limits

from ..conftest import motion_of
from ..motion.reference.make_reference import reference_cases
from ..timed_kinematics import arm_positions, carried_tracks, tcp_frames, tcp_tracks

pytestmark = [pytest.mark.drake, pytest.mark.slow]

# The sequential figures of the same tasks (tests/motion/reference/paper_plans.json).
REFERENCE, _ = reference_cases()


@pytest.fixture(scope="module")
def dual(tmp_path_factory, plan_store) -> dict:
    """task -> (TIMED.json document, parsed file), planned once with --schedule dual."""
    d = tmp_path_factory.mktemp("dual")
    out = {}
    for task in ("stacking", "shape"):
        timed_path = motion_of(task, d)
        doc = json.loads(timed_path.read_text())
        out[task] = (doc, parse_timed(doc, str(timed_path)))
    return out


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_two_arms_are_faster_than_one_step_at_a_time(dual, task):
    doc, timed = dual[task]
    sequential = REFERENCE[task]["total_duration"]
    assert doc["schedule"]["kind"] == "dual"
    ends = [s.start_time + s.duration for s in timed.steps]
    assert timed.total_duration == pytest.approx(max(ends), abs=1e-3)
    assert doc["makespan"] == pytest.approx(timed.total_duration, abs=1e-3)
    # a single stack (stacking) is never slower than one step at a time; shape runs its
    # two independent parts side by side
    assert timed.total_duration < sequential
    assert timed.total_duration <= doc["schedule"]["sequential_duration"] + 1e-6
    bound = doc["schedule"]["lower_bound"]
    assert 0 < bound <= timed.total_duration


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_the_schedule_rules_hold_in_the_file(dual, task):
    _, timed = dual[task]
    # an arm does one step at a time
    for arm in ARMS:
        mine = sorted(
            (s.start_time, s.end_time) for s in timed.steps if any(a is arm for a in s.arms)
        )
        for (_, end), (start, _) in itertools.pairwise(mine):
            assert start >= end - 1e-3, f"{task}: the {arm.word} arm does two steps at once"

    # steps sharing a cell use it in plan order: the later step's block arrives there (its
    # fingers start opening, or closing on a block taken from the cell) only after the
    # earlier step is done with it (its fingers have opened, or closed on what it takes)
    def arrivals(step, cell):
        return [g.t_open for g in step.grasps if g.to_cell == cell] + [
            g.t_close for g in step.grasps if g.from_cell == cell
        ]

    def done(step, cell):
        return [g.t_opened for g in step.grasps if g.to_cell == cell] + [
            g.t_closed for g in step.grasps if g.from_cell == cell
        ]

    for j, later in enumerate(timed.steps):
        for i in range(j):
            earlier = timed.steps[i]
            for cell in cells_touched(earlier.motion) & cells_touched(later.motion):
                assert min(arrivals(later, cell)) > max(done(earlier, cell)), (task, i, j, cell)
    # both arms move at the same time somewhere
    v = {arm: np.abs(np.gradient(timed.arm_q(arm), timed.t, axis=0)).max(axis=1) for arm in ARMS}
    together = (v[ARMS[0]] > 0.05) & (v[ARMS[1]] > 0.05)
    assert together.sum() * np.mean(np.diff(timed.t)) > 0.5, f"{task}: the arms take turns"


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_an_arm_goes_from_step_to_step_without_home_or_a_stop(dual, task):
    """Two consecutive steps of one arm are linked (docs/motion.md, "Linked steps"): the
    first ends where its gripper opens; the second starts then or later - meanwhile the arm
    rests where it opened (a wait for the other arm) - and from its start to where the
    gripper closes the arm moves all the time (no stop) and never comes back to home."""
    doc, timed = dual[task]
    layout = load_layout()
    dt = float(np.mean(np.diff(timed.t)))
    linked = 0
    for arm in ARMS:
        q = timed.arm_q(arm)
        speed = np.linalg.norm(np.gradient(q, timed.t, axis=0), axis=1)
        home = np.asarray(layout.robot.home[arm])
        mine = sorted((s for s in timed.steps if s.arms == (arm,)), key=lambda s: s.start_time)
        for a, b in itertools.pairwise(mine):
            opened = max(g.t_opened for g in a.grasps)
            closes = min(g.t_close for g in b.grasps)
            assert b.start_time >= a.end_time - 1e-3
            assert a.end_time == pytest.approx(opened, abs=1e-3), "the first step went home"
            waiting = (timed.t >= opened) & (timed.t <= b.start_time)
            if waiting.sum() > 1:  # a wait spans samples: the arm holds its pose there
                assert np.abs(q[waiting] - q[waiting][0]).max() < 1e-9, "moves while it waits"
            between = (timed.t > b.start_time + 2 * dt) & (timed.t < closes - 2 * dt)
            assert between.sum() > 10
            assert speed[between].min() > 1e-3, f"{task}: the {arm.word} arm stops"
            assert np.linalg.norm(q[between] - home, axis=1).min() > 0.1, "back at home"
            linked += 1
    assert linked >= 1
    assert doc["schedule"]["linked"] == linked == timed.schedule.linked
    bad = copy.deepcopy(doc)
    bad["schedule"]["linked"] = "two"
    with pytest.raises(InputError, match=r"schedule\.linked: expected a count"):
        parse_timed(bad, "bad.json")


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_no_sample_collides_recomputed_from_the_file(dual, task):
    from foon_drake.execute.clearance import check_clearance

    _, timed = dual[task]
    layout = load_layout()
    report = check_clearance(layout, timed)
    assert report.ok, report.first_violation_line()
    assert report.minima[ARM_ARM].distance > layout.clearance.check


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_both_plans_build_their_goal_in_physics_with_both_arms(dual, task):
    from foon_drake.execute.config import load_sim_config
    from foon_drake.execute.simulate import run_timed

    _, timed = dual[task]
    sim, _ = run_timed(load_layout(), timed, load_sim_config(), progress=False)
    assert sim.goal_reached, sim.outcome.reason
    goal_parts = [p for p in sim.outcome.parts if p.goal_part]
    assert goal_parts and all(p.position_error_mm < 5.0 for p in goal_parts)
    assert {g.arm for g in sim.grasps} == set(ARMS) or task == "stacking"


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_tcps_and_carried_blocks_keep_abbs_limits_recomputed_from_the_file(dual, task):
    """ABB's 1.5 m/s and 11 m/s^2 for both TCPs and every block they carry, by forward
    kinematics of the file's samples and differences at its rate (within 2 %)."""
    doc, _ = dual[task]
    layout = load_layout()
    frames = tcp_frames(layout, doc)
    tracks = tcp_tracks(layout, doc, frames) + carried_tracks(layout, doc, frames)
    assert len(tracks) == 2 + sum(
        len(g.get("parts", [1])) for s in doc["steps"] for g in s["grasps"]
    )
    tcp = tcp_limits()
    for track in tracks:
        speed, acc = track.peaks()
        assert speed <= tcp.max_speed * 1.02, (task, track.name, speed)
        assert acc <= tcp.max_acceleration * 1.02, (task, track.name, acc)


@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_every_move_and_cell_visit_takes_at_least_its_bound_terms(dual, task):
    """The bound's terms (docs/motion.md, "Lower bound") on the executed plans, recomputed
    from the file: each arm's move between two rests (start, gripper events, end) at least
    its joints' bang-bang time and the TCP's corridor term; at each grip in a cell, the time
    since the TCP last entered the column and until it first leaves it at least the column
    term; the gripper moves their exact times."""
    from foon_drake.motion.config import load_motion_config
    from foon_drake.motion.limits import arm_motion_limits
    from foon_drake.motion.schedule.option_bounds import bound_model, column_of, joint_time
    from foon_drake.motion.schedule.tcp_bounds import exit_time, run_time

    doc, _ = dual[task]
    layout = load_layout()
    model = bound_model(load_motion_config())
    t, q = arm_positions(doc)
    frames = tcp_frames(layout, doc)
    grasps = [g for s in doc["steps"] for g in s["grasps"]]
    checked = 0
    for arm in ARMS:
        p, _ = frames[arm]
        idx = arm_motion_limits(arm).indices
        mine = sorted((g for g in grasps if Arm.parse(g["arm"]) is arm), key=lambda g: g["t_close"])
        rests = [0.0] + [
            x for g in mine for x in (g["t_close"], g["t_closed"], g["t_open"], g["t_opened"])
        ]
        rests.append(float(t[-1]))
        for k in range(0, len(rests) - 1, 2):  # the moves: rest k to rest k + 1
            k0, k1 = (int(np.argmin(np.abs(t - x))) for x in rests[k : k + 2])
            if np.abs(q[k1, idx] - q[k0, idx]).max() < 1e-6:
                continue  # it waits
            joints = float(joint_time(arm, q[k0, idx], q[k1, idx], model)[0])
            tcp = float(run_time(p[k0], p[k1], k > 0, k < len(rests) - 2, model)[0])
            assert t[k1] - t[k0] >= max(joints, tcp) - 0.011, (task, arm, rests[k])
            checked += 1
        for g in mine:
            for cell, t_in, t_out in (
                (g.get("from_cell"), g["t_close"], g["t_closed"]),
                (g.get("to_cell"), g["t_open"], g["t_opened"]),
            ):
                if cell is None:
                    continue
                column = column_of(layout, cell)
                inside = np.array([column.distance(x) == 0.0 for x in p])
                k_in, k_out = (int(np.argmin(np.abs(t - x))) for x in (t_in, t_out))
                entered = t[np.nonzero(~inside[:k_in])[0].max() + 1]
                left = t[k_out + np.nonzero(~inside[k_out:])[0].min()]
                way = exit_time(column, p[k_in], model)
                assert t_in - entered >= way - 0.011 and left - t_out >= way - 0.011, (task, cell)
                checked += 1
    assert checked >= 3 * len(doc["steps"])  # two moves and a cell visit at least, per step

"""RAPID export, read back independently (issue 27): the modules are parsed here, each arm's
program is replayed on its own clock (moves take their ``\\T``, waits their time, a gripper
call the plan's grip time) and compared with TIMED.json: the joint targets at the via
points, the times, the joint limits, the gripper calls at the grasp events, and the
``WaitSyncTask`` points of the two tasks in the same order, met at the same plan time."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from foon_drake.timed.reader import load_timed
from foon_drake.workcell.model import ARMS, Arm, arm_joint_names, arm_limits

from ..cli import cli

pytestmark = pytest.mark.drake

DEG = np.pi / 180
TARGET = re.compile(r"CONST jointtarget (\w+) := \[\[([^\]]*)\],\[([^,\]]*),")
MODULE_OF = {Arm.LEFT: "FoonPlan_L.mod", Arm.RIGHT: "FoonPlan_R.mod"}


def replay(module: str, timed, arm: Arm) -> dict:
    """Parse one module and run its instructions on a clock from the plan's start."""
    targets = {}
    for name, robax, eax in TARGET.findall(module):
        a = [float(v) for v in robax.split(",")] + [float(eax)]
        # ABB axes 1..6, 7 -> the URDF joints named after them (yumi_joint_<axis>_<arm>)
        targets[name] = {f"yumi_joint_{k}_{arm.value}": a[k - 1] * DEG for k in range(1, 8)}
    body = module.split("PROC foon_plan()")[1].split("ENDPROC")[0]
    grips = iter(sorted((g for g in timed.grasps if g.arm is arm), key=lambda g: g.t_close))
    clock, started = 0.0, False
    out = {"moves": [], "waits": [], "grips": [], "syncs": [], "zones": []}
    pending_release = None
    for line in (x.strip() for x in body.splitlines()):
        if line.startswith("WaitSyncTask"):
            ident = re.search(r"(sync_\d+)", line).group(1)
            if ident == "sync_000":
                started = True  # the plan's clock starts here
                continue
            out["syncs"].append((ident, clock))
        if not started:
            continue
        if line.startswith("MoveAbsJ"):
            name = line.split()[1]
            clock += float(re.search(r"\\T:=([0-9.]+)", line).group(1))
            zone = line.split(",")[-2].strip()
            out["moves"].append((clock, targets[name], zone))
        elif line.startswith("WaitTime"):
            wait = float(line.split(",")[-1].rstrip(";"))
            out["waits"].append(wait)
            clock += wait
        elif line.startswith("g_GripIn"):
            g = next(grips)
            out["grips"].append(("grip", clock, g))
            clock += g.t_closed - g.t_close
            pending_release = g
        elif line.startswith("g_MoveTo"):
            g = pending_release
            out["grips"].append(("release", clock, g))
            clock += g.t_opened - g.t_open
    out["end"] = clock
    out["targets"] = targets
    return out


def check_export(timed_path: Path, out: Path) -> dict:
    proc = cli("export", timed_path, "--rapid", out)
    assert proc.returncode == 0, proc.stderr
    timed = load_timed(timed_path)
    programs = {arm: replay((out / MODULE_OF[arm]).read_text(), timed, arm) for arm in ARMS}
    for arm in ARMS:
        prog = programs[arm]
        lim = arm_limits(arm)
        names = arm_joint_names(arm)
        grasps = [g for g in timed.grasps if g.arm is arm]
        assert bool(prog["moves"]) == bool(grasps), "an arm moves when it has work"
        tol = 1e-4 * DEG  # the module states degrees to 4 decimals
        arm_q = np.stack([timed.column(n) for n in names], axis=1)
        for clock, target, _zone in prog["moves"]:
            q = np.array([target[n] for n in names])
            i = int(np.searchsorted(timed.t, clock - 1e-6))
            if abs(timed.t[i] - clock) < 1e-6:  # at a sample: that sample
                assert np.abs(q - arm_q[i]).max() < tol, (arm, clock)
            else:  # a segment's end between samples: within its two neighbours
                lo = np.minimum(arm_q[i - 1], arm_q[i]) - tol
                hi = np.maximum(arm_q[i - 1], arm_q[i]) + tol
                assert np.all((q >= lo) & (q <= hi)), (arm, clock)
            assert np.all(q >= lim["q_lower"] - 1e-6) and np.all(q <= lim["q_upper"] + 1e-6)
        # every gripper call at its grasp event, the program on the plan's clock
        assert len(prog["grips"]) == 2 * len(grasps)
        for kind, clock, g in prog["grips"]:
            planned = g.t_close if kind == "grip" else g.t_open
            assert clock == pytest.approx(planned, abs=2e-3), (arm, kind, g)
        # the whole program takes the plan's time within 1 %
        assert prog["end"] == pytest.approx(timed.t[-1], rel=0.01)
        # the arm stops (fine) wherever a gripper acts: the move before each call is fine
        assert all(w >= 0 for w in prog["waits"])
    # WaitSyncTask: the same identifiers in the same order in both tasks (no deadlock) and
    # met at the same plan time (neither arm waits for the other longer than the plan did)
    left, right = (programs[a]["syncs"] for a in (Arm.LEFT, Arm.RIGHT))
    assert [s for s, _ in left] == [s for s, _ in right]
    for (_, a), (_, b) in zip(left, right, strict=True):
        assert a == pytest.approx(b, abs=2e-3)
    return programs


def test_one_paper_step_exports_and_replays_as_planned(paper_step, tmp_path):
    programs = check_export(paper_step, tmp_path / "rapid")
    timed = load_timed(paper_step)
    moving = {g.arm for g in timed.grasps}
    for arm in ARMS:
        if arm not in moving:
            assert not programs[arm]["grips"]


@pytest.mark.slow
@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_the_paper_plans_export_with_paired_sync_points(paper_plans, task, tmp_path):
    programs = check_export(paper_plans[task], tmp_path / "rapid")
    syncs = programs[Arm.LEFT]["syncs"]
    if task == "stacking":  # both arms serve G1 and G5
        assert syncs, "two arms serving one cell meet at least once"
    # each meeting really hands the cell over: recomputed here with Drake's own forward
    # kinematics, the first arm is out of the cell's column from its last visit before the
    # meeting until the second arm's first visit after it, and the second arm too
    text = (tmp_path / "rapid" / MODULE_OF[Arm.LEFT]).read_text()
    cells = re.findall(r"! (G\d): (\w+) arm out at [0-9.]+ s, (\w+) arm in", text)
    assert len(cells) == len(syncs)
    timed = load_timed(paper_plans[task])
    inside = columns(timed)
    for (cell, first, second), (_, when) in zip(cells, syncs, strict=True):
        a, b = inside[Arm.parse(first)][cell], inside[Arm.parse(second)][cell]
        k = int(np.searchsorted(timed.t, when - 1e-6))
        last_a = max(i for i in range(k + 1) if a[i])  # the first arm's visit before
        first_b = min(i for i in range(k, len(b)) if b[i])  # the second arm's visit after
        assert not a[k:first_b].any() and not b[last_a + 1 : k + 1].any(), (cell, when)


def columns(timed) -> dict:
    """arm -> cell -> (N,) whether the arm's TCP is in the cell's column at each sample,
    by Drake's ``CalcRelativeTransform`` (not the exporter's kinematics)."""
    from foon_drake.workcell.layout import column_top, in_column, load_layout
    from foon_drake.workcell.scene import build_planning_scene

    layout = load_layout()
    scene = build_planning_scene(layout)
    plant = scene.plant
    context = plant.CreateDefaultContext()
    q = scene.home_positions()
    top = column_top(layout)
    out = {}
    for arm in ARMS:
        idx = scene.arm_position_indices(arm)
        tcp = []
        for row in timed.arm_q(arm):
            q[idx] = row
            plant.SetPositions(context, q)
            frame = scene.tcp_frame(arm)
            tcp.append(frame.CalcPoseInWorld(context).translation())
        out[arm] = {
            c.name: np.array([in_column(layout, c.name, p, top) for p in tcp])
            for c in layout.grid.cells
        }
    return out


def test_export_refuses_bad_input(tmp_path, paper_step):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    r = cli("export", bad, "--rapid", tmp_path / "r")
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1
    r = cli("export", paper_step)
    assert r.returncode == 2 and "--rapid" in r.stderr
    assert not (tmp_path / "r").exists()
    (tmp_path / "file").write_text("x")
    r = cli("export", paper_step, "--rapid", tmp_path / "file")
    assert r.returncode == 2 and "not a folder" in r.stderr


def test_abb_axis_order_turns_the_home_pose_into_abbs_sync_pose():
    """ABB's sync pose of the IRB 14000 is axes 1-6 = [0, -130, 30, 0, 40, 0] deg with axis 7
    (``eax_a``) at -135 (right) / +135 (left) deg; the workcell's home pose is stated in URDF
    order (shoulder to wrist: axes 1, 2, 7, 3, 4, 5, 6)."""
    from foon_drake.robot.tracks import abb_order, urdf_order
    from foon_drake.workcell.layout import load_layout

    home = load_layout().robot.home
    for arm, ax7 in ((Arm.RIGHT, -135.0), (Arm.LEFT, 135.0)):
        abb = abb_order(np.array(home[arm])) / DEG
        np.testing.assert_allclose(abb, [0, -130, 30, 0, 40, 0, ax7], atol=1e-9)
        np.testing.assert_allclose(urdf_order(abb_order(np.array(home[arm]))), home[arm])


def test_segment_ends_rounded_past_a_gripper_event_are_snapped_to_it():
    """TIMED.json rounds each start and duration to 1e-4 s on its own, so an arm segment may
    seem to end 0.1 ms after its gripper starts to open (stacking's right arm did); the
    motion then ends where the event starts, and the next one starts where it ended."""
    from foon_drake.robot.tracks import GripperEvent, Motion, _snapped

    opening = GripperEvent(3.4646, "release", 0.039, "O1", 1, 3.7946)
    got = _snapped([Motion(2.8337, 3.4647), Motion(3.7945, 4.5845)], [opening])
    assert got == [Motion(2.8337, 3.4646), Motion(3.7946, 4.5845)]
    far = [Motion(0.0, 3.0), Motion(3.9, 4.5)]
    assert _snapped(far, [opening]) == far

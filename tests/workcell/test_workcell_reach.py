"""Grasps and collision-free IK over the whole workcell, with real Drake."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.drake, pytest.mark.slow]


@pytest.fixture(scope="module")
def table(layout):
    from foon_drake.workcell.reach import reachability

    return reachability(layout, first_only=True)


def test_grasp_poses(layout):
    from foon_drake.workcell.grasps import cell_grasps, slot_grasps

    grasps = slot_grasps(layout, 1)
    assert len(grasps) == 4
    for g in grasps:
        z_axis = g.X_WTcp.rotation().matrix()[:, 2]
        assert np.allclose(z_axis, [0, 0, -1])  # approach straight down
        p = g.X_WTcp.translation()
        assert np.allclose(p, [0.33, -0.20, layout.bench_top + 0.006])  # tips 6 mm above bench
        assert np.allclose(g.X_WPre.translation() - p, [0, 0, layout.grasp.approach_height])
    yaws = sorted(round(math.degrees(g.relative_yaw)) for g in cell_grasps(layout, "G5", 3, "O1"))
    assert yaws == [0, 90, 180, 270]
    top = cell_grasps(layout, "G5", 3, "O1")[0].X_WTcp.translation()[2]
    h = layout.part_type("O1").size[2]
    assert top == pytest.approx(layout.bench_top + 2 * h + layout.grasp.tip_clearance)


def test_every_target_is_reachable(table, layout):
    from foon_drake.workcell.reach import all_targets, format_table

    print("\n" + format_table(table))
    reached = {(e.target, e.level) for e in table if e.reachable}
    assert reached == set(all_targets(layout))
    by = {(e.target, e.level, e.arm): e.reachable for e in table}
    for s in layout.stock:  # the arm the file assigns reaches its slot
        assert by[(s.name, 1, s.arm)], s.name
    centre_line = [c.name for c in layout.grid.cells if abs(c.xy[1]) < 1e-9]
    assert centre_line == ["G2", "G5", "G8"]
    for cell in centre_line:
        for level in (1, 2, 3):
            assert by[(cell, level, "r")] and by[(cell, level, "l")], (cell, level)


def test_solutions_are_verified_independently(table, layout):
    """FK reproduces the grasp pose; SceneGraphCollisionChecker finds no collision."""
    from foon_drake.workcell.reach import target_grasps, target_obstacles
    from foon_drake.workcell.scene import build_planning_scene

    checked = 0
    for e in table:
        if not e.reachable:
            continue
        scene = build_planning_scene(layout, obstacles=target_obstacles(layout, e.target, e.level))
        checker = scene.make_collision_checker()
        ctx = scene.plant.CreateDefaultContext()
        grasps = {g.yaw: g for g in target_grasps(layout, e.target, e.level)}
        for yaw, q in e.solutions.items():
            scene.plant.SetPositions(ctx, q)
            x = scene.tcp_frame(e.arm).CalcPoseInWorld(ctx)
            goal = grasps[yaw].X_WTcp
            assert np.linalg.norm(x.translation() - goal.translation()) < 1e-3
            assert (x.rotation().inverse() @ goal.rotation()).ToAngleAxis().angle() < 0.01
            assert checker.CheckConfigCollisionFree(q), (e.target, e.level, e.arm)
            other = scene.arm_position_indices("l" if e.arm == "r" else "r")
            assert np.allclose(q[other], scene.home_positions()[other])
            checked += 1
    assert checked == sum(len(e.solutions) for e in table) >= 70


def test_ik_reports_an_unreachable_pose(layout):
    from pydrake.math import RigidTransform

    from foon_drake.workcell.grasps import tcp_rotation_top_down
    from foon_drake.workcell.reach import solve_tcp_ik
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(layout)
    far = RigidTransform(tcp_rotation_top_down(0.0), [1.2, 0.0, layout.bench_top + 0.05])
    res = solve_tcp_ik(scene, "r", far, random_seeds=1)
    assert not res.success and res.message == "pose"


def test_cli_json_and_html(tmp_path, capsys):
    from foon_drake.cli import main

    out = tmp_path / "workcell.html"
    assert main(["workcell", "--json", "--first-only", "--html", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["unreachable"] == []
    assert len(doc["entries"]) == 2 * (12 + 27)
    html = out.read_text()
    assert len(html) > 100_000 and "<html" in html.lower()
    assert "http://" not in html.split("<body", 1)[-1][:2000]  # no remote resources up front

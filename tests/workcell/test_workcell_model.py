"""The YuMi model (models/yumi) and the Drake scenes, with real Drake."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
import time

import numpy as np
import pytest

from foon_drake.workcell.model import (
    YUMI_DIR,
    YUMI_URDF,
    arm_joint_names,
    arm_limits,
    finger_joint_names,
)

pytestmark = pytest.mark.drake

FACTS = json.loads((YUMI_DIR / "yumi_facts.json").read_text())


@pytest.fixture(scope="module")
def scene(layout):
    from foon_drake.workcell.scene import build_scene

    return build_scene(layout)


@pytest.fixture(scope="module")
def planning(layout):
    from foon_drake.workcell.scene import build_planning_scene

    return build_planning_scene(layout)


def _set_arm(scene, context, arm, q_deg):
    for joint, q in zip(scene.arm_joints(arm), np.radians(q_deg), strict=True):
        joint.set_angle(context, q)


def _in_body(scene, context, frame_name):
    body = scene.frame("yumi_body")
    return scene.frame(frame_name).CalcPose(context, body).translation()


def test_generated_files_are_current():
    spec = importlib.util.spec_from_file_location("yumi_generate", YUMI_DIR / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = gen  # dataclasses look their module up
    try:
        spec.loader.exec_module(gen)
    finally:
        del sys.modules[spec.name]
    urdf, limits = gen.build_urdf(FACTS)
    assert YUMI_URDF.read_text() == urdf
    assert (YUMI_DIR / "limits.yaml").read_text() == gen.limits_yaml(limits)


@pytest.mark.parametrize("arm", ["r", "l"])
def test_forward_kinematics_at_zero(scene, arm):
    ctx = scene.plant.CreateDefaultContext()
    _set_arm(scene, ctx, arm, [0] * 7)
    check = FACTS["arms"][arm]["fk_check_q0"]
    for link, expected in check["link_origins_in_body"].items():
        err = np.linalg.norm(_in_body(scene, ctx, link) - expected)
        assert err < 1e-3, (link, err)
    # The facts' "flange_gripper_base" is the gripper base, 7 mm beyond yumi_link_7's origin.
    err = np.linalg.norm(
        _in_body(scene, ctx, f"gripper_{arm}_base") - check["flange_gripper_base_in_body"]
    )
    assert err < 1e-3


@pytest.mark.parametrize("arm", ["r", "l"])
def test_forward_kinematics_at_home(scene, layout, arm):
    ctx = scene.plant.CreateDefaultContext()  # default = home
    home = FACTS["fk_check_home_pose"][arm]
    assert np.allclose(np.degrees(layout.robot.home[arm]), home["q_urdf_order_deg"])
    # ABB's home values refer to the gripper base (flange + 7 mm), not yumi_link_7's origin.
    err = np.linalg.norm(_in_body(scene, ctx, f"gripper_{arm}_base") - home["flange_in_body_m"])
    assert err < 1e-3
    link7 = np.linalg.norm(_in_body(scene, ctx, f"yumi_link_7_{arm}") - home["flange_in_body_m"])
    assert link7 > 3e-3  # so the check above is not vacuous about which frame is meant


@pytest.mark.parametrize("arm", ["r", "l"])
def test_joints_match_the_facts(scene, arm):
    plant = scene.plant
    for joint, fact in zip(scene.arm_joints(arm), FACTS["arms"][arm]["joints"], strict=True):
        assert joint.name() == fact["urdf_name"]
        assert joint.position_lower_limits()[0] == pytest.approx(fact["lower_rad"], abs=1e-8)
        assert joint.position_upper_limits()[0] == pytest.approx(fact["upper_rad"], abs=1e-8)
        assert joint.velocity_upper_limits()[0] == pytest.approx(fact["velocity_rad_s"], abs=1e-8)
        assert np.allclose(joint.revolute_axis(), fact["axis"])
        assert joint.parent_body().name() == fact["parent"]
        assert joint.child_body().name() == fact["child"]
        assert 10.0 <= joint.acceleration_upper_limits()[0] <= 50.0
    assert [j.name() for j in scene.arm_joints(arm)] == arm_joint_names(arm)
    limits = arm_limits(arm)
    assert np.allclose(scene.arm_limits(arm)["a_upper"], limits["a_upper"])
    assert np.allclose(scene.arm_limits(arm)["v_upper"], limits["v_upper"])
    for name in finger_joint_names(arm):
        finger = plant.GetJointByName(name)
        assert finger.position_lower_limits()[0] == 0.0
        assert finger.position_upper_limits()[0] == pytest.approx(0.025)
    actuator = plant.GetJointActuatorByName(f"{finger_joint_names(arm)[0]}_motor")
    assert actuator.effort_limit() == pytest.approx(20.0)


def test_acceleration_limits_bound_the_tcp_acceleration(planning):
    """One joint at its limit accelerates the TCP by at most ABB's 11 m/s^2 (sampled)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant = planning.plant
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    idx = planning.arm_position_indices("r")
    a_max = planning.arm_limits("r")["a_upper"]
    worst = 0.0
    for _ in range(200):
        plant.SetPositions(ctx, rng.uniform(lo, hi))
        jac = plant.CalcJacobianTranslationalVelocity(
            ctx,
            JacobianWrtVariable.kQDot,
            planning.tcp_frame("r"),
            [0, 0, 0],
            plant.world_frame(),
            plant.world_frame(),
        )[:, idx]
        worst = max(worst, float(np.max(np.linalg.norm(jac, axis=0) * a_max)))
    assert worst <= 11.0 + 1e-6


def test_masses_and_inertias(scene):
    plant = scene.plant
    ctx = plant.CreateDefaultContext()
    total = plant.CalcTotalMass(ctx, [scene.models.yumi])
    assert total == pytest.approx(38.0, abs=0.05)
    for index in plant.GetBodyIndices(scene.models.yumi):
        body = plant.get_body(index)
        m = body.default_mass()
        assert 0.005 < m < 30.0, body.name()
        inertia = body.default_rotational_inertia()
        assert inertia.CouldBePhysicallyValid(), body.name()
        moments = inertia.CalcPrincipalMomentsOfInertia()
        assert not np.allclose(moments, 0.1), body.name()  # not the public placeholder
        assert m != pytest.approx(2.0), body.name()
    gripper = sum(
        plant.GetBodyByName(n).default_mass()
        for n in ("gripper_r_base", "gripper_r_finger_r", "gripper_r_finger_l")
    )
    assert gripper == pytest.approx(0.215, abs=1e-6)  # ABB tooldata


def test_frames_and_tcp(scene, layout):
    plant = scene.plant
    ctx = plant.CreateDefaultContext()
    for cell in layout.grid.cells:
        p = scene.frame(cell.frame_name).CalcPoseInWorld(ctx).translation()
        assert np.allclose(p, [*cell.xy, layout.bench_top])
    for slot in layout.stock:
        p = scene.frame(slot.frame_name).CalcPoseInWorld(ctx).translation()
        assert np.allclose(p, [*slot.xy, layout.bench_top])
    for arm in ("r", "l"):
        plant.GetJointByName(finger_joint_names(arm)[0]).set_translation(ctx, 0.02)
        plant.GetJointByName(finger_joint_names(arm)[1]).set_translation(ctx, 0.02)
        tcp = scene.tcp_frame(arm)
        x_tf = [plant.GetFrameByName(f"gripper_{arm}_finger_{s}").CalcPose(ctx, tcp) for s in "rl"]
        # Fingers symmetric about the TCP along the jaw (x), tips at the TCP's height.
        assert x_tf[0].translation()[0] == pytest.approx(-0.02)
        assert x_tf[1].translation()[0] == pytest.approx(0.02)
        assert x_tf[0].translation()[2] == pytest.approx(-0.040)
        flange = scene.frame(f"yumi_link_7_{arm}").CalcPose(ctx, tcp)
        assert np.linalg.norm(flange.translation()) == pytest.approx(0.1307)


def test_block_poses(layout):
    from foon_drake.workcell.blocks import block_pose_in_cell, block_pose_in_slot

    h = layout.part_type("O2").size[2]
    x = block_pose_in_slot(layout, 3)
    assert np.allclose(x.translation(), [0.47, -0.20, layout.bench_top + h / 2])
    for level in (1, 2, 3):
        x = block_pose_in_cell(layout, "G5", level, "O2")
        assert np.allclose(x.translation(), [0.40, 0.0, layout.bench_top + h / 2 + h * (level - 1)])


def test_load_is_fast_and_offline(layout):
    from pydrake.planning import RobotDiagramBuilder

    from foon_drake.workcell.scene import add_workcell, build_scene

    start = time.perf_counter()
    scene = build_scene(layout)
    elapsed = time.perf_counter() - start
    assert elapsed < 1.0
    assert len(scene.models.blocks) == 12
    builder = RobotDiagramBuilder(0.001)
    add_workcell(builder.plant(), layout, parser=builder.parser())
    names = builder.parser().package_map().GetPackageNames()
    assert "drake_models" not in names  # the only remote package is gone: nothing to fetch
    assert "foon_drake_yumi" in names
    assert builder.parser().package_map().GetPath("foon_drake_yumi") == str(YUMI_DIR)
    text = YUMI_URDF.read_text()
    assert "package://" not in text and "http" not in text.replace("http://drake.mit.edu", "")


def test_simulation_scene(scene, layout):
    plant = scene.plant
    assert plant.time_step() > 0
    assert plant.num_constraints() == 2  # the finger couplers (<mimic>)
    ctx = scene.diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    for slot in layout.stock:
        body = plant.GetBodyByName(slot.block_name)
        assert body.is_floating_base_body()
        p = body.EvalPoseInWorld(pc).translation()
        h = layout.part_type(slot.part).size[2]
        assert np.allclose(p[:2], slot.xy) and p[2] == pytest.approx(layout.bench_top + h / 2)
    for arm in ("r", "l"):
        opening = plant.GetJointByName(finger_joint_names(arm)[0]).get_translation(pc)
        assert opening == layout.robot.home_finger_opening


def test_home_is_collision_free(planning, scene):
    checker = planning.make_collision_checker()
    assert checker.CheckConfigCollisionFree(planning.home_positions())
    # Also in the simulation scene (fingers free), robot against everything.
    query = scene.plant.get_geometry_query_input_port().Eval(
        scene.plant.GetMyContextFromRoot(scene.diagram.CreateDefaultContext())
    )
    inspector = query.inspector()
    robot_pairs = [
        p
        for p in query.ComputePointPairPenetration()
        if "yumi" in inspector.GetName(p.id_A) + inspector.GetName(p.id_B)
        or "gripper" in inspector.GetName(p.id_A) + inspector.GetName(p.id_B)
    ]
    assert robot_pairs == []


def test_random_configurations_are_mostly_free(planning, layout):
    """Missing filters would make (almost) every configuration collide."""
    checker = planning.make_collision_checker()
    plant = planning.plant
    rng = np.random.default_rng(11)
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    home = planning.home_positions()
    n = 400
    both = sum(checker.CheckConfigCollisionFree(rng.uniform(lo, hi)) for _ in range(n)) / n
    fractions = {}
    for arm in ("r", "l"):
        idx = planning.arm_position_indices(arm)
        free = 0
        for _ in range(n):
            q = home.copy()
            q[idx] = rng.uniform(lo[idx], hi[idx])
            free += checker.CheckConfigCollisionFree(q)
        fractions[arm] = free / n
    print(f"collision-free fraction: both arms random {both:.2f}, one arm {fractions}")
    assert both > 0.2
    assert min(fractions.values()) > 0.45


def test_planning_scene_with_held_blocks(layout):
    from foon_drake.workcell.blocks import stack_blocks, stock_blocks
    from foon_drake.workcell.scene import build_planning_scene

    scene = build_planning_scene(
        layout,
        obstacles=stock_blocks(layout) + stack_blocks(layout, "G5", ["O1", "O2"]),
        held={"l": ["O3", "O2"]},
    )
    plant = scene.plant
    assert plant.num_positions() == 14
    assert list(scene.arm_position_indices("r")) == list(range(7))
    assert list(scene.arm_position_indices("l")) == list(range(7, 14))
    checker = scene.make_collision_checker()
    assert checker.CheckConfigCollisionFree(scene.home_positions())
    ctx = plant.CreateDefaultContext()
    held = plant.GetBodyByName("held_l_1_O3").EvalPoseInWorld(ctx)
    tcp = scene.tcp_frame("l").CalcPoseInWorld(ctx)
    # The TCP is centred in the held block, grasp_depth below its top face; with O2 riding
    # on O3 the grasp is shallower, so the housing stays above O2.
    from foon_drake.workcell.blocks import grasp_depth
    from foon_drake.workcell.model import FINGER_LENGTH

    h = layout.part_type("O3").size[2]
    depth = grasp_depth(layout, "O3", ["O2"])
    assert depth == pytest.approx(
        min(
            h - layout.grasp.tip_clearance,
            FINGER_LENGTH - layout.grasp.housing_clearance - layout.part_type("O2").size[2],
        )
    )
    offset = tcp.inverse() @ held
    assert np.allclose(offset.translation(), [0, 0, h / 2 - depth], atol=1e-9)
    assert math.isclose(
        plant.GetFrameByName("gripper_l_finger_r")
        .CalcPose(ctx, scene.tcp_frame("l"))
        .translation()[0],
        -layout.part_type("O3").size[0] / 2,
        abs_tol=1e-9,
    )

"""The expected state after each grasp, and pose errors modulo the block's symmetry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from foon_drake.errors import InputError
from foon_drake.execute.outcome import check_poses, on_bench, places_after, pose_error
from foon_drake.timed.reader import parse_timed
from foon_drake.workcell.blocks import block_pose_in_cell, block_pose_in_slot

from .test_inputs import minimal

pytestmark = pytest.mark.drake


def _grasp(slot, cell, level, t0, part):
    return {
        "arm": "r",
        "part": part,
        "from_slot": slot,
        "to_cell": cell,
        "to_level": level,
        "t_close": t0,
        "t_open": t0 + 0.1,
    }


def stacking_doc() -> dict:
    doc = minimal()
    doc["trajectory"]["t"] = [0.0, 1.0, 2.0]
    doc["initial_stock"] = {}
    doc["steps"][0]["grasps"] = [
        _grasp(1, "G5", 1, 0.1, "O1"),
        _grasp(2, "G5", 2, 0.5, "O2"),
        _grasp(3, "G5", 3, 0.9, "O3"),
    ]
    return doc


def test_places_follow_the_grasps(layout):
    timed = parse_timed(stacking_doc())
    final = places_after(layout, timed)
    assert final["block_02_O2"].where == "G5 level 2"
    want = block_pose_in_cell(layout, "G5", 3, "O3", below=["O1", "O2"])
    assert final["block_03_O3"].pose.IsExactlyEqualTo(want)
    assert not final["block_05_O4"].moved
    half = places_after(layout, timed, 0.65)  # O1 and O2 placed, O3 not yet
    assert half["block_03_O3"].where == "slot 3" and half["block_02_O2"].moved


def test_inconsistent_grasps_are_input_errors(layout):
    doc = stacking_doc()
    doc["steps"][0]["grasps"][2]["to_level"] = 2
    with pytest.raises(InputError, match="cannot place at level 2"):
        places_after(layout, parse_timed(doc, "p.json"))
    doc = stacking_doc()
    doc["steps"][0]["grasps"][1]["part"] = "O4"
    with pytest.raises(InputError, match="grasp takes"):
        places_after(layout, parse_timed(doc, "p.json"))
    doc = stacking_doc()
    doc["steps"][0]["grasps"][1]["from_slot"] = 1
    with pytest.raises(InputError, match="slot 1 is empty"):
        places_after(layout, parse_timed(doc, "p.json"))


def test_pose_error_modulo_symmetry():
    cube = (0.036, 0.036, 0.036)
    goal = RigidTransform([0.4, 0.0, 0.768])
    turned = RigidTransform(RotationMatrix.MakeZRotation(math.pi / 2), [0.4, 0.0, 0.768])
    assert pose_error(goal, turned, cube) == pytest.approx((0.0, 0.0), abs=1e-9)
    tilted = RigidTransform(RotationMatrix.MakeXRotation(math.radians(7)), [0.403, 0.004, 0.768])
    dp, da = pose_error(goal, tilted, cube)
    assert dp == pytest.approx(0.005) and math.degrees(da) == pytest.approx(7.0)
    slab = (0.036, 0.030, 0.020)  # a 90 deg turn is no symmetry of a non-square block
    assert math.degrees(pose_error(goal, turned, slab)[1]) == pytest.approx(90.0)


def test_check_poses_flags_moved_stock_and_falls(layout, cfg):
    timed = parse_timed(stacking_doc())
    places = places_after(layout, timed)
    poses = {name: p.pose for name, p in places.items()}
    kw = dict(
        position_tolerance=cfg.position_tolerance,
        angle_tolerance=cfg.angle_tolerance,
        stock_tolerance=cfg.stock_tolerance,
        stock_angle_tolerance=cfg.stock_angle_tolerance,
    )
    assert all(r.ok for r in check_poses(layout, timed, poses, places, **kw))
    p = block_pose_in_slot(layout, 5).translation()
    poses["block_05_O4"] = RigidTransform(p + np.array([0.006, 0.0, 0.0]))
    poses["block_03_O3"] = RigidTransform([0.4, 0.0, 0.3])  # on the floor
    bad = {r.block: r for r in check_poses(layout, timed, poses, places, **kw) if not r.ok}
    assert set(bad) == {"block_05_O4", "block_03_O3"}
    assert not bad["block_03_O3"].on_bench and bad["block_05_O4"].position_error_mm == 6.0
    assert not on_bench(layout, poses["block_03_O3"])

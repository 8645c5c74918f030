"""The trajectory store (foon_drake/motion/segment/store.py, issue 24): entries read back
exactly, keys follow every input, unreadable entries are planned again, and a plan read from
the store is the plan planned without it - every sample of its TIMED.json."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.drake
REPO = Path(__file__).resolve().parents[2]


def _segment():
    from foon_drake.motion.candidates.ops import OpKind
    from foon_drake.motion.segment.checks import Checks
    from foon_drake.motion.segment.segments import PathKind, Segment
    from foon_drake.workcell.model import Arm

    rng = np.random.default_rng(7)
    return Segment(
        arm=Arm.LEFT,
        kind=OpKind.FREE,
        duration=1.0 / 3.0,
        label="transfer O3 -> G5",
        path_kind=PathKind.FUSED,
        order=4,
        knots=np.linspace(0, 1, 11),
        control_points=rng.normal(size=(7, 14)),
        scaling_t=np.array([0.0, 0.1, 1 / 3]),
        scaling_s=np.array([0.0, 0.5, 1.0]),
        scaling_sd=np.array([0.0, np.pi, 0.0]),
        q_start=rng.normal(size=14),
        q_end=rng.normal(size=14),
        lower_bound=0.1 + 0.2,
        optimiser_duration=None,
        checks=Checks(min_clearance_m=math.inf, max_friction_ratio=None),
        ops=3,
    )


def _fields(seg) -> dict:
    out = {}
    for f in dataclasses.fields(seg):
        if f.name.startswith("_"):
            continue
        v = getattr(seg, f.name)
        out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
    return out


def test_a_segment_reads_back_bit_for_bit(tmp_path) -> None:
    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.failure import Failure, FailureKind
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.workcell.layout import load_layout

    store = TrajectoryStore(tmp_path, load_layout(), MotionConfig())
    seg = _segment()
    key = store.key("segment", {"anything": [1.0, 2.0]})
    assert store.get("segment", key) is None  # empty
    store.put("segment", key, seg)
    back = store.get("segment", key)
    assert _fields(back) == _fields(seg)
    assert back.checks.min_clearance_m == math.inf and back.arm is seg.arm
    assert np.array_equal(back.positions(np.linspace(0, seg.duration, 5)),
                          seg.positions(np.linspace(0, seg.duration, 5)))  # fmt: skip
    failed = Failure(FailureKind.COLLISION, "no collision-free path (gripper_r_base - O1)")
    store.put("segment", "f" + key[1:], failed)
    assert store.get("segment", "f" + key[1:]) == failed
    assert (store.hits, store.misses, store.entries()) == (2, 2, 2)


def test_keys_follow_the_inputs_the_settings_and_the_workcell(tmp_path) -> None:
    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.workcell.layout import load_layout

    layout, config = load_layout(), MotionConfig()
    a = TrajectoryStore(tmp_path, layout, config)
    assert a.key("segment", {"q0": [0.1]}) == TrajectoryStore(tmp_path, layout, config).key(
        "segment", {"q0": [0.1]}
    )
    tighter = dataclasses.replace(
        config, timing=dataclasses.replace(config.timing, limit_margin=0.9)
    )
    moved = dataclasses.replace(
        layout, clearance=dataclasses.replace(layout.clearance, check=0.003)
    )
    keys = {
        a.key("segment", {"q0": [0.1]}),
        a.key("segment", {"q0": [0.1 + 1e-15]}),
        a.key("run", {"q0": [0.1]}),
        TrajectoryStore(tmp_path, layout, tighter).key("segment", {"q0": [0.1]}),
        TrajectoryStore(tmp_path, moved, config).key("segment", {"q0": [0.1]}),
    }
    assert len(keys) == 5
    # the file a workcell was read from is not part of it: a copy elsewhere is the same
    renamed = dataclasses.replace(layout, source="/elsewhere/workcell.yaml")
    assert TrajectoryStore(tmp_path, renamed, config).context == a.context


@pytest.mark.parametrize(
    "damage",
    [
        lambda p: p.write_bytes(p.read_bytes()[:100]),  # cut short
        lambda p: p.write_text(p.read_text().replace('"format":1', '"format":0')),
        lambda p: p.write_text(json.dumps({**json.loads(p.read_text()), "key": "0" * 64})),
        lambda p: p.write_text(json.dumps({**json.loads(p.read_text()), "segment": {"arm": 1}})),
        lambda p: p.write_bytes(b"\xff\xfe"),
    ],
)
def test_an_entry_that_is_not_ours_is_planned_again(tmp_path, damage) -> None:
    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.workcell.layout import load_layout

    store = TrajectoryStore(tmp_path, load_layout(), MotionConfig())
    key = store.key("segment", {"x": 1})
    store.put("segment", key, _segment())
    (path,) = tmp_path.glob("segment/*/*.json")
    damage(path)
    assert store.get("segment", key) is None
    store.put("segment", key, _segment())  # replaced
    assert _fields(store.get("segment", key)) == _fields(_segment())


@pytest.mark.slow
def test_a_plan_from_the_store_is_the_plan_planned_without_it(tmp_path) -> None:
    """One paper step (stacking's first pick-and-place) planned without a store, into an
    empty one, and from it: the same TIMED.json, every sample (wall-clock figures aside);
    the warm plan plans no piece."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    sys.path.insert(0, str(REPO / "tests" / "motion" / "reference"))
    from make_reference import cases
    from same_plans import _plan_only

    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import MotionConfig
    from foon_drake.motion.planner import plan_motions
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import load_layout

    plan_motions = inspect.unwrap(plan_motions)  # not the session's plan store: plan here
    layout, taught = load_layout(), load_taught()
    _, task, _, steps = next(iter(cases()))
    docs, stores = [], []
    for use_store in (False, True, True):
        store = TrajectoryStore(tmp_path / "store", layout, MotionConfig()) if use_store else None
        timed = plan_motions(task, steps[:1], layout, progress=False, taught=taught, store=store)
        assert timed.ok
        docs.append(_plan_only(timed_document(timed)))
        stores.append(store)
    assert docs[0] == docs[1] == docs[2]
    cold, warm = stores[1], stores[2]
    assert cold.misses > 0 and cold.hits == 0
    assert warm.misses == 0 and warm.hits > 0
    assert warm.entries() == cold.misses  # one file per piece planned

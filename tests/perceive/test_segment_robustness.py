"""Segmentation at the noise limits of real tracking, and the recorder's determinism."""

from __future__ import annotations

import random
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from foon_drake.foon.demo import demonstration_from_yaml
from foon_drake.foon.model import Action
from foon_drake.perceive.csvformat import format_csv
from foon_drake.perceive.random_demos import random_recordable_demonstration
from foon_drake.perceive.recorder import Noise, record
from foon_drake.perceive.segment import segment
from foon_drake.perceive.tracks import Recording, Track
from foon_drake.workcell.layout import MAX_LEVEL

from .conftest import off_centre_stacking

LIMIT = Noise.preset("limit")


def _steps(seg):
    return [s.step.as_dict() for s in seg.steps]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**9), st.integers(3, 12))
def test_random_demonstrations_at_the_noise_limits(layout, seed, steps):
    demo = random_recordable_demonstration(random.Random(seed), steps, layout)
    recording, log = record(demo, layout, LIMIT, seed)
    seg = segment(recording, layout)
    assert _steps(seg) == [s.as_dict() for s in demo.steps]
    assert seg.goal == demo.goal
    # every no-op lift the human made is reported (the hands saw it), none is a step
    lifts = [n for n in seg.notes if "lifted" in n]
    for part, t in log.noops:
        assert any(n.startswith(f"{part} lifted at t=") for n in lifts), (part, t, lifts)


def test_random_demonstrations_use_every_action_and_the_layout_height(layout):
    seen, tallest = set(), 0
    for seed in range(40):
        demo = random_recordable_demonstration(random.Random(seed), 10, layout)
        seen |= {s.action for s in demo.steps}
        tallest = max([tallest, *(len(c) for _, c in demo.goal.cells)])
    assert seen == set(Action)
    assert tallest == MAX_LEVEL


@pytest.mark.parametrize(
    "change",
    [
        {"occlusion": False},  # carried parts visible: held still in mid-air is not a rest
        {"hands": False},  # no hand tracks at all
        {"rate_hz": (15.0, 15.0)},
        {"rate_hz": (60.0, 60.0)},
    ],
)
def test_other_tracker_settings(demos, layout, change):
    noise = replace(LIMIT, **change)
    for name, demo in demos.items():
        for seed in range(3):
            recording, _ = record(demo, layout, noise, seed)
            assert _steps(segment(recording, layout)) == [s.as_dict() for s in demo.steps], (
                name,
                seed,
            )


def test_recorder_is_deterministic(demos, layout):
    demo = demos["shape_3"]
    a = format_csv(record(demo, layout, LIMIT, 5)[0])
    b = format_csv(record(demo, layout, LIMIT, 5)[0])
    c = format_csv(record(demo, layout, LIMIT, 6)[0])
    assert a == b
    assert a != c


def test_noise_spec_parsing():
    n = Noise.parse("limit,rate_hz=20:40,occlusion=0,position_sigma=0.001")
    assert n.rate_hz == (20.0, 40.0) and not n.occlusion and n.position_sigma == 0.001
    assert n.burst_max == LIMIT.burst_max
    assert Noise.parse("none").position_sigma == 0.0
    with pytest.raises(ValueError, match="unknown noise setting"):
        Noise.parse("default,fog=2")
    with pytest.raises(ValueError, match="unknown noise preset"):
        Noise.parse("loud")


def _shifted(recording: Recording, part: str, after: float, shift) -> Recording:
    tr = recording.parts[part]
    xyz = tr.xyz.copy()
    xyz[tr.t >= after] += np.asarray(shift)
    parts = dict(recording.parts)
    parts[part] = Track(part, tr.t, xyz, tr.quat)
    return Recording(recording.source, parts, recording.hands)


def test_a_nudge_is_not_a_manipulation(recorded, layout):
    """A part at rest slid by 10 mm (no lift) keeps its place."""
    recording, _ = recorded[("stacking_1", 0)]
    seg = segment(recording, layout)
    last = seg.steps[-1]
    moved = _shifted(recording, last.parts[0], last.span[1] + 1.0, (0.007, 0.007, 0.0))
    assert _steps(segment(moved, layout)) == _steps(seg)


def test_far_off_centre_is_low_confidence_and_flagged(demos, layout):
    """O1 and O2 standing 31 mm off G1 (inside the 34 mm tolerance): the same steps, but the
    step that put O1 there is flagged, in the result and in the YAML written for review."""
    from foon_drake.perceive.demofile import format_segmented

    demo = demos["stacking_1"]
    recording, seg0, shifted = off_centre_stacking(demos, layout)
    assert all(s.confidence == 1.0 for s in seg0.steps)
    seg = segment(shifted, layout)
    assert _steps(seg) == _steps(seg0)
    assert seg.steps[0].low_confidence and "31 mm off G1" in seg.steps[0].doubts[0]
    assert not seg.steps[3].low_confidence
    text = format_segmented(seg, recording)
    flagged = [line for line in text.splitlines() if "# LOW:" in line]
    assert len(flagged) == 2 and "to: G1" in flagged[0]  # O1 and O2 placed at G1
    learned = demonstration_from_yaml(text)
    assert [s.as_dict() for s in learned.steps] == [s.as_dict() for s in demo.steps]


def test_a_part_riding_on_a_moved_stack_unseen_at_the_target(layout):
    """Found by hypothesis at the limits: O1-2 stands on O4-1, the stack is moved G2 -> G6 and
    O1-2 then moved on to G7 before the tracker saw it at G6. It must have ridden along: the
    steps are right, the two involved are flagged low confidence and the inference is noted."""
    seed = 519343
    demo = random_recordable_demonstration(random.Random(seed), 11, layout)
    recording, _ = record(demo, layout, LIMIT, seed)
    seg = segment(recording, layout)
    assert _steps(seg) == [s.as_dict() for s in demo.steps]
    assert [s.low_confidence for s in seg.steps][2:4] == [True, True]
    assert any("rode along on the stack moved G2 -> G6" in n for n in seg.notes)

"""Segmentation for other people and other trackers (docs/recordings.md, "People and
trackers"): the widened recorder at every behaviour's limit, recordings without hands, and
hand-written recordings of the cases an independent model showed (a hand that hovers over
the last block to the end, a pause in mid-air seen by motion capture, a tracker that swaps
two identical parts)."""

from __future__ import annotations

import random
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from foon_drake.cli import main
from foon_drake.foon import merge, subgraph
from foon_drake.foon.retrieval import retrieve
from foon_drake.foon.weights import paper_weights
from foon_drake.perceive.csvformat import parse_csv
from foon_drake.perceive.random_demos import random_recordable_demonstration
from foon_drake.perceive.recorder import Noise, record
from foon_drake.perceive.segment import segment

from .conftest import DEMO_NAMES, off_centre_stacking

WIDE = Noise.preset("wide")
LIMIT = Noise.preset("limit")

# Each behaviour alone at its stated limit, on top of the `limit` tracker noise.
BEHAVIOURS = {
    "linger_3s": {"linger": (3.0, 3.0)},
    "hover_3s": {"hover": (3.0, 3.0)},
    "fast_0.6s": {"carry_s": (0.6, 0.6)},
    "slow_4s": {"carry_s": (4.0, 4.0)},
    "any_side": {"side_approach": 1.0},
    "late_start": {"late_start": 1.0},
    "early_end_hand_near": {"early_end": 1.0, "linger": (3.0, 3.0)},
    "motion_capture": {"visible_carry": 1.0},
    "motion_capture_no_hands": {"visible_carry": 1.0, "hands": False},
    "no_hands": {"hands": False},
    "one_hand": {"one_hand": 1.0},
    "120_hz_stamp_jitter": {"rate_hz": (120.0, 120.0), "stamp_jitter": 0.002},
    "swaps": {"swap_rate": 6.0, "swap_max": 1.0},
}


def _steps(seg):
    return [s.step.as_dict() for s in seg.steps]


@pytest.mark.parametrize("behaviour", sorted(BEHAVIOURS))
def test_paper_demonstrations_with_each_behaviour_at_its_limit(demos, layout, behaviour):
    noise = replace(LIMIT, **BEHAVIOURS[behaviour])
    for name, demo in demos.items():
        for seed in range(2):
            recording, log = record(demo, layout, noise, seed, f"{name}.csv")
            seg = segment(recording, layout)
            assert _steps(seg) == [s.as_dict() for s in demo.steps], (name, seed, log.person)
            assert seg.goal == demo.goal


def test_tables_unchanged_from_recordings_of_many_behaviours(demos, layout):
    """The six demonstrations, each recorded by a different wide-drawn person and tracker,
    learn the same universal FOONs and retrieve the same trees as plans/demos (Tables I-III
    are computed from exactly these)."""
    weights = paper_weights()
    goals = [demos["stacking_1"].goal, demos["shape_1"].goal]
    yaml_subs = {n: subgraph(d) for n, d in demos.items()}
    for seed in range(3):
        rec_subs = {}
        for k, name in enumerate(DEMO_NAMES):
            recording, _ = record(demos[name], layout, WIDE, 1000 * seed + k, f"{name}.csv")
            rec_subs[name] = subgraph(segment(recording, layout).demonstration())
        for names in (DEMO_NAMES[:3], DEMO_NAMES[:4], DEMO_NAMES):
            ours = merge(*(rec_subs[n] for n in names))
            theirs = merge(*(yaml_subs[n] for n in names))
            assert ours == theirs, (seed, names)
            for goal in goals:
                a, b = retrieve(ours, goal, weights), retrieve(theirs, goal, weights)
                assert (a.plan is None) == (b.plan is None)
                if a.plan is not None:
                    assert a.plan.units == b.plan.units


@settings(
    max_examples=20,
    deadline=None,
    derandomize=True,  # the same 20 cases each run: at >= 99 % per recording, not flaky
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.integers(0, 10**9), st.integers(3, 12), st.booleans())
def test_random_demonstrations_by_wide_people(layout, seed, steps, hands):
    demo = random_recordable_demonstration(random.Random(seed), steps, layout)
    recording, log = record(demo, layout, replace(WIDE, hands=hands), seed)
    seg = segment(recording, layout)
    assert _steps(seg) == [s.as_dict() for s in demo.steps], log.person
    assert seg.goal == demo.goal


def test_the_wider_model_is_drawn_per_recording(layout, demos):
    people = {record(demos["shape_3"], layout, WIDE, seed)[1].person for seed in range(40)}
    assert len(people) == 40
    assert {p.occlusion for p in people} == {True, False}
    assert {len(p.hands) for p in people} == {0, 1, 2}
    assert {p.side_approach for p in people} == {True, False}
    assert min(p.tempo for p in people) < 0.8 < 2.5 < max(p.tempo for p in people)


def test_todays_presets_draw_nothing_of_the_wider_model():
    """With the wider settings off, the person is the documented one and no number is drawn
    for it, so a seed gives the tracks it gave before the wider model existed (checked
    against 8acbb53 when it was added: identical CSV for 30 demonstrations x 2 presets)."""
    import numpy as np

    from foon_drake.perceive.recorder import Person

    for preset in ("default", "limit", "none"):
        rng = np.random.default_rng(1)
        assert Person.draw(Noise.preset(preset), rng) == Person()
        assert rng.uniform() == np.random.default_rng(1).uniform()


# -- hand-written recordings: the cases an independent human and tracker showed -------------

HEADER = "t,part,x,y,z,qw,qx,qy,qz\n"
SLOT1 = (0.33, -0.20, 0.7625)  # O1-1's stock slot
SLOT7 = (0.33, 0.20, 0.7625)  # O1-2's
G5 = (0.40, 0.0, 0.7625)
G2 = (0.32, 0.0, 0.7625)


def _rows(name: str, t0: float, t1: float, xyz, rate: float = 30.0) -> list[tuple]:
    n = round((t1 - t0) * rate)
    return [(t0 + i / rate, name, xyz) for i in range(n)]


def _csv(rows) -> str:
    lines = []
    for t, name, (x, y, z) in sorted(rows, key=lambda r: (r[0], r[1])):
        q = ",,,," if name.startswith("hand_") else ",1,0,0,0"
        lines.append(f"{t:.4f},{name},{x:.4f},{y:.4f},{z:.4f}{q}")
    return HEADER + "\n".join(lines) + "\n"


def test_a_hand_hovering_over_the_last_block_until_the_end(layout):
    """The hand lets go of O1-1 at G5 and stays 50 mm above it until the recording ends:
    the block stands on the bench, so it rests there (it was 'held' by the old rule)."""
    rows = _rows("O1-1", 10.0, 11.0, SLOT1) + _rows("O1-1", 12.0, 15.0, G5)
    rows += _rows("hand_right", 10.0, 11.0, (0.74, 0.22, 0.93))
    rows += _rows("hand_right", 11.5, 15.0, (G5[0], G5[1], G5[2] + 0.05))
    seg = segment(parse_csv(_csv(rows), "hover.csv"), layout)
    assert _steps(seg) == [{"action": "pick_place", "part": "O1", "to": "G5"}]


def test_a_pause_in_mid_air_seen_by_motion_capture_without_hands(layout):
    """O1-1 carried in view from its slot to G5, held still 40 mm above G2 for 0.8 s on
    the way; no hand tracked. Nothing stands on G2: the pause is in mid-air, not a rest."""
    rows = _rows("O1-1", 10.0, 11.0, SLOT1)
    path = [(SLOT1[0], SLOT1[1], SLOT1[2] + 0.04), (G2[0], G2[1], G2[2] + 0.04)]
    rows += [(11.0 + i / 30, "O1-1", _lerp(SLOT1, path[0], i / 6)) for i in range(6)]
    rows += [(11.2 + i / 30, "O1-1", _lerp(path[0], path[1], i / 15)) for i in range(15)]
    rows += _rows("O1-1", 11.7, 12.5, path[1])
    rows += [(12.5 + i / 30, "O1-1", _lerp(path[1], G5, i / 15)) for i in range(15)]
    rows += _rows("O1-1", 13.0, 14.0, G5)
    seg = segment(parse_csv(_csv(rows), "mocap.csv"), layout)
    assert _steps(seg) == [{"action": "pick_place", "part": "O1", "to": "G5"}]


def test_a_tracker_that_swaps_two_identical_parts_for_a_moment(layout):
    """O1-1 is placed at G5; later the tracker calls O1-1 'O1-2' and O1-2 'O1-1' for a
    second. Two parts cannot be in one place: the swap is noted and changes nothing."""
    rows = _rows("O1-1", 10.0, 11.0, SLOT1) + _rows("O1-1", 12.0, 14.0, G5)
    rows += _rows("O1-1", 14.0, 15.0, SLOT7) + _rows("O1-1", 15.0, 16.0, G5)
    rows += _rows("O1-2", 10.0, 14.0, SLOT7) + _rows("O1-2", 14.0, 15.0, G5)
    rows += _rows("O1-2", 15.0, 16.0, SLOT7)
    seg = segment(parse_csv(_csv(rows), "swap.csv"), layout)
    assert _steps(seg) == [{"action": "pick_place", "part": "O1", "to": "G5"}]
    assert any("swapped their names" in n for n in seg.notes), seg.notes


def _lerp(a, b, u):
    return tuple(x + (y - x) * u for x, y in zip(a, b, strict=True))


def test_a_refused_recording_gets_a_review_page(tmp_path, capsys):
    """Released in mid-air above G5: exit 2 with one line, no YAML, and the review page
    shows the heights and hand distance around the problem."""
    rows = _rows("O1-1", 10.0, 11.0, SLOT1) + _rows("O1-1", 12.0, 13.0, (0.40, 0.0, 0.81))
    rec = tmp_path / "bad.csv"
    rec.write_text(_csv(rows))
    out = tmp_path / "bad.yaml"
    code = main(["segment", str(rec), "-o", str(out), "--review", str(tmp_path / "review")])
    captured = capsys.readouterr()
    assert code == 2
    assert len(captured.err.strip().splitlines()) == 1
    assert "released in mid-air above G5" in captured.err
    assert not out.exists()
    page = (tmp_path / "review" / "bad.html").read_text()
    assert "Not segmented" in page and "released in mid-air above G5" in page
    assert page.count("data:image/png;base64,") == 2


def test_a_low_confidence_step_shows_its_evidence(demos, layout):
    """O1 standing 31 mm off G1 (inside the tolerance) is low confidence; the review page
    then shows the heights and hand distance around that step."""
    from foon_drake.perceive.review import review_html

    _, _, shifted = off_centre_stacking(demos, layout)
    seg = segment(shifted, layout)
    assert seg.steps[0].low_confidence
    page = review_html(shifted, seg, layout)
    assert "Evidence around the low-confidence steps" in page
    assert page.count('alt="step 1"') == 2  # the evidence and the grid view


# Recordings of the tune split that each failed before a rule of rests.py or a guarantee of
# the recorder existed (benchmarks/segment.py --split tune: recording i has seed i * 100003).
FOUND_WHILE_TUNING = [
    ("wide", 24, "a carried stack's parts support each other whatever order they land in"),
    ("wide", 140, "a slow set-down is split where it drifts; only the bottom rests"),
    ("wide", 329, "an early end shows the final rest for 0.3 s without a long gap"),
    ("wide", 932, "a swap: away for a moment to where the other part was, and back"),
    ("wide", 1033, "a late start keeps the first stock rest in view"),
    ("wide,hands=0", 633, "an unsupported still run in the stock is held"),
    ("wide,hands=0", 1951, "unseen parts hold a part only at the top of a possible stack"),
    ("wide,hands=0", 1132, "runs found to be swaps are no evidence that later runs are"),
    ("wide", 283, "a run swapped at the same time is still a swap's twin"),
    ("wide,hands=0", 557, "dropping a swap uncovers the evidence for another (passes)"),
    ("wide,hands=0", 627, "a same-type switch at the end is not a swap at the end"),
    ("wide,hands=0", 2205, "a recording that ends in a swap"),
    ("wide,hands=0", 2380, "a part seen leaving a rest holds up nothing after it"),
    ("wide,hands=0", 2605, "a rest seen 0.3 s from its arrival at the end is found"),
    ("wide,hands=0", 2777, "a rest's first moments after arrival count towards its 0.2 s"),
    ("wide,hands=0", 3994, "the other part seen standing at the same spot, longer: a swap"),
]


@pytest.mark.parametrize(("spec", "index", "what"), FOUND_WHILE_TUNING)
def test_cases_found_while_tuning(layout, spec, index, what):
    seed = index * 100_003
    rng = random.Random(seed)
    demo = random_recordable_demonstration(rng, rng.randint(4, 14), layout, f"tune_{index}")
    recording, _ = record(demo, layout, Noise.parse(spec), seed=seed)
    assert _steps(segment(recording, layout)) == [s.as_dict() for s in demo.steps], what


def test_a_lift_put_back_under_a_hand_is_still_noted(layout):
    """Found by hypothesis at the limit preset: after a no-op lift the part was seen only in
    scraps; they must not be joined across the hand's visit, or the lift goes unreported."""
    demo = random_recordable_demonstration(random.Random(11), 11, layout)
    recording, log = record(demo, layout, LIMIT, 11)
    seg = segment(recording, layout)
    assert _steps(seg) == [s.as_dict() for s in demo.steps]
    for part, _ in log.noops:
        assert any(n.startswith(f"{part} lifted at t=") for n in seg.notes), seg.notes

"""The motion level's results on the paper plans equal the stored reference
(tests/motion/reference/paper_plans.json, recorded by make_reference.py): refactoring must
not change which candidate wins, any duration (1e-6 s), bound, validity or check.

The comparison is exact against the recording of this machine's numerics (BLAS kernel,
SIMD level, versions: make_reference.numerics). A machine without one is compared with the
first recording as far as numerics allow (the same steps, candidates and segments, durations
within 8 %) and says how to record its own."""

from __future__ import annotations

import json

import pytest

from .reference.make_reference import numerics, reference_cases, summarise

pytestmark = [pytest.mark.drake, pytest.mark.slow]
REFERENCE, EXACT = reference_cases()
CROSS_MACHINE = 0.08  # relative: another local optimum of SNOPT / the branch and bound


def _pruned(reason: str | None) -> bool:
    return reason is not None and reason.startswith("pruned")


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_same_results_as_the_reference(reference_plans, name: str) -> None:
    want = REFERENCE[name]
    got = summarise(reference_plans[name])
    if not EXACT:
        _as_far_as_numerics_allow(got, want)
        pytest.skip(
            f"the exact comparison needs a recording for {numerics()}: run "
            "tests/motion/reference/make_reference.py tests/motion/reference/paper_plans.json"
        )
    assert got["total_duration"] == pytest.approx(want["total_duration"], abs=1e-6)
    assert len(got["steps"]) == len(want["steps"])
    for g, w in zip(got["steps"], want["steps"], strict=True):
        assert g["label"] == w["label"]
        assert g["chosen"] == w["chosen"]
        assert g["duration"] == pytest.approx(w["duration"], abs=1e-6)
        assert g["start_time"] == pytest.approx(w["start_time"], abs=1e-6)
        for key, value in w["checks"].items():
            assert g["checks"][key] == pytest.approx(value, abs=1e-5), key
        assert [(s["label"], s["kind"]) for s in g["segments"]] == [
            (s["label"], s["kind"]) for s in w["segments"]
        ]
        for gs, ws in zip(g["segments"], w["segments"], strict=True):
            assert gs["duration"] == pytest.approx(ws["duration"], abs=1e-6)
            assert gs["lower_bound"] == pytest.approx(ws["lower_bound"], abs=1e-6)
        assert [c["name"] for c in g["candidates"]] == [c["name"] for c in w["candidates"]]
        for gc, wc in zip(g["candidates"], w["candidates"], strict=True):
            assert gc["valid"] == wc["valid"], gc["name"]
            assert gc["lower_bound"] == pytest.approx(wc["lower_bound"], abs=1e-6)
            if wc["valid"]:
                assert gc["duration"] == pytest.approx(wc["duration"], abs=1e-6)
            assert _pruned(gc["reason"]) == _pruned(wc["reason"]), gc["name"]
        for gg, wg in zip(g["grasps"], w["grasps"], strict=True):
            for key in ("t_close", "t_closed", "t_open", "t_opened", "to_cell", "to_level"):
                assert gg[key] == pytest.approx(wg[key], abs=1e-6), key


def _as_far_as_numerics_allow(got: dict, want: dict) -> None:
    assert got["total_duration"] == pytest.approx(want["total_duration"], rel=CROSS_MACHINE)
    for g, w in zip(got["steps"], want["steps"], strict=True):
        assert g["label"] == w["label"] and g["chosen"] is not None
        assert g["duration"] == pytest.approx(w["duration"], rel=CROSS_MACHINE)
        assert sorted(c["name"] for c in g["candidates"]) == sorted(
            c["name"] for c in w["candidates"]
        )


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_every_sample_keeps_the_clearance_recomputed_from_timed_json(reference_plans, name):
    """The independent check of the output (foon_drake.execute.clearance) on the reference
    plans, from their TIMED.json: no sample closer than the one clearance."""
    from foon_drake.execute.clearance import check_clearance
    from foon_drake.timed.reader import parse_timed
    from foon_drake.timed.writer import timed_document

    plan = reference_plans[name]
    report = check_clearance(plan.layout, parse_timed(timed_document(plan), name))
    assert report.samples > 100
    assert report.ok, report.first_violation_line()


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_tcps_and_carried_blocks_keep_abbs_limits_recomputed_from_timed_json(reference_plans, name):
    """ABB's 1.5 m/s and 11 m/s^2 (within 2 %) for both TCPs and every carried block of the
    reference plans, by forward kinematics of their TIMED.json samples (tests/timed_kinematics)."""
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.model import tcp_limits

    from ..timed_kinematics import carried_tracks, tcp_frames, tcp_tracks

    plan = reference_plans[name]
    doc = json.loads(json.dumps(timed_document(plan)))
    frames = tcp_frames(plan.layout, doc)
    carried = carried_tracks(plan.layout, doc, frames)
    assert carried
    tcp = tcp_limits()
    for track in tcp_tracks(plan.layout, doc, frames) + carried:
        speed, acc = track.peaks()
        assert speed <= tcp.max_speed * 1.02, (name, track.name, speed)
        assert acc <= tcp.max_acceleration * 1.02, (name, track.name, acc)

"""The motion level's results on the paper plans equal the stored reference
(tests/motion/reference/paper_plans.json, recorded by make_reference.py): refactoring must
not change which candidate wins, any duration (1e-6 s), bound, validity or check."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .reference.make_reference import summarise

pytestmark = pytest.mark.drake
REFERENCE = json.loads(
    (Path(__file__).parent / "reference" / "paper_plans.json").read_text(encoding="utf-8")
)


def _pruned(reason: str | None) -> bool:
    return reason is not None and reason.startswith("pruned")


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_same_results_as_the_reference(reference_plans, name: str) -> None:
    want = REFERENCE[name]
    got = summarise(reference_plans[name])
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


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_every_sample_keeps_the_clearance_recomputed_from_timed_json(reference_plans, name):
    """The independent check of the output (foon_drake.execute.clearance) on the reference
    plans, from their TIMED.json: no sample closer than the one clearance."""
    from foon_drake.execute.clearance import check_clearance
    from foon_drake.motion.timed_json import parse_timed, timed_document

    plan = reference_plans[name]
    report = check_clearance(plan.layout, parse_timed(timed_document(plan), name))
    assert report.samples > 100
    assert report.ok, report.first_violation_line()

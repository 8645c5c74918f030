"""The test session's plan store (tests/plan_store.py): a plan is read back only under the
key of everything that decides it - change a setting, a step, the layout or the code and it
is planned again; the same call is planned once, also from two processes at a time; every
read is a fresh copy.

``plan_motions`` here is a stand-in with the real one's signature that counts its calls and
returns a small result: what is tested is the store's keying, not the planner (whose results
the store returns unchanged: tests/motion and tests/execute use it for every plan)."""

from __future__ import annotations

import dataclasses
import inspect
import multiprocessing
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from foon_drake.foon.model import Action, Motion
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.config import load_motion_config
from foon_drake.workcell.layout import load_layout

from .plan_store import REPO, PlanStore, code_digest, plan_key

pytestmark = pytest.mark.drake

STEP = MotionStep(0, Motion(Action.PICK_PLACE, ("O1",), "stock", "G5"))


def counting_planner(calls: list):
    """A stand-in for ``plan_motions`` (same signature) that records each call it plans."""
    from foon_drake.motion.planner import plan_motions

    def plan(*args, **kwargs):
        bound = inspect.signature(plan_motions).bind(*args, **kwargs)
        calls.append(bound.arguments)
        config = bound.arguments.get("config")
        margin = config.timing.limit_margin if config else None
        return SimpleNamespace(layout_path="?", margin=margin, steps=[len(calls)])

    plan.__signature__ = inspect.signature(plan_motions)  # type: ignore[attr-defined]
    return plan


def test_the_same_call_is_planned_once_and_a_changed_setting_again(tmp_path):
    calls: list = []
    store = PlanStore(tmp_path, code="c1")
    plan = store.wrap(counting_planner(calls))
    layout, config = load_layout(), load_motion_config()

    first = plan("t", [STEP], layout, workers=2, progress=False)
    again = plan("t", (STEP,), layout, workers=2, progress=True, config=config, source="x.json")
    assert len(calls) == 1 and (store.planned, store.read) == (1, 1)
    assert again.steps == first.steps == [1]
    assert again is not first  # a fresh copy each read
    again.steps.append("edited by a test")
    assert plan("t", [STEP], layout, workers=2).steps == [1]

    slower = dataclasses.replace(
        config, timing=dataclasses.replace(config.timing, limit_margin=0.97)
    )
    changed = plan("t", [STEP], layout, workers=2, config=slower)
    assert len(calls) == 2 and changed.margin == 0.97  # the setting reached the planner
    plan("t", [STEP], layout, workers=1)  # another worker count
    plan("t", [dataclasses.replace(STEP, index=1)], layout, workers=2)  # another step
    plan("t", [STEP], dataclasses.replace(layout, source="other.yaml"), workers=2)
    assert len(calls) == 5

    other_code = PlanStore(tmp_path, code="c2").wrap(counting_planner(calls))
    other_code("t", [STEP], layout, workers=2)  # same folder, changed code: planned again
    assert len(calls) == 6


def test_the_layout_path_is_only_recorded(tmp_path):
    """TIMED.json's ``layout`` names the file as the caller gave it: the same plan, read
    back with the name of this call (``layout_path or layout.source``, as plan_motions)."""
    calls: list = []
    plan = PlanStore(tmp_path, code="c").wrap(counting_planner(calls))
    layout = load_layout()
    assert plan("t", [STEP], layout, layout_path="plans/workcell.yaml").layout_path == (
        "plans/workcell.yaml"
    )
    assert plan("t", [STEP], layout).layout_path == layout.source
    assert len(calls) == 1


def test_keys_fill_in_the_defaults_as_the_planner_does():
    """``config=None`` is plans/motion.yaml as loaded, ``taught=None`` plans/taught."""
    from foon_drake.motion.candidates.taught import load_taught

    layout = load_layout()
    bare = plan_key("c", task="t", steps=[STEP], layout=layout, config=None, taught=None)
    full = plan_key(
        "c",
        task="t",
        steps=[STEP],
        layout=layout,
        config=load_motion_config(),
        taught=load_taught(),
    )
    assert bare == full
    assert plan_key("d", task="t", steps=[STEP], layout=layout) != bare


def test_the_code_digest_covers_every_file_of_the_package_and_the_model(tmp_path):
    package, model = tmp_path / "foon_drake", tmp_path / "models" / "yumi"
    shutil.copytree(REPO / "foon_drake", package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "models" / "yumi", model, ignore=shutil.ignore_patterns("__pycache__"))
    before = code_digest(package, model)
    assert before == code_digest(package, model)
    planner = package / "motion" / "planner.py"
    planner.write_text(planner.read_text() + "\n# changed\n")
    after_code = code_digest(package, model)
    urdf = next(p for p in model.rglob("*") if p.is_file())
    urdf.write_bytes(urdf.read_bytes() + b" ")
    assert len({before, after_code, code_digest(package, model)}) == 3


def _ask(folder: str, log: str) -> None:
    def slow_plan() -> list:
        with open(log, "a") as f:
            f.write("planned\n")
        time.sleep(0.5)
        return ["plan"]

    assert PlanStore(Path(folder), code="c").get_or_compute("k" * 64, slow_plan) == ["plan"]


def test_two_processes_asking_at_once_plan_once(tmp_path):
    log = tmp_path / "log.txt"
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_ask, args=(str(tmp_path / "s"), str(log))) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0]
    assert log.read_text() == "planned\n"


def test_an_exception_is_not_stored_and_a_torn_entry_is_planned_again(tmp_path):
    store = PlanStore(tmp_path, code="c")

    def fails():
        raise ValueError("impossible step")

    with pytest.raises(ValueError, match="impossible step"):
        store.get_or_compute("a" * 64, fails)
    assert store.get_or_compute("a" * 64, lambda: 1) == 1
    store.path("b" * 64).write_bytes(b"\x80\x05 torn")
    assert store.get_or_compute("b" * 64, lambda: 2) == 2
    assert store.planned == 2

"""Shared fixtures for the execution tests: timed plans built by the IK test fixture and the
outputs of simulating them (each simulated once per session)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from foon_drake.execute.config import SimConfig, load_sim_config
from foon_drake.workcell.layout import Workcell, load_layout

from ..cli import cli

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def layout() -> Workcell:
    return load_layout()


@pytest.fixture(scope="session")
def cfg() -> SimConfig:
    return load_sim_config()


def paper_first_step_moves(layout: Workcell):
    """Step 1 of the paper's optimal stacking plan (O1 from stock to G5), as retrieved by the
    task level, turned into a fixture move for the right arm from the first O1 slot."""
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.report import retrieval_json
    from foon_drake.foon.retrieval import retrieve
    from foon_drake.foon.weights import paper_weights

    from .fixture_plan import Move

    goal = load_goal(REPO / "plans" / "tasks" / "stacking.yaml")
    foon = load_and_merge(sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml")))
    result = retrieve(foon, goal.state, paper_weights(), "exact")
    first = retrieval_json(goal.task, goal.state, foon, result)["plan"]["steps"][0]
    assert (first["action"], first["from"], first["onto"]) == ("pick_place", "stock", [])
    slot = next(s.index for s in layout.stock if s.part == first["part"] and s.arm == "r")
    return [Move(slot, first["to"], 1, "r")]


def write_json(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


run_cli = cli  # a command run in-process (tests/cli.py): its exit status, stdout and stderr


@pytest.fixture(scope="session", autouse=True)
def _plans_from_the_store(plan_store):
    """Every plan of the execution tests through the session's plan store."""


@pytest.fixture(scope="session")
def one_step(layout, tmp_path_factory) -> Path:
    """TIMED.json of the paper's first stacking step (test fixture trajectories)."""
    from .fixture_plan import fixture_timed

    doc = fixture_timed(layout, paper_first_step_moves(layout), task="stacking_step1")
    return write_json(tmp_path_factory.mktemp("timed") / "step1.json", doc)


@pytest.fixture(scope="session")
def one_step_sim(one_step, tmp_path_factory):
    """The physics simulation of ``one_step`` through the CLI: (process, output dir)."""
    out = tmp_path_factory.mktemp("sim_step1")
    proc = run_cli("simulate", str(one_step), "-o", str(out), "--no-progress")
    return proc, out

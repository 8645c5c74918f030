"""Physics trials of a unit (foon_drake/measure/trials.py, docs/trials.md): real Drake.

One unit, ``pick_place O1 stock->G5``, is planned once for the module; its trajectory is then
executed in physics under a nominal world (succeeds), far-out pose errors (fails: the
fingers miss the block), the same draws twice (identical), and through ``measure --trials``
with a cache (the planning is reused when only the randomisation changes).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from foon_drake.errors import InputError
from foon_drake.measure.randomisation import Dist, load_randomisation
from foon_drake.measure.trials import Conditions, estimate

from ..cli import cli

REPO = Path(__file__).resolve().parents[2]
UNIT = "pick_place O1 stock->G5"


def _spec_yaml(position_mm: float = 2.0, friction: float = 0.2) -> str:
    return (
        "seed: 0\n"
        f"pose:\n  position_mm: {{distribution: uniform, half_width: {position_mm}}}\n"
        "  yaw_deg: {distribution: uniform, half_width: 3.0}\n"
        f"blocks:\n  friction: {{distribution: uniform, half_width: {friction}}}\n"
        "  mass: {distribution: uniform, half_width: 0.2}\n"
        "arms:\n  joint_offset_deg: {distribution: normal, sigma: 0.03}\n"
        "  gain: {distribution: uniform, half_width: 0.2}\n"
    )


@pytest.fixture(scope="module")
def unit_doc():
    """The TIMED.json document of the unit's one-step plan (as measure makes it)."""
    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.units import plan_unit
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import load_motion_config
    from foon_drake.timed.writer import timed_document
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    foon = load_and_merge([str(REPO / "plans" / "demos" / "shape_1.yaml")])
    unit = next(u for u in foon.units if u.motion.label == UNIT)
    layout = load_layout(DEFAULT_LAYOUT)
    result, timed = plan_unit(unit, layout, config=load_motion_config(), taught=load_taught())
    assert result.ok, result.reason
    return unit.label, timed_document(timed), layout


def _runner(unit_doc, spec, seed=0):
    from foon_drake.execute.config import load_sim_config
    from foon_drake.measure.trials import UnitTrials

    label, doc, layout = unit_doc
    return UnitTrials(label, doc, layout, spec, seed, load_sim_config())


@pytest.mark.slow
@pytest.mark.drake
def test_a_nominal_trial_succeeds(unit_doc, tmp_path) -> None:
    none = dataclasses.replace(
        load_randomisation(),
        position=Dist("none", 0.0),
        yaw=Dist("none", 0.0),
        friction=Dist("none", 0.0),
        mass=Dist("none", 0.0),
        joint_offset=Dist("none", 0.0),
        gain=Dist("none", 0.0),
    )
    result = _runner(unit_doc, none).run(0)
    assert result.success, result.detail
    assert result.cause is None and result.sim_seconds > 2.5


@pytest.mark.slow
@pytest.mark.drake
def test_far_out_pose_errors_make_the_fingers_miss_and_repeat_exactly(unit_doc, tmp_path) -> None:
    path = tmp_path / "far.yaml"
    path.write_text(_spec_yaml(position_mm=15.0))
    spec = load_randomisation(path)
    runner = _runner(unit_doc, spec)
    grasped = next(p.block for p in runner.places.values() if p.moved)
    # the trial whose grasped block stands farthest off (its draw, no physics needed)
    index = max(
        range(20), key=lambda i: math.hypot(*runner.conditions(i).block_offsets[grasped][:2])
    )
    assert math.hypot(*runner.conditions(index).block_offsets[grasped][:2]) > 0.010
    result = runner.run(index)
    assert not result.success
    assert result.cause == "miss", result.detail
    assert grasped in result.detail and "not gripped" in result.detail
    # the same seed, unit and index on a scene built afresh: the same trial, to the digit
    again = _runner(unit_doc, spec).run(index)
    assert (again.success, again.cause, again.detail) == (False, "miss", result.detail)


def test_draws_depend_on_seed_unit_and_index_only() -> None:
    spec = load_randomisation()
    blocks = ["block_01_O1", "block_02_O1", "block_G5_L1_O2"]
    a = Conditions.draw(spec, 7, "u", 3, blocks)
    # the same trial drawn later, after other trials, or with the blocks listed differently
    for i in range(3):
        Conditions.draw(spec, 7, "u", i, blocks)
    assert Conditions.draw(spec, 7, "u", 3, list(reversed(blocks))) == a
    assert Conditions.draw(spec, 8, "u", 3, blocks) != a
    assert Conditions.draw(spec, 7, "v", 3, blocks) != a
    assert Conditions.draw(spec, 7, "u", 4, blocks) != a
    dx = [c[0] for c in a.block_offsets.values()]
    assert all(abs(x) <= 0.002 for x in dx) and len(set(dx)) == 3
    assert all(0.8 <= f <= 1.2 for f in a.friction.values())


def test_estimator_and_wilson_interval_on_known_counts() -> None:
    e = estimate(18, 20)
    assert e.value == pytest.approx(19 / 22)
    assert (e.low, e.high) == (pytest.approx(0.69897, abs=1e-4), pytest.approx(0.97215, abs=1e-4))
    e = estimate(0, 10)
    assert e.value == pytest.approx(1 / 12) and e.low == 0.0
    assert e.high == pytest.approx(3.8415 / 13.8415, abs=1e-4)
    e = estimate(20, 20)
    assert e.value == pytest.approx(21 / 22) and e.high == 1.0
    assert e.low == pytest.approx(20 / (20 + 1.959964**2), abs=1e-4)
    with pytest.raises(ValueError):
        estimate(3, 2)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("pose: [", "malformed YAML"),
        ("seed: -1\n", "seed"),
        (_spec_yaml(position_mm=-1.0), "pose.position_mm"),
        (
            _spec_yaml().replace(
                "uniform, half_width: 0.2}\n  mass", "gauss, half_width: 0.2}\n  mass"
            ),
            "blocks.friction",
        ),
        (_spec_yaml().replace("arms:", "arm:"), "arm: unknown key"),
        (
            _spec_yaml().replace("  gain: {distribution: uniform, half_width: 0.2}\n", ""),
            "arms.gain",
        ),
    ],
)
def test_a_bad_randomisation_file_is_one_line_exit_2(tmp_path, text, message) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    proc = cli(
        *("measure", REPO / "plans" / "demos" / "shape_1.yaml", "-o", tmp_path / "W.yaml"),
        *("--trials", "2", "--randomisation", bad, "--no-cache"),
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and message in lines[0], proc.stderr
    assert not (tmp_path / "W.yaml").exists()


def test_the_trial_key_follows_randomisation_n_and_seed(tmp_path) -> None:
    from foon_drake.execute.config import load_sim_config
    from foon_drake.measure.with_trials import trial_key

    sim = load_sim_config()
    a, b, c = (tmp_path / n for n in ("a.yaml", "b.yaml", "c.yaml"))
    a.write_text(_spec_yaml())
    b.write_text(
        "# the same distributions, other comments and seed\n"
        + _spec_yaml().replace("seed: 0", "seed: 5")
    )
    c.write_text(_spec_yaml(friction=0.25))
    sa, sb, sc = (load_randomisation(p) for p in (a, b, c))
    key = trial_key("k" * 64, sa, 20, 0, sim)
    assert trial_key("k" * 64, sb, 20, 0, sim) == key  # the file's seed is not --seed
    assert trial_key("k" * 64, sc, 20, 0, sim) != key  # the friction range changed
    assert trial_key("k" * 64, sa, 21, 0, sim) != key
    assert trial_key("k" * 64, sa, 20, 1, sim) != key
    assert trial_key("j" * 64, sa, 20, 0, sim) != key  # another unit / layout / planner
    assert trial_key("k" * 64, sa, 20, 0, dataclasses.replace(sim, held_tolerance=0.02)) != key


def _one_unit_foon(tmp_path: Path) -> Path:
    demo = tmp_path / "one.yaml"
    demo.write_text(
        "task: one\ngoal: {G5: [O1]}\nsteps:\n  - {action: pick_place, part: O1, to: G5}\n"
    )
    return demo


@pytest.mark.slow
@pytest.mark.drake
def test_measure_trials_through_the_cache_reuses_the_plan(tmp_path) -> None:
    from foon_drake.foon.weights import load_weight_table

    demo, cache, out = _one_unit_foon(tmp_path), tmp_path / "cache", tmp_path / "W.yaml"
    spec = tmp_path / "r.yaml"
    spec.write_text(_spec_yaml())

    def measure(*extra: str) -> str:
        proc = cli(
            *("measure", demo, "-o", out, "--trials", "1", "--cache", cache, "--no-progress"),
            *("--randomisation", spec, *extra),
        )
        assert proc.returncode == 0, proc.stderr
        return proc.stderr

    first = measure()
    assert "1 units simulated" in first and "1 planned" in first, first
    table = load_weight_table(str(out))  # the weight table loader reads what measure wrote
    (entry,) = __import__("yaml").safe_load(out.read_text())["units"]
    k = entry["trials"]["successes"]
    assert entry["success_rate"] == pytest.approx(round((k + 1) / 3, 4))
    assert entry["trials"]["n"] == 1 and entry["trials"]["estimator"].startswith("laplace")
    assert next(iter(table.unit_labels.values())).success_rate == entry["success_rate"]
    second = measure()
    assert "1 from the cache" in second and "0 units simulated" in second, second
    spec.write_text(_spec_yaml(friction=0.1))  # new randomisation: trials again, plan reused
    third = measure()
    assert "1 units simulated" in third and "0 planned" in third, third
    stored = list((cache / "trials").rglob("*.json"))
    assert len(stored) == 2 and all(json.loads(p.read_text())["doc"]["trials"] for p in stored)


@pytest.mark.slow
@pytest.mark.drake
def test_initial_cells_are_read_and_stand_in_the_grid(unit_doc) -> None:
    from foon_drake.execute.outcome import initial_blocks, places_after
    from foon_drake.timed.reader import parse_timed

    _label, doc, layout = unit_doc
    assert "initial_cells" not in doc  # an empty grid is not written: task plans unchanged
    doc = json.loads(json.dumps(doc))
    doc["initial_cells"] = {"G1": ["O1", "O2"]}
    timed = parse_timed(doc, "unit.json")
    assert timed.initial_cells == {"G1": ("O1", "O2")}
    names = [b.name for b in initial_blocks(layout, timed)]
    assert names[-2:] == ["block_G1_L1_O1", "block_G1_L2_O2"] and len(names) == 14
    places = places_after(layout, timed)
    assert places["block_G1_L2_O2"].where == "G1 level 2" and not places["block_G1_L2_O2"].moved
    doc["initial_cells"] = {"G1": "O1"}
    with pytest.raises(InputError, match="initial_cells"):
        parse_timed(doc, "unit.json")
    doc["initial_cells"] = {"G12": ["O1"]}
    with pytest.raises(InputError, match=r"initial_cells\.G12"):
        initial_blocks(layout, parse_timed(doc, "unit.json"))

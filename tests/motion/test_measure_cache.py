"""The measurement cache of `foon-drake measure` (issue 15): content keys, resuming after a
kill, corrupt entries measured again.

Real Drake planning, kept small: two hand-written stacking demonstrations of 2 and 3
pick-and-places (2 and 3 units; the second holds the first's two units), about 7 s a unit.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.drake
REPO = Path(__file__).resolve().parents[2]

DEMO_A = """task: stacking
goal: {G5: [O1, O2]}
steps:
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
"""
DEMO_B = DEMO_A.replace("[O1, O2]", "[O1, O2, O3]") + "  - {action: pick_place, part: O3, to: G5}\n"


def entries(cache: Path) -> list[Path]:
    return sorted(cache.glob("*/*.json"))  # the atomic writes' temporaries end in .tmp


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("demos")
    (d / "a.yaml").write_text(DEMO_A)
    (d / "b.yaml").write_text(DEMO_B)
    return {"a": d / "a.yaml", "b": d / "b.yaml"}


@pytest.fixture(scope="module")
def cache_a(demos, tmp_path_factory) -> Path:
    """Demonstration A measured once into a fresh cache (2 units planned)."""
    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.units import measure_units
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.workcell.layout import load_layout

    cache = MeasureCache(tmp_path_factory.mktemp("cache") / "measure")
    foon = load_and_merge([demos["a"]], report=None)
    # the taught via-points the CLI loads (plans/taught): the CLI's runs below share its keys
    ms = measure_units(foon, load_layout(), taught=load_taught(), cache=cache)
    assert [m.cached for m in ms] == [False, False] and all(m.ok for m in ms)
    assert (cache.hits, cache.misses) == (0, 2)
    assert len(entries(cache.directory)) == 2
    return cache.directory


def _keys(foon, layout_path: Path, config=None):
    from foon_drake.measure.units import unit_keys
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import load_layout

    keys = unit_keys(foon, load_layout(layout_path), config or load_motion_config(), load_taught())
    return {u.label: k for u, k in keys.items()}


def test_keys_follow_the_content_of_unit_layout_and_settings(demos, tmp_path) -> None:
    from foon_drake.foon.io import load_and_merge
    from foon_drake.motion.config import load_motion_config

    foon = load_and_merge([demos["a"]], report=None)
    layout = REPO / "plans" / "workcell.yaml"
    keys = _keys(foon, layout)
    assert len(set(keys.values())) == len(keys) == 2
    assert _keys(load_and_merge([demos["a"]], report=None), layout) == keys  # stable

    # the layout's content counts, not its name or its comments
    copy = tmp_path / "copy.yaml"
    copy.write_text("# a comment\n" + layout.read_text())
    assert _keys(foon, copy) == keys
    # one number changed (the clearance the checks require) or the 36 mm variant: all change
    text = layout.read_text()
    assert "check: 0.002" in text
    copy.write_text(text.replace("check: 0.002", "check: 0.0021", 1))
    for other in (copy, REPO / "plans" / "workcell_36mm.yaml"):
        changed = _keys(foon, other)
        assert changed.keys() == keys.keys()
        assert not set(changed.values()) & set(keys.values()), other
    # the motion settings as loaded: one value changed, every key changes
    config = load_motion_config()
    slower = dataclasses.replace(
        config, timing=dataclasses.replace(config.timing, gridpoints=config.timing.gridpoints + 1)
    )
    assert not set(_keys(foon, layout, slower).values()) & set(keys.values())

    # merging another demonstration keeps the old units' keys
    merged = _keys(load_and_merge([demos["a"], demos["b"]], report=None), layout)
    assert len(merged) == 3 and {k: merged[k] for k in keys} == keys


@pytest.mark.slow
def test_merging_a_demonstration_plans_only_the_new_units(demos, cache_a, tmp_path) -> None:
    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.units import measure_units
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.workcell.layout import load_layout

    shutil.copytree(cache_a, tmp_path / "c")
    cache = MeasureCache(tmp_path / "c")
    foon = load_and_merge([demos["a"], demos["b"]], report=None)
    ms = measure_units(foon, load_layout(), taught=load_taught(), cache=cache)
    assert (cache.hits, cache.misses) == (2, 1)  # one unit planned: O3 onto O1,O2
    planned = [m.unit.motion.label for m in ms if not m.cached]
    assert planned == ["pick_place O3 stock->G5 onto O1,O2"]
    assert all(m.ok and m.duration > 0 for m in ms)
    assert len(entries(tmp_path / "c")) == 3


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH")
    return {**os.environ, "PYTHONPATH": str(REPO) + (os.pathsep + path if path else "")}


@pytest.mark.slow
def test_a_killed_measure_resumes_and_writes_the_same_table(
    demos, tmp_path, monkeypatch, capfd
) -> None:
    """SIGKILL after the first stored unit, run again: the table is byte for byte the one of
    an uninterrupted run without a cache.  Compared with a run that plans everything afresh
    (not one from the same cache) so that the test also shows the cached values are used
    exactly as freshly planned ones, and that nothing of the run's timing reaches W.yaml."""
    from foon_drake.cli import main

    cache, out = tmp_path / "cache", tmp_path / "resumed.yaml"
    argv = ["measure", str(demos["b"]), "-o", str(out), "--cache", str(cache), "--no-progress"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "foon_drake", *argv],
        cwd=REPO,
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 300
        while not entries(cache) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert entries(cache), proc.stderr.read().decode() if proc.poll() is not None else ""
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    stored = len(entries(cache))
    assert 1 <= stored < 3, stored  # killed in the middle: not all measured, no table
    assert not out.exists()

    capfd.readouterr()
    assert main(argv) == 0
    err = capfd.readouterr().err
    assert f"({stored} units from the cache {cache}, {3 - stored} planned)" in err, err
    assert len(entries(cache)) == 3

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    fresh = tmp_path / "fresh.yaml"
    assert main(["measure", str(demos["b"]), "-o", str(fresh), "--no-cache", "--no-progress"]) == 0
    assert "(no cache)" in capfd.readouterr().err
    assert not (tmp_path / "xdg").exists()  # --no-cache stores nothing
    assert out.read_bytes() == fresh.read_bytes()
    assert b"planning" not in out.read_bytes() and b"seconds" not in out.read_bytes()


@pytest.mark.slow
def test_a_corrupt_entry_is_measured_again(demos, cache_a, tmp_path, capfd) -> None:
    import json

    from foon_drake.cli import main

    def run(cache: Path, out: Path) -> str:
        argv = ["measure", str(demos["a"]), "-o", str(out), "--cache", str(cache)]
        assert main([*argv, "--no-progress"]) == 0
        return capfd.readouterr().err

    intact, broken = tmp_path / "intact", tmp_path / "broken"
    shutil.copytree(cache_a, intact)
    shutil.copytree(cache_a, broken)
    first, second = entries(broken)
    first.write_bytes(b'{"format": 1, "key": "\xff')  # cut short, not even UTF-8
    doc = json.loads(second.read_text())
    second.write_text(json.dumps({**doc, "duration": "fast"}))  # JSON, but not an entry
    capfd.readouterr()

    err = run(broken, tmp_path / "w_broken.yaml")
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert f"(0 units from the cache {broken}, 2 planned)" in err
    for path in (first, second):  # replaced by valid entries
        assert isinstance(json.loads(path.read_text())["duration"], float)
    assert "(2 units from the cache" in run(intact, tmp_path / "w_intact.yaml")
    assert (tmp_path / "w_broken.yaml").read_bytes() == (tmp_path / "w_intact.yaml").read_bytes()


def test_the_code_digest_covers_the_motion_rooms_workcell_timed_and_model(tmp_path) -> None:
    """A change in any file that plans (a room of foon_drake/motion included) changes every
    key: the digest read the motion folder's top level only before this test."""
    from foon_drake.digests import PLANNING_CODE, code_digest

    package, model = tmp_path / "foon_drake", tmp_path / "yumi"
    for name in PLANNING_CODE:
        src = REPO / "foon_drake" / name
        if src.is_file():
            package.mkdir(exist_ok=True)
            shutil.copy(src, package / name)
        else:
            shutil.copytree(src, package / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "models" / "yumi", model)
    before = code_digest(package, model)
    assert before == code_digest(package, model)
    seen = {before}
    for changed in (
        package / "motion" / "segment" / "timing.py",
        package / "motion" / "continuous" / "whole_run.py",
        package / "workcell" / "scene.py",
        package / "timed" / "results.py",
        package / "limits.py",
        model / "limits.yaml",
    ):
        changed.write_bytes(changed.read_bytes() + b"\n# changed\n")
        seen.add(code_digest(package, model))
    assert len(seen) == 7

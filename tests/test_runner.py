"""The unit runner (foon_drake/runner.py) and `measure` through it (issue 15, point 3):
every backend gives every item's result once; a worker that dies on its first item has the
item run again elsewhere and the table is complete and byte for byte the serial one.

One local Ray instance (2 CPUs) for the whole module.  The Drake tests measure a two-unit
demonstration (the one of tests/motion/test_measure_cache.py).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from foon_drake.runner import LocalPool, RayCluster, Serial, WorkerLost, run_items
from tests.motion.test_measure_cache import DEMO_A  # the two-unit demonstration

REPO = Path(__file__).resolve().parents[1]
# measure planned in this process goes through the session's plan store (tests/plan_store.py)
pytestmark = pytest.mark.usefixtures("plan_store")


@dataclass(frozen=True)
class Square:
    """A job factory: each worker's job squares an item and says which process did it."""

    def __call__(self):
        pid = os.getpid()
        return lambda x: (x * x, pid)


@dataclass(frozen=True)
class DiesOnFirstItem:
    """Wraps a job factory: the first worker to create ``flag`` exits on its first item, as
    a worker process killed by the OOM killer or a lost node would."""

    factory: Any
    flag: str

    def __call__(self):
        job = self.factory()

        def run(item):
            try:
                os.close(os.open(self.flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return job(item)
            os._exit(3)

        return run


@dataclass(frozen=True)
class AlwaysDies:
    def __call__(self):
        return lambda item: os._exit(3)


@dataclass(frozen=True)
class Raises:
    def __call__(self):
        def run(item):
            raise ValueError(f"bad item {item}")

        return run


@pytest.fixture(scope="module")
def ray_instance():
    """A local Ray instance with 2 CPUs, once per module; this module's job factories are
    sent by value (Ray's workers do not import the tests)."""
    import ray

    from foon_drake.runner import start_local_ray

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    start_local_ray(num_cpus=2)
    yield ray
    ray.shutdown()


def results(factory, items, backend) -> dict[int, Any]:
    out: dict[int, Any] = {}
    for i, r in run_items(factory, items, backend):
        assert i not in out, f"item {i} returned twice"
        out[i] = r
    return out


@pytest.mark.slow
def test_every_backend_returns_every_item_once(ray_instance, tmp_path) -> None:
    items = list(range(7))
    want = {i: i * i for i in items}
    for backend in (Serial(), LocalPool(2), RayCluster(actors=2)):
        got = results(Square(), items, backend)
        assert {i: r[0] for i, r in got.items()} == want, backend
        pids = {r[1] for r in got.values()}
        assert (os.getpid() in pids) == isinstance(backend, Serial), backend
        assert len(pids) <= (2 if not isinstance(backend, Serial) else 1)  # long-lived workers
    for backend in (Serial(), LocalPool(2), RayCluster()):  # nothing to do: nothing started
        with contextlib.closing(run_items(Square(), [], backend)) as nothing:
            assert list(nothing) == []


@pytest.mark.slow
def test_a_worker_that_dies_has_its_item_run_elsewhere(ray_instance, tmp_path) -> None:
    items = list(range(5))
    for name, backend in (("pool", LocalPool(2)), ("ray", RayCluster(actors=2))):
        flag = tmp_path / f"{name}.died"
        got = results(DiesOnFirstItem(Square(), str(flag)), items, backend)
        assert flag.exists(), name  # a worker did die on an item
        assert {i: r[0] for i, r in got.items()} == {i: i * i for i in items}, name


@pytest.mark.slow
def test_a_job_that_always_kills_its_worker_is_given_up(ray_instance) -> None:
    for backend in (LocalPool(2), RayCluster(actors=2)):
        with pytest.raises(WorkerLost, match="died 2 times"):
            list(run_items(AlwaysDies(), [1, 2], backend, max_attempts=2))


@pytest.mark.slow
def test_an_exception_of_the_job_comes_back_unchanged(ray_instance) -> None:
    for backend in (Serial(), LocalPool(2), RayCluster(actors=2)):
        with pytest.raises(ValueError, match="bad item"):
            list(run_items(Raises(), [1, 2], backend))


def test_ray_not_installed_is_one_line_exit_2(monkeypatch, tmp_path, capsys) -> None:
    from foon_drake.cli import main

    demo = tmp_path / "a.yaml"
    demo.write_text(DEMO_A)
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as when not installed
    assert main(["measure", str(demo), "-o", str(tmp_path / "w.yaml"), "--ray", "auto"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'foon-drake[ray]'" in err[0], err
    assert not (tmp_path / "w.yaml").exists()


def _table(ms) -> str:
    """W.yaml as `foon-drake measure` writes it (after its comment lines)."""
    from foon_drake.measure.units import weight_table_yaml, weights_from_measurements

    base = yaml.safe_load((REPO / "plans" / "weights" / "paper.yaml").read_text())
    t_ref, weights = weights_from_measurements(ms)
    return yaml.safe_dump(weight_table_yaml(base, ms, t_ref, weights), sort_keys=False, width=200)


@pytest.mark.slow
@pytest.mark.drake
def test_measure_on_ray_with_a_dying_actor_writes_the_serial_table(ray_instance, tmp_path):
    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.units import UnitPlanning, measure_units
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import load_layout

    demo = tmp_path / "a.yaml"
    demo.write_text(DEMO_A)
    foon, layout = load_and_merge([demo], report=None), load_layout()
    config, taught = load_motion_config(), load_taught()
    serial = measure_units(foon, layout, config=config, taught=taught)
    assert len(serial) == 2 and all(m.ok for m in serial)

    flag = tmp_path / "died"
    cache = MeasureCache(tmp_path / "cache")
    job = DiesOnFirstItem(UnitPlanning(layout, config, tuple(taught)), str(flag))
    on_ray = measure_units(
        foon, layout, backend=RayCluster(actors=2), cache=cache, job=job, config=config
    )
    assert flag.exists()  # one actor died on its first unit; the unit was planned elsewhere
    assert (cache.hits, cache.misses, cache.write_failures) == (0, 2, 0)  # stored by the driver
    assert [m.unit for m in on_ray] == [m.unit for m in serial]
    assert [(m.ok, m.duration, m.reason, m.chosen) for m in on_ray] == [
        (m.ok, m.duration, m.reason, m.chosen) for m in serial
    ]
    assert _table(on_ray) == _table(serial)


@pytest.mark.slow
@pytest.mark.drake
@pytest.mark.parametrize("backend", [["--ray", "auto"], ["--workers", "2"]])
def test_ctrl_c_of_measure_exits_130_and_writes_nothing(ray_instance, tmp_path, backend) -> None:
    """Ctrl-C to the process group (as a terminal sends it) while the actors or the pool's
    processes plan: exit 130, no table, no traceback."""
    demo, out = tmp_path / "a.yaml", tmp_path / "w.yaml"
    demo.write_text(DEMO_A)
    path = os.environ.get("PYTHONPATH")
    env = {**os.environ, "PYTHONPATH": str(REPO) + (os.pathsep + path if path else "")}
    argv = ["measure", str(demo), "-o", str(out), *backend, "--cache", str(tmp_path / "c")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "foon_drake", *argv],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        time.sleep(8.0)  # Ray connected, the actors building their scenes or planning
        assert proc.poll() is None, proc.stderr.read()
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=60)
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    assert code == 130, err[-2000:]
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "foon-drake: interrupted"
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.drake
def test_measure_trials_on_ray_gives_the_serial_trials(ray_instance, tmp_path) -> None:
    """`measure --trials` runs a unit's planning and its physics trials as one work item of
    the runner: on Ray (2 actors, one per unit) every trial's outcome is the serial run's -
    each trial's conditions depend on (seed, unit, index) only.  Pose errors of up to 8 mm
    make some trials fail, so the comparison is not of all-successes."""
    from foon_drake.execute.config import load_sim_config as load_sim_config
    from foon_drake.foon.io import load_and_merge
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.randomisation import load_randomisation
    from foon_drake.measure.with_trials import measure_with_trials
    from foon_drake.workcell.layout import load_layout
    from tests.execute.test_trials import _spec_yaml

    demo, spec_path = tmp_path / "a.yaml", tmp_path / "r.yaml"
    demo.write_text(DEMO_A)
    spec_path.write_text(_spec_yaml(position_mm=8.0))
    foon, layout = load_and_merge([demo], report=None), load_layout()
    spec, sim = load_randomisation(spec_path), load_sim_config()
    kwargs = {"spec": spec, "trials": 3, "seed": 4, "sim": sim}
    serial = measure_with_trials(foon, layout, cache=None, **kwargs)
    cache = MeasureCache(tmp_path / "cache")
    on_ray = measure_with_trials(foon, layout, cache=cache, backend=RayCluster(actors=2), **kwargs)

    def outcomes(results):
        return [
            [(t.index, t.success, t.cause, t.detail) for t in r.outcome.trials] for r in results
        ]

    assert all(r.outcome is not None for r in serial)
    assert outcomes(on_ray) == outcomes(serial)
    assert [r.measurement.duration for r in on_ray] == [r.measurement.duration for r in serial]
    assert (cache.hits, cache.misses) == (0, 2)  # plans stored by the driver as they came
    assert len(list((cache.directory / "trials").rglob("*.json"))) == 2
    print("trial outcomes:", outcomes(serial))

"""``foon-drake measure --trials N``: measured weights whose W_SR comes from physics trials.

Per unit (foon_drake/measure/trials.py does the physics): its planning result comes from
the measurement cache or is planned (:func:`foon_drake.measure.units.plan_unit`); an
executable unit's trials come from the cache under :func:`trial_key` or are run on its
one-step TIMED plan (stored in the cache beside the unit's entry, so a new randomisation
re-runs only the trials, not the planning).  Planning and trials of a unit are one work item
of :func:`foon_drake.runner.run_items`: in this process, a local pool or on Ray, like the
planning of ``measure`` (docs/motion.md, "Measuring on many cores or a cluster").
W_SR = (k + 1) / (N + 2); units that cannot be planned keep 0.01.  docs/trials.md.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foon_drake.digests import digest
from foon_drake.foon.model import FunctionalUnit
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.measure.cache import CachedResult, MeasureCache
from foon_drake.measure.randomisation import Randomisation
from foon_drake.measure.trials import TRIALS_FORMAT, TrialJob, TrialOutcome, run_unit_trials
from foon_drake.measure.units import UnitMeasurement, plan_unit, unit_keys
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.runner import Backend, LocalPool, Serial, run_items

# The code that decides a trial (its digest is part of every trial key).
SIM_CODE = (
    "measure/trials.py",
    "measure/randomisation.py",
    "execute/diagram.py",
    "execute/simulate.py",
    "execute/riders.py",
    "execute/outcome.py",
    "execute/config.py",
)


@functools.cache
def sim_code_digest() -> str:
    """SHA-256 of the simulation code, read once: the code this process runs."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parents[1]  # foon_drake/
    for name in SIM_CODE:
        h.update(name.encode() + b"\0" + (here / name).read_bytes() + b"\0")
    return h.hexdigest()


def trial_key(plan_key: str, spec: Randomisation, trials: int, seed: int, sim: Any) -> str:
    """The key of a unit's trials: its planning key (layout, settings, motion code, ...),
    the randomisation's digest, N, the seed, the simulation settings and code."""
    return digest(
        {
            "format": TRIALS_FORMAT,
            "plan": plan_key,
            "randomisation": spec.digest(),
            "trials": trials,
            "seed": seed,
            "sim": sim,
            "code": sim_code_digest(),
        }
    )


@dataclass
class UnitTrialsResult:
    measurement: UnitMeasurement
    outcome: TrialOutcome | None  # None: the unit cannot be planned (W_SR 0.01)
    cached: bool = False  # the trials came from the cache


@dataclass(frozen=True)
class TrialItem:
    """One unit's work in a worker: plan it (``timed_doc`` None: its plan is not stored) and,
    when it can be executed, run its trials."""

    unit: FunctionalUnit
    timed_doc: Mapping[str, Any] | None


@dataclass(frozen=True)
class PlannedAndTried:
    result: CachedResult | None  # None: the stored plan was used
    timed_doc: dict | None  # the unit's one-step TIMED.json, when planned here and valid
    outcome: TrialOutcome | None  # None: not executable, no trials


@dataclass(frozen=True)
class UnitTrialsJob:
    """The job of a worker of ``measure --trials`` (picklable, for
    :func:`foon_drake.runner.run_items`): it builds the planning scenes once (like
    :class:`~foon_drake.measure.units.UnitPlanning`); per unit it plans if needed, then runs
    the trials on the unit's own physics diagram (:func:`run_unit_trials`)."""

    layout: Any
    config: Any
    taught: tuple
    spec: Randomisation
    trials: int
    seed: int
    sim: Any
    store: Any = None  # the trajectory store (motion/segment/store.py)

    def __call__(self) -> Callable[[TrialItem], PlannedAndTried]:
        from foon_drake.motion.candidates.situation import SceneCache

        scenes = SceneCache(self.layout)
        scenes.get([])
        return functools.partial(_plan_and_try, self, scenes)


def _plan_and_try(job: UnitTrialsJob, scenes: Any, item: TrialItem) -> PlannedAndTried:
    from foon_drake.timed.writer import timed_document

    result, doc = None, item.timed_doc
    if doc is None:
        result, timed = plan_unit(
            item.unit,
            job.layout,
            config=job.config,
            taught=list(job.taught),
            scenes=scenes,
            store=job.store,
        )
        if not result.ok or timed is None:
            return PlannedAndTried(result, None, None)
        doc = timed_document(timed)
    trial = TrialJob(item.unit.label, doc, job.layout, job.spec, job.trials, job.seed, job.sim)
    outcome = run_unit_trials(trial)
    return PlannedAndTried(result, doc if result is not None else None, outcome)


def measure_with_trials(
    foon,
    layout,
    *,
    spec: Randomisation,
    trials: int,
    seed: int,
    sim,
    cache: MeasureCache | None,
    config=None,
    taught: Sequence[TaughtVia] = (),
    store=None,
    workers: int = 1,
    backend: Backend | None = None,
    progress: bool = False,
) -> list[UnitTrialsResult]:
    """Measure every unit of ``foon`` and run ``trials`` physics trials of each executable
    one.  From the cache: a unit's plan (and its TIMED.json) and its trials under
    :func:`trial_key`; the rest is the work items of :func:`foon_drake.runner.run_items` on
    ``backend`` (default: this process for ``workers`` 1, else a local pool), one
    :class:`TrialItem` per unit, every result stored the moment it arrives."""
    from tqdm import tqdm

    from foon_drake.motion.config import MotionConfig

    config = config or MotionConfig()  # the shipped plans/motion.yaml's values
    taught = tuple(taught)  # the command loads the workcell's (plans/taught)
    if backend is None:
        backend = Serial() if workers <= 1 else LocalPool(workers)
    keys = unit_keys(foon, layout, config, taught)
    units = sorted(foon.units)
    ledger = _Ledger(cache, spec, trials, seed, sim)
    todo = [item for unit in units if (item := ledger.look_up(unit, keys[unit])) is not None]
    raise_if_interrupted()
    job = UnitTrialsJob(layout, config, tuple(taught), spec, trials, seed, sim, store)
    bar = tqdm(total=len(todo), unit="unit", file=sys.stderr, disable=not progress, desc="trials")
    try:
        with contextlib.closing(run_items(job, todo, backend)) as finished:
            for i, done in finished:
                unit = todo[i].unit
                ledger.store(unit, keys[unit], done)
                bar.update(1)
    finally:
        bar.close()
    return [ledger.result(unit) for unit in units]


class _Ledger:
    """What is known of every unit: its plan and trial outcome, and which of them came
    from the cache; every result stored in the cache the moment it arrives."""

    def __init__(self, cache: MeasureCache | None, spec, trials: int, seed: int, sim):
        self.cache, self.spec, self.trials, self.seed, self.sim = cache, spec, trials, seed, sim
        self.plans: dict[FunctionalUnit, CachedResult] = {}
        self.outcomes: dict[FunctionalUnit, TrialOutcome | None] = {}
        self.from_cache: set[FunctionalUnit] = set()  # plans taken from the cache
        self.tried_before: set[FunctionalUnit] = set()  # trials taken from the cache

    def _trial_key(self, key: str) -> str:
        return trial_key(key, self.spec, self.trials, self.seed, self.sim)

    def look_up(self, unit: FunctionalUnit, key: str) -> TrialItem | None:
        """The cache's plan and trials of ``unit``; the work item for what is missing."""
        cache = self.cache
        plan = cache.get(key) if cache is not None else None
        if plan is not None and not plan.ok:  # nothing to try
            self.plans[unit], self.outcomes[unit] = plan, None
            self.from_cache.add(unit)
            return None
        stored = None
        if plan is not None and cache is not None:
            stored = TrialOutcome.from_json(cache.get_doc("trials", self._trial_key(key)))
            if stored is not None and (
                stored.unit != unit.label or len(stored.trials) != self.trials
            ):
                stored = None
        if stored is not None:
            self.plans[unit], self.outcomes[unit] = plan, stored
            self.from_cache.add(unit)
            self.tried_before.add(unit)
            return None
        doc = cache.get_timed(key) if plan is not None and cache is not None else None
        if plan is not None and doc is None:
            cache.hits -= 1  # planned again below, for its trajectory
            plan = None
        if plan is not None:
            self.plans[unit] = plan
            self.from_cache.add(unit)
        return TrialItem(unit, doc)

    def store(self, unit: FunctionalUnit, key: str, done) -> None:
        """A finished work item: its plan (if planned now) and its outcome."""
        cache = self.cache
        if done.result is not None:
            self.plans[unit] = done.result
            if cache is not None:  # the plan first: an entry always has its plan
                if done.timed_doc is not None:
                    cache.put_timed(key, done.timed_doc)
                cache.put(key, unit.label, done.result)
        self.outcomes[unit] = done.outcome
        if cache is not None and done.outcome is not None:
            cache.put_doc("trials", self._trial_key(key), done.outcome.to_json())

    def result(self, unit: FunctionalUnit) -> UnitTrialsResult:
        plan = self.plans[unit]
        return UnitTrialsResult(
            UnitMeasurement(
                unit,
                plan.ok,
                plan.duration if plan.ok else None,
                plan.reason,
                plan.planning_seconds,
                plan.chosen,
                unit in self.from_cache,
            ),
            self.outcomes[unit],
            cached=unit in self.tried_before,
        )


def trials_table(
    base: dict, results: list[UnitTrialsResult], mapping: str, spec: Randomisation, seed: int
) -> tuple[dict[str, Any], float | None]:
    """The weight table (measure/units.py's, W_e from the durations) with W_SR from the
    trials and a ``trials`` record per unit (read back by foon/weights.py)."""
    from foon_drake.foon.weights import UNEXECUTABLE_SR
    from foon_drake.measure.units import weight_table_yaml, weights_from_measurements

    ms = [r.measurement for r in results]
    t_ref, weights = weights_from_measurements(ms, mapping)
    for r in results:
        if r.outcome is not None:
            _sr, eff = weights[r.measurement.unit.label]
            weights[r.measurement.unit.label] = (round(r.outcome.estimate.value, 4), eff)
    doc = weight_table_yaml(base, ms, t_ref, weights, mapping)
    by_label = {r.measurement.unit.label: r for r in results}
    for entry in doc["units"]:
        r = by_label[entry["unit"]]
        if r.outcome is None:
            continue
        e = r.outcome.estimate
        causes = r.outcome.causes()
        entry["note"] += (
            f"; {e.successes}/{e.trials} trials succeeded, 95 % [{e.low:.3f}, {e.high:.3f}]"
            + (
                ""
                if not causes
                else "; failed: " + ", ".join(f"{c} {k}" for c, k in causes.items())
            )
        )
        first = r.outcome.first_failure()
        entry["trials"] = {
            "n": e.trials,
            "successes": e.successes,
            "estimator": e.estimator,
            "interval": e.interval,
            "low": round(e.low, 4),
            "high": round(e.high, 4),
            "failures": causes,
            "first_failure": None if first is None else f"trial {first.index}: {first.detail}",
            "seed": seed,
            "randomisation": spec.digest()[:16],
        }
    doc["description"] = (
        f"{doc['description']}; W_SR from physics trials: (k + 1) / (N + 2) of k successes "
        f"in N trials, Wilson 95 % interval (units that cannot be planned: {UNEXECUTABLE_SR})"
    )
    return doc, t_ref

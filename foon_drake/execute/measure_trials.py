"""``foon-drake measure --trials N``: measured weights whose W_SR comes from physics trials.

Per unit (foon_drake/execute/trials.py does the physics): its planning result comes from
the measurement cache or is planned (:func:`foon_drake.motion.measure.measure_unit`); an
executable unit's trials come from the cache under :func:`trial_key` or are run on its
one-step TIMED plan (stored in the cache beside the unit's entry, so a new randomisation
re-runs only the trials, not the planning).  W_SR = (k + 1) / (N + 2); units that cannot be
planned keep 0.01.  docs/trials.md.
"""

from __future__ import annotations

import functools
import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foon_drake.execute.trials import (
    TRIALS_FORMAT,
    Randomisation,
    TrialJob,
    TrialOutcome,
    run_unit_trials,
)
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.measure import UnitMeasurement, measure_unit, unit_keys
from foon_drake.motion.measure_cache import MeasureCache, digest

# The code that decides a trial (its digest is part of every trial key).
SIM_CODE = ("trials.py", "diagram.py", "simulate.py", "outcome.py", "config.py")


@functools.cache
def sim_code_digest() -> str:
    """SHA-256 of the simulation code, read once: the code this process runs."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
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
    taught=None,
    workers: int = 1,
    progress: bool = False,
) -> list[UnitTrialsResult]:
    """Measure every unit of ``foon`` and run ``trials`` physics trials of each executable
    one (serially; one job per unit is :func:`~foon_drake.execute.trials.run_unit_trials`)."""
    from tqdm import tqdm

    from foon_drake.motion.config import load_config
    from foon_drake.motion.taught import load_taught

    config = config or load_config()
    taught = load_taught() if taught is None else taught
    keys = unit_keys(foon, layout, config, taught)
    units = sorted(foon.units)
    bar = tqdm(
        total=len(units) * trials,
        unit="trial",
        file=sys.stderr,
        disable=not progress,
        desc="trials",
    )
    out = []
    try:
        for unit in units:
            raise_if_interrupted()
            key = keys[unit]
            tkey = trial_key(key, spec, trials, seed, sim)
            stored = None
            if cache is not None:
                stored = TrialOutcome.from_json(cache.get_doc("trials", tkey))
                if stored is not None and (
                    stored.unit != unit.label or len(stored.trials) != trials
                ):
                    stored = None
            m = measure_unit(
                unit,
                layout,
                key=key,
                cache=cache,
                config=config,
                taught=taught,
                workers=workers,
                keep_timed=stored is None,
            )
            if not m.ok:
                out.append(UnitTrialsResult(m, None))
            elif stored is not None:
                out.append(UnitTrialsResult(m, stored, cached=True))
            else:
                job = TrialJob(unit.label, m.timed_doc or {}, layout, spec, trials, seed, sim)
                outcome = run_unit_trials(job)
                if cache is not None:
                    cache.put_doc("trials", tkey, outcome.to_json())
                m.timed_doc = None  # not kept: thousands of units would fill the memory
                out.append(UnitTrialsResult(m, outcome))
            bar.update(trials)
    finally:
        bar.close()
    return out


def trials_table(
    base: dict, results: list[UnitTrialsResult], mapping: str, spec: Randomisation, seed: int
) -> tuple[dict[str, Any], float | None]:
    """The weight table (motion/measure.py's, W_e from the durations) with W_SR from the
    trials and a ``trials`` record per unit (read back by foon/weights.py)."""
    from foon_drake.motion.measure import (
        UNEXECUTABLE_SR,
        weight_table_yaml,
        weights_from_measurements,
    )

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

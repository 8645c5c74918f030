"""Measured weights: plan every unit of a FOON on the robot and turn the result into W_SR, W_e.

Each unit is planned alone, in the world its inputs describe (its input stacks standing in
their cells, everything else empty, the stock full), as a one-step plan.  W_SR = 1 when a
valid trajectory exists, 0.01 when not (the paper's value for motions the robot cannot
execute).  W_e from the time-optimal duration T, two mappings:

* ``exp`` (default): W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95), T_ref the fastest
  single-part pick-and-place (which so gets the paper's 0.95).  The product of W_e over a plan
  is exp(-total time / tau): the integrated weight ranks plans by their total execution time
  (among equally reliable ones), which is what "minimum execution time" should mean.
* ``ratio``: W_e = T_ref / T clipped to (0, 1].  Per-unit ratios multiply, so a plan of more,
  individually fast steps can beat a shorter plan (measured: the shape task, docs/motion.md).

With a :class:`~foon_drake.measure.cache.MeasureCache` every unit's result is stored
the moment it is measured and units measured before under the same key are not planned again
(the key, resuming: :mod:`foon_drake.measure.cache`).

The units are planned by :func:`foon_drake.runner.run_items`: in this process, in a local
pool of processes or on Ray actors, each worker building its planning scenes once
(:class:`UnitPlanning`); the driver stores each result as it arrives (docs/motion.md,
"Measuring on many cores or a cluster").
"""

from __future__ import annotations

import contextlib
import functools
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import Action, AssemblyState, FunctionalUnit
from foon_drake.foon.weights import UNEXECUTABLE_SR
from foon_drake.foon.world import apply_unit
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.measure.cache import CachedResult, MeasureCache, context_digest, unit_key
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.motion.config import MotionConfig
from foon_drake.runner import Backend, JobFactory, LocalPool, Serial, run_items
from foon_drake.workcell.layout import Workcell

if TYPE_CHECKING:
    from foon_drake.motion.segment.store import TrajectoryStore
    from foon_drake.timed.results import TimedPlan

MIN_EFFICIENCY = 0.01


@dataclass
class UnitMeasurement:
    unit: FunctionalUnit
    ok: bool
    duration: float | None
    reason: str | None
    planning_seconds: float
    chosen: str | None = None  # the valid candidate taken, when planned
    cached: bool = False  # taken from the measurement cache, not planned in this run


def unit_step(unit: FunctionalUnit) -> MotionStep:
    """``unit`` as a one-step plan, in the grid its inputs describe."""
    before = AssemblyState.from_mapping({n.location: n.component for n in unit.grid_inputs})
    after = apply_unit(before.as_dict(), unit)
    return MotionStep(0, unit.motion, before, AssemblyState.from_mapping(after or {}))


def unit_keys(
    foon: Foon, layout: Workcell, config: MotionConfig, taught: list
) -> dict[FunctionalUnit, str]:
    """The measurement-cache key of every unit of ``foon`` (:mod:`~.measure_cache`)."""
    context = context_digest(layout, config, taught)
    out = {}
    for unit in sorted(foon.units):
        step = unit_step(unit)
        out[unit] = unit_key(unit.label, step.before.as_dict(), step.after.as_dict(), context)
    return out


def measure_units(
    foon: Foon,
    layout: Workcell,
    *,
    workers: int = 1,
    backend: Backend | None = None,
    progress: bool = False,
    config: MotionConfig | None = None,
    taught: Sequence[TaughtVia] = (),
    cache: MeasureCache | None = None,
    store: TrajectoryStore | None = None,
    job: JobFactory | None = None,
) -> list[UnitMeasurement]:
    """Plan each unit of ``foon`` alone (see the module docstring); with ``cache``, take
    the units measured before from it and store each new result as soon as it is known.

    The units to plan are the work items of :func:`foon_drake.runner.run_items` on
    ``backend`` (default: this process for ``workers`` 1, else a local pool of ``workers``
    processes); each worker builds its planning scenes once.  ``job``: what a worker runs on
    a unit (default :class:`UnitPlanning`; a factory returning a function unit ->
    :class:`CachedResult`).  The result does not depend on the backend or on the order in
    which units finish."""
    from foon_drake.motion.config import MotionConfig

    config = config or MotionConfig()  # the shipped plans/motion.yaml's values
    taught = tuple(taught)  # the command loads the workcell's (plans/taught)
    if backend is None:
        backend = Serial() if workers <= 1 else LocalPool(workers)
    units = sorted(foon.units)
    keys = unit_keys(foon, layout, config, taught) if cache is not None else {}
    results: dict[FunctionalUnit, CachedResult] = {}
    cached: set[FunctionalUnit] = set()
    todo = []
    for unit in units:
        hit = cache.get(keys[unit]) if cache is not None else None
        if hit is not None:
            results[unit] = hit
            cached.add(unit)
        else:
            todo.append(unit)
    raise_if_interrupted()
    job = job or UnitPlanning(layout, config, tuple(taught), store=store)
    bar = _progress(len(todo), "measure units", progress)
    try:
        with contextlib.closing(run_items(job, todo, backend)) as finished:
            for i, result in finished:
                unit = todo[i]
                if cache is not None:  # stored at once: a killed run loses only units in flight
                    cache.put(keys[unit], unit.label, result)
                results[unit] = result
                bar.update(1)
    finally:
        bar.close()
    return [_measurement(u, results[u], cached=u in cached) for u in units]


@dataclass(frozen=True)
class UnitPlanning:
    """The job of a measuring worker (picklable, for :func:`foon_drake.runner.run_items`):
    called once in the worker, it builds the planning scenes of ``layout`` and returns the
    function that plans one unit on them.  ``candidate_workers`` > 1 plans each unit's
    candidates in a pool of processes of its own (the per-candidate parallelism of
    ``foon-drake motion --workers``; docs/motion.md compares the two)."""

    layout: Workcell
    config: MotionConfig
    taught: tuple
    candidate_workers: int = 1
    store: TrajectoryStore | None = None  # the trajectory store (motion/segment/store.py)

    def __call__(self) -> Callable[[FunctionalUnit], CachedResult]:
        from foon_drake.motion.candidates.situation import SceneCache

        scenes = SceneCache(self.layout)
        scenes.get([])  # the empty scene now (imports, parsing), not in the first unit
        return functools.partial(
            _plan_unit_entry,
            layout=self.layout,
            config=self.config,
            taught=list(self.taught),
            scenes=scenes,
            workers=self.candidate_workers,
            store=self.store,
        )


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not enabled, leave=False)


def _measurement(unit: FunctionalUnit, r: CachedResult, *, cached: bool) -> UnitMeasurement:
    return UnitMeasurement(
        unit, r.ok, r.duration if r.ok else None, r.reason, r.planning_seconds, r.chosen, cached
    )


def plan_unit(
    unit: FunctionalUnit,
    layout: Workcell,
    *,
    config: MotionConfig,
    taught: list,
    scenes: Any = None,
    workers: int = 1,
    store: TrajectoryStore | None = None,
) -> tuple[CachedResult, TimedPlan | None]:
    """Plan ``unit`` alone as a one-step plan from the grid its inputs describe (those stacks
    in ``initial_cells``, the unit's outputs as the plan's ``goal``): the result as a cache
    entry, and the timed plan (None when the unit cannot even start in this workcell; what
    ``measure --trials`` simulates)."""
    from foon_drake.errors import InputError
    from foon_drake.motion.planner import plan_motions

    step = unit_step(unit)
    try:
        timed = plan_motions(
            unit.label,
            [step],
            layout,
            goal=step.after,
            workers=workers,
            progress=False,
            config=config,
            taught=taught,
            initial_cells=step.before.as_dict(),
            scenes=scenes,
            store=store,
        )
    except InputError as exc:  # the unit cannot even start in this workcell
        return CachedResult(False, None, f"not executable here: {exc}", 0.0), None
    s = timed.steps[0]
    result = CachedResult(
        s.ok,
        s.duration if s.ok else None,
        s.reason,
        s.planning_seconds,
        s.chosen.name if s.chosen is not None else None,
    )
    return result, timed


def _plan_unit_entry(unit: FunctionalUnit, **kwargs: Any) -> CachedResult:
    return plan_unit(unit, **kwargs)[0]


REFERENCE_EFFICIENCY = 0.95  # W_e of the fastest pick-and-place under the exp mapping


def weights_from_measurements(
    ms: list[UnitMeasurement], mapping: str = "exp"
) -> tuple[float | None, dict[str, tuple[float, float]]]:
    """T_ref and {unit label: (W_SR, W_e)} (see the module docstring for the mappings)."""
    if mapping not in ("exp", "ratio"):
        raise ValueError(f"mapping must be 'exp' or 'ratio', not {mapping!r}")
    refs = [
        m.duration
        for m in ms
        if m.ok and m.unit.motion.action is Action.PICK_PLACE and m.duration is not None
    ]
    t_ref = min(refs) if refs else (min((m.duration for m in ms if m.ok), default=None))
    tau = t_ref / math.log(1.0 / REFERENCE_EFFICIENCY) if t_ref else None
    out = {}
    for m in ms:
        if m.ok and m.duration and t_ref:
            eff = math.exp(-m.duration / tau) if mapping == "exp" else t_ref / m.duration
            out[m.unit.label] = (1.0, max(MIN_EFFICIENCY, min(1.0, eff)))
        else:
            out[m.unit.label] = (UNEXECUTABLE_SR, MIN_EFFICIENCY)
    return t_ref, out


def weight_table_yaml(
    defaults_doc: Mapping[str, Any],
    ms: list[UnitMeasurement],
    t_ref: float | None,
    weights: dict,
    mapping: str = "exp",
) -> dict[str, Any]:
    """A complete weight table: the defaults/overrides of ``defaults_doc`` plus ``units:``."""
    units = []
    for m in ms:
        sr, eff = weights[m.unit.label]
        note = f"T = {m.duration:.3f} s" if m.ok else f"not executable: {m.reason}"
        units.append(
            {"unit": m.unit.label, "success_rate": sr, "efficiency": round(eff, 4), "note": note}
        )
    return {
        "description": (
            f"measured by foon-drake measure: W_SR 1 / {UNEXECUTABLE_SR}, "
            + (
                "W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95)"
                if mapping == "exp"
                else "W_e = T_ref / T"
            )
            + f" (T_ref = {t_ref:.3f} s, the fastest pick-and-place)"
            if t_ref
            else "measured"
        ),
        "defaults": dict(defaults_doc["defaults"]),
        "overrides": list(defaults_doc.get("overrides") or []),
        "units": units,
    }

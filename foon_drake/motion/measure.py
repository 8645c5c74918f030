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

With a :class:`~foon_drake.motion.measure_cache.MeasureCache` every unit's result is stored
the moment it is measured and units measured before under the same key are not planned again
(the key, resuming: :mod:`foon_drake.motion.measure_cache`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from foon_drake.foon.graph import Foon
from foon_drake.foon.model import Action, AssemblyState, FunctionalUnit
from foon_drake.foon.world import apply_unit
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.config import MotionConfig
from foon_drake.motion.measure_cache import CachedResult, MeasureCache, context_digest, unit_key
from foon_drake.motion.steps import MotionStep
from foon_drake.workcell.layout import Workcell

if TYPE_CHECKING:
    from foon_drake.motion.planner import TimedPlan

UNEXECUTABLE_SR = 0.01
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
    timed_doc: dict | None = field(default=None, repr=False)  # TIMED.json (keep_timed)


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
    progress: bool = False,
    config: MotionConfig | None = None,
    taught: list | None = None,
    cache: MeasureCache | None = None,
) -> list[UnitMeasurement]:
    """Plan each unit of ``foon`` alone (see the module docstring); with ``cache``, take
    the units measured before from it and store each new result as soon as it is known."""
    from foon_drake.motion.config import load_config
    from foon_drake.motion.taught import load_taught

    config = config or load_config()  # once: a bad settings file is an error, not a weight
    taught = load_taught() if taught is None else taught
    keys = unit_keys(foon, layout, config, taught) if cache is not None else {}
    out = []
    for unit in sorted(foon.units):
        raise_if_interrupted()
        out.append(
            measure_unit(
                unit,
                layout,
                key=keys.get(unit, ""),
                cache=cache,
                workers=workers,
                progress=progress,
                config=config,
                taught=taught,
            )
        )
    return out


def measure_unit(
    unit: FunctionalUnit,
    layout: Workcell,
    *,
    key: str,
    cache: MeasureCache | None,
    config: MotionConfig,
    taught: list,
    workers: int = 1,
    progress: bool = False,
    keep_timed: bool = False,
) -> UnitMeasurement:
    """One unit: from ``cache`` under ``key`` if measured before, else planned (and stored).

    ``keep_timed``: the measurement carries the TIMED.json document of the unit's one-step
    plan (``timed_doc``, what ``measure --trials`` simulates); with a cache it is stored
    beside the entry, and a valid unit whose entry has no stored plan is planned again."""
    if cache is not None:
        hit = cache.get(key)
        if hit is not None:
            doc = cache.get_timed(key) if keep_timed and hit.ok else None
            if not keep_timed or not hit.ok or doc is not None:
                return _measurement(unit, hit, cached=True, timed_doc=doc)
            cache.hits -= 1  # planned again below, for its trajectory
    result, timed = plan_unit(
        unit, layout, workers=workers, progress=progress, config=config, taught=taught
    )
    doc = None
    if keep_timed and timed is not None and result.ok:
        from foon_drake.motion.timed_json import timed_document

        doc = timed_document(timed)
    if cache is not None:
        if doc is not None:
            cache.put_timed(key, doc)
        cache.put(key, unit.label, result)  # after the plan: an entry always has its plan
    return _measurement(unit, result, cached=False, timed_doc=doc)


def _measurement(
    unit: FunctionalUnit, r: CachedResult, *, cached: bool, timed_doc: dict | None = None
) -> UnitMeasurement:
    return UnitMeasurement(
        unit,
        r.ok,
        r.duration if r.ok else None,
        r.reason,
        r.planning_seconds,
        r.chosen,
        cached,
        timed_doc,
    )


def plan_unit(
    unit: FunctionalUnit,
    layout: Workcell,
    *,
    config: MotionConfig,
    taught: list,
    workers: int = 1,
    progress: bool = False,
) -> tuple[CachedResult, TimedPlan | None]:
    """Plan ``unit`` alone as a one-step plan from the grid its inputs describe (those stacks
    in ``initial_cells``, the unit's outputs as the plan's ``goal``): the result, and the
    timed plan (None when the unit cannot even start in this workcell)."""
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
            progress=progress,
            config=config,
            taught=taught,
            initial_cells=step.before.as_dict(),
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

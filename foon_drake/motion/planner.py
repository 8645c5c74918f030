"""The motion level: every step of a task plan -> the minimum-time valid trajectory.

For each step (in execution order, each in the world the steps before it left): generate
candidates (arm, stock slot, grasp yaws, taught via-points; all IK solved), sort them by their
bang-bang lower bound, and plan them in that order (optimise, TOPPRA, dense check), skipping
every candidate whose lower bound cannot beat the best valid duration found so far.  With
``workers > 1`` candidates run in worker processes that build their own scenes.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from foon_drake.errors import InputError
from foon_drake.motion.candidates import (
    CandidateResult,
    Executor,
    _init_worker,
    run_in_worker,
    warm_up,
)
from foon_drake.motion.config import MotionConfig, load_config
from foon_drake.motion.primitives import (
    ARM_NAMES,
    Candidate,
    IkSolver,
    StepSpec,
    check_step_against_state,
    step_candidates,
)
from foon_drake.motion.situation import SceneCache, WorldState
from foon_drake.motion.taught import load_taught
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import arm_joint_names, finger_joint_names


@dataclass
class StepResult:
    step: StepSpec
    raw: dict
    start_time: float
    chosen: CandidateResult | None
    candidates: list[CandidateResult]
    grasps: list[dict]
    planning_seconds: float
    reason: str | None = None

    @property
    def ok(self) -> bool:
        return self.chosen is not None

    @property
    def duration(self) -> float:
        return self.chosen.duration if self.chosen else 0.0

    def label(self) -> str:
        s = self.step
        if s.action == "switch":
            return f"step {s.index + 1} (switch {','.join(s.parts)} at {s.target})"
        return f"step {s.index + 1} ({s.action} {','.join(s.parts)} {s.source}->{s.target})"


@dataclass
class TimedPlan:
    """Timed trajectories of a whole task plan (``to_json()`` is TIMED.json)."""

    task: str
    layout: Workcell
    layout_path: str
    steps: list[StepResult]
    planning_seconds: float
    q_home: np.ndarray
    position_names: list[str]
    rate_hz: float = 100.0
    initial_stock: dict[int, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.steps)

    @property
    def failures(self) -> list[StepResult]:
        return [s for s in self.steps if not s.ok]

    @property
    def total_duration(self) -> float:
        return sum(s.duration for s in self.steps)

    def failure_line(self) -> str | None:
        if self.ok:
            return None
        f = self.failures[0]
        return f"{f.label()} cannot be executed: {f.reason}"

    def sample(self, rate_hz: float | None = None) -> tuple[list[str], np.ndarray, np.ndarray]:
        """The whole plan sampled at ``rate_hz``: names, t, q (arm joints and fingers)."""
        from foon_drake.motion.timed_json import sample_plan

        return sample_plan(self, rate_hz or self.rate_hz)

    def to_json(self) -> dict[str, Any]:
        from foon_drake.motion.timed_json import timed_json

        return timed_json(self)


def _steps_from_plan(
    plan: Mapping[str, Any], source: str
) -> tuple[str, list[tuple[StepSpec, dict]]]:
    if not isinstance(plan, Mapping):
        raise InputError("expected a JSON object (the output of `plan --json`)", source)
    body = plan.get("plan")
    if body is None:
        raise InputError("no plan in this file (the task level found none)", source)
    if not isinstance(body, Mapping) or not isinstance(body.get("steps"), list):
        raise InputError("plan.steps: expected a list of steps", source)
    out = []
    for i, raw in enumerate(body["steps"]):
        where = f"plan.steps[{i}]"
        if not isinstance(raw, Mapping):
            raise InputError(f"{where}: expected an object", source)
        action = raw.get("action")
        try:
            before = {str(c): [str(p) for p in v] for c, v in (raw.get("before") or {}).items()}
            after = {str(c): [str(p) for p in v] for c, v in (raw.get("after") or {}).items()}
            if action == "pick_place":
                spec = StepSpec(
                    i, action, [str(raw["part"])], str(raw["from"]), str(raw["to"]), before, after
                )
                if spec.source != "stock":
                    raise InputError(f"{where}.from: pick_place takes parts from 'stock'", source)
            elif action in ("move", "move_top"):
                parts = [str(p) for p in raw["parts"]]
                spec = StepSpec(i, action, parts, str(raw["from"]), str(raw["to"]), before, after)
            elif action == "switch":
                parts = [str(p) for p in raw["parts"]]
                if len(parts) != 2:
                    raise InputError(f"{where}.parts: a switch swaps two parts", source)
                spec = StepSpec(i, action, parts, str(raw["at"]), str(raw["at"]), before, after)
            else:
                raise InputError(f"{where}.action: unknown action {action!r}", source)
        except KeyError as exc:
            raise InputError(f"{where}: missing key {exc.args[0]!r}", source) from None
        except (TypeError, AttributeError):
            raise InputError(f"{where}: malformed step", source) from None
        out.append((spec, dict(raw)))
    return str(plan.get("task", "task")), out


def validate_plan(
    plan: Mapping[str, Any], layout: Workcell, source: str = "<plan>"
) -> list[StepSpec]:
    """Check names and the step sequence against the workcell (InputError on bad input)."""
    _, steps = _steps_from_plan(plan, source)
    state = WorldState.initial(layout, np.zeros(14))
    for spec, _raw in steps:
        why = check_step_against_state(spec, state, layout)
        if why:
            raise InputError(why, source, f"step {spec.index + 1}")
        _advance_abstract(state, spec)
    return [s for s, _ in steps]


def _advance_abstract(state: WorldState, spec: StepSpec) -> None:
    if spec.action == "switch":
        st = state.cells[spec.target]
        st[-2], st[-1] = st[-1], st[-2]
        return
    if spec.source == "stock":
        slot = next(s for s, p in sorted(state.stock.items()) if p == spec.parts[0])
        state.stock.pop(slot)
    else:
        st = state.cells[spec.source]
        del st[-len(spec.parts) :]
        if not st:
            state.cells.pop(spec.source)
    state.cells.setdefault(spec.target, []).extend(spec.parts)


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not enabled, leave=False)


def evaluate_candidates(
    cands: Sequence[Candidate],
    executor: Executor | None,
    pool: ProcessPoolExecutor | None,
    workers: int,
    bar=None,
    prune: bool = True,
) -> list[CandidateResult]:
    """Plan candidates in lower-bound order, pruning those that cannot beat the best."""
    results: list[CandidateResult] = []
    best = math.inf
    order = sorted(cands, key=lambda c: c.lower_bound)

    def skipped(c: Candidate) -> CandidateResult:
        return CandidateResult(
            c.name,
            c.arm,
            False,
            None,
            f"pruned: lower bound {c.lower_bound:.3f} s >= best {best:.3f} s",
            0.0,
            c.lower_bound,
        )

    if pool is None or workers <= 1:
        assert executor is not None
        for c in order:
            if prune and c.lower_bound >= best:
                results.append(skipped(c))
            else:
                r = executor.run(c, best if prune else math.inf)
                results.append(r)
                if r.valid and r.duration < best:
                    best = r.duration
            if bar is not None:
                bar.update(1)
        return results
    queue = list(order)
    running: dict = {}
    while queue or running:
        while queue and len(running) < workers:
            c = queue.pop(0)
            if prune and c.lower_bound >= best:
                results.append(skipped(c))
                if bar is not None:
                    bar.update(1)
                continue
            running[pool.submit(run_in_worker, c, best if prune else math.inf)] = c
        if not running:
            break
        done, _ = wait(list(running), return_when=FIRST_COMPLETED)
        for f in done:
            running.pop(f)
            r = f.result()
            results.append(r)
            if r.valid and r.duration < best:
                best = r.duration
            if bar is not None:
                bar.update(1)
    return results


def plan_motions(
    plan: Mapping[str, Any],
    layout: Workcell,
    *,
    workers: int = 1,
    progress: bool = True,
    config: MotionConfig | None = None,
    taught_dir: str | Path | None = None,
    layout_path: str | None = None,
    initial_cells: Mapping[str, Sequence[str]] | None = None,
    stop_at_failure: bool = True,
    source: str = "<plan>",
) -> TimedPlan:
    """Timed, collision-checked trajectories for every step of ``plan`` (a `plan --json` dict).

    ``initial_cells`` puts stacks in the grid at the start (default: empty grid, full stock).
    Bad input raises InputError; a step that cannot be executed is reported in the result.
    """
    start = time.perf_counter()
    config = config or load_config()
    task, steps = _steps_from_plan(plan, source)
    taught = load_taught(taught_dir)
    cache = SceneCache(layout)
    ik = IkSolver(layout, cache, config)
    base = cache.get([])
    q_home = base.scene.home_positions()
    names = _position_names(base.scene)
    state = WorldState.initial(layout, q_home, initial_cells)
    abstract = state.copy()
    for spec, _ in steps:
        why = check_step_against_state(spec, abstract, layout)
        if why:
            raise InputError(why, source, f"step {spec.index + 1}")
        _advance_abstract(abstract, spec)
    executor = Executor(layout, config) if workers <= 1 else None
    pool = (
        ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(layout, config))
        if workers > 1
        else None
    )
    if pool is not None:  # start the workers now: they load Drake while IK runs here
        for _ in range(workers):
            pool.submit(warm_up)
    results: list[StepResult] = []
    t_now = 0.0
    initial_stock = dict(state.stock)
    try:
        outer = _progress(len(steps), "motion steps", progress)
        for spec, raw in steps:
            t0 = time.perf_counter()
            cands, bad = step_candidates(spec, state, layout, ik, config, taught)
            bar = _progress(len(cands), f"step {spec.index + 1} candidates", progress)
            evaluated = evaluate_candidates(cands, executor, pool, workers, bar)
            bar.close()
            valid = [r for r in evaluated if r.valid]
            all_results = evaluated + [
                CandidateResult(b.name, b.arm, False, None, b.reason, 0.0, math.inf) for b in bad
            ]
            chosen = min(valid, key=lambda r: r.duration) if valid else None
            grasps: list[dict] = []
            reason = None
            if chosen is None:
                reason = _failure_reason(all_results)
            else:
                cand = next(c for c in cands if c.name == chosen.name)
                grasps = _grasp_times(cand, chosen, t_now)
                after = cand.info["after"]
                state = WorldState(after.stock, after.cells, q_home.copy())
            results.append(
                StepResult(
                    spec, raw, t_now, chosen, all_results, grasps, time.perf_counter() - t0, reason
                )
            )
            outer.update(1)
            if chosen is None and stop_at_failure:
                break
            t_now += chosen.duration if chosen else 0.0
        outer.close()
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return TimedPlan(
        task,
        layout,
        layout_path or layout.source,
        results,
        time.perf_counter() - start,
        q_home,
        names,
        config.output.rate_hz,
        initial_stock,
    )


def _failure_reason(results: Sequence[CandidateResult]) -> str:
    if not results:
        return "unreachable: no candidate (no arm, slot or grasp)"
    reasons = [r.reason for r in results if r.reason and not r.reason.startswith("pruned")]
    if not reasons:
        return "no valid candidate"
    for key in ("TOPPRA", "collision", "unreachable"):
        for r in reasons:
            if key in r:
                return r
    return reasons[0]


def _grasp_times(cand: Candidate, res: CandidateResult, t0: float) -> list[dict]:
    starts = np.concatenate([[0.0], np.cumsum([s.duration for s in res.segments])])
    out = []
    for g in cand.grasps:
        out.append(
            {
                "arm": g.arm,
                "part": g.parts[0],
                "parts": list(g.parts),
                **g.source,
                "to_cell": g.to_cell,
                "to_level": g.to_level,
                "t_close": round(float(t0 + starts[g.close_op]), 4),
                "t_closed": round(float(t0 + starts[g.close_op + 1]), 4),
                "t_open": round(float(t0 + starts[g.open_op]), 4),
                "t_opened": round(float(t0 + starts[g.open_op + 1]), 4),
            }
        )
    return out


def _position_names(scene) -> list[str]:
    names = [""] * scene.plant.num_positions()
    for arm in ("r", "l"):
        for i, n in zip(scene.arm_position_indices(arm), arm_joint_names(arm), strict=True):
            names[i] = n
    return names


FINGER_NAMES = [n for arm in ("r", "l") for n in finger_joint_names(arm)]
ARM_LABEL = ARM_NAMES

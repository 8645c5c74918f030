"""The motion level: every step of a task plan -> the minimum-time valid trajectory.

For each step (in execution order, each in the world the steps before it left): generate
candidates (arm, stock slot, grasp yaws, taught via-points; all IK solved; primitives.py),
plan them by branch and bound (optimise, TOPPRA, dense check; evaluate.py) and keep the
fastest valid one.  With ``workers > 1`` candidates run in worker processes that build their
own scenes.  The data flow and its types are drawn in docs/motion.md.
"""

from __future__ import annotations

import enum
import itertools
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.model import Action, AssemblyState
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.arm_arm import OFFSET_STEP, ArmArmChecker
from foon_drake.motion.config import MotionConfig, load_config
from foon_drake.motion.dual import (
    PlannedOption,
    SlotGroup,
    bound_stand_ins,
    conservative_states,
    linked_option,
    option_from,
    plan_order_constraints,
    provisional_groups,
    with_entries,
)
from foon_drake.motion.evaluate import (
    CandidatePlanner,
    CandidateResult,
    candidates_in_worker,
    evaluate_candidates,
    evaluate_groups,
    evaluate_per_arm,
    init_worker,
    warm_up,
)
from foon_drake.motion.failure import Failure, FailureKind, explain
from foon_drake.motion.links import link_in_worker, linkable, plan_link, without_way_home
from foon_drake.motion.primitives import (
    Candidate,
    IkSolver,
    arms_label,
    step_candidates,
    transfer_candidates,
)
from foon_drake.motion.schedule import (
    Forbidden,
    Option,
    Schedule,
    arm_sequences,
    base_id,
    forbid,
    linked_successors,
    makespan_lower_bound,
    option_id,
    schedule_resolving,
    sequential_schedule,
)
from foon_drake.motion.situation import SceneCache, WorldState
from foon_drake.motion.steps import MotionStep, advance, why_not_startable
from foon_drake.motion.taught import TaughtVia, load_taught
from foon_drake.motion.timed_json import GraspEvent
from foon_drake.motion.whole_run import fuse_chosen, fuse_in_worker, fuse_result
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, Arm, arm_joint_names


@dataclass
class StepResult:
    """One step planned: the chosen candidate (None: no valid one) and every candidate."""

    step: MotionStep
    start_time: float
    chosen: CandidateResult | None
    candidates: list[CandidateResult]
    grasps: list[GraspEvent]
    planning_seconds: float
    failure: Failure | None = None

    @property
    def ok(self) -> bool:
        return self.chosen is not None

    @property
    def duration(self) -> float:
        return self.chosen.duration if self.chosen else 0.0

    @property
    def reason(self) -> str | None:
        return None if self.failure is None else str(self.failure)

    def search(self) -> dict[str, int]:
        """How the branch and bound went: candidates built (and without IK), planned, and
        pruned by the bound before or during planning."""
        return {
            "candidates": len(self.candidates),
            "without_ik": sum(
                1
                for c in self.candidates
                if c.failure and c.failure.kind is FailureKind.UNREACHABLE and not c.planned
            ),
            "planned": sum(c.planned for c in self.candidates),
            "pruned_before_planning": sum(c.pruned and not c.planned for c in self.candidates),
            "stopped_by_bound": sum(c.pruned and c.planned for c in self.candidates),
            "valid": sum(c.valid for c in self.candidates),
        }

    @property
    def arm_label(self) -> str | None:
        return arms_label(self.chosen.arms) if self.chosen else None

    def label(self) -> str:
        return self.step.label()


class ScheduleKind(enum.StrEnum):
    """How the steps are put on the arms (docs/motion.md, "Two-arm schedule")."""

    DUAL = "dual"  # both arms at once, the makespan minimised (motion/schedule.py)
    SEQUENTIAL = "sequential"  # one step at a time in plan order, the best arm per step


@dataclass
class ScheduleInfo:
    """How a two-arm schedule was found, and how good it is."""

    kind: ScheduleKind
    sequential_duration: float  # the chosen options one after the other
    lower_bound: float | None = None  # on the makespan of any schedule (motion/bounds.py)
    optimal: bool = True  # the search finished (not stopped by its node limit)
    nodes: int = 0
    rounds: int = 1  # searches, each after adding the delays of arm-arm conflicts found
    delays: list[dict] = field(default_factory=list)  # the arm-arm delays added
    options: int = 0  # options planned (steps x arms x stock slots)
    late_slot_groups: int = 0  # slot groups planned because a schedule used them provisionally
    arm_arm_queries: int = 0
    links_planned: int = 0  # links between an arm's consecutive steps planned (motion/links.py)
    linked: int = 0  # steps of the schedule that continue their arm's previous step

    def to_json(self) -> dict:
        return {
            "kind": self.kind.value,
            "sequential_duration": round(self.sequential_duration, 4),
            "lower_bound": None if self.lower_bound is None else round(self.lower_bound, 4),
            "optimal": self.optimal,
            "nodes": self.nodes,
            "rounds": self.rounds,
            "delays": self.delays,
            "options": self.options,
            "late_slot_groups": self.late_slot_groups,
            "arm_arm_queries": self.arm_arm_queries,
            "links_planned": self.links_planned,
            "linked": self.linked,
        }


@dataclass
class TimedPlan:
    """Timed trajectories of a whole task plan (foon_drake.motion.timed_json writes it)."""

    task: str
    layout: Workcell
    layout_path: str
    steps: list[StepResult]
    planning_seconds: float
    q_home: np.ndarray
    position_names: list[str]
    rate_hz: float = 100.0
    initial_stock: dict[int, str] = field(default_factory=dict)
    goal: AssemblyState | None = None
    schedule: ScheduleInfo | None = None  # None: sequential
    # stacks standing in the grid at the start ({cell: parts, bottom first}; empty: none)
    initial_cells: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.steps)

    @property
    def failures(self) -> list[StepResult]:
        return [s for s in self.steps if not s.ok]

    @property
    def total_duration(self) -> float:
        """The makespan: when the last step ends (steps may overlap in a two-arm schedule)."""
        return max((s.start_time + s.duration for s in self.steps if s.ok), default=0.0)

    @property
    def schedule_kind(self) -> ScheduleKind:
        return self.schedule.kind if self.schedule else ScheduleKind.SEQUENTIAL

    def failure_line(self) -> str | None:
        if self.ok:
            return None
        f = self.failures[0]
        return f"{f.label()} cannot be executed: {f.reason}"


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, disable=not enabled, leave=False)


def plan_motions(
    task: str,
    steps: Sequence[MotionStep],
    layout: Workcell,
    *,
    goal: AssemblyState | None = None,
    workers: int = 1,
    progress: bool = True,
    config: MotionConfig | None = None,
    taught: Sequence[TaughtVia] | None = None,
    layout_path: str | None = None,
    initial_cells: Mapping[str, Sequence[str]] | None = None,
    stop_at_failure: bool = True,
    source: str = "<plan>",
    schedule: ScheduleKind = ScheduleKind.SEQUENTIAL,
    scenes: SceneCache | None = None,
) -> TimedPlan:
    """Timed, collision-checked trajectories for every step of a task plan.

    ``schedule`` DUAL puts the steps on both arms at once (each step planned in a world safe
    for any order, the makespan minimised, arm-arm conflicts resolved by delays:
    docs/motion.md, "Two-arm schedule"); SEQUENTIAL does one step at a time in plan order.

    ``initial_cells`` puts stacks in the grid at the start (default: empty grid, full stock);
    ``taught`` via-points default to plans/taught.  A step that cannot start in the world
    the steps before it leave raises InputError (naming ``source`` and the step); a step
    without a valid trajectory is reported in the result.

    ``scenes``: planning scenes of ``layout`` built before (a worker that plans many units
    builds them once, :mod:`foon_drake.motion.measure`); scenes are keyed by their contents,
    so the result is the same as with fresh ones.
    """
    start = time.perf_counter()
    config = config or load_config()
    taught = load_taught() if taught is None else list(taught)
    cache = scenes if scenes is not None else SceneCache(layout)
    ik = IkSolver(layout, cache, config)
    base = cache.get([])
    q_home = base.scene.home_positions()
    state = WorldState.initial(layout, q_home, initial_cells)
    abstract = state.copy()
    for step in steps:
        why = why_not_startable(step, abstract, layout)
        if why:
            raise InputError(why, source, f"step {step.index + 1}")
        advance(abstract, step)
    planner = CandidatePlanner(layout, config, scenes) if workers <= 1 else None
    pool = (
        ProcessPoolExecutor(workers, initializer=init_worker, initargs=(layout, config))
        if workers > 1
        else None
    )
    if pool is not None:  # start the workers now: they load Drake while IK runs here
        for _ in range(workers):
            pool.submit(warm_up)
    initial_stock = dict(state.stock)
    ctx = _Planning(layout, config, taught, ik, planner, pool, workers, progress)
    info = None
    try:
        if schedule is ScheduleKind.DUAL:
            results, info = _plan_dual(ctx, steps, q_home, initial_cells, base, cache)
        else:
            results = _plan_sequential(ctx, steps, state, q_home, stop_at_failure)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return TimedPlan(
        task=task,
        layout=layout,
        layout_path=layout_path or layout.source,
        steps=results,
        planning_seconds=time.perf_counter() - start,
        q_home=q_home,
        position_names=_position_names(base.scene),
        rate_hz=config.output.rate_hz,
        initial_stock=initial_stock,
        goal=goal,
        schedule=info,
        initial_cells={c: tuple(p) for c, p in sorted((initial_cells or {}).items()) if p},
    )


@dataclass
class _Planning:
    """What planning a step needs, passed around by the two schedules."""

    layout: Workcell
    config: MotionConfig
    taught: Sequence[TaughtVia]
    ik: IkSolver
    planner: CandidatePlanner | None
    pool: ProcessPoolExecutor | None
    workers: int
    progress: bool

    def evaluate(self, cands, desc: str) -> list[CandidateResult]:
        bar = _progress(len(cands), desc, self.progress)
        try:
            return evaluate_candidates(cands, self.planner, self.pool, self.workers, bar)
        finally:
            bar.close()


def _plan_sequential(ctx: _Planning, steps, state, q_home, stop_at_failure) -> list[StepResult]:
    """One step at a time in plan order, each with its fastest candidate."""
    results: list[StepResult] = []
    t_now = 0.0
    outer = _progress(len(steps), "motion steps", ctx.progress)
    for step in steps:
        raise_if_interrupted()
        t0 = time.perf_counter()
        cands, bad = _candidates(step, state, ctx.layout, ctx.ik, ctx.config, ctx.taught, ctx.pool)
        evaluated = ctx.evaluate(cands, f"step {step.index + 1} candidates")
        everything = evaluated + [CandidateResult.infeasible(b) for b in bad]
        valid = [r for r in evaluated if r.valid]
        chosen = min(valid, key=lambda r: r.duration) if valid else None
        grasps: list[GraspEvent] = []
        failure = None
        if chosen is None:
            failure = explain(r.failure for r in everything if r.failure is not None)
        else:
            cand = next(c for c in cands if c.name == chosen.name)
            if ctx.config.continuous.enabled:  # stop only at gripper events
                chosen = fuse_chosen(cand, chosen, ctx.planner, ctx.pool)
            grasps = grasp_events(step.index, cand, chosen, t_now)
            state = WorldState(cand.after.stock, cand.after.cells, q_home.copy())
        results.append(
            StepResult(step, t_now, chosen, everything, grasps, time.perf_counter() - t0, failure)
        )
        outer.update(1)
        if chosen is None and stop_at_failure:
            break
        t_now += chosen.duration if chosen else 0.0
    outer.close()
    return results


MAX_SCHEDULE_ROUNDS = 40  # searches with arm-arm delays before one step at a time is used


def _plan_dual(ctx: _Planning, steps, q_home, initial_cells, base, cache):
    """Every step's options (the best candidate per arm and stock slot, planned in a world
    safe for any order), then the schedule of least makespan; arm-arm conflicts of
    overlapping options become delays and the schedule is searched again."""
    states = conservative_states(steps, ctx.layout, q_home, initial_cells)
    scene = base.scene
    tcp = base.tcp_position
    indices = {arm: scene.arm_position_indices(arm) for arm in ARMS}
    takes_from_stock: dict[str, int] = {}  # part type -> steps taking it from the stock
    for step in steps:
        if step.source == "stock":
            takes_from_stock[step.parts[0]] = takes_from_stock.get(step.parts[0], 0) + 1
    options: list[list[PlannedOption]] = []
    everything: list[list[CandidateResult]] = []
    seconds: list[float] = []
    # option id -> the slot group a provisional option stands for (steps taking a part type
    # that other steps take too: a slot group beyond each arm's fastest is planned only when
    # a schedule found uses it; docs/motion.md, "Two-arm schedule")
    provisional: dict[str, SlotGroup] = {}
    outer = _progress(len(steps), "motion steps (options)", ctx.progress)
    for step, state in zip(steps, states, strict=True):
        raise_if_interrupted()
        t0 = time.perf_counter()
        cands, bad = _candidates(step, state, ctx.layout, ctx.ik, ctx.config, ctx.taught, ctx.pool)
        shared = step.source == "stock" and takes_from_stock[step.parts[0]] > 1
        bar = _progress(len(cands), f"step {step.index + 1} options", ctx.progress)
        kept, results = evaluate_per_arm(cands, ctx.planner, ctx.pool, ctx.workers, bar)
        bar.close()
        if shared:
            for group in provisional_groups(step, cands, results, kept):
                provisional[option_id(group.option)] = group
        results += [CandidateResult.infeasible(b) for b in bad]
        planned = []
        for res in sorted(kept.values(), key=lambda r: r.duration):
            cand = next(c for c in cands if c.name == res.name)
            planned.append(_option(ctx, step, cand, res, tcp, indices))
        options.append(planned)
        everything.append(results)
        seconds.append(time.perf_counter() - t0)
        outer.update(1)
        if not planned:
            outer.close()
            failure = explain(r.failure for r in results if r.failure is not None)
            # the steps before it have options but no schedule yet: only the failure counts
            return [StepResult(step, 0.0, None, results, [], seconds[-1], failure)], None
    outer.close()
    checker = ArmArmChecker(cache, q_home, ctx.layout.clearance.check)
    before = plan_order_constraints(steps)
    by_id = {option_id(p.option): p for opts in options for p in opts}
    forbidden: dict[tuple[str, str], list[Forbidden]] = {}
    delays: list[dict] = []
    rounds = 0

    def searched() -> list[list[Option]]:
        """Every step's options for the search: planned and provisional."""
        out = [[p.option for p in opts] for opts in options]
        for group in provisional.values():
            out[group.option.step].append(group.option)
        return out

    late_groups = 0  # slot groups planned because a schedule used their provisional option

    def resolve(pending: list[Option]) -> list[Option | None]:
        """Plan the slot groups of provisional options a schedule used (their options)."""
        nonlocal late_groups
        groups = [provisional.pop(option_id(o)) for o in pending]
        late_groups += len(groups)
        t0 = time.perf_counter()
        done = _plan_groups(ctx, groups, steps, tcp, indices)
        share = (time.perf_counter() - t0) / len(groups)  # of the planning time, per group
        out: list[Option | None] = []
        for group, planned, results in done:
            j = group.option.step
            everything[j] = _merged(everything[j], results)
            seconds[j] += share
            out.append(None if planned is None else planned.option)
            if planned is not None:
                options[j].append(planned)
                by_id[option_id(planned.option)] = planned
        return out

    fused: set[str] = set()  # options whose continuous version was tried
    rest: dict[str, CandidateResult] = {}  # rest-to-rest results of fused options
    tried_links: set[tuple[str, str]] = set()
    links_planned = 0
    link_steps = ctx.config.continuous.enabled and ctx.config.continuous.link_steps
    while True:
        raise_if_interrupted()
        rounds += 1
        if rounds > MAX_SCHEDULE_ROUNDS:  # give up overlapping: one step at a time
            found = sequential_schedule([[p.option for p in opts] for opts in options])
            break
        found = schedule_resolving(searched(), before, resolve, forbidden=forbidden)
        as_run = _as_run(found, by_id)
        conflict = _first_arm_arm_conflict(found, as_run, checker)
        if conflict is None:
            todo = [
                option_id(s.option)
                for s in found.steps
                if ctx.config.continuous.enabled and option_id(s.option) not in fused
            ]
            if not todo:
                pairs = _pairs_to_link(found, by_id, tried_links) if link_steps else []
                if not pairs:
                    break
                # link the arms' consecutive steps of this schedule, then search again
                tried_links.update(pairs)
                links_planned += len(pairs)
                for (pid, oid), seg in zip(pairs, _link_all(ctx, pairs, by_id, rest), strict=True):
                    if isinstance(seg, Failure):
                        continue
                    nxt = by_id[oid]
                    step = steps[nxt.option.step]
                    new = linked_option(
                        step,
                        by_id[pid],
                        nxt,
                        seg,
                        ctx.layout,
                        tcp,
                        indices,
                        lambda res, step=step, cand=nxt.candidate: _holds(step, cand, res),
                    )
                    by_id[option_id(new.option)] = new
                    fused.add(option_id(new.option))
                    options[nxt.option.step].append(new)
                continue
            # continuous motion for the chosen options, then search again with them
            fused.update(todo)
            for oid, res in zip(todo, _fuse_all(ctx, [by_id[i] for i in todo]), strict=True):
                old = by_id[oid]
                if res is old.result or not res.valid or res.duration >= old.result.duration:
                    continue
                rest[oid] = old.result
                new = _option(ctx, steps[old.option.step], old.candidate, res, tcp, indices)
                options[old.option.step] = [
                    new if p is old else p for p in options[old.option.step]
                ]
                by_id[oid] = new
                forbidden = {k: v for k, v in forbidden.items() if oid not in k}
            continue
        first, second, offset, hit = conflict
        least = checker.least_offset(as_run[first], as_run[second], offset + OFFSET_STEP)
        forbid(forbidden, by_id[first].option, by_id[second].option, offset, least)
        delays.append(
            {
                "first": first,
                "second": second,
                "conflict_at": round(hit.time, 3),
                "bodies": list(hit.bodies),
                "offset_from": round(offset, 3),
                "offset_to": round(least, 3),
            }
        )
    results_out = []
    successors = linked_successors(found.steps)
    for s, opts_results, secs in zip(found.steps, everything, seconds, strict=True):
        p = by_id[option_id(s.option)]
        step = steps[s.option.step]
        result = p.result
        if s.option.step in successors:  # the next step goes on from where this one opens
            result, _ = without_way_home(p.candidate, p.result)
        grasps = grasp_events(step.index, p.candidate, result, s.start)
        results_out.append(StepResult(step, s.start, result, opts_results, grasps, secs, None))
    base = [[p for p in opts if p.option.after is None] for opts in options]
    # the bound covers every option the search had: slot groups never planned too
    bounded = [[(p.option, p.candidate) for p in opts] for opts in base]
    for group in provisional.values():
        step = steps[group.option.step]
        bounded[group.option.step] += bound_stand_ins(group, step, ctx.layout, tcp)
    info = ScheduleInfo(
        ScheduleKind.DUAL,
        sequential_duration=sum(by_id[base_id(s.option)].option.duration for s in found.steps),
        lower_bound=makespan_lower_bound(with_entries(bounded, tcp)),
        optimal=found.optimal,
        nodes=found.nodes,
        rounds=rounds,
        delays=delays,
        options=sum(len(o) for o in base),
        late_slot_groups=late_groups,
        arm_arm_queries=checker.queries,
        links_planned=links_planned,
        linked=len(successors),
    )
    return results_out, info


def _plan_groups(ctx: _Planning, pending: Sequence[SlotGroup], steps, tcp, indices):
    """The options of slot groups a schedule used provisionally: each group's best valid
    candidate (one branch and bound over the groups), as (group, option or None, the
    results of its candidates planned now)."""
    bar = _progress(sum(len(g.todo) for g in pending), "more stock slots", ctx.progress)
    try:
        best, results = evaluate_groups(
            [g.todo for g in pending],
            [g.known for g in pending],
            ctx.planner,
            ctx.pool,
            ctx.workers,
            bar,
        )
    finally:
        bar.close()
    out = []
    for group, res, mine in zip(pending, best, results, strict=True):
        planned = None
        if res is not None:
            step = steps[group.option.step]
            cand = next(c for c in group.candidates if c.name == res.name)
            planned = _option(ctx, step, cand, res, tcp, indices)
        out.append((group, planned, mine))
    return out


def _option(ctx: _Planning, step: MotionStep, cand, res, tcp, indices) -> PlannedOption:
    """The schedule's option of a planned candidate (dual.option_from with its grasps)."""
    return option_from(step, cand, res, ctx.layout, tcp, indices, _holds(step, cand, res))


def _merged(results: Sequence[CandidateResult], newer: Sequence[CandidateResult]):
    """A step's candidate results with those planned again replaced by the newer ones."""
    by_name = {r.name: r for r in newer}
    return [by_name.get(r.name, r) for r in results]


def _holds(step: MotionStep, cand: Candidate, res: CandidateResult) -> list[tuple]:
    """(arm, from, to, parts) of every block the candidate's grippers hold, option time."""
    return [
        (g.arm, g.t_close, g.t_opened if g.t_opened is not None else g.t_open, g.parts)
        for g in grasp_events(step.index, cand, res, 0.0)
    ]


def _fuse_all(ctx: _Planning, planned: Sequence[PlannedOption]) -> list[CandidateResult]:
    """Continuous versions of options (in the pool's workers at once when there is one)."""
    if ctx.pool is None:
        return [fuse_result(ctx.planner, p.candidate, p.result) for p in planned]
    futures = [ctx.pool.submit(fuse_in_worker, p.candidate, p.result) for p in planned]
    return [f.result() for f in futures]


def _pairs_to_link(found: Schedule, by_id, tried: set[tuple[str, str]]) -> list[tuple[str, str]]:
    """(earlier, later) home-to-home option ids of every two consecutive steps of one arm in
    ``found`` that could be linked (both one-arm, nothing in between) and were not tried."""
    pairs = []
    for mine in arm_sequences(found.steps).values():
        for a, b in itertools.pairwise(mine):
            prev, nxt = base_id(a.option), base_id(b.option)
            key = (prev, nxt)
            if key in tried or key in pairs:
                continue
            if linkable(by_id[prev].candidate, by_id[nxt].candidate) is None:
                pairs.append(key)
    return pairs


def _link_all(ctx: _Planning, pairs, by_id, rest) -> list:
    """The links of ``pairs`` (motion/links.py), in the pool's workers when there is one."""
    jobs = []
    for pid, oid in pairs:
        prev, nxt = by_id[pid], by_id[oid]
        jobs.append(
            (prev.candidate, rest.get(pid, prev.result), nxt.candidate, rest.get(oid, nxt.result))
        )
    if ctx.pool is None:
        return [plan_link(ctx.planner, *job) for job in jobs]
    futures = [ctx.pool.submit(link_in_worker, *job) for job in jobs]
    return [f.result() for f in futures]


def _as_run(found: Schedule, by_id) -> dict[str, PlannedOption]:
    """The options as the schedule runs them: one continued by a linked step runs until its
    gripper opens (its way home is not run), then its arm rests there until the linked
    step starts (a wait where the other arm's path conflicts)."""
    out = dict(by_id)
    by_step = {s.option.step: s for s in found.steps}
    for step, nxt in linked_successors(found.steps).items():
        s = by_step[step]
        p = by_id[option_id(s.option)]
        opened = p.option.duration - nxt.option.lead
        tracks = {arm: track.until(opened) for arm, track in p.tracks.items()}
        option = replace(p.option, duration=max(nxt.start - s.start, opened))
        out[option_id(s.option)] = replace(p, option=option, tracks=tracks)
    return out


def _first_arm_arm_conflict(found: Schedule, by_id, checker: ArmArmChecker):
    """The first pair of overlapping options on different arms that collide, as (id of the
    earlier, id of the later, offset, conflict), or None."""
    order = sorted(found.steps, key=lambda s: s.start)
    for i, a in enumerate(order):
        for b in order[i + 1 :]:
            if b.start >= a.end or set(a.option.arms) & set(b.option.arms):
                continue
            ida, idb = option_id(a.option), option_id(b.option)
            hit = checker.conflict(by_id[ida], by_id[idb], b.start - a.start)
            if hit is not None:
                return ida, idb, b.start - a.start, hit
    return None


def _candidates(step, state, layout, ik, config, taught, pool):
    """A step's candidates; with a worker pool the left arm's IK runs in a worker while the
    main process solves the right arm's (the same list, in the same order: each arm's
    candidates sorted by lower bound, the right arm's first among equal bounds)."""
    if pool is None or step.action is Action.SWITCH:
        return step_candidates(step, state, layout, ik, config, taught)
    left = pool.submit(candidates_in_worker, step, state, taught, (Arm.LEFT,))
    right, bad_right = transfer_candidates(
        step, state, layout, ik, config, taught, arms=(Arm.RIGHT,)
    )
    left_cands, bad_left = left.result()
    return sorted(right + left_cands, key=lambda c: c.lower_bound), bad_right + bad_left


def grasp_events(
    step_index: int, cand: Candidate, res: CandidateResult, t0: float
) -> list[GraspEvent]:
    """The candidate's carries with plan times: each op's start is the sum of the segments
    before it (the fingers start closing at ``t_close``, hold from ``t_closed``, ...).  A
    fused segment covers several ops (``Segment.ops``); grips are never fused, so every
    grip and the op after it start a segment."""
    starts: dict[int, float] = {}
    op, t = 0, 0.0
    for s in res.segments:
        starts[op] = t
        op, t = op + s.ops, t + s.duration
    starts[op] = t

    def at(op: int) -> float:
        return round(float(t0 + starts[op]), 4)

    return [
        GraspEvent(
            step=step_index,
            arm=c.arm,
            parts=c.parts,
            from_slot=c.from_slot,
            from_cell=c.from_cell,
            from_level=c.from_level,
            to_cell=c.to_cell,
            to_level=c.to_level,
            t_close=at(c.close_op),
            t_closed=at(c.close_op + 1),
            t_open=at(c.open_op),
            t_opened=at(c.open_op + 1),
        )
        for c in cand.carries
    ]


def _position_names(scene) -> list[str]:
    names = [""] * scene.plant.num_positions()
    for arm in ARMS:
        for i, n in zip(scene.arm_position_indices(arm), arm_joint_names(arm), strict=True):
            names[i] = n
    return names

"""The two-arm schedule (``schedule=DUAL``, docs/motion.md "Two-arm schedule").

Every step's options (the best candidate per arm and stock slot, planned in a world safe for
any order: :func:`plan_options`), then the schedule of least makespan (:class:`DualSearch`):
arm-arm conflicts of overlapping options become delays and the schedule is searched again;
with continuous motion on, the chosen options are fused and their arms' consecutive steps
linked, each followed by another search.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from foon_drake.interrupts import raise_if_interrupted
from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.choice.evaluate import CandidateResult, evaluate_groups, evaluate_per_arm
from foon_drake.motion.continuous.links import link_in_worker, linkable, plan_link, without_way_home
from foon_drake.motion.continuous.whole_run import fuse_in_worker, fuse_result
from foon_drake.motion.failure import Failure, explain
from foon_drake.motion.planning import Planning, grasp_events, progress_bar, step_candidates_of
from foon_drake.motion.schedule.arm_arm import OFFSET_STEP, ArmArmChecker
from foon_drake.motion.schedule.makespan_bound import makespan_lower_bound
from foon_drake.motion.schedule.model import (
    Option,
    Schedule,
    arm_sequences,
    base_id,
    linked_successors,
    option_id,
)
from foon_drake.motion.schedule.option_bounds import bound_model, bound_options, with_entries
from foon_drake.motion.schedule.options import (
    PlannedOption,
    SlotGroup,
    conservative_states,
    linked_option,
    option_from,
    plan_order_constraints,
    provisional_groups,
)
from foon_drake.motion.schedule.search import (
    Forbidden,
    forbid,
    schedule_resolving,
    sequential_schedule,
)
from foon_drake.timed.results import ScheduleInfo, ScheduleKind, StepResult
from foon_drake.workcell.model import ARMS

# searches before both arms at once gives way to one arm at a time (linked), and that to one
# step at a time (docs/motion.md, "Two-arm schedule", step 4)
MAX_SCHEDULE_ROUNDS = 40


def plan_dual(ctx: Planning, steps, q_home, initial_cells, base, cache, kind=ScheduleKind.DUAL):
    """(step results, ScheduleInfo) of the two-arm schedule of least makespan (``kind``
    one-at-a-time: the least with one arm moving at a time); a step without any option ends
    it: ([its result], None)."""
    options = plan_options(ctx, steps, q_home, initial_cells, base)
    if isinstance(options, StepResult):
        return [options], None
    checker = ArmArmChecker(cache, q_home, ctx.layout.clearance.check)
    search = DualSearch(ctx, steps, options, checker, kind)
    found = search.run()
    return search.step_results(found), search.info(found)


@dataclass
class StepOptions:
    """Every step's planned options, its candidates' results and planning time, and the
    provisional options standing for slot groups not planned yet."""

    tcp: object  # the base scene's TCP position function
    indices: dict  # arm -> its joints' indices in the plant's positions
    options: list[list[PlannedOption]] = field(default_factory=list)
    everything: list[list[CandidateResult]] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    candidates: list[list[Candidate]] = field(default_factory=list)  # every step's (the bound)
    # option id -> the slot group a provisional option stands for (steps taking a part type
    # that other steps take too: a slot group beyond each arm's fastest is planned only when
    # a schedule found uses it; docs/motion.md, "Two-arm schedule")
    provisional: dict[str, SlotGroup] = field(default_factory=dict)


def plan_options(ctx: Planning, steps, q_home, initial_cells, base) -> StepOptions | StepResult:
    """Each step's options in a world safe for any order, or the result of the first step
    that has none (the steps before it have options but no schedule: only its failure counts)."""
    states = conservative_states(steps, ctx.layout, q_home, initial_cells)
    scene = base.scene
    out = StepOptions(base.tcp_position, {arm: scene.arm_position_indices(arm) for arm in ARMS})
    takes_from_stock: dict[str, int] = {}  # part type -> steps taking it from the stock
    for step in steps:
        if step.source == "stock":
            takes_from_stock[step.parts[0]] = takes_from_stock.get(step.parts[0], 0) + 1
    outer = progress_bar(len(steps), "motion steps (options)", ctx.progress)
    for step, state in zip(steps, states, strict=True):
        raise_if_interrupted()
        t0 = time.perf_counter()
        cands, bad = step_candidates_of(
            step, state, ctx.layout, ctx.ik, ctx.config, ctx.taught, ctx.pool
        )
        shared = step.source == "stock" and takes_from_stock[step.parts[0]] > 1
        bar = progress_bar(len(cands), f"step {step.index + 1} options", ctx.progress)
        kept, results = evaluate_per_arm(cands, ctx.planner, ctx.pool, ctx.workers, bar)
        bar.close()
        if shared:
            for group in provisional_groups(step, cands, results, kept):
                out.provisional[option_id(group.option)] = group
        results += [CandidateResult.infeasible(b) for b in bad]
        planned = []
        for res in sorted(kept.values(), key=lambda r: r.duration):
            cand = next(c for c in cands if c.name == res.name)
            planned.append(_option(ctx, step, cand, res, out.tcp, out.indices))
        out.options.append(planned)
        out.everything.append(results)
        out.candidates.append(list(cands))
        out.seconds.append(time.perf_counter() - t0)
        outer.update(1)
        if not planned:
            outer.close()
            failure = explain(r.failure for r in results if r.failure is not None)
            return StepResult(step, 0.0, None, results, [], out.seconds[-1], failure)
    outer.close()
    return out


class DualSearch:
    """The schedule search over the steps' options, repeated until no arm-arm conflict,
    fusion or link is left to add (at most MAX_SCHEDULE_ROUNDS searches)."""

    def __init__(
        self,
        ctx: Planning,
        steps,
        planned: StepOptions,
        checker: ArmArmChecker,
        kind: ScheduleKind = ScheduleKind.DUAL,
    ):
        self.ctx, self.steps, self.checker, self.kind = ctx, steps, checker, kind
        self.max_rounds = MAX_SCHEDULE_ROUNDS
        self.tcp, self.indices = planned.tcp, planned.indices
        self.options, self.everything = planned.options, planned.everything
        self.seconds, self.provisional = planned.seconds, planned.provisional
        self.candidates = planned.candidates
        self.before = plan_order_constraints(steps)
        self.by_id = {option_id(p.option): p for opts in self.options for p in opts}
        self.forbidden: dict[tuple[str, str], list[Forbidden]] = {}
        self.delays: list[dict] = []
        self.rounds = 0
        self.late_groups = 0  # slot groups planned because a schedule used their provisional option
        self.fused: set[str] = set()  # options whose continuous version was tried
        self.rest: dict[str, CandidateResult] = {}  # rest-to-rest results of fused options
        self.tried_links: set[tuple[str, str]] = set()
        self.links_planned = 0
        cont = ctx.config.continuous
        self.link_steps = cont.enabled and cont.link_steps

    def run(self) -> Schedule:
        """Search, resolve the first arm-arm conflict, fuse, link - until nothing changes."""
        while True:
            raise_if_interrupted()
            self.rounds += 1
            if self.rounds > self.max_rounds:
                if self.kind is ScheduleKind.DUAL:  # overlaps never settled: one arm at a time
                    self.kind = ScheduleKind.ONE_AT_A_TIME
                    self.max_rounds += MAX_SCHEDULE_ROUNDS
                    continue
                self.kind = ScheduleKind.SEQUENTIAL  # what TIMED.json then says it is
                return sequential_schedule([[p.option for p in opts] for opts in self.options])
            found = schedule_resolving(
                self.searched(),
                self.before,
                self.resolve,
                forbidden=self.forbidden,
                one_at_a_time=self.kind is ScheduleKind.ONE_AT_A_TIME,
            )
            as_run = _as_run(found, self.by_id)
            conflict = _first_arm_arm_conflict(found, as_run, self.checker)
            if conflict is not None:
                self.delay(conflict, as_run)
                continue
            todo = [
                option_id(s.option)
                for s in found.steps
                if self.ctx.config.continuous.enabled and option_id(s.option) not in self.fused
            ]
            if todo:  # continuous motion for the chosen options, then search again with them
                self.fuse(todo)
                continue
            pairs = _pairs_to_link(found, self.by_id, self.tried_links) if self.link_steps else []
            if not pairs:
                return found
            self.link(pairs)  # the arms' consecutive steps of this schedule, then search again

    def searched(self) -> list[list[Option]]:
        """Every step's options for the search: planned and provisional."""
        out = [[p.option for p in opts] for opts in self.options]
        for group in self.provisional.values():
            out[group.option.step].append(group.option)
        return out

    def resolve(self, pending: list[Option]) -> list[Option | None]:
        """Plan the slot groups of provisional options a schedule used (their options)."""
        groups = [self.provisional.pop(option_id(o)) for o in pending]
        self.late_groups += len(groups)
        t0 = time.perf_counter()
        done = _plan_groups(self.ctx, groups, self.steps, self.tcp, self.indices)
        share = (time.perf_counter() - t0) / len(groups)  # of the planning time, per group
        out: list[Option | None] = []
        for group, planned, results in done:
            j = group.option.step
            self.everything[j] = _merged(self.everything[j], results)
            self.seconds[j] += share
            out.append(None if planned is None else planned.option)
            if planned is not None:
                self.options[j].append(planned)
                self.by_id[option_id(planned.option)] = planned
        return out

    def delay(self, conflict, as_run) -> None:
        """Forbid the conflicting pair's offsets up to the least one that is clear."""
        first, second, offset, hit = conflict
        least = self.checker.least_offset(as_run[first], as_run[second], offset + OFFSET_STEP)
        forbid(self.forbidden, self.by_id[first].option, self.by_id[second].option, offset, least)
        self.delays.append(
            {
                "first": first,
                "second": second,
                "conflict_at": round(hit.time, 3),
                "bodies": list(hit.bodies),
                "offset_from": round(offset, 3),
                "offset_to": round(least, 3),
            }
        )

    def fuse(self, todo: list[str]) -> None:
        """Replace each option by its continuous version where that is valid and faster."""
        self.fused.update(todo)
        for oid, res in zip(todo, _fuse_all(self.ctx, [self.by_id[i] for i in todo]), strict=True):
            old = self.by_id[oid]
            if res is old.result or not res.valid or res.duration >= old.result.duration:
                continue
            self.rest[oid] = old.result
            j = old.option.step
            new = _option(self.ctx, self.steps[j], old.candidate, res, self.tcp, self.indices)
            self.options[j] = [new if p is old else p for p in self.options[j]]
            self.by_id[oid] = new
            self.forbidden = {k: v for k, v in self.forbidden.items() if oid not in k}

    def link(self, pairs: list[tuple[str, str]]) -> None:
        """Plan the links of ``pairs``; each valid one adds a linked option of the later step."""
        self.tried_links.update(pairs)
        self.links_planned += len(pairs)
        links = _link_all(self.ctx, pairs, self.by_id, self.rest)
        for (pid, oid), seg in zip(pairs, links, strict=True):
            if isinstance(seg, Failure):
                continue
            nxt = self.by_id[oid]
            step = self.steps[nxt.option.step]
            new = linked_option(
                step,
                self.by_id[pid],
                nxt,
                seg,
                self.ctx.layout,
                self.tcp,
                self.indices,
                lambda res, step=step, cand=nxt.candidate: _holds(step, cand, res),
            )
            self.by_id[option_id(new.option)] = new
            self.fused.add(option_id(new.option))
            self.options[nxt.option.step].append(new)

    def step_results(self, found: Schedule) -> list[StepResult]:
        """The chosen option of every step at its start in ``found``, with its grasps."""
        out = []
        successors = linked_successors(found.steps)
        for s, opts_results, secs in zip(found.steps, self.everything, self.seconds, strict=True):
            p = self.by_id[option_id(s.option)]
            step = self.steps[s.option.step]
            result = p.result
            if s.option.step in successors:  # the next step goes on from where this one opens
                result, _ = without_way_home(p.candidate, p.result)
            grasps = grasp_events(step.index, p.candidate, result, s.start)
            out.append(StepResult(step, s.start, result, opts_results, grasps, secs, None))
        return out

    def info(self, found: Schedule) -> ScheduleInfo:
        """How the schedule was found, its sequential figure and the makespan's lower bound."""
        base = [[p for p in opts if p.option.after is None] for opts in self.options]
        model = bound_model(self.ctx.config)
        # the bound covers every candidate of every step, planned or not
        bounded = [
            bound_options(step, cands, self.ctx.layout, self.tcp, model)
            for step, cands in zip(self.steps, self.candidates, strict=True)
        ]
        return ScheduleInfo(
            self.kind,
            sequential_duration=sum(
                self.by_id[base_id(s.option)].option.duration for s in found.steps
            ),
            lower_bound=makespan_lower_bound(with_entries(bounded, self.tcp, model)),
            optimal=found.optimal,
            nodes=found.nodes,
            rounds=self.rounds,
            delays=self.delays,
            options=sum(len(o) for o in base),
            late_slot_groups=self.late_groups,
            arm_arm_queries=self.checker.queries,
            links_planned=self.links_planned,
            linked=len(linked_successors(found.steps)),
        )


def _plan_groups(ctx: Planning, pending: Sequence[SlotGroup], steps, tcp, indices):
    """The options of slot groups a schedule used provisionally: each group's best valid
    candidate (one branch and bound over the groups), as (group, option or None, the
    results of its candidates planned now)."""
    bar = progress_bar(sum(len(g.todo) for g in pending), "more stock slots", ctx.progress)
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


def _option(ctx: Planning, step: MotionStep, cand, res, tcp, indices) -> PlannedOption:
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


def _fuse_all(ctx: Planning, planned: Sequence[PlannedOption]) -> list[CandidateResult]:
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


def _link_all(ctx: Planning, pairs, by_id, rest) -> list:
    """The links of ``pairs`` (continuous/links.py), in the pool's workers when there is one."""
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

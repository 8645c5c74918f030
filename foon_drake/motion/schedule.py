"""The two-arm schedule: which arm does each step and when it starts (docs/motion.md,
"Two-arm schedule").

Pure data and search, no Drake.  Each step has *options*: one per arm (and stock slot) that
can do it, each with its planned duration and its *cell windows* - the times, from the
option's start, during which its gripper is in the column above a grid cell (measured from
its trajectory, foon_drake.motion.dual).  A schedule picks one option per step and a start
time, subject to:

* an arm does one step at a time (a two-arm switch occupies both);
* a stock slot gives its part to one step;
* steps sharing a cell (foon.order: the plan's partial order) serve it one at a time and in
  plan order: the later one enters the cell's column only after the earlier one has left
  it (``start_j + enter_j >= start_i + leave_i``);
* pairs of options on different arms that collide when started some offsets apart get
  those offsets forbidden (:class:`Forbidden`, found by the arm-arm check; the search is
  then run again).

The search is a depth-first branch and bound over *dispatch sequences*: steps are added in
order of their start times (every step starts no earlier than the one dispatched before it,
dependent steps in plan order), each with one of its options, at its earliest start.  For
fixed options and per-arm sequences the earliest start schedule minimises the makespan (all
constraints are lower bounds on start times, the makespan is non-decreasing in them), and
every schedule whose starts follow some dispatch sequence is reached, so the result is the
optimum over those schedules; a node limit ends the search early on large plans
(``optimal`` then says False).  The bound of a node is the largest of: the makespan so far,
each arm's busy time plus the shortest work left that only it can do, and half the two
arms' busy time plus the shortest work left.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from foon_drake.errors import NoPlanError
from foon_drake.workcell.model import ARMS, Arm

MAX_NODES = 200_000


@dataclass(frozen=True)
class CellBound:
    """Lower bounds (s) of an option's visit to a cell's column: from the option's start
    until its gripper can enter the column, inside it, and from leaving it to the end."""

    head: float
    inside: float
    tail: float


@dataclass(frozen=True)
class OptionBound:
    """Physical lower bounds of an option (foon_drake.motion.dual: joint bang-bang between
    the configurations where an arm rests, gripper times, TCP limits near the cells)."""

    total: float
    cells: Mapping[str, CellBound] = field(default_factory=dict)


@dataclass(frozen=True)
class Option:
    """One way of doing one step: by these arms, taking from this slot, in this time."""

    step: int  # index of the step in the plan
    key: str  # unique among the step's options (e.g. "right arm, slot 1")
    arms: tuple[Arm, ...]
    duration: float
    windows: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # cell -> times
    slot: int | None = None
    bound: OptionBound | None = None


@dataclass(frozen=True)
class Forbidden:
    """Start offsets ``start_y - start_x`` in ``[lo, hi)`` at which two options collide."""

    lo: float
    hi: float


def forbid(
    forbidden: dict[tuple[str, str], list[Forbidden]],
    first: Option,
    second: Option,
    offset: float,
    clear_at: float,
) -> None:
    """Record that ``second`` must not start ``offset`` .. ``clear_at`` s after ``first``."""
    a, b = option_id(first), option_id(second)
    if a < b:
        forbidden.setdefault((a, b), []).append(Forbidden(offset, clear_at))
    else:  # in the key's order the offsets change sign; the clear end stays clear
        forbidden.setdefault((b, a), []).append(Forbidden(-clear_at + 1e-9, -offset + 1e-9))


def _clear_of(offsets, prev: Scheduled, o: Option, t: float) -> float:
    """The earliest start >= t of ``o`` outside the offsets forbidden with ``prev``."""
    a, b = option_id(prev.option), option_id(o)
    key, sign = ((a, b), 1.0) if a < b else ((b, a), -1.0)
    for _ in range(100):
        delta = sign * (t - prev.start)
        hit = next((f for f in offsets.get(key, ()) if f.lo <= delta < f.hi), None)
        if hit is None:
            return t
        # move o later: along +delta (o is y) to hi, along -delta (o is x) below lo
        t = prev.start + hit.hi if sign > 0 else prev.start - hit.lo + 1e-9
    return t


@dataclass(frozen=True)
class Scheduled:
    option: Option
    start: float

    @property
    def end(self) -> float:
        return self.start + self.option.duration


@dataclass
class Schedule:
    """The chosen option and start of every step, in plan order."""

    steps: list[Scheduled]
    makespan: float
    optimal: bool
    nodes: int


class NoSchedule(NoPlanError):
    """No option of some step can be scheduled (e.g. the stock slots run out)."""


def _lag(a: Option, b: Option) -> float:
    """``start_b - start_a`` needed for b (later in plan order) to enter every shared cell
    after a has left it."""
    lag = -math.inf
    for cell, (_, leave) in a.windows.items():
        if cell in b.windows:
            lag = max(lag, leave - b.windows[cell][0])
    return lag


def schedule(
    options: Sequence[Sequence[Option]],
    before: Mapping[int, frozenset[int]],
    *,
    forbidden: Mapping[tuple[str, str], Sequence[Forbidden]] | None = None,
    max_nodes: int = MAX_NODES,
) -> Schedule:
    """The schedule of least makespan (see the module docstring).

    ``options[j]`` are step j's options; ``before[j]`` the steps that must precede j (sharing
    a cell, earlier in the plan).  ``forbidden[(id_x, id_y)]`` (ids by :func:`option_id`,
    ``id_x < id_y``): offsets ``start_y - start_x`` at which the two options must not run.
    """
    n = len(options)
    if any(not o for o in options):
        missing = next(j for j, o in enumerate(options) if not o)
        raise NoSchedule(f"step {missing + 1} has no option")
    offsets = {k: list(v) for k, v in (forbidden or {}).items()}
    least = [min(o.duration for o in opts) for opts in options]
    # work that only this arm can do: steps whose every option uses it
    needs = {
        arm: [least[j] if all(arm in o.arms for o in options[j]) else 0.0 for j in range(n)]
        for arm in ARMS
    }
    best: list[Scheduled] | None = None
    best_makespan = math.inf
    nodes = 0
    stopped = False
    chosen: dict[int, Scheduled] = {}
    free = {arm: 0.0 for arm in ARMS}
    used_slots: set[int] = set()

    def bound(last_start: float, makespan: float) -> float:
        left = [j for j in range(n) if j not in chosen]
        work = sum(least[j] * len(_min_arms(options[j])) for j in left)
        b = max(makespan, (sum(free.values()) + work) / 2)
        for arm in ARMS:
            b = max(b, free[arm] + sum(needs[arm][j] for j in left))
        if left:
            b = max(b, last_start + min(least[j] for j in left))
        return b

    def earliest(o: Option, last_start: float) -> float:
        t = max([last_start] + [free[arm] for arm in o.arms])
        for i in before.get(o.step, ()):
            prev = chosen[i]
            t = max(t, prev.start + _lag(prev.option, o))
        for _ in range(4 * len(chosen) + 1):  # pushing past one may hit another
            pushed = t
            for prev in chosen.values():
                if set(prev.option.arms) & set(o.arms) or prev.end <= pushed:
                    continue
                pushed = max(pushed, _clear_of(offsets, prev, o, pushed))
            if pushed == t:
                break
            t = pushed
        return t

    def visit(last_start: float, makespan: float) -> None:
        nonlocal best, best_makespan, nodes, stopped
        if len(chosen) == n:
            if makespan < best_makespan - 1e-9:
                best_makespan = makespan
                best = sorted(chosen.values(), key=lambda s: s.option.step)
            return
        nodes += 1
        if nodes > max_nodes:
            stopped = True
            return
        if bound(last_start, makespan) >= best_makespan - 1e-9:
            return
        branches = []
        for j in range(n):
            if j in chosen or not before.get(j, frozenset()) <= chosen.keys():
                continue
            for o in options[j]:
                if o.slot is not None and o.slot in used_slots:
                    continue
                start = earliest(o, last_start)
                branches.append((start + o.duration, start, j, o))
        for _end, start, j, o in sorted(branches, key=lambda b: (b[0], b[1], b[2])):
            saved = dict(free)
            chosen[j] = Scheduled(o, start)
            for arm in o.arms:
                free[arm] = start + o.duration
            if o.slot is not None:
                used_slots.add(o.slot)
            visit(start, max(makespan, start + o.duration))
            del chosen[j]
            free.update(saved)
            if o.slot is not None:
                used_slots.discard(o.slot)
            if stopped:
                return

    visit(0.0, 0.0)
    if best is None:
        raise NoSchedule("no assignment of arms and stock slots does every step")
    return Schedule(best, best_makespan, optimal=not stopped, nodes=nodes)


def _min_arms(opts: Sequence[Option]) -> tuple[Arm, ...]:
    return min(opts, key=lambda o: len(o.arms)).arms


def option_id(o: Option) -> str:
    """The id of an option in ``forbidden``."""
    return f"{o.step}:{o.key}"


def sequential_schedule(options: Sequence[Sequence[Option]]) -> Schedule:
    """One step at a time in plan order, each with its fastest option (slots permitting):
    the baseline every two-arm schedule of the same options is at least as fast as."""
    t = 0.0
    out = []
    used: set[int] = set()
    for opts in options:
        usable = [o for o in opts if o.slot is None or o.slot not in used]
        if not usable:
            raise NoSchedule("the stock slots run out")
        o = min(usable, key=lambda o: o.duration)
        if o.slot is not None:
            used.add(o.slot)
        out.append(Scheduled(o, t))
        t += o.duration
    return Schedule(out, t, optimal=True, nodes=len(out))


MAX_SPLIT_STEPS = 16


def _split_bound(options: Sequence[Sequence[Option]], total) -> float:
    """The least, over the ways of giving each step to an arm (or both), of the larger arm
    load, each step counted with its least bound on that arm."""
    per_arm = []  # per step: {arms: least bound}
    for opts in options:
        best: dict[tuple[Arm, ...], float] = {}
        for o in opts:
            best[o.arms] = min(best.get(o.arms, math.inf), total(o))
        per_arm.append(best)
    if len(per_arm) > MAX_SPLIT_STEPS:
        return max(
            sum(min(b.values()) for b in per_arm if all(arm in a for a in b)) for arm in ARMS
        )
    loads = {(0.0, 0.0)}
    for best in per_arm:
        nxt = set()
        for right, left in loads:
            for arms, t in best.items():
                nxt.add(
                    (
                        right + t if Arm.RIGHT in arms else right,
                        left + t if Arm.LEFT in arms else left,
                    )
                )
        # keep the Pareto front: a split no better on either arm is dropped
        front = sorted(nxt)
        loads, low = set(), math.inf
        for right, left in front:
            if left < low - 1e-12:
                loads.add((right, left))
                low = left
    return min(max(right, left) for right, left in loads)


def makespan_lower_bound(options: Sequence[Sequence[Option]]) -> float:
    """A lower bound on the makespan of any two-arm schedule of these steps, from the
    options' physical bounds (:class:`OptionBound`), the largest of:

    * the work: every step's least bound times the arms it needs, shared by two arms;
    * the arms' loads: each arm does its steps one at a time, so the makespan is at least
      the larger load of the best split of the steps between the arms (every split is
      tried up to ``MAX_SPLIT_STEPS`` steps; beyond, each arm's steps only it can do);
    * each cell: the steps touching it serve it one after another, so the first one's
      way in, every step's time inside and the last one's way out add up.
    """

    def least(opts: Sequence[Option], value) -> float:
        return min(value(o) for o in opts)

    def total(o: Option) -> float:
        return o.bound.total if o.bound else 0.0

    work = sum(least(opts, lambda o: total(o) * len(o.arms)) for opts in options)
    bound = max(work / len(ARMS), _split_bound(options, total))
    cells: dict[str, list[int]] = {}
    for j, opts in enumerate(options):
        for cell in set.intersection(*(set(o.windows) for o in opts)):
            cells.setdefault(cell, []).append(j)
    for cell, js in cells.items():

        def part(o: Option, what: str, c: str = cell) -> float:
            b = o.bound.cells.get(c) if o.bound else None
            return getattr(b, what) if b else 0.0

        chain = least(options[js[0]], lambda o: part(o, "head"))
        chain += sum(least(options[j], lambda o: part(o, "inside")) for j in js)
        chain += least(options[js[-1]], lambda o: part(o, "tail"))
        bound = max(bound, chain)
    return bound

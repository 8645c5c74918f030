"""The two-arm schedule: which arm does each step and when it starts (docs/motion.md,
"Two-arm schedule").

Pure data and search, no Drake.  Each step has *options*: one per arm (and stock slot) that
can do it, each with its planned duration and its *cell windows* - the times, from the
option's start, during which its gripper is in the column above a grid cell (measured from
its trajectory, schedule/options.py).  A schedule picks one option per step and a start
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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from foon_drake.motion.schedule.model import (
    NoSchedule,
    Option,
    Schedule,
    Scheduled,
    base_id,
    option_id,
    run_makespan,
)
from foon_drake.motion.stage_clock import timed
from foon_drake.workcell.model import ARMS, Arm

MAX_NODES = 200_000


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


def _lag(a: Option, b: Option, extends: Mapping[str, float] | None = None) -> float:
    """``start_b - start_a`` needed for b (later in plan order) to enter every shared cell
    after a has left it (``extends``: when the linked option continuing a on its arm leaves
    a's columns, if later than a's own way home)."""
    lag = -math.inf
    for cell, (_, leave) in a.windows.items():
        if cell in b.windows:
            if extends and cell in extends:
                leave = max(leave, extends[cell])
            lag = max(lag, leave - b.windows[cell][0])
    return lag


@timed("schedule")
def schedule(
    options: Sequence[Sequence[Option]],
    before: Mapping[int, frozenset[int]],
    *,
    forbidden: Mapping[tuple[str, str], Sequence[Forbidden]] | None = None,
    max_nodes: int = MAX_NODES,
    one_at_a_time: bool = False,
) -> Schedule:
    """The schedule of least makespan (see the module docstring).

    ``options[j]`` are step j's options; ``before[j]`` the steps that must precede j (sharing
    a cell, earlier in the plan).  ``forbidden[(id_x, id_y)]`` (ids by :func:`option_id`,
    ``id_x < id_y``): offsets ``start_y - start_x`` at which the two options must not run.
    ``one_at_a_time``: one arm moves at a time (the baseline with linked steps, docs/motion.md
    "Baselines"): a step starts once the one before it has ended - or has opened its gripper,
    when its arm waits there for the link that continues it.
    """
    if any(not o for o in options):
        missing = next(j for j, o in enumerate(options) if not o)
        raise NoSchedule(f"step {missing + 1} has no option")
    modes = [True] if one_at_a_time else [False, True]
    found = []
    for mode in modes:
        search = _DispatchSearch(options, before, forbidden or {}, max_nodes, mode)
        search.visit(0.0, 0.0)
        if search.best is not None:
            best = search.best
            found.append(
                Schedule(best, run_makespan(best), optimal=not search.stopped, nodes=search.nodes)
            )
    if not found:
        raise NoSchedule("no assignment of arms and stock slots does every step")
    # Both arms at once: the better of its own search and the one-at-a-time one, whose waits
    # at a gripper opening (a later start than the earliest) it does not try itself
    # (docs/motion.md, "Baselines")
    return min(found, key=lambda f: f.makespan + 1e-9 * (f is not found[0]))


class _DispatchSearch:
    """The depth-first branch and bound over dispatch sequences, its partial schedule as
    state: the steps placed (``chosen``), when each arm is free, each arm's last step."""

    def __init__(self, options, before, forbidden, max_nodes: int, one_at_a_time: bool = False):
        self.options, self.before, self.max_nodes = options, before, max_nodes
        self.one_at_a_time = one_at_a_time
        self.busy: dict[int, float] = {}  # step -> until when it moves the robot (one at a time)
        self.waiting: dict[Arm, Scheduled] = {}  # arm -> its step that waits for its link
        # base option id -> how long before its end its gripper has opened (its linked options'
        # lead, the same for all of them in the planner; the least, should they differ)
        self.lead_of: dict[str, float] = {}
        for opts in options:
            for o in opts:
                if o.after is not None:
                    self.lead_of[o.after] = min(self.lead_of.get(o.after, math.inf), o.lead)
        self.n = n = len(options)
        self.offsets = {k: list(v) for k, v in forbidden.items()}
        # the arm time an option takes at least (a linked one starts ``lead`` before the end
        # of the option it follows)
        self.least = least = [min(o.duration - o.lead for o in opts) for opts in options]
        # work that only this arm can do: steps whose every option uses it
        self.needs = {
            arm: [least[j] if all(arm in o.arms for o in options[j]) else 0.0 for j in range(n)]
            for arm in ARMS
        }
        self.best: list[Scheduled] | None = None
        self.best_makespan = math.inf
        self.nodes = 0
        self.stopped = False
        self.chosen: dict[int, Scheduled] = {}
        self.free = {arm: 0.0 for arm in ARMS}
        self.last: dict[Arm, Scheduled | None] = {arm: None for arm in ARMS}
        # step -> when the linked option continuing it leaves its cells (waited_extends)
        self.linked_ext: dict[int, Mapping[str, float]] = {}
        # base option id -> the latest cell exits of the linked options that may continue it
        self.may_extend: dict[str, dict[str, float]] = {}
        for opts in options:
            for o in opts:
                if o.after is not None:
                    mine = self.may_extend.setdefault(o.after, {})
                    for cell, t in o.extends.items():
                        mine[cell] = max(mine.get(cell, -math.inf), t)
        self.used_slots: set[int] = set()

    def bound(self, last_start: float, makespan: float) -> float:
        left = [j for j in range(self.n) if j not in self.chosen]
        work = sum(self.least[j] * len(_min_arms(self.options[j])) for j in left)
        b = max(makespan, (sum(self.free.values()) + work) / 2)
        for arm in ARMS:
            b = max(b, self.free[arm] + sum(self.needs[arm][j] for j in left))
        if left:
            b = max(b, last_start + min(self.least[j] for j in left))
        return b

    def linkable(self, o: Option) -> bool:
        """A linked option only directly after the option it continues, on its arm; an arm
        that waits where its gripper opened goes on only with the link that continues it."""
        waits = [self.waiting[arm] for arm in o.arms if arm in self.waiting]
        if waits and (len(o.arms) > 1 or o.after != base_id(waits[0].option)):
            return False
        if o.after is None:
            return True
        prev = self.last[o.arms[0]]
        return prev is not None and len(prev.option.arms) == 1 and base_id(prev.option) == o.after

    def earliest(self, o: Option, last_start: float, extended: bool = False) -> float | None:
        """The earliest start of ``o``; None when a linked option cannot start then: it
        would leave its predecessor's cells later than steps placed already enter them.
        ``extended``: leave room for a link that may still continue a predecessor in a
        shared cell and leave it later (a second branch of the search)."""
        continued = self.last[o.arms[0]] if o.after is not None else None
        if continued is not None:
            t = max(last_start, continued.end - o.lead)
        else:
            t = max([last_start] + [self.free[arm] for arm in o.arms])
        if self.one_at_a_time:  # after every step placed, except the way home this one skips
            skipped = None if continued is None else continued.option.step
            t = max([t] + [end for j, end in self.busy.items() if j != skipped])
        for i in self.before.get(o.step, ()):
            prev = self.chosen[i]
            if i in self.linked_ext:
                ext = self.linked_ext[i]
            else:
                ext = self.may_extend.get(base_id(prev.option)) if extended else None
            t = max(t, prev.start + _lag(prev.option, o, ext))
        t = self._pushed_past_forbidden(o, t)
        if continued is not None and not self._leaves_in_time(o, continued, t):
            return None
        return t

    def _pushed_past_forbidden(self, o: Option, t: float) -> float:
        """``t`` pushed past the forbidden offsets to every overlapping step placed."""
        for _ in range(4 * len(self.chosen) + 1):  # pushing past one may hit another
            pushed = t
            for prev in self.chosen.values():
                if set(prev.option.arms) & set(o.arms) or prev.end <= pushed:
                    continue
                pushed = max(pushed, _clear_of(self.offsets, prev, o, pushed))
            if pushed == t:
                break
            t = pushed
        return t

    def _leaves_in_time(self, o: Option, continued: Scheduled, t: float) -> bool:
        """Steps already placed after the one ``o`` continues still find its cells left when
        they enter them (the link, and a wait before it, may leave later than the way home)."""
        i = continued.option.step
        ext = self.waited_extends(o, continued, t)
        for j, later in self.chosen.items():
            if (
                i in self.before.get(j, ())
                and later.start < continued.start + _lag(continued.option, later.option, ext) - 1e-9
            ):
                return False
        return True

    @staticmethod
    def waited_extends(o: Option, continued: Scheduled, start: float) -> Mapping[str, float]:
        """When the linked option ``o`` started at ``start`` leaves the cells of the option
        it continues (in that option's time): a wait at the opening holds them longer."""
        wait = max(start - (continued.end - o.lead), 0.0)
        if not o.exits:
            return o.extends
        out = dict(o.extends)
        for cell, leave in o.exits.items():
            out[cell] = max(out.get(cell, -math.inf), leave + wait)
        return out

    def branches(self, last_start: float) -> list[tuple[float, float, int, Option, bool]]:
        """(end, start, step, option, waits) of every option that can be dispatched next
        (``waits``: one at a time, its arm waits where it opens for a link that continues it,
        so the next step may start then)."""
        out = []
        for j in range(self.n):
            if j in self.chosen or not self.before.get(j, frozenset()) <= self.chosen.keys():
                continue
            for o in self.options[j]:
                if (o.slot is not None and o.slot in self.used_slots) or not self.linkable(o):
                    continue
                start = self.earliest(o, last_start)
                if start is not None:
                    out.append((start + o.duration, start, j, o, False))
                    if self.one_at_a_time and base_id(o) in self.lead_of and len(o.arms) == 1:
                        out.append((start + o.duration, start, j, o, True))
                if self.may_extend and not o.after:
                    later = self.earliest(o, last_start, extended=True)
                    if later is not None and start is not None and later > start + 1e-9:
                        out.append((later + o.duration, later, j, o, False))
        return out

    def visit(self, last_start: float, makespan: float) -> None:
        if len(self.chosen) == self.n and self.waiting:
            return  # an arm waits for a link that never comes
        if len(self.chosen) == self.n:
            if makespan < self.best_makespan - 1e-9:
                self.best_makespan = makespan
                self.best = sorted(self.chosen.values(), key=lambda s: s.option.step)
            return
        self.nodes += 1
        if self.nodes > self.max_nodes:
            self.stopped = True
            return
        if self.bound(last_start, makespan) >= self.best_makespan - 1e-9:
            return
        for _end, start, j, o, waits in sorted(
            self.branches(last_start), key=lambda b: (b[0], b[1], b[2], b[4])
        ):
            saved, saved_last, saved_waiting = dict(self.free), dict(self.last), dict(self.waiting)
            self._place(j, o, start, waits)
            self.visit(start, max(makespan, start + o.duration))
            self._unplace(j, o, saved, saved_last)
            self.waiting = saved_waiting
            if self.stopped:
                return

    def _place(self, j: int, o: Option, start: float, waits: bool = False) -> None:
        self.chosen[j] = Scheduled(o, start)
        self.busy[j] = start + o.duration - (self.lead_of[base_id(o)] if waits else 0.0)
        for arm in o.arms:
            self.waiting.pop(arm, None)  # a link continues it
            if waits:
                self.waiting[arm] = self.chosen[j]
        for arm in o.arms:
            self.free[arm] = start + o.duration
            if o.after is not None:
                prev = self.last[arm]
                self.linked_ext[prev.option.step] = self.waited_extends(o, prev, start)
            self.last[arm] = self.chosen[j]
        if o.slot is not None:
            self.used_slots.add(o.slot)

    def _unplace(self, j: int, o: Option, saved, saved_last) -> None:
        del self.chosen[j]
        del self.busy[j]
        self.free.update(saved)
        if o.after is not None:
            del self.linked_ext[saved_last[o.arms[0]].option.step]
        self.last.update(saved_last)
        if o.slot is not None:
            self.used_slots.discard(o.slot)


@timed("schedule")
def schedule_resolving(
    options: Sequence[Sequence[Option]],
    before: Mapping[int, frozenset[int]],
    resolve: Callable[[list[Option]], list[Option | None]],
    *,
    forbidden: Mapping[tuple[str, str], Sequence[Forbidden]] | None = None,
    max_nodes: int = MAX_NODES,
    one_at_a_time: bool = False,
) -> Schedule:
    """The schedule of least makespan when some options are provisional: search; while the
    schedule found uses provisional options, ``resolve(them)`` gives the planned option of
    each (or None: it has none), and the search runs again.

    A provisional option is a relaxation of its planned one - no longer, no cell windows, no
    forbidden offsets: without forbidden offsets every constraint is a lower bound on start
    times and the makespan does not decrease with them or with durations, so no schedule of
    the planned options beats the search's optimum.  A schedule found without provisional
    options is therefore optimal over the planned versions of all of them, and only those
    some search used were planned (docs/motion.md, "Two-arm schedule").  Forbidden offsets
    exclude intervals (a step that could start earlier may be pushed past one to a later
    start), so with them this holds only as far as the search itself is optimal."""
    current = [list(opts) for opts in options]
    while True:
        found = schedule(
            current, before, forbidden=forbidden, max_nodes=max_nodes, one_at_a_time=one_at_a_time
        )
        pending = [s.option for s in found.steps if s.option.provisional]
        if not pending:
            return found
        planned = resolve(pending)
        for old, new in zip(pending, planned, strict=True):
            mine = current[old.step]
            mine.remove(old)
            if new is not None:
                mine.append(new)


def _min_arms(opts: Sequence[Option]) -> tuple[Arm, ...]:
    return min(opts, key=lambda o: len(o.arms)).arms


def sequential_schedule(options: Sequence[Sequence[Option]]) -> Schedule:
    """One step at a time in plan order, the options of least total duration with each stock
    slot giving one part (each step's fastest where the slots permit; a depth-first search,
    fastest options first): the baseline every two-arm schedule of the same options is at
    least as fast as."""
    usable = [
        sorted((o for o in opts if o.after is None), key=lambda o: o.duration) for opts in options
    ]
    rest = [0.0] * (len(usable) + 1)  # least duration of the steps from j on
    for j in range(len(usable) - 1, -1, -1):
        rest[j] = rest[j + 1] + (usable[j][0].duration if usable[j] else math.inf)
    best: list[Option] | None = None
    best_total = math.inf
    chosen: list[Option] = []
    used: set[int] = set()

    def visit(j: int, total: float) -> None:
        nonlocal best, best_total
        if total + rest[j] >= best_total - 1e-12:
            return
        if j == len(usable):
            best, best_total = list(chosen), total
            return
        for o in usable[j]:
            if o.slot is not None and o.slot in used:
                continue
            chosen.append(o)
            if o.slot is not None:
                used.add(o.slot)
            visit(j + 1, total + o.duration)
            chosen.pop()
            used.discard(o.slot)

    visit(0, 0.0)
    if best is None:
        raise NoSchedule("the stock slots run out")
    out, t = [], 0.0
    for o in best:
        out.append(Scheduled(o, t))
        t += o.duration
    return Schedule(out, t, optimal=True, nodes=len(out))

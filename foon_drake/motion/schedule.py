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

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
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
    # For a one-arm option: the parts of ``total`` from home to its first gripper event and
    # from its last one back home, and the bounds from where other steps' grippers opened
    # (a linked step, docs/motion.md "Lower bound"); ``entry`` is the least way in.
    one_arm: bool = False  # head, tail and from_steps hold (else: not relaxed, a switch)
    head: float = 0.0
    tail: float = 0.0
    from_steps: Mapping[int, float] = field(default_factory=dict)  # step -> least bound
    # from that step's last gripper opening (same arm) to this option's first gripper event

    @property
    def entry(self) -> float:
        """The least bound of the way in: from home or from any other step."""
        return min([self.head, *self.from_steps.values()])

    @property
    def linked_total(self) -> float:
        """The bound of the option without its way home, entered from anywhere."""
        if not self.one_arm:
            return self.total
        return self.total - self.head - self.tail + self.entry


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
    # A *linked* option (docs/motion.md, "Linked steps") continues the arm's previous step
    # without returning home: it may only directly follow, on its arm, an option derived
    # from ``after`` (an option id), and starts ``lead`` s before that option's end (where
    # its gripper has opened: the option's way home is not run) or later: then the arm
    # waits there, at rest with its gripper open, and holds that cell meanwhile.
    after: str | None = None
    lead: float = 0.0
    base: str | None = None  # the id of the home-to-home option it was derived from
    # cell -> when, in the time of the option it follows, the link leaves that option's
    # columns (later than that option's own way home would: its window grows to there)
    extends: Mapping[str, float] = field(default_factory=dict)
    # cell -> when, in the same time, the link leaves each column of that option it starts
    # in, if it starts at the opening (a wait there moves these later by the wait)
    exits: Mapping[str, float] = field(default_factory=dict)
    # A *provisional* option stands for one not planned yet (schedule_resolving): a lower
    # bound on its duration, no cell windows; a search that uses it has it planned.
    provisional: bool = False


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
    # the arm time an option takes at least (a linked one starts ``lead`` before the end of
    # the option it follows)
    least = [min(o.duration - o.lead for o in opts) for opts in options]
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
    last: dict[Arm, Scheduled | None] = {arm: None for arm in ARMS}
    # step -> when the linked option continuing it leaves its cells (waited_extends)
    linked_ext: dict[int, Mapping[str, float]] = {}
    # base option id -> the latest cell exits of the linked options that may continue it
    may_extend: dict[str, dict[str, float]] = {}
    for opts in options:
        for o in opts:
            if o.after is not None:
                mine = may_extend.setdefault(o.after, {})
                for cell, t in o.extends.items():
                    mine[cell] = max(mine.get(cell, -math.inf), t)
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

    def linkable(o: Option) -> bool:
        """A linked option only directly after the option it continues, on its arm."""
        if o.after is None:
            return True
        prev = last[o.arms[0]]
        return prev is not None and len(prev.option.arms) == 1 and base_id(prev.option) == o.after

    def earliest(o: Option, last_start: float, extended: bool = False) -> float | None:
        """The earliest start of ``o``; None when a linked option cannot start then: it
        would leave its predecessor's cells later than steps placed already enter them.
        ``extended``: leave room for a link that may still continue a predecessor in a
        shared cell and leave it later (a second branch of the search)."""
        continued = last[o.arms[0]] if o.after is not None else None
        if continued is not None:
            t = max(last_start, continued.end - o.lead)
        else:
            t = max([last_start] + [free[arm] for arm in o.arms])
        for i in before.get(o.step, ()):
            prev = chosen[i]
            if i in linked_ext:
                ext = linked_ext[i]
            else:
                ext = may_extend.get(base_id(prev.option)) if extended else None
            t = max(t, prev.start + _lag(prev.option, o, ext))
        for _ in range(4 * len(chosen) + 1):  # pushing past one may hit another
            pushed = t
            for prev in chosen.values():
                if set(prev.option.arms) & set(o.arms) or prev.end <= pushed:
                    continue
                pushed = max(pushed, _clear_of(offsets, prev, o, pushed))
            if pushed == t:
                break
            t = pushed
        if continued is not None:
            # steps already placed after the one it continues must still find its cells
            # left when they enter them (the link, and a wait before it, may leave later
            # than the way home)
            i = continued.option.step
            ext = waited_extends(o, continued, t)
            for j, later in chosen.items():
                if (
                    i in before.get(j, ())
                    and later.start
                    < continued.start + _lag(continued.option, later.option, ext) - 1e-9
                ):
                    return None
        return t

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
                if (o.slot is not None and o.slot in used_slots) or not linkable(o):
                    continue
                start = earliest(o, last_start)
                if start is not None:
                    branches.append((start + o.duration, start, j, o))
                if may_extend and not o.after:
                    later = earliest(o, last_start, extended=True)
                    if later is not None and start is not None and later > start + 1e-9:
                        branches.append((later + o.duration, later, j, o))
        for _end, start, j, o in sorted(branches, key=lambda b: (b[0], b[1], b[2])):
            saved, saved_last = dict(free), dict(last)
            chosen[j] = Scheduled(o, start)
            for arm in o.arms:
                free[arm] = start + o.duration
                if o.after is not None:
                    linked_ext[last[arm].option.step] = waited_extends(o, last[arm], start)
                last[arm] = chosen[j]
            if o.slot is not None:
                used_slots.add(o.slot)
            visit(start, max(makespan, start + o.duration))
            del chosen[j]
            free.update(saved)
            if o.after is not None:
                del linked_ext[saved_last[o.arms[0]].option.step]
            last.update(saved_last)
            if o.slot is not None:
                used_slots.discard(o.slot)
            if stopped:
                return

    visit(0.0, 0.0)
    if best is None:
        raise NoSchedule("no assignment of arms and stock slots does every step")
    return Schedule(best, run_makespan(best), optimal=not stopped, nodes=nodes)


def schedule_resolving(
    options: Sequence[Sequence[Option]],
    before: Mapping[int, frozenset[int]],
    resolve: Callable[[list[Option]], list[Option | None]],
    *,
    forbidden: Mapping[tuple[str, str], Sequence[Forbidden]] | None = None,
    max_nodes: int = MAX_NODES,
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
        found = schedule(current, before, forbidden=forbidden, max_nodes=max_nodes)
        pending = [s.option for s in found.steps if s.option.provisional]
        if not pending:
            return found
        planned = resolve(pending)
        for old, new in zip(pending, planned, strict=True):
            mine = current[old.step]
            mine.remove(old)
            if new is not None:
                mine.append(new)


def run_end(s: Scheduled, successors: Mapping[int, Scheduled]) -> float:
    """When the step's arms are done with it: its end, or where its gripper opened when a
    linked step continues from there."""
    nxt = successors.get(s.option.step)
    return s.end - nxt.option.lead if nxt is not None else s.end


def run_makespan(steps: Sequence[Scheduled]) -> float:
    """The makespan of scheduled steps (a step continued by a linked one ends early)."""
    successors = linked_successors(steps)
    return max((run_end(s, successors) for s in steps), default=0.0)


def _min_arms(opts: Sequence[Option]) -> tuple[Arm, ...]:
    return min(opts, key=lambda o: len(o.arms)).arms


def option_id(o: Option) -> str:
    """The id of an option in ``forbidden``."""
    return f"{o.step}:{o.key}"


def base_id(o: Option) -> str:
    """The id of the home-to-home option ``o`` is (or was derived from)."""
    return o.base or option_id(o)


def arm_sequences(steps: Sequence[Scheduled]) -> dict[Arm, list[Scheduled]]:
    """Each arm's steps (a switch on both) in the order of their start times."""
    by_arm: dict[Arm, list[Scheduled]] = {}
    for s in sorted(steps, key=lambda s: s.start):
        for arm in s.option.arms:
            by_arm.setdefault(arm, []).append(s)
    return by_arm


def linked_successors(steps: Sequence[Scheduled]) -> dict[int, Scheduled]:
    """For every step whose option's way home is not run, the linked step after it (by
    step index of the earlier step)."""
    out = {}
    for mine in arm_sequences(steps).values():
        for prev, nxt in itertools.pairwise(mine):
            if nxt.option.after is not None and nxt.option.after == base_id(prev.option):
                out[prev.option.step] = nxt
    return out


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


MAX_SPLIT_STEPS = 16


def _split_bound(
    options: Sequence[Sequence[Option]], total, home: Mapping[Arm, float] | None = None
) -> float:
    """The least, over the ways of giving each step to an arm (or both), of the larger arm
    load, each step counted with its least bound on that arm, plus ``home[arm]`` for an arm
    that does any step (its way home after the last one)."""
    home = home or {}
    per_arm = []  # per step: {arms: least bound}
    for opts in options:
        best: dict[tuple[Arm, ...], float] = {}
        for o in opts:
            best[o.arms] = min(best.get(o.arms, math.inf), total(o))
        per_arm.append(best)

    def finished(load: float, arm: Arm) -> float:
        return load + home.get(arm, 0.0) if load > 0 else load

    if len(per_arm) > MAX_SPLIT_STEPS:
        return max(
            finished(sum(min(b.values()) for b in per_arm if all(arm in a for a in b)), arm)
            for arm in ARMS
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
    return min(max(finished(right, Arm.RIGHT), finished(left, Arm.LEFT)) for right, left in loads)


MAX_ASSIGNMENTS = 20_000


@dataclass
class _ArmBounds:
    """The bounds of a step's one-arm options on one arm, one tuple per option: (between
    its first and last gripper event, from home, to home, {step: from that step's last
    opening})."""

    options: list[tuple[float, float, float, Mapping[int, float]]]

    @property
    def tail(self) -> float:
        return min(t for _, _, t, _ in self.options)


def _arm_bounds(opts: Sequence[Option], arm: Arm) -> _ArmBounds | None:
    mine = [o.bound for o in opts if o.arms == (arm,) and o.bound and o.bound.one_arm]
    if not mine:
        return None
    return _ArmBounds([(b.total - b.head - b.tail, b.head, b.tail, b.from_steps) for b in mine])


def _arm_load(mine: Sequence[tuple[int, _ArmBounds]], whole: float) -> float:
    """Least time one arm needs for one-arm steps ``mine`` (step, bounds) plus ``whole``
    (two-arm steps, home to home): every step's core and way in - from home or from another
    of its steps, the least of the two per option, then the least over the step's options -
    with one step (the first) from home, and one way home (after the last)."""
    if not mine:
        return whole
    entered, from_home = [], []
    for j, b in mine:
        others = [i for i, _ in mine if i != j]
        entered.append(
            min(
                core + min([head] + [f.get(i, head) for i in others])
                for core, head, _, f in b.options
            )
        )
        from_home.append(min(core + head for core, head, _, _ in b.options))
    load = whole + sum(entered)
    load += min(h - e for h, e in zip(from_home, entered, strict=True))  # the first from home
    return load + min(b.tail for _, b in mine)


def _linked_split_bound(options: Sequence[Sequence[Option]]) -> float | None:
    """The least, over every assignment of the steps to arms, of the larger arm load
    (:func:`_arm_load`, which knows each arm's own steps: a step can only be entered from
    a step of its own arm); None when there are more than ``MAX_ASSIGNMENTS``."""
    choices = []  # per step: [(arms, {arm: _ArmBounds} or the two-arm total)]
    count = 1
    for opts in options:
        mine = []
        for arm in ARMS:
            b = _arm_bounds(opts, arm)
            if b is not None:
                mine.append(((arm,), b))
            elif any(o.arms == (arm,) for o in opts):
                return None  # a one-arm option without the linked bounds
        both = [o.bound.total if o.bound else 0.0 for o in opts if len(o.arms) > 1]
        if both:
            mine.append((tuple(ARMS), min(both)))
        if not mine:
            return None
        choices.append(mine)
        count *= len(mine)
        if count > MAX_ASSIGNMENTS:
            return None
    best = math.inf
    for pick in itertools.product(*choices):
        loads = []
        for arm in ARMS:
            one = [(j, b) for j, (arms, b) in enumerate(pick) if arms == (arm,)]
            whole = sum(b for arms, b in pick if len(arms) > 1)
            loads.append(_arm_load(one, whole))
        best = min(best, max(loads))
    return best


def makespan_lower_bound(options: Sequence[Sequence[Option]]) -> float:
    """A lower bound on the makespan of any two-arm schedule of these steps, from the
    options' physical bounds (:class:`OptionBound`), the largest of:

    * the work: every step's least bound times the arms it needs, shared by two arms;
    * the arms' loads: each arm does its steps one at a time, so the makespan is at least
      the larger load of the best split of the steps between the arms (every split is
      tried up to ``MAX_ASSIGNMENTS`` splits, each arm entering a step from home or from
      one of its own steps; beyond, the Pareto front of loads with each step entered from
      anywhere up to ``MAX_SPLIT_STEPS`` steps; beyond, each arm's steps only it can do);
    * each cell: the steps touching it serve it one after another, so the first one's
      way in, every step's time in the column and the last one's way out add up.

    A step's bound counts its way in from anywhere its arm may come from (home or another
    step's last gripper opening: steps may be linked) and not its way home; every arm that
    does a step goes home once, after its last one (at least its least way home).  Linked
    options (``after`` set) are not counted: their steps' home-to-home options bound them.
    """
    options = [[o for o in opts if o.after is None] for opts in options]

    def least(opts: Sequence[Option], value) -> float:
        return min(value(o) for o in opts)

    def total(o: Option) -> float:
        return o.bound.linked_total if o.bound else 0.0

    home = {
        arm: min(
            (
                o.bound.tail
                for opts in options
                for o in opts
                if o.bound and o.bound.one_arm and o.arms == (arm,)
            ),
            default=0.0,
        )
        for arm in ARMS
    }
    work = sum(least(opts, lambda o: total(o) * len(o.arms)) for opts in options)
    work += min(home.values()) if options else 0.0  # at least one arm goes home
    split = _linked_split_bound(options)
    if split is None:
        split = _split_bound(options, total, home)
    bound = max(work / len(ARMS), split)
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

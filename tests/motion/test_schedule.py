"""The two-arm schedule search (motion/schedule/search.py, pure): optimal against brute force,
every constraint holds in its result, never slower than one step at a time, and its lower
bound is below every schedule."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from foon_drake.motion.schedule.makespan_bound import makespan_lower_bound
from foon_drake.motion.schedule.model import (
    CellBound,
    Option,
    OptionBound,
    Schedule,
    linked_successors,
    option_id,
)
from foon_drake.motion.schedule.search import (
    Forbidden,
    forbid,
    schedule,
    schedule_resolving,
    sequential_schedule,
)
from foon_drake.workcell.model import ARMS, Arm

CELLS = ("G1", "G5", "G7")


@st.composite
def instances(draw):
    """Random steps with options on one or both arms, cell windows and stock slots."""
    n = draw(st.integers(1, 5))
    options, touched = [], []
    for j in range(n):
        cells = draw(st.sets(st.sampled_from(CELLS), min_size=1, max_size=2))
        touched.append(cells)
        part = draw(st.sampled_from(("O1", "O3")))
        both = draw(st.booleans()) and draw(st.booleans())  # a switch now and then
        arm_sets = [ARMS] if both else [(Arm.RIGHT,), (Arm.LEFT,)]
        opts = []
        for arms in arm_sets:
            for slot in draw(st.lists(st.integers(1, 4), min_size=1, max_size=2, unique=True)):
                d = draw(st.floats(1.0, 4.0))
                windows, cell_bounds = {}, {}
                for c in sorted(cells):
                    a = draw(st.floats(0.0, 0.8)) * d
                    b = a + draw(st.floats(0.05, 1.0)) * (d - a)
                    windows[c] = (a, b)
                    f = draw(st.floats(0.0, 1.0))
                    cell_bounds[c] = CellBound(f * a, f * (b - a), f * (d - b))
                bound = OptionBound(draw(st.floats(0.3, 1.0)) * d, cell_bounds)
                key = f"{arms[0].word if len(arms) == 1 else 'both'}, slot {slot}{part}"
                opts.append(
                    Option(j, key, arms, d, windows, slot + (10 if part == "O3" else 0), bound)
                )
        options.append(opts)
    before = {j: frozenset(i for i in range(j) if touched[i] & touched[j]) for j in range(n)}
    return options, before


def _lag(a: Option, b: Option) -> float:
    shared = set(a.windows) & set(b.windows)
    return max((a.windows[c][1] - b.windows[c][0] for c in shared), default=-math.inf)


def brute_force(options, before) -> float:
    """Every dispatch order of every option choice, each at its earliest start."""
    n = len(options)
    best = math.inf
    for choice in itertools.product(*options):
        slots = [o.slot for o in choice]
        if len(set(slots)) < len(slots):
            continue
        for order in itertools.permutations(range(n)):
            pos = {j: k for k, j in enumerate(order)}
            if any(pos[i] > pos[j] for j in range(n) for i in before[j]):
                continue
            free = {arm: 0.0 for arm in ARMS}
            start: dict[int, float] = {}
            last = 0.0
            for j in order:
                o = choice[j]
                t = max([last] + [free[a] for a in o.arms])
                for i in before[j]:
                    t = max(t, start[i] + _lag(choice[i], o))
                start[j] = t
                last = t
                for a in o.arms:
                    free[a] = t + o.duration
            best = min(best, max(start[j] + choice[j].duration for j in range(n)))
    return best


def assert_feasible(result: Schedule, before) -> None:
    """Every constraint of the module docstring, recomputed from the result."""
    steps = sorted(result.steps, key=lambda s: s.start)
    for i, a in enumerate(steps):
        for b in steps[i + 1 :]:
            if set(a.option.arms) & set(b.option.arms):
                assert b.start >= a.end - 1e-9, "an arm does two steps at once"
    by_step = {s.option.step: s for s in result.steps}
    for j, earlier in before.items():
        for i in earlier:
            a, b = by_step[i], by_step[j]
            for cell in set(a.option.windows) & set(b.option.windows):
                leave = a.start + a.option.windows[cell][1]
                enter = b.start + b.option.windows[cell][0]
                assert enter >= leave - 1e-9, f"steps {i} and {j} share {cell} at once"
    slots = [s.option.slot for s in result.steps if s.option.slot is not None]
    assert len(slots) == len(set(slots)), "a stock slot gives two parts"
    assert math.isclose(result.makespan, max(s.end for s in result.steps))


@settings(max_examples=60, deadline=None)
@given(instances())
def test_the_search_finds_the_brute_force_optimum(instance):
    options, before = instance
    expected = brute_force(options, before)
    if math.isinf(expected):
        return
    result = schedule(options, before)
    assert result.optimal
    assert math.isclose(result.makespan, expected, rel_tol=1e-9, abs_tol=1e-9)
    assert_feasible(result, before)


@settings(max_examples=60, deadline=None)
@given(instances())
def test_two_arms_are_never_slower_than_one_step_at_a_time(instance):
    options, before = instance
    try:
        seq = sequential_schedule(options)
    except Exception:
        return
    assert schedule(options, before).makespan <= seq.makespan + 1e-9


@settings(max_examples=60, deadline=None)
@given(instances())
def test_the_lower_bound_is_below_the_optimum(instance):
    options, before = instance
    expected = brute_force(options, before)
    if math.isinf(expected):
        return
    assert makespan_lower_bound(options) <= expected + 1e-9


@settings(max_examples=80, deadline=None)
@given(instances(), st.data())
def test_provisional_options_give_the_optimum_over_their_planned_versions(instance, data):
    """Options not planned yet enter the search with a lower bound on their duration and no
    cell windows; planned only when a schedule uses them (some have no valid version), the
    search ends with the optimum over every planned version (brute force), having planned
    only what some search used."""
    options, before = instance
    current, planned = [], {}
    for opts in options:
        mine = []
        for o in opts:
            if data.draw(st.booleans()):
                f = data.draw(st.floats(0.3, 1.0))
                valid = data.draw(st.integers(0, 4)) > 0
                planned[option_id(o)] = o if valid else None
                o = replace(o, duration=f * o.duration, windows={}, provisional=True)
            mine.append(o)
        current.append(mine)
    real = [[o for o in opts if planned.get(option_id(o), o) is not None] for opts in options]
    asked: list[str] = []

    def resolve(pending):
        asked.extend(option_id(o) for o in pending)
        return [planned[option_id(o)] for o in pending]

    expected = brute_force(real, before) if all(real) else math.inf
    if math.isinf(expected):
        return
    result = schedule_resolving(current, before, resolve)
    assert math.isclose(result.makespan, expected, rel_tol=1e-9, abs_tol=1e-9)
    assert not any(s.option.provisional for s in result.steps)
    assert_feasible(result, before)
    assert len(asked) == len(set(asked))  # each planned once


def test_a_provisional_option_is_planned_only_when_a_schedule_uses_it():
    """Two O3 steps on one arm need two stock slots: the other slots' options are
    provisional; the one the best schedule uses is planned, the others never are."""
    r = (Arm.RIGHT,)
    opts = [
        [Option(0, "right, slot 4", r, 3.0, {"G1": (1.0, 2.0)}, 4)],
        [Option(1, "right, slot 4", r, 3.3, {"G7": (1.0, 2.0)}, 4)],
    ]
    slow = [Option(j, "right, slot 9", r, 3.5, {}, 9, provisional=True) for j in (0, 1)]
    fast3 = [Option(j, "right, slot 3", r, 3.2, {}, 3, provisional=True) for j in (0, 1)]
    options = [[*opts[j], slow[j], fast3[j]] for j in (0, 1)]
    asked = []

    def resolve(pending):
        asked.extend(option_id(o) for o in pending)
        return [replace(o, duration=o.duration + 0.1, provisional=False) for o in pending]

    result = schedule_resolving(options, {0: frozenset(), 1: frozenset()}, resolve)
    # slot 4 then step 1's slot 3 (3.0 + 3.3): the first search used step 1's provisional
    # slot 3 (3.2); step 0's slot 3 could only give 3.3 + 3.3, slot 9 even more
    assert math.isclose(result.makespan, 6.3, abs_tol=1e-9)
    assert [s.option.slot for s in result.steps] == [4, 3]
    assert asked == ["1:right, slot 3"]


def test_one_step_at_a_time_finds_slots_for_every_step():
    """Each step's fastest option where the slots permit: step 0's fastest slot is the only
    one step 1 has, so step 0 takes its second (a greedy pick would leave step 1 none)."""
    r = (Arm.RIGHT,)
    options = [
        [Option(0, "right, slot 3", r, 3.0, {}, 3), Option(0, "right, slot 4", r, 3.2, {}, 4)],
        [Option(1, "right, slot 3", r, 3.1, {}, 3)],
    ]
    result = sequential_schedule(options)
    assert [s.option.slot for s in result.steps] == [4, 3]
    assert math.isclose(result.makespan, 6.3)
    assert math.isclose(result.steps[1].start, 3.2)
    free = [[replace(o, slot=None) for o in opts] for opts in options]
    assert math.isclose(sequential_schedule(free).makespan, 6.1)  # no slots: each its fastest


def test_forbidden_offsets_are_kept_whichever_arm_starts_first():
    right = Option(0, "right", (Arm.RIGHT,), 3.0, {"G1": (1.0, 2.0)}, 1)
    left = Option(1, "left", (Arm.LEFT,), 3.0, {"G9": (1.0, 2.0)}, 7)
    before = {0: frozenset(), 1: frozenset()}
    free = schedule([[right], [left]], before)
    assert free.makespan == 3.0  # side by side
    for first, second in ((right, left), (left, right)):
        forbidden: dict = {}
        forbid(forbidden, first, second, 0.0, 1.25)  # second must not start 0-1.25 s later
        forbid(forbidden, second, first, 0.0, 0.5)  # nor first 0-0.5 s after second
        delayed = schedule([[right], [left]], before, forbidden=forbidden)
        by_option = {s.option.key: s.start for s in delayed.steps}
        gap = by_option[second.key] - by_option[first.key]
        assert gap >= 1.25 or gap <= -0.5, by_option
        assert math.isclose(delayed.makespan, 3.5)  # the cheaper side: 0.5 s


def test_a_single_stack_overlaps_only_outside_the_cell():
    """Three steps on one cell: the other arm starts as soon as it will enter the cell
    after the first has left (1 s later); the third waits for the first arm."""
    opts = [
        [
            Option(j, arm.word, (arm,), 3.0, {"G5": (1.5, 2.5)}, 10 * j + k)
            for k, arm in enumerate(ARMS)
        ]
        for j in range(3)
    ]
    before = {0: frozenset(), 1: frozenset({0}), 2: frozenset({0, 1})}
    result = schedule(opts, before)
    assert_feasible(result, before)
    assert sorted(s.start for s in result.steps) == [0.0, 1.0, 3.0]
    assert math.isclose(result.makespan, 6.0)
    assert result.makespan < sequential_schedule(opts).makespan


# Linked options (docs/motion.md, "Linked steps"): a step that continues its arm's previous
# step from where that one's gripper opened, without the way home.


def _linked(o: Option, after: Option, lead: float, duration: float, **kw) -> Option:
    return Option(
        o.step,
        f"{o.key} after {option_id(after)}",
        o.arms,
        duration,
        kw.pop("windows", o.windows),
        o.slot,
        None,
        after=option_id(after),
        lead=lead,
        base=option_id(o),
        **kw,
    )


def assert_runs(result: Schedule, before) -> None:
    """The constraints with links: an arm's next step starts at its previous one's end, or
    (linked) ``lead`` before it or later (waiting where the gripper opened); cells are left
    (extended by links and by their waits) before entered."""
    successors = linked_successors(result.steps)
    by_step = {s.option.step: s for s in result.steps}
    for arm in ARMS:
        mine = sorted((s for s in result.steps if arm in s.option.arms), key=lambda s: s.start)
        for a, b in itertools.pairwise(mine):
            if successors.get(a.option.step) is b:
                assert b.start >= a.end - b.option.lead - 1e-9
            else:
                assert b.option.after is None or b.option.after != option_id(a.option)
                assert b.start >= a.end - 1e-9
    for j, earlier in before.items():
        for i in earlier:
            a, b = by_step[i], by_step[j]
            nxt = successors.get(i)
            for cell in set(a.option.windows) & set(b.option.windows):
                leave = a.option.windows[cell][1]
                if nxt is not None and nxt is not b:  # (the link itself has left)
                    wait = nxt.start - (a.end - nxt.option.lead)
                    leave = max(
                        leave,
                        nxt.option.extends.get(cell, -math.inf),
                        nxt.option.exits.get(cell, -math.inf) + wait,
                    )
                assert b.start + b.option.windows[cell][0] >= a.start + leave - 1e-9


def test_a_linked_step_starts_where_the_arm_let_go():
    """One arm, two steps: linked, the second starts 1 s before the first's end (its way
    home) and takes 2.5 s instead of 3 (its way out of home is the link)."""
    first = Option(0, "right", (Arm.RIGHT,), 3.0, {"G1": (1.0, 1.8)}, 1)
    second = Option(1, "right", (Arm.RIGHT,), 3.0, {"G2": (1.2, 2.0)}, 2)
    link = _linked(second, first, 1.0, 2.5, windows={"G2": (0.8, 1.6)})
    before = {0: frozenset(), 1: frozenset()}
    result = schedule([[first], [second, link]], before)
    assert_runs(result, before)
    assert [s.option.key for s in result.steps] == ["right", link.key]
    assert result.steps[1].start == 2.0
    assert math.isclose(result.makespan, 4.5)
    assert linked_successors(result.steps)[0] is result.steps[1]
    # the link goes only from the option it continues: from another one it is not used
    other = Option(0, "right, slot 3", (Arm.RIGHT,), 2.0, {"G1": (0.5, 1.5)}, 3)
    result = schedule([[other], [second, link]], before)
    assert [s.option.key for s in result.steps] == ["right, slot 3", "right"]
    assert math.isclose(result.makespan, 5.0)
    assert sequential_schedule([[first], [second, link]]).makespan == 6.0  # never linked


def test_a_linked_step_waits_where_the_gripper_opened_and_holds_the_cell():
    """The linked option would enter G5 before the left arm's step has left it: its arm
    waits 1 s at rest where its gripper opened (2.0 s), and the link still ends before the
    plain option would (5.5 s against 6.0 s)."""
    first = Option(0, "right", (Arm.RIGHT,), 3.0, {"G1": (1.0, 2.2)}, 1)
    left = Option(1, "left", (Arm.LEFT,), 4.0, {"G5": (0.5, 3.5)}, 7)
    second = Option(2, "right", (Arm.RIGHT,), 3.0, {"G5": (1.0, 2.0)}, 2)
    link = _linked(second, first, 1.0, 2.5, windows={"G5": (0.5, 1.5)}, exits={"G1": 2.1})
    before = {0: frozenset(), 1: frozenset(), 2: frozenset({1})}
    result = schedule([[first], [left], [second, link]], before)
    assert_runs(result, before)
    assert result.steps[2].option is link
    assert result.steps[2].start == 3.0
    assert math.isclose(result.makespan, 5.5)


def test_a_wait_where_the_gripper_opened_holds_that_cell():
    """The link must not overlap the left arm's first 3 s (an arm-arm conflict): it waits
    1 s where its gripper opened in G1, leaving G1 at 3.1 s instead of 2.1 s; the left arm's
    next step in G1 (free from 2.5 s) enters only then."""
    first = Option(0, "right", (Arm.RIGHT,), 3.0, {"G1": (1.0, 2.2)}, 1)
    other = Option(1, "left", (Arm.LEFT,), 2.5, {"G5": (0.2, 0.4)}, 7)
    second = Option(2, "right", (Arm.RIGHT,), 3.0, {"G5": (1.0, 2.0)}, 2)
    link = _linked(second, first, 1.0, 2.5, windows={"G5": (0.5, 1.5)}, exits={"G1": 2.1})
    later = Option(3, "left", (Arm.LEFT,), 1.0, {"G1": (0.0, 0.5)}, 8)
    before = {0: frozenset(), 1: frozenset(), 2: frozenset({1}), 3: frozenset({0})}
    forbidden = {(option_id(other), option_id(link)): [Forbidden(-10.0, 3.0)]}
    result = schedule([[first], [other], [second, link], [later]], before, forbidden=forbidden)
    assert_runs(result, before)
    by_step = {s.option.step: s for s in result.steps}
    assert by_step[2].option is link and by_step[2].start == 3.0
    assert math.isclose(by_step[3].start, 3.1)  # not 2.5: G1 is held by the waiting arm
    assert math.isclose(result.makespan, 5.5)
    without_hold = replace(link, exits={})
    result = schedule(
        [[first], [other], [second, without_hold], [later]],
        before,
        forbidden={(option_id(other), option_id(without_hold)): [Forbidden(-10.0, 3.0)]},
    )
    assert math.isclose({s.option.step: s for s in result.steps}[3].start, 2.5)


def test_a_link_that_leaves_the_cell_late_holds_the_cell():
    """A single stack on G5: the link of the right arm's two steps leaves G5 0.3 s later
    than the first step's way home would; the left arm's step enters after that."""
    opts = [
        [Option(j, arm.word, (arm,), 3.0, {"G5": (1.5, 2.5)}, 10 * j + k) for k, arm in
         enumerate(ARMS)]
        for j in range(3)
    ]  # fmt: skip
    link = _linked(opts[2][0], opts[0][0], 0.5, 2.4, windows={"G5": (1.4, 2.0)})
    link = replace(link, extends={"G5": 2.8})
    opts[2].append(link)
    before = {0: frozenset(), 1: frozenset({0}), 2: frozenset({0, 1})}
    result = schedule(opts, before)
    assert_runs(result, before)
    by_step = {s.option.step: s for s in result.steps}
    assert by_step[2].option is link
    assert math.isclose(by_step[1].start, by_step[0].start + 2.8 - 1.5)
    assert math.isclose(result.makespan, by_step[2].start + 2.4)
    assert result.makespan < schedule([o[:2] for o in opts], before).makespan


def test_the_lower_bound_lets_an_arm_go_from_step_to_step():
    """Two one-arm steps: home to home each needs 3 s (0.8 s from home, 0.7 s back); from
    one's opening to the other's closing 0.3 s.  Linked, the arm needs at least
    0.8 + 1.5 + 0.3 + 1.5 + 0.7 = 4.8 s (one way from home, one way back), not 6 s."""
    opts = []
    for j in range(2):
        bound = OptionBound(3.0, {}, one_arm=True, head=0.8, tail=0.7, from_steps={1 - j: 0.3})
        opts.append([Option(j, "right", (Arm.RIGHT,), 3.5, {}, j + 1, bound)])
    assert math.isclose(makespan_lower_bound(opts), 4.8)
    plain = [[replace(o, bound=OptionBound(3.0)) for o in x] for x in opts]
    assert math.isclose(makespan_lower_bound(plain), 6.0)
    # a linked option is not counted: its step's home-to-home options bound it
    link = _linked(opts[1][0], opts[0][0], 0.9, 3.0)
    assert math.isclose(makespan_lower_bound([opts[0], [*opts[1], link]]), 4.8)


def test_the_lower_bound_takes_each_option_whole():
    """A step's options each bound as a whole: one near home but a long way to carry (from
    home 2.0 s, between its gripper events 1.0 s), one far from home and a short carry (1.0
    s, 2.0 s), both 0.5 s back home: the step needs 3.5 s either way, not the 2.5 s of the
    least way from home plus the least carry."""
    r = (Arm.RIGHT,)
    opts = [
        Option(0, "right, slot 1", r, 3.6, {}, 1, OptionBound(3.5, {}, True, 2.0, 0.5)),
        Option(0, "right, slot 2", r, 3.6, {}, 2, OptionBound(3.5, {}, True, 1.0, 0.5)),
    ]
    assert math.isclose(makespan_lower_bound([opts]), 3.5)


@st.composite
def linked_instances(draw):
    """Random instances with links between one-arm options of different steps on one arm
    (random lead, duration, windows, late cell exits and the cells a wait holds)."""
    options, before = draw(instances())
    extra: list[list[Option]] = [[] for _ in options]
    for j, opts in enumerate(options):
        for o in opts:
            if len(o.arms) != 1:
                continue
            for i, prev_opts in enumerate(options):
                for p in prev_opts:
                    if i == j or p.arms != o.arms or not draw(st.booleans()):
                        continue
                    lead = draw(st.floats(0.1, 0.5)) * p.duration
                    d = draw(st.floats(0.5, 1.0)) * o.duration
                    windows = {c: (a * d / o.duration, b * d / o.duration) for c, (a, b) in
                               o.windows.items()}  # fmt: skip
                    extends, exits = {}, {}
                    for c, (_, leave) in p.windows.items():
                        if draw(st.booleans()):
                            extends[c] = leave + draw(st.floats(0.0, 0.5))
                        if draw(st.booleans()):
                            exits[c] = p.duration - lead + draw(st.floats(0.0, 0.3))
                    extra[j].append(
                        _linked(o, p, lead, d, windows=windows, extends=extends, exits=exits)
                    )
    return [opts + more for opts, more in zip(options, extra, strict=True)], before


@settings(max_examples=60, deadline=None)
@given(linked_instances())
def test_links_keep_every_rule_and_never_slow_the_schedule_down(instance):
    options, before = instance
    plain = [[o for o in opts if o.after is None] for opts in options]
    try:
        without = schedule(plain, before)
    except Exception:
        return
    result = schedule(options, before)
    assert_runs(result, before)
    slots = [s.option.slot for s in result.steps if s.option.slot is not None]
    assert len(slots) == len(set(slots))
    if without.optimal and result.optimal:
        assert result.makespan <= without.makespan + 1e-9


def _robot_intervals(result: Schedule) -> list[tuple[float, float]]:
    """When each step moves the robot: from its start to its end, or to its gripper's last
    opening when the next step of its arm is linked to it (its way home is not run)."""
    successors = linked_successors(result.steps)
    out = []
    for s in result.steps:
        nxt = successors.get(s.option.step)
        out.append((s.start, s.end - nxt.option.lead if nxt is not None else s.end))
    return sorted(out)


@settings(max_examples=60, deadline=None)
@given(linked_instances())
def test_one_at_a_time_moves_one_arm_at_a_time_and_is_between_the_others(instance):
    """The baseline with linked steps: no two steps move at once, every rule holds, never
    faster than both arms at once, never slower than one step at a time without links."""
    options, before = instance
    try:
        plain = sequential_schedule(options)
    except Exception:
        return
    one = schedule(options, before, one_at_a_time=True)
    assert_runs(one, before)
    for (_, end), (start, _) in itertools.pairwise(_robot_intervals(one)):
        assert start >= end - 1e-9, "two steps move at once"
    both = schedule(options, before)
    if one.optimal and both.optimal:
        assert both.makespan <= one.makespan + 1e-9
        assert one.makespan <= plain.makespan + 1e-9


def test_one_at_a_time_lets_an_arm_wait_where_it_opened():
    """Right, left, right: the right arm waits where it opened (2.0 s) while the left arm
    does its step, then its link goes on - 2.0 + 2.0 + 2.5 = 6.5 s - where going home in
    between would take 3.0 + 2.0 + 3.0 = 8.0 s."""
    first = Option(0, "right", (Arm.RIGHT,), 3.0, {"G1": (1.0, 1.8)}, 1)
    middle = Option(1, "left", (Arm.LEFT,), 2.0, {"G7": (0.5, 1.5)}, 5)
    last = Option(2, "right", (Arm.RIGHT,), 3.0, {"G2": (1.2, 2.0)}, 2)
    link = _linked(last, first, 1.0, 2.5, windows={"G2": (0.8, 1.6)})
    before = {0: frozenset(), 1: frozenset(), 2: frozenset()}
    options = [[first], [middle], [last, link]]
    one = schedule(options, before, one_at_a_time=True)
    assert_runs(one, before)
    assert [s.start for s in sorted(one.steps, key=lambda s: s.start)] == [0.0, 2.0, 4.0]
    assert math.isclose(one.makespan, 6.5)
    assert math.isclose(schedule(options, before).makespan, 4.5)  # both arms at once
    no_link = schedule([[first], [middle], [last]], before, one_at_a_time=True)
    assert math.isclose(no_link.makespan, 8.0)

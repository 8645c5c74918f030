"""The two-arm schedule search (motion/schedule.py, pure): optimal against brute force,
every constraint holds in its result, never slower than one step at a time, and its lower
bound is below every schedule."""

from __future__ import annotations

import itertools
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from foon_drake.motion.schedule import (
    CellBound,
    Option,
    OptionBound,
    Schedule,
    forbid,
    makespan_lower_bound,
    schedule,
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

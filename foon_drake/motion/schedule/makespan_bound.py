"""A lower bound on the makespan of any two-arm schedule of given options (docs/motion.md,
"Lower bound"): no schedule the search (foon_drake.motion.schedule.search) could find, on
any options of the same steps, is shorter.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from foon_drake.motion.schedule.model import Option
from foon_drake.workcell.model import ARMS, Arm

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
    """The bounds of a step's one-arm options on one arm, each option counted whole: the
    least of (its time between its first and last gripper event + its way in) over the
    options, with the way in from home (``from_home``) or from another step's last opening
    (``from_step``), and the least way home after it (``tail``)."""

    from_home: float
    from_step: Mapping[int, float]
    tail: float

    def entered(self, others) -> float:
        """The least bound with the way in from home or from one of the steps ``others``."""
        return min([self.from_home, *(self.from_step.get(i, math.inf) for i in others)])


def _arm_bounds(opts: Sequence[Option], arm: Arm) -> _ArmBounds | None:
    mine = [o.bound for o in opts if o.arms == (arm,) and o.bound and o.bound.one_arm]
    if not mine:
        return None
    cores = [b.total - b.head - b.tail for b in mine]
    from_step: dict[int, float] = {}
    for core, b in zip(cores, mine, strict=True):
        for i, t in b.from_steps.items():
            from_step[i] = min(from_step.get(i, math.inf), core + t)
    from_home = min(core + b.head for core, b in zip(cores, mine, strict=True))
    return _ArmBounds(from_home, from_step, min(b.tail for b in mine))


def _arm_load(mine: Sequence[tuple[int, _ArmBounds]], whole: float) -> float:
    """Least time one arm needs for one-arm steps ``mine`` (step, bounds) plus ``whole``
    (two-arm steps, home to home): every step's core and way in - from home or from another
    of its steps, the least of the two per option, then the least over the step's options -
    with one step (the first) from home, and one way home (after the last)."""
    if not mine:
        return whole
    entered = [b.entered([i for i, _ in mine if i != j]) for j, b in mine]
    from_home = [b.from_home for _, b in mine]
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

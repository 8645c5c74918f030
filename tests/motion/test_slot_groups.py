"""The stock slots a two-arm schedule plans only when a search uses them (schedule/options.py,
docs/motion.md "Two-arm schedule"): which slots become provisional options, their duration
(a lower bound), what is left to plan, and which candidates the lower bound counts."""

from __future__ import annotations

import math
from types import SimpleNamespace

from foon_drake.motion.choice.evaluate import CandidateResult
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.schedule.options import provisional_groups
from foon_drake.workcell.model import Arm

R = (Arm.RIGHT,)


def _cand(name: str, slot: int, lower_bound: float):
    """What the slot groups read of a candidate (primitives.Candidate has more)."""
    return SimpleNamespace(name=name, arms=R, slot=slot, lower_bound=lower_bound)


def _valid(c, duration: float) -> CandidateResult:
    return CandidateResult(c.name, c.arms, c.lower_bound, duration=duration, planned=True)


def _pruned(c, planned: bool) -> CandidateResult:
    why = Failure(FailureKind.PRUNED, "pruned")
    return CandidateResult(c.name, c.arms, c.lower_bound, failure=why, planned=planned)


def _failed(c) -> CandidateResult:
    why = Failure(FailureKind.COLLISION, "no collision-free path")
    return CandidateResult(c.name, c.arms, c.lower_bound, failure=why, planned=True)


def test_slots_left_by_the_branch_and_bound_become_provisional_options():
    step = SimpleNamespace(index=3)
    fast = _cand("slot 4, a", 4, 3.0)  # the arm's fastest slot: planned (kept)
    a, b, c = _cand("slot 3, a", 3, 3.2), _cand("slot 3, b", 3, 3.3), _cand("slot 3, c", 3, 3.5)
    d = _cand("slot 9, a", 9, 3.6)  # pruned before planning
    e = _cand("slot 10, a", 10, 3.7)  # planned to the end, no valid path: no option
    results = [
        _valid(fast, 3.1),
        _valid(a, 3.4),  # slot 3's best so far
        _pruned(b, planned=True),  # stopped by the bound half-way: still to plan
        _pruned(c, planned=False),
        _pruned(d, planned=False),
        _failed(e),
    ]
    kept = {(R, 4): results[0]}
    groups = {
        g.option.slot: g for g in provisional_groups(step, [fast, a, b, c, d, e], results, kept)
    }
    assert sorted(groups) == [3, 9]  # not the slot planned, not the slot without a valid path
    three, nine = groups[3], groups[9]
    assert all(g.option.provisional and g.option.windows == {} for g in (three, nine))
    assert three.option.step == 3 and three.option.key == "right arm, slot 3"
    # the least of the best so far (3.4) and the lower bounds of those still to plan
    assert math.isclose(three.option.duration, 3.3)
    assert [x.name for x in three.todo] == ["slot 3, b", "slot 3, c"]
    assert three.known is results[1]
    assert math.isclose(nine.option.duration, 3.6) and nine.known is None

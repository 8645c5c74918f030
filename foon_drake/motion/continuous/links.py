"""Linked steps: an arm goes from where its gripper opened in one step straight on to where
it closes in its next step, without returning home in between (docs/motion.md, "Linked
steps").

A one-arm step's candidate is ``approach, descend, close, ..., open, retreat, home``: it
starts and ends at home.  When the schedule gives the same arm two steps ``p`` then ``o``,
the link replaces ``p``'s ``retreat, home`` and ``o``'s ``approach, descend`` by one path:

1. a FREE op from the top of ``p``'s retreat (above where ``p`` placed) to the top of ``o``'s
   descent (above what ``o`` takes), planned like every free op (trajectory optimisation with
   collision constraints, the joint-space line tried too) in ``o``'s conservative world
   (schedule/options.py: it holds every block that may stand while ``o`` runs, ``p``'s block
   included);
2. ``p``'s retreat, that op and ``o``'s descent fused into one segment (continuous.fuse:
   one path timed by TOPPRA as a whole, vertical corridors at both blocks, every sample
   checked in the world of its piece).

The arm then stops only where its gripper opens (end of ``p``) and closes (in ``o``).  A
link that cannot be planned or fused is simply not offered: the steps keep their way home.
"""

from __future__ import annotations

from dataclasses import replace

from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.ops import Op, OpKind
from foon_drake.motion.choice.evaluate import CandidatePlanner, CandidateResult, worker_planner
from foon_drake.motion.continuous.blend import Piece
from foon_drake.motion.continuous.whole_run import fuse_run
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.segment.checks import Checks
from foon_drake.motion.segment.segments import Segment
from foon_drake.motion.stage_clock import timed

LINK_LABEL = "retreat + link + descend"


def _first_grip(cand: Candidate) -> int:
    return next(i for i, op in enumerate(cand.ops) if op.kind is OpKind.GRIP)


def _last_grip(cand: Candidate) -> int:
    return max(i for i, op in enumerate(cand.ops) if op.kind is OpKind.GRIP)


def linkable(prev: Candidate, nxt: Candidate) -> str | None:
    """Why the two candidates cannot be linked (None: they can): both one-arm, on the same
    arm, ``prev`` ending ``open, retreat, home`` and ``nxt`` starting ``approach, descend,
    close``."""
    if len(prev.arms) != 1 or prev.arms != nxt.arms:
        return "not one arm for both"
    k, c = _last_grip(prev), _first_grip(nxt)
    tail = [op.kind for op in prev.ops[k + 1 :]]
    head = [op.kind for op in nxt.ops[:c]]
    if tail != [OpKind.LINE, OpKind.FREE] or head != [OpKind.FREE, OpKind.LINE]:
        return "not a retreat and way home, then a way out and descent"
    return None


@timed("links")
def plan_link(
    planner: CandidatePlanner,
    prev: Candidate,
    prev_rest: CandidateResult,
    nxt: Candidate,
    nxt_rest: CandidateResult,
) -> Segment | Failure:
    """The checked segment from ``prev``'s last gripper opening to ``nxt``'s first closing
    (module docstring).  ``*_rest`` are the candidates' rest-to-rest results (one segment per
    op).  The segment's ``ops`` counts ``nxt``'s ops it covers (its approach and descent), so
    that ``nxt``'s grasp events are found in a result that starts with it."""
    why = linkable(prev, nxt)
    if why is not None:
        return Failure(FailureKind.TIMING, why)
    if len(prev_rest.segments) != len(prev.ops) or len(nxt_rest.segments) != len(nxt.ops):
        return Failure(FailureKind.TIMING, "no rest-to-rest pieces to link")
    arm = prev.arms[0]
    k, c = _last_grip(prev), _first_grip(nxt)
    retreat, descend = prev.ops[k + 1], nxt.ops[c - 1]
    above = nxt.ops[0]
    link = Op(arm, OpKind.FREE, above.q_end, above.world, "link")
    free = planner.arm_segment(link, retreat.q_end)
    if isinstance(free, Failure):
        return free.prefixed("link")
    pieces = [
        Piece(retreat, prev_rest.segments[k + 1]),
        Piece(link, free),
        Piece(descend, nxt_rest.segments[c - 1]),
    ]
    fused = fuse_run(planner, pieces)
    if isinstance(fused, Failure):
        return fused.prefixed("link")
    return replace(fused, ops=c, label=LINK_LABEL)


def link_in_worker(
    prev: Candidate, prev_rest: CandidateResult, nxt: Candidate, nxt_rest: CandidateResult
) -> Segment | Failure:
    """:func:`plan_link` in a worker process, on its own scenes."""
    return plan_link(worker_planner(), prev, prev_rest, nxt, nxt_rest)


def linked_result(nxt: Candidate, result: CandidateResult, link: Segment) -> CandidateResult:
    """``nxt``'s (fused) result with its way out and descent replaced by ``link``."""
    c, ops, i = _first_grip(nxt), 0, 0
    while ops < c:
        ops += result.segments[i].ops
        i += 1
    if ops != c:  # a segment crosses the first grip: never (grips are never fused)
        raise ValueError("the first gripper event is inside a segment")
    segments = [link, *result.segments[i:]]
    return replace(
        result,
        segments=segments,
        duration=sum(s.duration for s in segments),
        checks=Checks.worst(s.checks for s in segments if s.checks is not None),
    )


def without_way_home(cand: Candidate, result: CandidateResult) -> tuple[CandidateResult, float]:
    """``result`` ending where its gripper last opens, and the time of the part left out."""
    k, ops, i = _last_grip(cand), 0, 0
    while ops <= k:
        ops += result.segments[i].ops
        i += 1
    kept = result.segments[:i]
    rest = sum(s.duration for s in result.segments[i:])
    return replace(result, segments=kept, duration=sum(s.duration for s in kept)), rest

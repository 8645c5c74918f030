"""Motion primitives: a task step becomes candidate op sequences, with every IK solved.

Single-arm steps (pick_place, move, move_top): home -> above the source -> down -> close ->
up -> (taught via-points) -> above the target -> down -> open -> up -> home.  The grasped
block is the bottom of the moved parts; the parts on it ride along.

The dual-arm ``switch`` of the two top parts (lower, upper) of one stack: arm A lifts the
upper part and holds it aside (``hold_offset`` towards its own side, ``hold_height`` above
the stack), arm B lifts the lower part and holds it aside on its side, A puts its part down
where the lower one stood and goes home, B puts its part on top and goes home.  Each op
moves one arm; the other arm (with what it holds) is an obstacle where it stands.

Candidates differ by arm, stock slot, grasp yaws at both ends and taught via-points - every
combination whose poses have collision-free IK, none left out; all IK is solved here, so
the lower bound of each candidate is known before any optimisation (the search over them is
branch and bound, foon_drake.motion.choice.evaluate).  A
candidate that cannot be built (no collision-free IK) is reported as :class:`Infeasible`.
"""

from __future__ import annotations

from collections.abc import Sequence

from foon_drake.foon.model import Action
from foon_drake.motion.candidates.candidate import (
    Candidate,
    IkSolver,
    Infeasible,
)
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.candidates.switch import switch_candidates
from foon_drake.motion.candidates.taught import TaughtVia
from foon_drake.motion.candidates.transfer import transfer_candidates
from foon_drake.motion.config import MotionConfig
from foon_drake.workcell.layout import Workcell


def step_candidates(
    step: MotionStep,
    state: WorldState,
    layout: Workcell,
    ik: IkSolver,
    config: MotionConfig,
    taught: Sequence[TaughtVia] = (),
) -> tuple[list[Candidate], list[Infeasible]]:
    """Every candidate of ``step`` in ``state`` (sorted by lower bound) and the ones that
    could not be built."""
    if step.action is Action.SWITCH:
        return switch_candidates(step, state, layout, ik, config)
    return transfer_candidates(step, state, layout, ik, config, taught)

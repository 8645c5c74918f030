"""Why a candidate or a step has no valid trajectory: a kind (an enum) and a detail string.

Callers decide by the kind (``failure.kind is FailureKind.COLLISION``), people read the
detail; nothing matches substrings of messages.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass


class FailureKind(enum.StrEnum):
    """What went wrong, from "nothing could even be tried" to "it was not needed"."""

    UNREACHABLE = "unreachable"  # no collision-free IK for a grasp, placement or hold pose
    COLLISION = "collision"  # the dense check found contact or too little clearance
    TIMING = "timing"  # TOPPRA found no time parameterisation
    POSITION_LIMIT = "position limit"
    VELOCITY_LIMIT = "velocity limit"
    ACCELERATION_LIMIT = "acceleration limit"
    TCP_SPEED_LIMIT = "TCP speed limit"  # ABB: 1.5 m/s (TCP and carried blocks)
    TCP_ACCELERATION_LIMIT = "TCP acceleration limit"  # ABB: 11 m/s^2
    FRICTION_LIMIT = "friction limit"  # loose carried parts would slide
    CORRIDOR = "corridor"  # a fused path leaves the line above a block (continuous/fusing.py)
    ENDPOINT = "endpoint"  # the path misses its end configurations
    ZERO_LENGTH = "zero length"  # nothing to move (TOPPRA cannot time it)
    PRUNED = "pruned"  # cannot beat the best valid candidate: not a failure of the motion

    @property
    def is_limit(self) -> bool:
        """A limit exceeded between TOPPRA's grid points: re-timing may cure it."""
        return self in (
            FailureKind.VELOCITY_LIMIT,
            FailureKind.ACCELERATION_LIMIT,
            FailureKind.TCP_SPEED_LIMIT,
            FailureKind.TCP_ACCELERATION_LIMIT,
        )


@dataclass(frozen=True)
class Failure:
    """A failure kind and the sentence that explains it to a person."""

    kind: FailureKind
    detail: str

    def __str__(self) -> str:
        return self.detail

    def prefixed(self, label: str) -> Failure:
        """The same failure, said of the op ``label`` ("approach: ...")."""
        return Failure(self.kind, f"{label}: {self.detail}")


# Which failure explains a step best when every candidate failed: the most "physical" one
# (the robot could reach the poses but no timing / no collision-free path existed) first.
EXPLANATION_ORDER = (FailureKind.TIMING, FailureKind.COLLISION, FailureKind.UNREACHABLE)


def explain(failures: Iterable[Failure]) -> Failure:
    """The failure that explains a step whose candidates all failed (pruned ones ignored)."""
    real = [f for f in failures if f.kind is not FailureKind.PRUNED]
    if not real:
        return Failure(FailureKind.UNREACHABLE, "no valid candidate")
    for kind in EXPLANATION_ORDER:
        for f in real:
            if f.kind is kind:
                return f
    return real[0]

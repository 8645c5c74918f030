"""Where planning time goes: exclusive wall time per stage of the motion level.

The planner's hot paths are decorated :func:`timed` with their stage ("ik", "trajopt",
"toppra", "checks", "blend", "whole_run", "schedule", "links", "scenes"; see ``STAGES``).
A stage entered inside another pauses the outer one, so each second of planning is counted
once, in the innermost stage it was spent in; what no stage counts is "other". The clock
costs two ``perf_counter`` calls per call of a timed function; it counts in the process it
runs in (a worker's stages are its own). benchmarks/profile.py prints the table
(docs/benchmarks.md, "Where planning time goes").
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

F = TypeVar("F", bound=Callable)

STAGES = (
    "scenes",  # planning scenes built (one MultibodyPlant + SceneGraph per world)
    "ik",  # grasp and place configurations (candidates)
    "trajopt",  # KinematicTrajectoryOptimization of rest-to-rest segments
    "toppra",  # time-optimal parameterisation, with the Cartesian and friction limits
    "checks",  # dense clearance and limit checks of timed trajectories
    "blend",  # continuous motion: blending a run's pieces into one path
    "whole_run",  # continuous motion: the whole-run optimisation (its KTO solves)
    "schedule",  # the two-arm schedule's search and arm-arm checks
    "links",  # linked steps: the release-to-grasp moves planned between steps
)

_totals: dict[str, float] = dict.fromkeys(STAGES, 0.0)
_open: list[list] = []  # [stage, started] of the blocks entered and not left, innermost last


@contextmanager
def stage(name: str) -> Iterator[None]:
    """Count the block's wall time to ``name`` (minus the stages nested in it)."""
    now = time.perf_counter()
    if _open:
        outer = _open[-1]
        _totals[outer[0]] += now - outer[1]
    _open.append([name, now])
    try:
        yield
    finally:
        now = time.perf_counter()
        _totals[name] += now - _open.pop()[1]
        if _open:
            _open[-1][1] = now


def reset() -> None:
    """Every stage back to zero (before a measured run)."""
    for name in _totals:
        _totals[name] = 0.0


def totals() -> dict[str, float]:
    """Seconds per stage since the last :func:`reset`."""
    return dict(_totals)


def timed(name: str) -> Callable[[F], F]:
    """A decorator: every call of the function is counted to stage ``name``."""

    def wrap(fn: F) -> F:
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            with stage(name):
                return fn(*args, **kwargs)

        return inner  # type: ignore[return-value]

    return wrap

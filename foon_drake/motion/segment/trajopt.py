"""Collision-free free-space segments with Drake's KinematicTrajectoryOptimization.

The pattern (docs/motion.md, step 3): one arm moves (the other arm's control points are bounded
to where it stands), SNOPT with a capped number of major iterations, a first solve without
collision constraints, then a warm-started solve with ``MinimumDistanceLowerBoundConstraint``
at interior samples.  ``is_success()`` is not trusted: the caller checks the result densely
and, where it collides, :func:`optimize_segment` adds constraints there and solves again.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import SnoptSolver, SolverOptions
from pydrake.trajectories import BsplineTrajectory

from foon_drake.motion.config import TrajoptConfig
from foon_drake.motion.stage_clock import timed


@dataclass
class TrajoptResult:
    path: BsplineTrajectory | None
    duration: float  # the optimiser's own duration (s)
    seconds: float  # wall time
    solves: int
    solver_success: bool
    extra_samples: list[float] = field(default_factory=list)


def line_path(q0: np.ndarray, q1: np.ndarray, duration: float = 1.0) -> BsplineTrajectory:
    """The joint-space straight line q0 -> q1 as an order-2 B-spline on [0, duration]."""
    from pydrake.math import BsplineBasis, KnotVectorType

    basis = BsplineBasis(2, 2, KnotVectorType.kClampedUniform, 0.0, duration)
    return BsplineTrajectory(
        basis, [np.asarray(q0, float).reshape(-1, 1), np.asarray(q1, float).reshape(-1, 1)]
    )


def _straight_guess(
    q0: np.ndarray, q1: np.ndarray, n: int, duration: float, order: int = 4
) -> BsplineTrajectory:
    from pydrake.math import BsplineBasis, KnotVectorType

    basis = BsplineBasis(order, n, KnotVectorType.kClampedUniform, 0.0, duration)
    cps = [((1 - a) * q0 + a * q1).reshape(-1, 1) for a in np.linspace(0, 1, n)]
    return BsplineTrajectory(basis, cps)


@timed("trajopt")
def optimize_segment(
    plant,
    plant_context,
    q0: np.ndarray,
    q1: np.ndarray,
    moving: Sequence[int],
    v_max: np.ndarray,
    a_max: np.ndarray,
    config: TrajoptConfig,
    *,
    min_distance: float,
    initial_guess: BsplineTrajectory | None = None,
    extra_samples: Sequence[float] = (),
    collisions: bool = True,
) -> TrajoptResult:
    """A B-spline from rest at ``q0`` to rest at ``q1`` (full plant positions).

    Only the indices ``moving`` may change.  ``v_max``/``a_max`` are full-length limits.
    ``min_distance`` is kept by every unfiltered pair at the collision samples;
    ``extra_samples`` (in [0, 1]) add collision constraints where a previous answer collided.
    """
    start = time.perf_counter()
    n = plant.num_positions()
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    lower = plant.GetPositionLowerLimits().copy()
    upper = plant.GetPositionUpperLimits().copy()
    fixed = np.ones(n, bool)
    fixed[list(moving)] = False
    lower[fixed] = upper[fixed] = q0[fixed]
    cps = config.control_points
    span = np.abs(q1 - q0)
    guess_t = max(float(np.max(span / np.maximum(v_max, 1e-9))) * 2.0, 0.3)
    guess_t = min(max(guess_t, config.min_duration), config.max_duration)
    trajopt = KinematicTrajectoryOptimization(n, cps, 4, guess_t)
    prog = trajopt.get_mutable_prog()
    trajopt.AddDurationCost(1.0)
    trajopt.AddPathLengthCost(1.0)
    trajopt.AddPositionBounds(lower, upper)
    trajopt.AddVelocityBounds(-v_max, v_max)
    trajopt.AddAccelerationBounds(-a_max, a_max)
    trajopt.AddDurationConstraint(config.min_duration, config.max_duration)
    trajopt.AddPathPositionConstraint(q0, q0, 0.0)
    trajopt.AddPathPositionConstraint(q1, q1, 1.0)
    # No zero end velocities: a path with q'(0) = 0 is degenerate for TOPPRA (it sees no
    # velocity limit at the ends and the acceleration between grid points explodes); TOPPRA
    # makes every segment rest-to-rest anyway.
    guess = initial_guess or _straight_guess(q0, q1, cps, guess_t)
    trajopt.SetInitialGuess(guess)
    solver = SnoptSolver()
    options = SolverOptions()
    options.SetOption(solver.solver_id(), "Major iterations limit", config.major_iterations)
    solves = 0
    result = None
    if initial_guess is None:
        result = solver.Solve(prog, None, options)
        solves += 1
        trajopt.SetInitialGuess(trajopt.ReconstructTrajectory(result))
    if collisions:
        constraint = MinimumDistanceLowerBoundConstraint(
            plant, min_distance, plant_context, None, config.influence_offset
        )
        m = config.collision_samples
        samples = list(np.linspace(0, 1, m + 2)[1:-1]) + [float(s) for s in extra_samples]
        for s in samples:
            trajopt.AddPathPositionConstraint(constraint, float(s))
        result = solver.Solve(prog, None, options)
        solves += 1
    assert result is not None
    path = trajopt.ReconstructTrajectory(result)
    return TrajoptResult(
        path,
        float(path.end_time() - path.start_time()),
        time.perf_counter() - start,
        solves,
        bool(result.is_success()),
        list(extra_samples),
    )

"""Each physical term of the makespan's lower bound (motion/schedule/tcp_bounds.py,
option_bounds.py; derived in docs/motion.md, "Lower bound"), tried against a time-optimal
solver that may do anything the limits allow: a point mass (the TCP) or a joint with
piecewise-constant acceleration, its speed and acceleration limits exact at every sample
(speed is linear within a step, so its norm peaks at a sample), the corridor enforced at the
samples, up to and including the first sample above its height (the crossing put on the
grid: off it by less than one step of 1/20 of the time). Each term must hold (no trajectory
0.5 % faster) and be near what the solver reaches (so a wrong term would be caught: the cell
term before issue 26 is, below)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from foon_drake.motion.bounds import rest_to_rest_time
from foon_drake.motion.schedule.tcp_bounds import (
    BoundModel,
    Column,
    VerticalCorridor,
    exit_time,
    from_rest,
    run_time,
)

pytestmark = pytest.mark.drake

MODEL = BoundModel(v=1.5, a=11.0, joint_scale=1.0, corridor=VerticalCorridor(0.04, 0.002))
N = 20  # steps of the solver's trajectories
BELOW = 0.995  # no trajectory this much faster than a term
NEAR = 1.25  # and one within this factor of it


def _equal(prog, expressions, values) -> None:
    """Elementwise ``expressions == values``."""
    for e, x in zip(expressions, np.broadcast_to(values, np.shape(expressions)), strict=True):
        prog.AddLinearEqualityConstraint(e == float(x))


class PointMass:
    """A TCP trajectory of N steps over T seconds from rest at ``p0``, within the limits."""

    def __init__(self, T: float, p0, model: BoundModel = MODEL):
        from pydrake.solvers import MathematicalProgram

        self.prog = prog = MathematicalProgram()
        self.p = p = prog.NewContinuousVariables(N + 1, 3, "p")
        self.v = v = prog.NewContinuousVariables(N + 1, 3, "v")
        acc = prog.NewContinuousVariables(N, 3, "a")
        dt = T / N
        _equal(prog, p[0], np.asarray(p0, float))
        _equal(prog, v[0], 0.0)
        for k, i in itertools.product(range(N), range(3)):  # exact for constant acceleration
            prog.AddLinearEqualityConstraint(v[k + 1, i] - v[k, i] - dt * acc[k, i] == 0.0)
            step = p[k + 1, i] - p[k, i] - dt * v[k, i] - dt * dt / 2 * acc[k, i]
            prog.AddLinearEqualityConstraint(step == 0.0)
        for k in range(N):
            prog.AddLorentzConeConstraint(np.concatenate([[model.a + 0 * acc[k, 0]], acc[k]]))
        for k in range(N + 1):
            prog.AddLorentzConeConstraint(np.concatenate([[model.v + 0 * v[k, 0]], v[k]]))

    def in_corridor(self, ks, pose, tol: float) -> None:
        """Samples ``ks`` within ``tol`` of the vertical line through ``pose``."""
        for k in ks:
            dx, dy = self.p[k, 0] - float(pose[0]), self.p[k, 1] - float(pose[1])
            self.prog.AddLorentzConeConstraint(np.array([tol + 0 * dx, dx, dy]))

    def solvable(self) -> bool:
        from pydrake.solvers import ClarabelSolver

        return ClarabelSolver().Solve(self.prog).is_success()


def corridor_run_exists(T: float, p0, p1, at_start: bool, at_end: bool) -> bool:
    """Whether some trajectory goes from rest at ``p0`` to rest at ``p1`` in ``T`` keeping
    the corridors: every split of it into the samples up to where it first is above the
    start corridor (sample k0) and from where it last is above the end one (k1) is tried."""
    c = MODEL.corridor
    k0s = range(1, N) if at_start else [0]
    k1s = range(1, N) if at_end else [N]
    for k0, k1 in itertools.product(k0s, k1s):
        if k0 > k1:
            continue
        pm = PointMass(T, p0)
        _equal(pm.prog, pm.p[N], np.asarray(p1, float))
        _equal(pm.prog, pm.v[N], 0.0)
        if at_start:
            pm.in_corridor(range(k0 + 1), p0, c.tolerance)
            pm.prog.AddLinearConstraint(pm.p[k0, 2] >= p0[2] + c.height)
        if at_end:
            pm.in_corridor(range(k1, N + 1), p1, c.tolerance)
            pm.prog.AddLinearConstraint(pm.p[k1, 2] >= p1[2] + c.height)
        if pm.solvable():
            return True
    return False


def column_exit_exists(T: float, column: Column, pose, corridor: bool = True) -> bool:
    """Whether some trajectory from rest at ``pose`` is out of the column after ``T``
    (through any face), keeping the corridor up to where it first is above it (sample k0)."""
    c = MODEL.corridor
    cx, cy = column.centre
    faces = [(0, cx + column.half, 1), (0, cx - column.half, -1)]
    faces += [(1, cy + column.half, 1), (1, cy - column.half, -1), (2, column.top, 1)]
    for (axis, plane, sign), k0 in itertools.product(faces, range(1, N + 1)):
        pm = PointMass(T, pose)
        if corridor:
            pm.in_corridor(range(k0 + 1), pose, c.tolerance)
            pm.prog.AddLinearConstraint(pm.p[k0, 2] >= pose[2] + c.height)
        pm.prog.AddLinearConstraint(sign * (pm.p[N, axis] - plane) >= 0.0)
        if pm.solvable():
            return True
        if not corridor:
            break
    return False


# (start, end, corridor at the start, at the end): stock to cell at the same height, a hop
# between neighbouring cells a level apart, home (above, aside) down into a corridor
RUNS = [
    ([0.35, -0.2, 0.03], [0.45, 0.0, 0.03], True, True),
    ([0.45, 0.0, 0.03], [0.45, 0.08, 0.055], True, True),
    ([0.3, -0.3, 0.25], [0.45, 0.0, 0.03], False, True),
]


@pytest.mark.parametrize(("p0", "p1", "at_start", "at_end"), RUNS)
def test_no_run_between_rests_beats_its_tcp_term(p0, p1, at_start, at_end):
    bound = float(run_time(p0, p1, at_start, at_end, MODEL)[0])
    straight = float(run_time(p0, p1, False, False, MODEL)[0])
    assert bound > straight  # the corridors add to the straight line
    assert not corridor_run_exists(BELOW * bound, p0, p1, at_start, at_end)
    assert corridor_run_exists(NEAR * bound, p0, p1, at_start, at_end)


COLUMN = Column((0.45, 0.0), 0.04, 0.03 + 0.139)


@pytest.mark.parametrize("pose", [[0.45, 0.0, 0.03], [0.45, 0.01, 0.08], [0.46, 0.0, 0.13]])
def test_no_way_out_of_a_column_beats_its_cell_term(pose):
    bound = exit_time(COLUMN, pose, MODEL)
    assert not column_exit_exists(BELOW * bound, COLUMN, pose)
    assert column_exit_exists(NEAR * bound, COLUMN, pose)
    free = exit_time(COLUMN, pose, MODEL, corridor=False)  # any path: the nearest face
    assert not column_exit_exists(BELOW * free, COLUMN, pose, corridor=False)


def test_the_cell_term_before_issue_26_was_not_a_bound():
    """The old term charged the climb to the column top on the way out; a TCP in the corridor
    can leave through a side sooner, which the solver finds."""
    pose = [0.45, 0.0, 0.03]
    old = float(from_rest(COLUMN.top - pose[2], MODEL.v, MODEL.a))
    assert column_exit_exists(0.97 * old, COLUMN, pose)
    assert exit_time(COLUMN, pose, MODEL) < 0.97 * old


def _joint_move_exists(T: float, d: float, v: float, a: float) -> bool:
    """A joint from rest to rest over ``d`` in ``T`` at |v| <= v, |a| <= a (an LP)."""
    from pydrake.solvers import ClarabelSolver, MathematicalProgram

    prog = MathematicalProgram()
    x, dx = prog.NewContinuousVariables(N + 1, "x"), prog.NewContinuousVariables(N + 1, "v")
    ddx = prog.NewContinuousVariables(N, "a")
    dt = T / N
    prog.AddLinearEqualityConstraint(x[0] == 0.0)
    prog.AddLinearEqualityConstraint(x[N] == d)
    prog.AddLinearEqualityConstraint(dx[0] == 0.0)
    prog.AddLinearEqualityConstraint(dx[N] == 0.0)
    for k in range(N):
        prog.AddLinearEqualityConstraint(dx[k + 1] - dx[k] - dt * ddx[k] == 0.0)
        prog.AddLinearEqualityConstraint(x[k + 1] - x[k] - dt * dx[k] - dt * dt / 2 * ddx[k] == 0)
    prog.AddBoundingBoxConstraint(-a, a, ddx)
    prog.AddBoundingBoxConstraint(-v, v, dx)
    return ClarabelSolver().Solve(prog).is_success()


@pytest.mark.parametrize(
    ("d", "v", "a"), [(0.05, 3.14, 15.0), (1.2, 3.14, 20.5), (0.02, 0.025, 0.5)]
)
def test_no_joint_or_finger_move_beats_its_bang_bang_time(d, v, a):
    bound = float(rest_to_rest_time(np.array([d]), np.array([v]), np.array([a]))[0])
    assert not _joint_move_exists(BELOW * bound, d, v, a)
    assert _joint_move_exists(1.1 * bound, d, v, a)

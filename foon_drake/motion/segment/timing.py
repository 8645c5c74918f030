"""Time-optimal timing of a geometric path with TOPPRA (the ``toppra`` package).

The path is the optimiser's B-spline itself (re-splining waypoints would change the path and
could cut corners into collision, docs/motion.md).  toppra's own spline parametrizer
overshoots the acceleration limits by ~9 %, so s(t) is built here from the grid points of
``compute_parameterization``: constant path acceleration per grid interval, i.e. a cubic
Hermite through (s_i, s-dot_i), wrapped in a Drake ``PathParameterizedTrajectory``.

Carrying a component with loose parts on top adds a second-order constraint on the TCP's
acceleration a = J q'(s) s-ddot + (J q''(s) + J-dot q'(s)) s-dot^2, linear in (s-ddot,
s-dot^2): for every direction n_k of a polygon, n_k . a_xy <= safety mu (g + a_z) (the
linearised friction cone of a loose block resting on the carried one).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
import toppra.exceptions
from pydrake.trajectories import (
    PathParameterizedTrajectory,
    PiecewisePolynomial,
    Trajectory,
)

from foon_drake.motion.config import TimingConfig
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.motion.segment.arm_kinematics import ArmChain
from foon_drake.motion.stage_clock import timed


class DrakePath(toppra.interpolator.AbstractGeometricPath):
    """A Drake trajectory (B-spline or line) q(s), s in [start, end], seen by toppra."""

    def __init__(self, path: Trajectory):
        self.path = path
        self._d1 = path.MakeDerivative(1)
        self._d2 = self._d1.MakeDerivative(1)
        self._interval = np.array([path.start_time(), path.end_time()])

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        traj = (self.path, self._d1, self._d2)[order]
        if np.isscalar(path_positions):
            return np.asarray(traj.value(float(path_positions))).reshape(-1)
        ss = np.clip(np.asarray(path_positions, float), *self._interval)
        return np.asarray(traj.vector_values(list(ss))).T

    @property
    def dof(self) -> int:
        return self.path.rows()

    @property
    def path_interval(self) -> np.ndarray:
        return self._interval


_TCP = ((0.0, 0.0, 0.0),)  # the TCP itself, as the one point of a frame


def _point_terms(plant, context, frame, points, q, v, a) -> np.ndarray:
    """(points, 2, 3): the world velocity J v and acceleration J a + J-dot v of points fixed
    in ``frame`` (in its coordinates) at joint (q, v, a), by Drake, one state at a time
    (many states at once: motion/segment/arm_kinematics.py, equal to 1e-12)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    world = plant.world_frame()
    out = np.empty((len(points), 2, 3))
    for i, point in enumerate(points):
        jac = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, frame, np.asarray(point), world, world
        )
        bias = plant.CalcBiasTranslationalAcceleration(
            context, JacobianWrtVariable.kV, frame, np.asarray(point), world, world
        ).reshape(-1)
        out[i, 0] = jac @ v
        out[i, 1] = jac @ a + bias
    return out


class _GridSecondOrder(toppra.constraint.SecondOrderConstraint):
    """A second-order constraint a(s) s-ddot + b(s) s-dot^2 + c(s) in {F w <= g} whose
    a, b, c were computed for one grid (toppra's own class evaluates ``inv_dyn`` three
    times per grid point: with q' and q'' known, one kinematics evaluation gives all three).
    On another grid it falls back to toppra's computation through ``inv_dyn``."""

    def __init__(self, inv_dyn, f, g, dof, grid, a, b, c):
        super().__init__(
            inv_dyn,
            lambda _q: f,
            lambda _q: g,
            dof,
            discretization_scheme=toppra.constraint.DiscretizationType.Collocation,
        )
        self._grid, self._abc, self._fg = np.asarray(grid, float), (a, b, c), (f, g)

    def compute_constraint_params(self, path, gridpoints):
        if len(gridpoints) != len(self._grid) or not np.array_equal(gridpoints, self._grid):
            return super().compute_constraint_params(path, gridpoints)
        a, b, c = self._abc
        f, g = self._fg
        n = len(gridpoints)
        return a, b, c, np.repeat(f[None], n, axis=0), np.repeat(g[None], n, axis=0), None, None


@dataclass
class TcpAccelerationLimit:
    """Friction limit on the TCP acceleration of the arm that carries loose parts."""

    plant: object  # MultibodyPlant
    context: object  # its context
    frame: object  # the TCP frame
    mu: float
    safety: float
    gravity: float
    sides: int = 8

    @cached_property
    def chain(self) -> ArmChain:
        """The arm's kinematic chain to the TCP, read once from the plant."""
        return ArmChain(self.plant, self.frame)

    def accelerations(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(N, 3): the TCP's world acceleration at the joint states (q, q-dot, q-ddot), each
        (N, positions), all at once (the dense check's samples)."""
        return self.chain.terms(q, v, a, _TCP)[:, 0, 1]

    def inv_dyn(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """TCP translational acceleration (world) for joint (q, q-dot, q-ddot)."""
        return _point_terms(self.plant, self.context, self.frame, _TCP, q, v, a)[0, 1]

    def matrix(self) -> tuple[np.ndarray, np.ndarray]:
        """F, g of F w <= g: n_k . w_xy - safety mu w_z <= safety mu g for each side."""
        # n_k . a <= r cos(pi/n) for n directions is the polygon *inscribed* in the circle of
        # radius r, so every vertex (the largest |a_xy| allowed) stays within the friction cone.
        k = self.safety * self.mu * math.cos(math.pi / self.sides)
        rows = []
        for i in range(self.sides):
            th = 2 * math.pi * i / self.sides
            rows.append([math.cos(th), math.sin(th), -k])
        return np.array(rows), np.full(self.sides, k * self.gravity)

    def horizontal_ratios(self, acc: np.ndarray) -> np.ndarray:
        """(N,): :meth:`horizontal_ratio` of each row of ``acc`` (N, 3)."""
        cap = self.safety * self.mu * (self.gravity + acc[:, 2])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.hypot(acc[:, 0], acc[:, 1]) / cap
        return np.where(cap > 0, ratio, math.inf)

    def horizontal_ratio(self, acc: np.ndarray) -> float:
        """|a_xy| / (safety mu (g + a_z)): <= 1 means the loose parts stay put."""
        cap = self.safety * self.mu * (self.gravity + acc[2])
        return float(np.hypot(acc[0], acc[1]) / cap) if cap > 0 else math.inf

    def path_terms(self, geo: DrakePath, grid: np.ndarray) -> np.ndarray:
        """(grid, 2, 3): the TCP's J q' and J q'' + J-dot q' at the grid points (its
        acceleration is (J q') s-ddot + (J q'' + J-dot q') s-dot^2)."""
        q, qs, qss = geo(grid), geo(grid, 1), geo(grid, 2)
        return self.chain.terms(q, qs, qss, _TCP)[:, 0]

    def constraint(self, dof: int, geo: DrakePath, grid: np.ndarray):
        f, g = self.matrix()
        terms = self.path_terms(geo, grid)
        # a s-ddot + b s-dot^2 + c: the TCP acceleration (c = 0: no motion, no acceleration)
        return _GridSecondOrder(
            self.inv_dyn, f, g, dof, grid, terms[:, 0], terms[:, 1], np.zeros((len(grid), 3))
        )


def _icosphere(subdivisions: int = 1) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """Unit vertices and triangles of a subdivided icosahedron."""
    t = (1 + 5**0.5) / 2
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
        (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
        (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
        (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    pts = [np.array(v, float) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        mid: dict[tuple[int, int], int] = {}

        def middle(i: int, j: int, mid: dict = mid) -> int:
            key = (min(i, j), max(i, j))
            if key not in mid:
                m = pts[i] + pts[j]
                pts.append(m / np.linalg.norm(m))
                mid[key] = len(pts) - 1
            return mid[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(pts), faces


def ball_polytope(subdivisions: int = 1) -> tuple[np.ndarray, float]:
    """Directions n_k and a scale r such that {a : n_k . a <= r} lies inside the unit ball.

    The polytope {n_k . a <= 1} circumscribes the unit ball; its vertices (one per triangle
    of the icosphere, where three of its planes meet) are its farthest points, so scaling by
    1 / (the largest vertex norm) puts it inside the ball: a linear constraint that
    guarantees |a| <= a_max, at the price of r in the worst direction (0.934 with 42
    directions, 0.982 with the 162 used here).
    """
    normals, faces = _icosphere(subdivisions)
    far = max(float(np.linalg.norm(np.linalg.solve(normals[list(f)], np.ones(3)))) for f in faces)
    return normals, 1.0 / far


BALL_NORMALS, BALL_SCALE = ball_polytope(2)


@dataclass
class CartesianLimit:
    """ABB's Cartesian limits on one arm: the speed and the acceleration of the TCP and of
    the centres of the blocks it carries (points fixed in the TCP frame) stay within
    ``max_speed`` and ``max_acceleration`` (times ``margin``).

    For TOPPRA both are second-order constraints on the path: a point P moves with
    v_P = J_P q' s-dot and a_P = J_P q' s-ddot + (J_P q'' + J-dot_P q') s-dot^2.  The speed
    enters as |v_P|^2 = |J_P q'|^2 s-dot^2 <= v_max^2 (exact); the acceleration as
    n_k . a_P <= r a_max over the directions of :data:`BALL_NORMALS` (a polytope inside the
    ball of radius a_max, so the bound holds in every direction).
    """

    plant: object  # MultibodyPlant
    context: object
    frame: object  # the TCP frame
    points: tuple[tuple[float, float, float], ...]  # in the TCP frame; (0, 0, 0) is the TCP
    max_speed: float
    max_acceleration: float

    @cached_property
    def chain(self) -> ArmChain:
        """The arm's kinematic chain to the TCP, read once from the plant."""
        return ArmChain(self.plant, self.frame)

    def kinematics_many(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(N, points, 2, 3): each point's world velocity and acceleration at the joint
        states (q, v, a), each (N, positions), all at once (motion/segment/arm_kinematics.py:
        the dense check's samples, TOPPRA's path terms, the optimiser's constraint)."""
        return self.chain.terms(q, v, a, self.points)

    def kinematics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(points, 2, 3): each point's world velocity and acceleration at one state, by
        Drake (the reference the batched kinematics are tested against)."""
        return _point_terms(self.plant, self.context, self.frame, self.points, q, v, a)

    def inv_dyn(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Per point: |v_P|^2 and a_P (quadratic in v, linear in a: toppra's form)."""
        k = self.kinematics(q, v, a)
        return np.concatenate([[float(x[0] @ x[0]), *x[1]] for x in k])

    def matrix(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.points)
        m = len(BALL_NORMALS)
        f = np.zeros((n * (1 + m), 4 * n))
        g = np.empty(n * (1 + m))
        for i in range(n):
            r0 = i * (1 + m)
            f[r0, 4 * i] = 1.0
            g[r0] = (margin * self.max_speed) ** 2
            f[r0 + 1 : r0 + 1 + m, 4 * i + 1 : 4 * i + 4] = BALL_NORMALS
            g[r0 + 1 : r0 + 1 + m] = margin * self.max_acceleration * BALL_SCALE
        return f, g

    def path_terms(self, geo: DrakePath, grid: np.ndarray) -> np.ndarray:
        """(grid, points, 2, 3): each point's J q' and J q'' + J-dot q' at the grid points.
        Along q(s(t)) a point moves with v = (J q') s-dot and a = (J q') s-ddot +
        (J q'' + J-dot q') s-dot^2 (J-dot q' is quadratic in q'), so these two terms per grid
        point give both the TOPPRA constraint and the check of a timing (one kinematics
        evaluation per grid point)."""
        q, qs, qss = geo(grid), geo(grid, 1), geo(grid, 2)
        return self.kinematics_many(q, qs, qss)

    def constraint(self, dof: int, margin: float, grid: np.ndarray, terms: np.ndarray):
        """The limits as TOPPRA's second-order constraint on ``grid`` (``terms`` from
        :meth:`path_terms` on it): per point [|v|^2, a] = a s-ddot + b s-dot^2 + c with
        a = [0, J q'], b = [|J q'|^2, J q'' + J-dot q'], c = 0."""
        f, g = self.matrix(margin)
        first, second = terms[:, :, 0], terms[:, :, 1]  # (grid, points, 3)
        n = len(grid)
        a = np.concatenate([np.zeros((n, len(self.points), 1)), first], axis=2)
        b = np.concatenate([np.sum(first**2, axis=2, keepdims=True), second], axis=2)
        a, b = a.reshape(n, -1), b.reshape(n, -1)
        return _GridSecondOrder(self.inv_dyn, f, g, dof, grid, a, b, np.zeros_like(a))

    def satisfied(self, terms: np.ndarray, grid: np.ndarray, sd: np.ndarray, margin: float) -> bool:
        """Whether a timing (s-dot at the grid points, constant s-ddot between them) keeps
        every point within the limits at every grid point, on both sides of it - the polytope
        too: |a| <= r a_max implies n_k . a <= r a_max.  ``terms``: :meth:`path_terms`."""
        sd = np.maximum(sd, 0.0)
        sdd = np.diff(sd**2) / (2.0 * np.diff(grid))
        first, second = terms[:, :, 0], terms[:, :, 1]  # (grid, points, 3)
        v_cap = margin * self.max_speed
        a_cap = margin * self.max_acceleration * BALL_SCALE
        if np.max(np.linalg.norm(first * sd[:, None, None], axis=2)) > v_cap:
            return False
        before = np.concatenate([sdd[:1], sdd])  # s-ddot of the interval left of each point
        after = np.concatenate([sdd, sdd[-1:]])  # and right of it (one interval at the ends)
        for acc in (before, after):
            a = first * acc[:, None, None] + second * (sd**2)[:, None, None]
            if np.max(np.linalg.norm(a, axis=2)) > a_cap:
                return False
        return True

    def ratios(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[float, float]:
        """The largest point speed and acceleration (m/s, m/s^2) over the samples (q, v, a),
        each (N, positions) or one state."""
        k = self.kinematics_many(q, v, a)
        return float(np.max(np.linalg.norm(k[:, :, 0], axis=2))), float(
            np.max(np.linalg.norm(k[:, :, 1], axis=2))
        )


@dataclass
class Timing:
    """A timed segment: q(t) = path(s(t)), and how it was obtained."""

    trajectory: PathParameterizedTrajectory
    duration: float
    seconds: float  # wall time of TOPPRA
    gridpoints: int


def _time_scaling(ss: np.ndarray, sd: np.ndarray) -> PiecewisePolynomial:
    """s(t) with constant s-ddot on each grid interval (cubic Hermite through (s, s-dot))."""
    sd = np.maximum(sd, 0.0)
    ds = np.diff(ss)
    dt = 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-12)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return PiecewisePolynomial.CubicHermite(t, ss.reshape(1, -1), sd.reshape(1, -1))


def gridpoints_for(path: Trajectory, n: int) -> np.ndarray:
    return np.linspace(path.start_time(), path.end_time(), max(n, 10) + 1)


@timed("toppra")
def parameterize(
    path: Trajectory,
    v_max: np.ndarray,
    a_max: np.ndarray,
    config: TimingConfig,
    *,
    tcp_limit: TcpAccelerationLimit | None = None,
    cartesian: CartesianLimit | None = None,
    gridpoints: np.ndarray | None = None,
) -> Timing | Failure:
    """Time-optimal rest-to-rest timing of ``path`` under joint velocity/acceleration limits
    (times ``config.limit_margin``), optionally ABB's Cartesian limits (``cartesian``, with
    the same margin) and the carried-parts friction limit.
    When TOPPRA finds no parameterisation the result is a ``TIMING`` failure naming toppra's
    return code; errors that are not TOPPRA's own propagate."""
    start = time.perf_counter()
    m = config.limit_margin
    vlim = np.column_stack([-v_max * m, v_max * m])
    alim = np.column_stack([-a_max * m, a_max * m])
    constraints = [
        toppra.constraint.JointVelocityConstraint(vlim),
        toppra.constraint.JointAccelerationConstraint(
            alim, discretization_scheme=toppra.constraint.DiscretizationType.Collocation
        ),
    ]
    geo = DrakePath(path)
    grid = np.asarray(
        gridpoints if gridpoints is not None else gridpoints_for(path, config.gridpoints), float
    )
    if tcp_limit is not None:
        constraints.append(tcp_limit.constraint(geo.dof, geo, grid))
    sd = _solve(constraints, geo, grid)
    # The Cartesian constraint is costly to solve with: solve without it first; where that
    # optimum already satisfies it at every grid point (TOPPRA imposes constraints only
    # there), it is also the optimum with it.  Else solve with it.
    if cartesian is not None:
        terms = cartesian.path_terms(geo, grid)
        if not (isinstance(sd, np.ndarray) and cartesian.satisfied(terms, grid, sd, m)):
            sd = _solve([*constraints, cartesian.constraint(geo.dof, m, grid, terms)], geo, grid)
    if isinstance(sd, Failure):
        return sd
    scaling = _time_scaling(grid, sd)
    traj = PathParameterizedTrajectory(path, scaling)
    return Timing(traj, traj.end_time() - traj.start_time(), time.perf_counter() - start, len(grid))


def _solve(constraints: list, geo: DrakePath, grid: np.ndarray) -> np.ndarray | Failure:
    """TOPPRA's s-dot at the grid points, rest to rest (or a TIMING failure)."""
    try:
        algo = toppra.algorithm.TOPPRA(constraints, geo, gridpoints=grid)
        _sdd, sd, _v = algo.compute_parameterization(0.0, 0.0)
    except toppra.exceptions.ToppraError as exc:
        return Failure(FailureKind.TIMING, f"TOPPRA failed: {exc}")
    if sd is None or not np.all(np.isfinite(sd)):
        code = algo.problem_data.return_code
        return Failure(FailureKind.TIMING, f"TOPPRA failed ({getattr(code, 'name', code)})")
    return np.asarray(sd, float)


def drake_toppra_duration(
    path: Trajectory, plant, v_max: np.ndarray, a_max: np.ndarray, gridpoints: np.ndarray
) -> float | None:
    """The same problem solved by Drake's own ``Toppra`` (a cross-check for tests)."""
    from pydrake.multibody.optimization import Toppra

    toppra_drake = Toppra(path, plant, gridpoints)
    toppra_drake.AddJointVelocityLimit(-v_max, v_max)
    toppra_drake.AddJointAccelerationLimit(-a_max, a_max)
    s = toppra_drake.SolvePathParameterization()
    if s is None:
        return None
    return float(s.end_time() - s.start_time())

"""ABB's Cartesian limits as constraints of a ``KinematicTrajectoryOptimization``.

TOPPRA times every path under the TCP's speed and acceleration limits (timing.CartesianLimit),
but the optimiser only knows the joint limits: on the paper plans its whole-run paths moved
the TCP at up to 1.5 m/s and 11 m/s^2 where TOPPRA then had to slow down, 8-12 % of the
run's time (docs/motion.md, "Whole-run optimisation").  :func:`add_tcp_limits` gives the
optimiser the same limits at a few normalised times ``u``: with the optimiser's B-spline
q(u) = sum_j B_j(u) c_j on [0, 1] and its duration T, at time u T

    v = q'(u) / T,   a = q''(u) / T^2,
    v_P = J_P(q) v,  a_P = J_P(q) a + J-dot_P(q, v) v      (P: the TCP, the carried blocks)

and |v_P|^2 <= v_max^2, |a_P|^2 <= a_max^2, as one constraint on the arm's entries of the
control points that are not zero at u and on T.  Its gradient: d/da exact (J_P), d/dv of
the bias by central differences (exact: the bias is quadratic in v), d/dq by forward
differences.
"""

from __future__ import annotations

import numpy as np

FD_STEP_Q = 1e-6  # rad, forward differences in q
FD_STEP_V = 1e-2  # rad/s, central differences in v (exact for the bias, quadratic in v)


class TcpLimitsAt:
    """The Cartesian limits at one normalised time of the optimiser's B-spline."""

    def __init__(self, cartesian, q_fixed, arm_indices, weights, margin: float):
        """``cartesian``: timing.CartesianLimit (plant, context, frame, points, limits);
        ``q_fixed``: the full position vector (the other arm's entries stay there);
        ``weights``: (B_j, B'_j, B''_j) of the control points that are active at u."""
        self.lim = cartesian
        self.q_fixed = np.asarray(q_fixed, float)
        self.idx = np.asarray(arm_indices)
        self.w0, self.w1, self.w2 = (np.asarray(w, float) for w in weights)
        self.k = len(self.w0)  # active control points
        self.v_cap = (margin * cartesian.max_speed) ** 2
        self.a_cap = (margin * cartesian.max_acceleration) ** 2
        from pydrake.multibody.tree import JacobianWrtVariable

        plant = cartesian.plant
        world = plant.world_frame()
        self._drake = (plant, cartesian.context, cartesian.frame, world, JacobianWrtVariable.kV)
        self._points = [np.asarray(p, float) for p in cartesian.points]
        self._q = self.q_fixed.copy()
        self._v = np.zeros_like(self._q)

    def upper(self) -> np.ndarray:
        n = len(self.lim.points)
        return np.array([self.v_cap, self.a_cap] * n)

    def _state(self, x: np.ndarray):
        """(q (7), q' / T (7), q'' / T^2 (7), q-dot wrt u, q-ddot wrt u) from the variables
        [c_j (7 each, active j in order), T]."""
        cps = x[:-1].reshape(self.k, len(self.idx))
        t = x[-1]
        q = self.w0 @ cps
        qu = self.w1 @ cps
        quu = self.w2 @ cps
        return q, qu / t, quu / t**2, qu, quu

    def _set(self, q: np.ndarray | None, v: np.ndarray) -> None:
        plant, ctx = self.lim.plant, self.lim.context
        if q is not None:
            self._q[self.idx] = q
            plant.SetPositions(ctx, self._q)
        self._v[self.idx] = v
        plant.SetVelocities(ctx, self._v)

    def _terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points, 3, 7) Jacobians of the points' velocities wrt the arm's joints, and
        (points, 3) their bias accelerations at (q, v)."""
        self._set(q, v)
        plant, ctx, frame, world, kv = self._drake
        jac = np.empty((len(self._points), 3, len(self.idx)))
        for i, p in enumerate(self._points):
            jac[i] = plant.CalcJacobianTranslationalVelocity(ctx, kv, frame, p, world, world)[
                :, self.idx
            ]
        return jac, self._bias_here()

    def _bias_here(self) -> np.ndarray:
        """(points, 3) bias accelerations at the context's (q, v)."""
        plant, ctx, frame, world, kv = self._drake
        return np.array(
            [
                plant.CalcBiasTranslationalAcceleration(ctx, kv, frame, p, world, world).reshape(-1)
                for p in self._points
            ]
        )

    def values(self, x: np.ndarray) -> np.ndarray:
        q, v, a, _, _ = self._state(x)
        jac, bias = self._terms(q, v)
        return _squares(jac @ v, jac @ a + bias)

    def gradient(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, d values / d x)."""
        q, v, a, qu, quu = self._state(x)
        t = x[-1]
        jac, bias = self._terms(q, v)
        vp = jac @ v  # (points, 3)
        ap = jac @ a + bias
        n, dof = len(self.lim.points), len(self.idx)
        # d v_P / d(q, v), d a_P / d(q, v, a)
        dvp_dq = np.empty((n, 3, dof))
        dap_dq = np.empty((n, 3, dof))
        for i in range(dof):
            dq = np.zeros(dof)
            dq[i] = FD_STEP_Q
            j2, b2 = self._terms(q + dq, v)
            dvp_dq[:, :, i] = (j2 @ v - vp) / FD_STEP_Q
            dap_dq[:, :, i] = (j2 @ a + b2 - ap) / FD_STEP_Q
        # the bias is quadratic in v: b(v + h e_i) = b(v) + h db/dv_i + h^2 b(e_i), so
        # db/dv_i = (b(v + h e_i) - b(v - h e_i)) / 2h exactly (positions set once)
        self._set(q, v)
        dap_dv = np.empty((n, 3, dof))
        for i in range(dof):
            dv = np.zeros(dof)
            dv[i] = FD_STEP_V
            self._set(None, v + dv)
            up = self._bias_here()
            self._set(None, v - dv)
            dap_dv[:, :, i] = (up - self._bias_here()) / (2 * FD_STEP_V)
        # squared norms: d|w|^2 = 2 w . dw
        gs_q = 2 * np.einsum("pk,pki->pi", vp, dvp_dq)
        gs_v = 2 * np.einsum("pk,pki->pi", vp, jac)
        ga_q = 2 * np.einsum("pk,pki->pi", ap, dap_dq)
        ga_v = 2 * np.einsum("pk,pki->pi", ap, dap_dv)
        ga_a = 2 * np.einsum("pk,pki->pi", ap, jac)
        # chain to the variables: q = w0 c, v = w1 c / T, a = w2 c / T^2 (columns: control
        # point j's 7 entries at j * 7, then T)
        grad = np.empty((2 * n, len(x)))
        dv_dt, da_dt = -qu / t**2, -2 * quu / t**3
        for p in range(n):
            grad[2 * p, :-1] = (np.outer(self.w0, gs_q[p]) + np.outer(self.w1 / t, gs_v[p])).ravel()
            grad[2 * p + 1, :-1] = (
                np.outer(self.w0, ga_q[p])
                + np.outer(self.w1 / t, ga_v[p])
                + np.outer(self.w2 / t**2, ga_a[p])
            ).ravel()
            grad[2 * p, -1] = gs_v[p] @ dv_dt
            grad[2 * p + 1, -1] = ga_v[p] @ dv_dt + ga_a[p] @ da_dt
        return _squares(vp, ap), grad

    def __call__(self, x):
        x = np.asarray(x)
        if x.dtype != object:
            return self.values(x.astype(float))
        from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

        xv = ExtractValue(x).reshape(-1)
        dx = ExtractGradient(x)
        values, grad = self.gradient(xv)
        return InitializeAutoDiff(values.reshape(-1, 1), grad @ dx).reshape(-1)


def _squares(vp: np.ndarray, ap: np.ndarray) -> np.ndarray:
    """[|v_P|^2, |a_P|^2] per point, in the constraint's order."""
    return np.ravel(np.column_stack([np.sum(vp**2, axis=1), np.sum(ap**2, axis=1)]))


def basis_weights(basis, u: float) -> tuple[list[int], np.ndarray]:
    """(the control points active at ``u``, their (B_j, B'_j, B''_j) as a (3, k) array) of a
    scalar B-spline basis on [0, 1]: the spline whose control points are the unit vectors
    has the basis functions as its components."""
    from pydrake.trajectories import BsplineTrajectory

    n = basis.num_basis_functions()
    unit = BsplineTrajectory(basis, [np.eye(n)[:, [j]] for j in range(n)])
    d1 = unit.MakeDerivative(1)
    rows = np.array([x.value(u).reshape(-1) for x in (unit, d1, d1.MakeDerivative(1))])
    active = [j for j in range(n) if np.any(np.abs(rows[:, j]) > 1e-12)]
    return active, rows[:, active]


def add_tcp_limits(kto, cartesian, q_fixed, arm_indices, samples, margin: float) -> None:
    """The Cartesian limits of ``cartesian`` at the normalised times ``samples`` of ``kto``."""
    prog = kto.get_mutable_prog()
    cps = kto.control_points()  # (positions, control points) of decision variables
    idx = np.asarray(arm_indices)
    for u in samples:
        active, w = basis_weights(kto.basis(), float(u))
        c = TcpLimitsAt(cartesian, q_fixed, idx, w, margin)
        variables = np.concatenate([cps[idx, j] for j in active] + [[kto.duration()]])
        upper = c.upper()
        prog.AddConstraint(c, np.full(len(upper), -np.inf), upper, variables, "tcp limits")

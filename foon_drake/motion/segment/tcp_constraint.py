"""ABB's Cartesian limits as constraints of a ``KinematicTrajectoryOptimization``.

TOPPRA times every path under the TCP's speed and acceleration limits (timing.CartesianLimit),
but the optimiser only knows the joint limits: on the paper plans its whole-run paths moved
the TCP at up to 1.5 m/s and 11 m/s^2 where TOPPRA then had to slow down, 8-12 % of the
run's time (docs/motion.md, "Whole-run optimisation").  :func:`add_tcp_limits` gives the
optimiser the same limits at a few normalised times ``u``: with the optimiser's B-spline
q(u) = sum_j B_j(u) c_j on [0, 1] and its duration T, at time u T

    v = q'(u) / T,   a = q''(u) / T^2,
    v_P = J_P(q) v,  a_P = J_P(q) a + J-dot_P(q, v) v      (P: the TCP, the carried blocks)

and |v_P|^2 <= v_max^2, |a_P|^2 <= a_max^2, on the arm's entries of the control points
and on T.  Its gradient: d/da exact (J_P, linear), d/dv by central differences (exact: v_P
is linear and the bias quadratic in v), d/dq by forward differences.
"""

from __future__ import annotations

import numpy as np

FD_STEP_Q = 1e-6  # rad, forward differences in q
FD_STEP_V = 1e-2  # rad/s, central differences in v (exact for the bias, quadratic in v)


class TcpLimitsRun:
    """The Cartesian limits at every normalised time ``samples`` of the optimiser's B-spline
    as one constraint on all of the arm's control points and T: every state - and every
    state of the finite differences - evaluated in one batch by the arm's kinematic chain
    in numpy (motion/segment/arm_kinematics.py, equal to Drake's to 1e-12): one call where
    Drake's Jacobian and bias took two per point, sample and difference."""

    def __init__(self, cartesian, q_fixed, arm_indices, weights, margin: float):
        """``weights``: (samples, 3, control points): (B_j, B'_j, B''_j) at each sample."""
        self.lim = cartesian
        self.q_fixed = np.asarray(q_fixed, float)
        self.idx = np.asarray(arm_indices)
        w = np.asarray(weights, float)
        self.w0, self.w1, self.w2 = w[:, 0], w[:, 1], w[:, 2]  # (S, n)
        self.n = w.shape[2]
        self.v_cap = (margin * cartesian.max_speed) ** 2
        self.a_cap = (margin * cartesian.max_acceleration) ** 2

    def upper(self) -> np.ndarray:
        return np.tile([self.v_cap, self.a_cap], len(self.w0) * len(self.lim.points))

    def _state(self, x: np.ndarray):
        cps = x[:-1].reshape(self.n, len(self.idx))
        t = x[-1]
        qu, quu = self.w1 @ cps, self.w2 @ cps
        return self.w0 @ cps, qu / t, quu / t**2, qu, quu

    def _kinematics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(N, points, 2, 3) for the arm's (N, 7) joint states."""
        full = np.tile(self.q_fixed, (3, len(q), 1))
        full[1:] = 0.0
        full[0][:, self.idx], full[1][:, self.idx], full[2][:, self.idx] = q, v, a
        return self.lim.kinematics_many(full[0], full[1], full[2])

    def values(self, x: np.ndarray) -> np.ndarray:
        q, v, a, _, _ = self._state(x)
        k = self._kinematics(q, v, a)
        return _squares_run(k[:, :, 0], k[:, :, 1])

    def gradient(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, d values / d x): forward differences in q, central in v (exact: the
        velocity is linear and the bias quadratic in v), exact in a (linear)."""
        q, v, a, qu, quu = self._state(x)
        t = x[-1]
        s, dof = q.shape
        eye = np.eye(dof)
        # the batch: base, q + h e_i, v + h e_i, v - h e_i (each for every sample)
        qs = np.concatenate([q[None], q[None] + FD_STEP_Q * eye[:, None], *[q[None]] * 2 * dof])
        vs = np.concatenate(
            [v[None], *[v[None]] * dof, v[None] + FD_STEP_V * eye[:, None],
             v[None] - FD_STEP_V * eye[:, None]]
        )  # fmt: skip
        k = self._kinematics(
            qs.reshape(-1, dof), vs.reshape(-1, dof), np.tile(a, (1 + 3 * dof, 1))
        ).reshape(1 + 3 * dof, s, -1, 2, 3)
        vp, ap = k[0, :, :, 0], k[0, :, :, 1]  # (S, P, 3)
        dvp_dq = np.moveaxis((k[1 : 1 + dof, :, :, 0] - vp) / FD_STEP_Q, 0, -1)  # (S, P, 3, 7)
        dap_dq = np.moveaxis((k[1 : 1 + dof, :, :, 1] - ap) / FD_STEP_Q, 0, -1)
        plus, minus = k[1 + dof : 1 + 2 * dof], k[1 + 2 * dof :]
        jac = np.moveaxis((plus[..., 0, :] - minus[..., 0, :]) / (2 * FD_STEP_V), 0, -1)
        dap_dv = np.moveaxis((plus[..., 1, :] - minus[..., 1, :]) / (2 * FD_STEP_V), 0, -1)
        gs_q = 2 * np.einsum("spk,spki->spi", vp, dvp_dq)
        gs_v = 2 * np.einsum("spk,spki->spi", vp, jac)
        ga_q = 2 * np.einsum("spk,spki->spi", ap, dap_dq)
        ga_v = 2 * np.einsum("spk,spki->spi", ap, dap_dv)
        ga_a = 2 * np.einsum("spk,spki->spi", ap, jac)
        n_pts = vp.shape[1]
        grad = np.zeros((s, n_pts, 2, self.n * dof + 1))
        w0, w1, w2 = (
            self.w0[:, None, :, None],
            self.w1[:, None, :, None] / t,
            self.w2[:, None, :, None] / t**2,
        )
        grad[:, :, 0, :-1] = (w0 * gs_q[:, :, None] + w1 * gs_v[:, :, None]).reshape(s, n_pts, -1)
        grad[:, :, 1, :-1] = (
            w0 * ga_q[:, :, None] + w1 * ga_v[:, :, None] + w2 * ga_a[:, :, None]
        ).reshape(s, n_pts, -1)
        dv_dt, da_dt = -qu / t**2, -2 * quu / t**3  # (S, 7)
        grad[:, :, 0, -1] = np.einsum("spi,si->sp", gs_v, dv_dt)
        grad[:, :, 1, -1] = np.einsum("spi,si->sp", ga_v, dv_dt) + np.einsum(
            "spi,si->sp", ga_a, da_dt
        )
        return _squares_run(vp, ap), grad.reshape(s * n_pts * 2, -1)

    def __call__(self, x):
        x = np.asarray(x)
        if x.dtype != object:
            return self.values(x.astype(float))
        from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

        xv = ExtractValue(x).reshape(-1)
        dx = ExtractGradient(x)
        values, grad = self.gradient(xv)
        return InitializeAutoDiff(values.reshape(-1, 1), grad @ dx).reshape(-1)


def _squares_run(vp: np.ndarray, ap: np.ndarray) -> np.ndarray:
    """[|v_P|^2, |a_P|^2] per sample and point, in the constraint's order."""
    return np.stack([np.sum(vp**2, -1), np.sum(ap**2, -1)], -1).reshape(-1)


def basis_weights_all(basis, samples) -> np.ndarray:
    """(samples, 3, control points): every basis function's value and first two
    derivatives at each normalised time."""
    from pydrake.trajectories import BsplineTrajectory

    n = basis.num_basis_functions()
    unit = BsplineTrajectory(basis, [np.eye(n)[:, [j]] for j in range(n)])
    d1 = unit.MakeDerivative(1)
    curves = (unit, d1, d1.MakeDerivative(1))
    return np.array([[c.value(float(u)).reshape(-1) for c in curves] for u in samples])


def add_tcp_limits(kto, cartesian, q_fixed, arm_indices, samples, margin: float) -> None:
    """The Cartesian limits of ``cartesian`` at the normalised times ``samples`` of ``kto``,
    as one constraint (:class:`TcpLimitsRun`)."""
    prog = kto.get_mutable_prog()
    cps = kto.control_points()  # (positions, control points) of decision variables
    idx = np.asarray(arm_indices)
    c = TcpLimitsRun(cartesian, q_fixed, idx, basis_weights_all(kto.basis(), samples), margin)
    variables = np.concatenate([cps[idx, j] for j in range(cps.shape[1])] + [[kto.duration()]])
    upper = c.upper()
    prog.AddConstraint(c, np.full(len(upper), -np.inf), upper, variables, "tcp limits")

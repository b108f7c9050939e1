"""Guard for the optimised hot path of cpf_sim.dynamics: Dynamics.step must agree with a
straightforward, unoptimised re-implementation of the model (dense Udwadia-Kalaba with
np.linalg.solve, explicit SO(3) errors, textbook RK4), written here from the module docstring."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets
from cpf_sim.attitude import desired_attitude, limit_forces
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state
from sim_testutil import flown_state, paper_params, random_params

LOAD0 = np.array([0.0, 0.0, -10.0])


def _vee(M):
    return np.array([M[2, 1], M[0, 2], M[1, 0]])


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def reference_rhs(P, y, fl, b3d, yaw, r):
    """dy/dt with all wires taut; y = (p (N,3), pl (3,), v, vl, R (N,3,3), w (N,3))."""
    n = P.n_uav
    p, pl, v, vl, R, w = y
    g = P.gravity * np.array([0.0, 0.0, 1.0])
    Rd = desired_attitude(b3d, yaw)
    # UAV accelerations without the wires, and attitude loop
    a_u = np.zeros((n + 1, 3))
    wdot = np.zeros((n, 3))
    for i in range(n):
        b3 = R[i][:, 2]
        T = max(0.0, -fl[i] @ b3)
        a_u[i] = (-T * b3 - P.drag[i] * v[i]) / P.mass[i] + g
        c, s = math.cos(yaw[i]), math.sin(yaw[i])
        bx, by, bz = b3d[i]
        nu2 = 1.0 / (bz * bz + (c * bx + s * by) ** 2)
        wd = np.array([0.0, 0.0, r[i] * bz * nu2])
        eR = 0.5 * _vee(Rd[i].T @ R[i] - R[i].T @ Rd[i])
        ew = w[i] - R[i].T @ Rd[i] @ wd
        kR = P.att_natural_frequency[i] ** 2
        kW = 2.0 * P.att_damping_ratio[i] * P.att_natural_frequency[i]
        J = np.diag(P.inertia[i])
        tauM = J @ (-kR * eR - kW * ew)
        wdot[i] = np.linalg.solve(J, _skew(J @ w[i]) @ w[i] + tauM)
    a_u[n] = g
    # Udwadia-Kalaba: A qdd = b with g_i = |L_i|^2 - d_i^2, Baumgarte stabilised
    A = np.zeros((n, 3 * n + 3))
    b = np.zeros(n)
    om, ze = P.baumgarte_omega, P.baumgarte_zeta
    for i in range(n):
        L, Ld = p[i] - pl, v[i] - vl
        A[i, 3 * i:3 * i + 3] = 2 * L
        A[i, 3 * n:] = -2 * L
        gi, gdi = L @ L - P.wire_length[i] ** 2, 2 * L @ Ld
        b[i] = -2 * Ld @ Ld - 2 * ze * om * gdi - om * om * gi
    minv = np.repeat(np.concatenate([1.0 / P.mass, [1.0 / P.load_mass]]), 3)
    lam = np.linalg.solve((A * minv) @ A.T, b - A @ a_u.ravel())
    acc = a_u.ravel() + minv * (A.T @ lam)
    dR = np.array([R[i] @ _skew(w[i]) for i in range(n)])
    return (v, vl, acc[:3 * n].reshape(n, 3), acc[3 * n:], dR, wdot), 2.0 * lam


def reference_step(P, state, force, yaw_rate):
    """One RK4 step of P.dt (one sub-step), commands held; returns (flat x, mu at the new state)."""
    n = P.n_uav
    fl, b3d, _, _ = limit_forces(P, force)
    r = np.clip(yaw_rate, -P.max_yaw_rate, P.max_yaw_rate)
    y0 = (state.p.copy(), state.pl.copy(), state.v.copy(), state.vl.copy(), state.R.copy(),
          state.w.copy())
    h = P.dt

    def add(y, k, c):
        return tuple(a + c * b for a, b in zip(y, k))

    k1, _ = reference_rhs(P, y0, fl, b3d, state.yaw_sp, r)
    k2, _ = reference_rhs(P, add(y0, k1, h / 2), fl, b3d, state.yaw_sp + r * h / 2, r)
    k3, _ = reference_rhs(P, add(y0, k2, h / 2), fl, b3d, state.yaw_sp + r * h / 2, r)
    k4, _ = reference_rhs(P, add(y0, k3, h), fl, b3d, state.yaw_sp + r * h, r)
    y = tuple(a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y0, k1, k2, k3, k4))
    R = np.array([1.5 * Ri - 0.5 * Ri @ Ri.T @ Ri for Ri in y[4]])
    y = y[:4] + (R, y[5])
    _, mu = reference_rhs(P, y, fl, b3d, state.yaw_sp + r * h, r)
    x = np.concatenate([y[0].ravel(), y[1], y[2].ravel(), y[3], y[4].ravel(), y[5].ravel()])
    return x, mu


@pytest.mark.parametrize('n,seed', [(1, 0), (3, 1), (3, 2), (5, 3), (12, 4)])
def test_step_matches_reference_implementation(n, seed):
    rng = np.random.default_rng(seed)
    P = random_params(n, rng)
    assert P.substeps == 1
    # perturb the state off the hover (velocities, rates, small attitude error) to exercise
    # every term, keeping the wires taut
    dyn, s, f = flown_state(P, rng, 20, 0.2)
    assert s.taut.all() and s.slack_transitions == 0
    for _ in range(5):
        cmd = (f + rng.normal(0, 0.2, (n, 3)), rng.normal(0, 0.5, n))
        x_ref, mu_ref = reference_step(P, s, *cmd)
        s_new, info = dyn.step(s, cmd)
        scale = np.maximum(1.0, np.abs(x_ref))
        assert np.max(np.abs(s_new.x - x_ref) / scale) < 1e-11
        L = s_new.p - s_new.pl
        np.testing.assert_allclose(info.cable_force, mu_ref[:, None] * L, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(info.tension, -mu_ref * np.linalg.norm(L, axis=1), rtol=1e-9, atol=1e-9)
        s = s_new


def test_step_does_not_alias_buffers():
    """States returned by successive steps are independent arrays (the integrator reuses work
    buffers internally)."""
    P = paper_params(3)
    rho = formation_offsets(np.full(3, math.radians(60.0)), 2 * np.pi * np.arange(3) / 3, P.wire_length)
    s0, f = hover_state(P, LOAD0 + rho, LOAD0)
    dyn = Dynamics(P)
    s1, i1 = dyn.step(s0, (f + 1.0, np.zeros(3)))
    x1, t1 = s1.x.copy(), i1.tension.copy()
    s2, i2 = dyn.step(s1, (f - 1.0, np.zeros(3)))
    np.testing.assert_array_equal(s1.x, x1)
    np.testing.assert_array_equal(i1.tension, t1)
    assert not np.shares_memory(s1.x, s2.x) and not np.shares_memory(s0.x, s1.x)

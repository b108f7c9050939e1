"""Coordination of the path parameters over the communication graph (paper Sec. V, eq. 50).

Pure numpy, no rclpy. ERRATA (50): the law uses gamma, not gamma_dot,

    v_tilde = -K1 L gamma - K2 (gamma_dot - v_L 1 + K1 L gamma),

and agent i evaluates its row from its own gamma_i and its neighbours' gamma_j:

    (L gamma)_i = sum_{j in N_i} (gamma_i - gamma_j),
    v_tilde_i   = -k1 (L gamma)_i - k2 (eta_i + k1 (L gamma)_i),   eta_i = gamma_dot_i - v_L(gamma_i).

Integration of the agent's own (gamma, gamma_dot) over one node step (`propagate_gamma`)
-------------------------------------------------------------------------------------------
The gamma dynamics (44) with (50) are stiff: about s^2 + (k_eta + k2) s + k1 (1 + k2) deg_i = 0,
|s| ~ 100 rad/s for 12 UAVs on the complete graph, so explicit Euler at 10 ms diverges. Over the
step [t_k, t_k + dt] the agent therefore solves its own gamma ODE EXACTLY (matrix exponential of
a 4x4 affine system) with:
  * the plant state held: h3 of the controller evaluated at step k and held (it is O(|z|), smooth);
  * v_L linearised at gamma_k: v_L(gamma) = v_L(gamma_k) + v_L'(gamma_k) (gamma - gamma_k);
  * the neighbours predicted to first order from what they published at step k,
    gamma_j(t_k + s) = gamma_j + gamma_dot_j s  (a zero-order hold of gamma_j would bias every
    agent backwards by deg_i gamma_dot dt / 2 in (L gamma)_i: at 3 m/s that is an eta offset
    of about -0.5 m/s; the first-order hold has an O(gamma_ddot dt^2) error that cancels once
    the agents are synchronised).
The resulting distributed map is stable on every graph (its spectrum matches exp(s dt) of the
continuous coupled system, see the tests for the complete graph of 12).
"""
from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np

from .controller import Gains


def laplacian_row_sum(gamma_i: float, neighbor_gammas: Iterable[float]) -> float:
    """(L gamma)_i = sum over neighbours j of (gamma_i - gamma_j)."""
    return float(sum(gamma_i - float(g) for g in neighbor_gammas))


def v_tilde_row(gamma_i: float, gamma_dot_i: float, v_L_i: float,
                neighbor_gammas: Iterable[float], k1: float, k2: float) -> float:
    """Coordination input of agent i, eq. (50) in the gamma form (ERRATA) [m/s^2]."""
    lg = laplacian_row_sum(gamma_i, neighbor_gammas)
    eta = float(gamma_dot_i) - float(v_L_i)
    return -k1 * lg - k2 * (eta + k1 * lg)


# ---------------------------------------------------------------------------------------------
# Vectorised consensus-only model (no plant: h3 = 0), for analysis and tests.

ProfileFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def constant_profile(speed: float) -> ProfileFn:
    def f(gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.asarray(gamma, dtype=float)
        return np.full_like(g, speed), np.zeros_like(g)
    return f


def consensus_rhs(gamma: np.ndarray, gamma_dot: np.ndarray, lap: np.ndarray, profile: ProfileFn,
                  gains: Gains) -> tuple[np.ndarray, np.ndarray]:
    """Time derivative of (gamma, gamma_dot) of all agents for (44) with h3 = 0 and (50)."""
    vl, dvl = profile(gamma)
    lg = lap @ gamma
    eta = gamma_dot - vl
    v_tilde = -gains.k1 * lg - gains.k2 * (eta + gains.k1 * lg)
    return gamma_dot, -gains.k_eta * eta + dvl * gamma_dot + v_tilde


def simulate_consensus(gamma0: Sequence[float], lap: np.ndarray, profile: ProfileFn, gains: Gains, *,
                       t_end: float, dt: float,
                       gamma_dot0: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous-time consensus-only model integrated by RK4 with step dt [s] up to t_end [s];
    gamma_dot0 defaults to v_L(gamma0). Returns (t, gamma[k, i], gamma_dot[k, i])."""
    g = np.asarray(gamma0, dtype=float).copy()
    gd = profile(g)[0].copy() if gamma_dot0 is None else np.asarray(gamma_dot0, dtype=float).copy()
    n = int(round(t_end / dt))
    ts = np.arange(n + 1) * dt
    G = np.empty((n + 1, g.size))
    GD = np.empty((n + 1, g.size))
    G[0], GD[0] = g, gd
    for k in range(n):
        a1, b1 = consensus_rhs(g, gd, lap, profile, gains)
        a2, b2 = consensus_rhs(g + 0.5 * dt * a1, gd + 0.5 * dt * b1, lap, profile, gains)
        a3, b3 = consensus_rhs(g + 0.5 * dt * a2, gd + 0.5 * dt * b2, lap, profile, gains)
        a4, b4 = consensus_rhs(g + dt * a3, gd + dt * b3, lap, profile, gains)
        g = g + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        gd = gd + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
        G[k + 1], GD[k + 1] = g, gd
    return ts, G, GD


# ---------------------------------------------------------------------------------------------
# The agent's own gamma integration over one node step.

def expm_small(z: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring with a degree-12 Taylor series.

    After scaling, ||z / 2^s||_inf <= 0.25, so the truncation error is below 1e-16 relative;
    numpy only (no scipy import, no threaded BLAS call for a 4x4).
    """
    z = np.asarray(z, dtype=float)
    norm = float(np.max(np.sum(np.abs(z), axis=1))) if z.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    zs = z / (2.0 ** s)
    eye = np.eye(z.shape[0])
    term = eye.copy()
    out = eye.copy()
    for k in range(1, 13):
        term = term @ zs / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def _expm_step_matrix(z10: float, z11: float, z12: float, z13: float,
                      dt: float) -> tuple[float, float, float, float]:
    """Entries (0, 1), (0, 3), (1, 1), (1, 3) of expm_small(z) for the matrix of propagate_gamma,

        z = [[0, dt, 0, 0], [z10, z11, z12, z13], [0, 0, 0, dt], [0, 0, 0, 0]],

    by the same algorithm as expm_small (same norm, scaling, degree-12 Taylor series and
    squarings), written out for this sparsity on Python floats: only rows 0 and 1 are carried
    (rows 2 and 3 of every term and power are known: the exponential's are [0, 0, 1, b] and
    [0, 0, 0, 1], b = dt / 2^s doubled at every squaring). A product of known zeros is skipped,
    which leaves every other sum as it is, so the result equals expm_small's up to the order of
    rounding inside numpy's 4x4 matmul (last bits).
    """
    norm = max(abs(dt), abs(z10) + abs(z11) + abs(z12) + abs(z13))    # inf-norm (rows 0, 1 and 2)
    s = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    scale = 2.0 ** s
    z01 = z23 = dt / scale                      # zs = z / 2^s
    z10, z11, z12, z13 = z10 / scale, z11 / scale, z12 / scale, z13 / scale
    # term_k = term_{k-1} zs / k, rows 0 and 1 (a0..a3, b0..b3); out = sum of the terms
    a0, a1, a2, a3 = 1.0, 0.0, 0.0, 0.0
    b0, b1, b2, b3 = 0.0, 1.0, 0.0, 0.0
    e00, e01, e02, e03 = a0, a1, a2, a3
    e10, e11, e12, e13 = b0, b1, b2, b3
    for k in range(1, 13):
        a0, a1, a2, a3 = (a1 * z10 / k, (a0 * z01 + a1 * z11) / k, a1 * z12 / k,
                          (a1 * z13 + a2 * z23) / k)
        b0, b1, b2, b3 = (b1 * z10 / k, (b0 * z01 + b1 * z11) / k, b1 * z12 / k,
                          (b1 * z13 + b2 * z23) / k)
        e00, e01, e02, e03 = e00 + a0, e01 + a1, e02 + a2, e03 + a3
        e10, e11, e12, e13 = e10 + b0, e11 + b1, e12 + b2, e13 + b3
    b = z23                                     # entry (2, 3) of the series: dt / 2^s
    for _ in range(s):                          # out = out @ out
        e00, e01, e02, e03, e10, e11, e12, e13 = (
            e00 * e00 + e01 * e10, e00 * e01 + e01 * e11,
            e00 * e02 + e01 * e12 + e02, e00 * e03 + e01 * e13 + e02 * b + e03,
            e10 * e00 + e11 * e10, e10 * e01 + e11 * e11,
            e10 * e02 + e11 * e12 + e12, e10 * e03 + e11 * e13 + e12 * b + e13)
        b = b + b
    return e01, e03, e11, e13


def _floats(values) -> list:
    if isinstance(values, (list, tuple)):
        return [float(x) for x in values]
    return np.asarray(values, dtype=float).reshape(-1).tolist()


def propagate_gamma(gamma: float, gamma_dot: float, dt: float, v_L: float, dv_L: float, h3: float,
                    neighbor_gammas: Sequence[float], neighbor_gamma_dots: Sequence[float],
                    gains: Gains) -> tuple[float, float]:
    """Exact solution over `dt` of gamma_ddot = -k_eta eta - h3 + v_L' gamma_dot + v_tilde_i.

    v_L(gamma) is linearised at `gamma` (v_L, dv_L = its value and d/dgamma there), h3 is held,
    and neighbour j follows gamma_j + gamma_dot_j s over the step (s in [0, dt]). With
    neighbor_gamma_dots all zero this is a zero-order hold of the neighbours.
    Returns (gamma, gamma_dot) at the end of the step.

    The state w = [x, y, s, 1] (x = gamma - gamma_k, y = gamma_dot, s = time in the step) obeys
    w_dot = A w with the 4x4 A below; w(dt) = expm(A dt) w(0), computed on floats by
    _expm_step_matrix (the algorithm of expm_small).
    """
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f'dt must be finite and > 0 s, got {dt!r}')
    ng = _floats(neighbor_gammas)
    ngd = _floats(neighbor_gamma_dots)
    if len(ng) != len(ngd):
        raise ValueError('neighbor_gammas and neighbor_gamma_dots must have the same length')
    gamma, gamma_dot = float(gamma), float(gamma_dot)
    deg = float(len(ng))
    c = gains.k1 * (1.0 + gains.k2)
    d = gains.k_eta + gains.k2
    lg0 = sum(gamma - g for g in ng)            # (L gamma)_i at the start of the step
    s1 = sum(ngd)                               # rate of the neighbours' sum
    # A = [[0, 1, 0, 0], [a10, a11, a12, a13], [0, 0, 0, 1], [0, 0, 0, 0]]
    a10 = d * dv_L - c * deg
    a11 = -d + dv_L
    a12 = c * s1
    a13 = d * v_L - h3 - c * lg0
    e01, e03, e11, e13 = _expm_step_matrix(a10 * dt, a11 * dt, a12 * dt, a13 * dt, 1.0 * dt)
    # w(dt) = E [0, gamma_dot, 0, 1]
    return gamma + (e01 * gamma_dot + e03), e11 * gamma_dot + e13


def simulate_distributed(gamma0: Sequence[float], lap: np.ndarray, profile: ProfileFn, gains: Gains, *,
                         t_end: float, dt: float, first_order_hold: bool = True,
                         gamma_dot0: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The node's discrete scheme for all agents at once (h3 = 0): each agent propagates its own
    gamma exactly over the node's step dt [s] with `propagate_gamma`, its neighbours' (gamma_j,
    gamma_dot_j) of step k held (first-order hold, or zero-order if first_order_hold is False), up
    to t_end [s]; gamma_dot0 defaults to v_L(gamma0). Returns (t, gamma, gamma_dot)."""
    g = np.asarray(gamma0, dtype=float).copy()
    gd = profile(g)[0].copy() if gamma_dot0 is None else np.asarray(gamma_dot0, dtype=float).copy()
    n_agents = g.size
    nbrs = [[j for j in range(n_agents) if j != i and lap[i, j] != 0.0] for i in range(n_agents)]
    n = int(round(t_end / dt))
    G = np.empty((n + 1, n_agents))
    GD = np.empty((n + 1, n_agents))
    G[0], GD[0] = g, gd
    for k in range(n):
        vl, dvl = profile(g)
        new_g = np.empty_like(g)
        new_gd = np.empty_like(gd)
        for i in range(n_agents):
            rates = gd[nbrs[i]] if first_order_hold else np.zeros(len(nbrs[i]))
            new_g[i], new_gd[i] = propagate_gamma(g[i], gd[i], dt, vl[i], dvl[i], 0.0,
                                                  g[nbrs[i]], rates, gains)
        g, gd = new_g, new_gd
        G[k + 1], GD[k + 1] = g, gd
    return np.arange(n + 1) * dt, G, GD

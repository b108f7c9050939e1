"""The low-level controller inside each simulated UAV (paper Sec. IV), numpy: the force
limits, the desired attitude, and the attitude loop (PD on SO(3)) of ``Dynamics``.

Input: a desired force f_d [N, world NED] and a yaw rate r [rad/s] (eqs. 16-18: f_d is tau).
Both are held constant over a step (zero-order hold).

1. Magnitude: if ||f_d|| > max_thrust, f_d is scaled to max_thrust; |r| is clipped to
   max_yaw_rate (both reported as saturated, ``magnitude_saturated``).
2. Tilt: keep the vertical ("up", -z) component, cap the horizontal one at up * tan(max_tilt)
   (``tilt_limited``). If f_d has no upward component the UAV cannot produce it: the limited
   force is 0 (thrust 0) and the desired attitude is tilted by max_tilt towards the horizontal
   part of f_d (level if there is none). Steps 1-2 give f_lim (``commanded_force``,
   ``limit_forces``).
3. Desired attitude R_d: body z axis b3_d = -f_lim/||f_lim|| (so the tilt is <= max_tilt) and ZYX
   (Euler) yaw equal to the yaw setpoint psi_sp: b1_d is orthogonal to b3_d in the vertical plane
   of the heading [cos psi_sp, sin psi_sp, 0] (``desired_attitude``). psi_sp is integrated from
   r (one setpoint per UAV, kept in the state): within a step psi_sp(t) = psi_sp(t_k) + r (t - t_k),
   so in steady state the UAV's yaw is the integral of r (eq. 17), angles about NED z
   (north -> east positive).
4. Collective thrust ``T = max(0, f_lim . (-b3))``, the projection on the actual thrust axis (as
   in Lee et al.): with the attitude settled the thrust force is exactly f_lim; while the
   attitude lags, only the component along the actual thrust axis is produced (``Dynamics``).
5. Attitude loop (``AttitudeLoop``), PD on SO(3) with the geometric errors of Lee et al.:
   ``e_R = vee(R_d^T R - R^T R_d) / 2``, ``e_w = w - R^T R_d w_d``, w_d = [0, 0, r bz nu^2] the
   desired body rate (R_d turns about b3_d while psi_sp moves; nu: see ``_heading_basis``),
   ``tau_M = J (-omega_n^2 e_R - 2 zeta omega_n e_w)`` into eq. (5).
   Linearised, each axis is a 2nd-order loop with natural frequency omega_n and damping
   ratio zeta (25 rad/s and 0.9 in the paper scenario: 90 % of a tilt step in 0.15 s, overshoot
   0.15 %). The gyroscopic term of (5) is integrated, not cancelled (it is small at these rates).
   There is no feed-forward of the rate of change of b3_d, so a change of the commanded
   direction is followed with the lag of this loop; a yaw-rate ramp is tracked without lag.
   Limits: no torque or rotor-speed saturation; thrust in [0, max_thrust]; the tilt of the
   *desired* attitude is <= max_tilt (the actual tilt can overshoot it by the loop's overshoot);
   max_tilt < 90 deg (no inverted flight), so a UAV cannot accelerate downward faster than g.
"""
from __future__ import annotations

import numpy as np

from .kernels import feasible_forces
from .params import SimParams
from .state import TINY

__all__ = ['limit_forces', 'desired_attitude', 'AttitudeLoop']


def limit_forces(params: SimParams, force: np.ndarray):
    """Low-level controller steps 1-2 (module docstring): desired forces (N,3) ->
    (f_lim (N,3), b3_d (N,3) desired body z axis, magnitude_saturated (N,), tilt_limited (N,)).
    tilt_limited is also true for a non-zero force without an upward component."""
    f = np.ascontiguousarray(force, dtype=float)
    if f.ndim == 2 and f.shape[1] == 3 and f.shape[0] == params.n_uav:   # the compiled fast path
        fl, b3d = np.empty_like(f), np.empty_like(f)
        mag, tilt = np.empty(f.shape[0], dtype=bool), np.empty(f.shape[0], dtype=bool)
        if feasible_forces(f, params._max_thrust2, params._tan_tilt2, fl, b3d, mag, tilt):
            return fl, b3d, mag, tilt
    up = -f[:, 2]
    with np.errstate(over='ignore'):        # absurd (finite) values: inf here means saturated
        sq = f * f
        h2 = sq[:, 0] + sq[:, 1]
        n2 = h2 + sq[:, 2]
        mag_sat = n2 > params._max_thrust2
        tilt_lim = h2 > (up * up) * params._tan_tilt2
    tilt_lim |= up <= 0.0
    if not np.count_nonzero(mag_sat | tilt_lim):        # fast path: feasible as it is
        return f.copy(), f / -np.sqrt(n2)[:, None], mag_sat, tilt_lim
    hn = np.hypot(f[:, 0], f[:, 1])                     # overflow-safe for absurd values
    norm = np.hypot(hn, f[:, 2])
    tan_t = params._tan_tilt
    tilt_lim = (hn > np.maximum(up, 0.0) * tan_t * (1.0 + 1e-12) + TINY) | (up <= 0.0)
    if mag_sat.any():
        scale = np.where(mag_sat, params.max_thrust / np.maximum(norm, TINY), 1.0)
        f = f * scale[:, None]
        norm, hn, up = norm * scale, hn * scale, up * scale
    up_c = np.maximum(up, 0.0)
    cap = up_c * tan_t
    scale = np.where(tilt_lim, cap / np.maximum(hn, TINY), 1.0)
    fl = np.empty_like(f)
    fl[:, :2] = f[:, :2] * scale[:, None]
    fl[:, 2] = -up_c
    fln = np.sqrt(np.einsum('ij,ij->i', fl, fl))
    # desired thrust direction n = -b3_d
    n = np.empty_like(f)
    st, ct = np.sin(params.max_tilt), np.cos(params.max_tilt)
    has_h = hn > TINY
    hdir = f[:, :2] / np.where(has_h, hn, 1.0)[:, None]
    n[:, :2] = np.where(has_h[:, None], hdir * st[:, None], 0.0)
    n[:, 2] = np.where(has_h, -ct, -1.0)
    ok = fln > 1e-9
    n[ok] = fl[ok] / fln[ok, None]
    return fl, -n, mag_sat, tilt_lim & (norm > 1e-9)


def _make_heading_map():
    """Q (12, 18): [vec(b b^T), b] @ Q = [vec(A), vec(B)] for ``_heading_basis``."""
    Q = np.zeros((12, 18))
    Q[11, 0], Q[9, 2] = 1.0, -1.0                          # A row 0 = (bz, 0, -bx)
    Q[1, 3], Q[0, 4], Q[8, 4], Q[5, 5] = -1.0, 1.0, 1.0, -1.0   # A row 1 = b3 x row 0
    Q[11, 10], Q[10, 11] = 1.0, -1.0                       # B row 0 = (0, bz, -by)
    Q[4, 12], Q[8, 12], Q[1, 13], Q[2, 14] = -1.0, -1.0, 1.0, 1.0   # B row 1 = b3 x row 0
    return Q


_HEADING_MAP = _make_heading_map()


def _heading_basis(b3d):
    """(A, B) (..., 3, 3) with R_d^T = nu (cos psi A + sin psi B) + [0; 0; b3_d] (rows), for unit
    b3_d (..., 3): b1_d = nu (bz h - (h.b3) e3) with h = [cos psi, sin psi, 0],
    b2_d = b3_d x b1_d, nu = 1 / sqrt(bz^2 + (h.b3)^2). (Quadratic in b3_d: one matmul.)"""
    shape = b3d.shape[:-1]
    b = b3d.reshape(-1, 3)
    feats = np.concatenate([(b[:, :, None] * b[:, None, :]).reshape(-1, 9), b], axis=1)
    AB = feats @ _HEADING_MAP
    return AB[:, :9].reshape(shape + (3, 3)), AB[:, 9:].reshape(shape + (3, 3))


def desired_attitude(b3d: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Desired rotation R_d (..., N, 3, 3) with body z axis b3_d (..., N, 3) and ZYX (Euler) yaw
    ``yaw`` (..., N): b1_d is the unit vector orthogonal to b3_d in the vertical plane of the
    heading [cos yaw, sin yaw, 0], so that yaw_from_rotation(R_d) == yaw exactly. (Lee et al. project the
    heading onto the plane orthogonal to b3_d instead; that yaw differs at second order in the tilt.)"""
    b3d, yaw = np.broadcast_arrays(np.asarray(b3d, dtype=float), np.asarray(yaw, dtype=float)[..., None])
    yaw = yaw[..., 0]
    c, s = np.cos(yaw), np.sin(yaw)
    A, B = _heading_basis(b3d)
    nu = 1.0 / np.sqrt(b3d[..., 2] ** 2 + (c * b3d[..., 0] + s * b3d[..., 1]) ** 2)
    rows = (nu * c)[..., None, None] * A + (nu * s)[..., None, None] * B    # R_d^T
    rows[..., 2, :] = b3d
    return np.swapaxes(rows, -1, -2)


class AttitudeLoop:
    """The attitude PD of every UAV (step 5 of the module docstring) as the integrator uses it:
    the desired attitudes at the RK4 stage times (``targets``) and the attitude part of the
    right-hand side (``rates``)."""

    def __init__(self, params: SimParams):
        P = params
        self.n = P.n_uav
        kR = (P.att_natural_frequency ** 2)
        self._kW = 2.0 * P.att_damping_ratio * P.att_natural_frequency
        vee = np.zeros((3, 9))                           # e_R = vee @ vec(E) = vee(E - E^T)/2
        vee[0, 7], vee[0, 5] = 0.5, -0.5
        vee[1, 2], vee[1, 6] = 0.5, -0.5
        vee[2, 3], vee[2, 1] = 0.5, -0.5
        self._mkR_vee = -kR[:, None, None] * vee        # (N,3,9)
        gs = np.zeros((3, 9))                            # vec(S(w)) = w @ gs
        gs[2, 1], gs[1, 2], gs[2, 3], gs[0, 5], gs[1, 6], gs[0, 7] = -1, 1, 1, -1, -1, 1
        self._gs = gs
        zsel = np.zeros((3, 9))                          # (E^T e3)_i = vec(E)[6 + i]
        zsel[0, 6], zsel[1, 7], zsel[2, 8] = 1.0, 1.0, 1.0
        self._zsel = zsel
        self._JJ = P.inertia[:, None, :] / P.inertia[:, :, None]      # J_j / J_i
        self._kWI = (2.0 * P.att_damping_ratio * P.att_natural_frequency)[:, None, None] * np.eye(3)

    def targets(self, b3d, yaw0, r, h):
        """R_d^T (3,N,3,3) and the attitude-error matrices Mt (3,N,3,9) at the three RK4 stage
        times (t, t+h/2, t+h); Mt @ vec(R_d^T R) = -kR e_R + kW R^T R_d w_d. Within the step b3_d
        is fixed and the yaw setpoint moves at r, so R_d turns about its own z axis:
        w_d = [0, 0, r bz nu^2] (body)."""
        yaws = np.multiply.outer((0.0, 0.5 * h, h), r)
        yaws += yaw0                                            # (3,N)
        c, s = np.cos(yaws), np.sin(yaws)
        A, B = _heading_basis(b3d)
        bz = b3d[:, 2]
        hb = c * b3d[:, 0]
        hb += s * b3d[:, 1]
        hb *= hb
        hb += bz * bz
        nu2 = 1.0 / hb
        nu = np.sqrt(nu2)
        c *= nu
        s *= nu
        RdT = c[:, :, None, None] * A
        RdT += s[:, :, None, None] * B
        RdT[:, :, 2, :] = b3d
        nu2 *= self._kW * r * bz                               # kW w_d,z
        Mt = nu2[:, :, None, None] * self._zsel
        Mt += self._mkR_vee
        return RdT, Mt

    def rates(self, X, K, RdT, Mt):
        """Attitude part of dx/dt at state views X into K (state.StateViews): R' = R S(w) and
        w' from J w' = -w x J w + tau_M, tau_M = J (-kR e_R - kW e_w); RdT, Mt of one stage."""
        n = self.n
        R = X.R
        E = np.matmul(RdT, R)                            # R_d^T R
        tq = np.matmul(Mt, E.reshape(n, 9, 1))           # (N,3,1)
        S3 = (X.w @ self._gs).reshape(n, 3, 3)           # S(w)
        np.matmul(R, S3, out=K.R)                        # R' = R S(w)
        Gw = S3 * self._JJ                               # J^-1 S(w) J: w x Jw / J = Gw w
        Gw += self._kWI
        np.subtract(tq, np.matmul(Gw, X.wc), out=K.wc)

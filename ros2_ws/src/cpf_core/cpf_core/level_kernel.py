"""The level formation's allocation at one gamma (cpf_core.level_formation, steps 1-3 of its module
doc; docs/rigid_load.md, "Holding the load level"), compiled with numba: an agent evaluates it
at seven gammas a step (its reference, p_d' and p_d'' by differences, and p_d'' averaged), which in
numpy cost about 30 times the point mass's whole reference; ``slots_many`` takes the seven in one
call (``LevelFormationPath.eval_smoothed``).

``slots(share, rho_hat, attach, lengths, w, psi, tilt, line_dir, line_point, weight)``: share
(N,3) the formation's k_i, rho_hat (N,3) its unit wire directions in the load frame, attach (N,3)
[m] the attachment points (body frame), lengths (N,) [m]; w (3,) [m/s^2] the load's effective
gravity g e3 - a_L (+ bias), world; psi [rad] the desired heading; tilt: the point mass's frame
tilts (formation.tilt); line_dir (3,), line_point (3,) [m]: where the attachment points lie on one
line (the bar's), its unit direction and a point of it (body frame), else line_dir 0. Returns
(offsets (N,3) [m] a_i + L_i u_i from p_L, u (N,3), tensions per kg (N,) [N/kg]).

Forces at points on one line d through p0 make no moment about it: whatever the correction,
d . sum a_i x dt_i = d . (p0 x sum dt_i). The moment asked for is then moved onto that plane
(its d-component set from the force, which is carried exactly), and A Q A^T lam = b, singular but
consistent, is solved with full pivoting, the free component of lam 0 (A^T annihilates it, so the
wires' forces are the same for any). Compiled at import with an explicit signature (cpf_core.jit;
scripts/setup.sh compiles it whenever this file changed).
"""
import math

import numpy as np

from .jit import njit

__all__ = ['slots', 'slots_many']

_A2 = 'float64[:, ::1]'
_V = 'float64[::1]'
_SIG = (f'Tuple((float64[:, ::1], float64[:, ::1], float64[::1]))({_A2}, {_A2}, {_A2}, {_V}, {_V}, float64, boolean, '
        f'{_V}, {_V}, float64)')
_A3 = 'float64[:, :, ::1]'
_SIG_MANY = (f'Tuple(({_A3}, {_A3}, {_A2}))({_A2}, {_A2}, {_A2}, {_V}, {_A2}, {_V}, boolean, {_V}, {_V}, float64)')
PIVOT_TOL = 1e-12       # [-] a pivot below this times the largest: a free component (lam's null direction)


@njit('float64[::1](float64[:, ::1], float64[::1])')
def _solve_full_pivot(M, b):
    """x with M x = b by Gaussian elimination with full pivoting (M, b copied); a pivot below
    PIVOT_TOL times the first leaves its component free, set to 0 (a singular, consistent M)."""
    n = b.shape[0]
    A = M.copy()
    r = b.copy()
    col = np.arange(n)
    rank = n
    first = 0.0
    for k in range(n):
        pi, pj, best = k, k, -1.0
        for i in range(k, n):
            for j in range(k, n):
                if abs(A[i, j]) > best:
                    pi, pj, best = i, j, abs(A[i, j])
        if k == 0:
            first = best
        if best <= PIVOT_TOL * first:
            rank = k
            break
        if pi != k:
            for j in range(n):
                A[k, j], A[pi, j] = A[pi, j], A[k, j]
            r[k], r[pi] = r[pi], r[k]
        if pj != k:
            for i in range(n):
                A[i, k], A[i, pj] = A[i, pj], A[i, k]
            col[k], col[pj] = col[pj], col[k]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            if f != 0.0:
                for j in range(k, n):
                    A[i, j] -= f * A[k, j]
                r[i] -= f * r[k]
    y = np.zeros(n)
    for k in range(rank - 1, -1, -1):
        acc = r[k]
        for j in range(k + 1, rank):
            acc -= A[k, j] * y[j]
        y[k] = acc / A[k, k]
    x = np.zeros(n)
    for k in range(n):
        x[col[k]] = y[k]
    return x


@njit(_SIG)
def slots(share, rho_hat, attach, lengths, w, psi, tilt, line_dir, line_point, weight):
    n = share.shape[0]
    c, s = math.cos(psi), math.sin(psi)
    Rd = np.zeros((3, 3))
    Rd[0, 0], Rd[0, 1], Rd[1, 0], Rd[1, 1], Rd[2, 2] = c, -s, s, c, 1.0
    Rw = Rd.copy()
    if tilt:                                     # the point mass's R_l^n = Rd Rx(phi) Ry(theta)
        wx, wy, wz = c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2]
        if wz <= 0.0:
            raise ValueError('the load would need a downward acceleration beyond g')
        phi, th = math.atan2(-wy, wz), math.atan2(wx, math.sqrt(wy * wy + wz * wz))
        cx, sx, cy, sy = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
        B = np.zeros((3, 3))                     # Rx(phi) Ry(theta)
        B[0, 0], B[0, 2] = cy, sy
        B[1, 0], B[1, 1], B[1, 2] = sx * sy, cx, -sx * cy
        B[2, 0], B[2, 1], B[2, 2] = -cx * sy, sx, cx * cy
        for j in range(3):
            for k in range(3):
                Rw[j, k] = Rd[j, 0] * B[0, k] + Rd[j, 1] * B[1, k] + Rd[j, 2] * B[2, k]
    q = np.zeros(3)                              # Rw^T w
    for k in range(3):
        q[k] = Rw[0, k] * w[0] + Rw[1, k] * w[1] + Rw[2, k] * w[2]
    cw = weight / (1.0 + weight)
    t0 = np.empty((n, 3))
    arms = np.empty((n, 3))
    AQ = np.empty((n, 6, 3))                     # A_i Q_i = [Q_i; S_i Q_i], S_i x = a_i x x
    M = np.zeros((6, 6))
    b = np.zeros(6)
    tau = 0.0                                    # the even share: the mean designed tension
    for i in range(n):
        tau += (share[i, 0] * q[0] + share[i, 1] * q[1] + share[i, 2] * q[2]) / n
    for i in range(n):
        for j in range(3):                       # step 1: t0 = tau Rw rho_hat, the arm Rd r
            t0[i, j] = tau * (Rw[j, 0] * rho_hat[i, 0] + Rw[j, 1] * rho_hat[i, 1] + Rw[j, 2] * rho_hat[i, 2])
            arms[i, j] = Rd[j, 0] * attach[i, 0] + Rd[j, 1] * attach[i, 1] + Rd[j, 2] * attach[i, 2]
        ax, ay, az = arms[i, 0], arms[i, 1], arms[i, 2]
        norm = math.sqrt(t0[i, 0] ** 2 + t0[i, 1] ** 2 + t0[i, 2] ** 2)
        for j in range(3):
            for k in range(3):
                AQ[i, j, k] = (1.0 if j == k else 0.0) - cw * (t0[i, j] / norm) * (t0[i, k] / norm)
        for k in range(3):                       # S Q: column k is a x (column k of Q)
            q0, q1, q2 = AQ[i, 0, k], AQ[i, 1, k], AQ[i, 2, k]
            AQ[i, 3, k] = ay * q2 - az * q1
            AQ[i, 4, k] = az * q0 - ax * q2
            AQ[i, 5, k] = ax * q1 - ay * q0
        for j in range(6):                       # M += [A_i Q_i, A_i Q_i S^T]; row r S^T = a x r
            r0, r1, r2 = AQ[i, j, 0], AQ[i, j, 1], AQ[i, j, 2]
            M[j, 0] += r0
            M[j, 1] += r1
            M[j, 2] += r2
            M[j, 3] += ay * r2 - az * r1
            M[j, 4] += az * r0 - ax * r2
            M[j, 5] += ax * r1 - ay * r0
        t0x, t0y, t0z = t0[i, 0], t0[i, 1], t0[i, 2]
        b[0] -= t0x
        b[1] -= t0y
        b[2] -= t0z
        b[3] -= ay * t0z - az * t0y
        b[4] -= az * t0x - ax * t0z
        b[5] -= ax * t0y - ay * t0x
    b[0] -= w[0]
    b[1] -= w[1]
    b[2] -= w[2]
    if line_dir[0] != 0.0 or line_dir[1] != 0.0 or line_dir[2] != 0.0:
        d = Rd @ line_dir                        # the moment asked for moved onto the reachable plane
        p0 = Rd @ line_point
        c0 = d[0] * (p0[1] * b[2] - p0[2] * b[1]) + d[1] * (p0[2] * b[0] - p0[0] * b[2]) + \
            d[2] * (p0[0] * b[1] - p0[1] * b[0])
        e = d[0] * b[3] + d[1] * b[4] + d[2] * b[5] - c0
        for k in range(3):
            b[3 + k] -= e * d[k]
    lam = _solve_full_pivot(M, b)                # step 2
    off = np.empty((n, 3))
    u = np.empty((n, 3))
    T = np.empty(n)
    for i in range(n):
        t = np.empty(3)
        for k in range(3):                       # step 3: t = t0 + (A_i Q_i)^T lam
            acc = t0[i, k]
            for j in range(6):
                acc += AQ[i, j, k] * lam[j]
            t[k] = acc
        Ti = math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2)
        T[i] = Ti
        for k in range(3):
            u[i, k] = t[k] / Ti
            off[i, k] = arms[i, k] + lengths[i] * u[i, k]
    return off, u, T


@njit(_SIG_MANY)
def slots_many(share, rho_hat, attach, lengths, W, psi, tilt, line_dir, line_point, weight):
    """``slots`` at K gammas in one call: W (K,3) their w, psi (K,) their headings; returns (offsets
    (K,N,3), u (K,N,3), tensions (K,N)), row k ``slots``' result for W[k], psi[k], the same numbers."""
    K, n = W.shape[0], share.shape[0]
    off = np.empty((K, n, 3))
    u = np.empty((K, n, 3))
    T = np.empty((K, n))
    for k in range(K):
        o, uk, tk = slots(share, rho_hat, attach, lengths, W[k], psi[k], tilt, line_dir, line_point, weight)
        off[k] = o
        u[k] = uk
        T[k] = tk
    return off, u, T

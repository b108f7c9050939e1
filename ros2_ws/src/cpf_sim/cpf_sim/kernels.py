"""The compiled kernels of the physics (issue 31, "physics at the cost of its arithmetic"), in
numba, on the flat state of ``cpf_sim.state``:

* ``rk4_free``: one RK4 step with no body on the ground: what ``Dynamics._rk4_numpy`` computes
  (the stages of ``Dynamics._rhs``: ``Wires.targets``, ``Wires.woodbury``,
  ``AttitudeLoop.targets`` and ``AttitudeLoop.rates``, and the re-orthonormalisation of R);
* ``wires_free``: ``Wires.targets`` and ``Wires.woodbury`` (the multipliers StepInfo and the push
  test take);
* ``wire_outputs``: StepInfo's tensions, wire forces, residuals and slack;
* ``feasible_forces``: ``attitude.limit_forces`` when no limit is active;
* ``distances``: ``Wires.distances``.

Each is written out per UAV on floats: the same equations in the same order, except that the
sums numpy leaves to BLAS (3-term dot products and 3 x 3 matmuls, with fused multiply-adds) are
plain left-to-right sums here. They agree with the numpy code to rounding (``test_kernels.py``:
1e-12 relative on seeded random states, bit for bit where no sum is reordered); the numpy code
stays the reference, and the path with a body on the ground. docs/physics.md, "The compiled
step", says what they cost and why numba.

Compiled once per machine: ``cache=True`` keeps the machine code beside this file (``__pycache__``),
so a process after the first loads it (about 0.5 s) instead of compiling it (about 4 s);
scripts/setup.sh compiles it whenever this file changed. Every signature is explicit, its inputs
read-only (a writable array is taken too): an argument of another type or layout is a TypeError,
never a second compilation.
"""
import math

import numpy as np
from cpf_core.jit import njit

__all__ = ['rk4_free', 'wires_free', 'distances', 'wire_outputs', 'feasible_forces', 'constants', 'U_INV_M', 'U_DM', 'U_C0L2', 'U_KR', 'U_KW', 'U_J', 'NU']

# the per-UAV constants, columns of U (N, NU): 1/m [1/kg], D/m (3) [1/s], c0 d^2 [m^2/s^2],
# kR = omega_n^2 [1/s^2], kW = 2 zeta omega_n [1/s], J (3) [kg m^2]
U_INV_M, U_DM, U_C0L2, U_KR, U_KW, U_J = 0, 1, 4, 5, 6, 7
NU = 10
# the scalars, S (5,): c1 = 2 zeta_b omega_b [1/s], c0 = omega_b^2 / 2 [1/s^2], m_l [kg], 1/m_l, g [m/s^2]
NS = 5


def constants(params):
    """(U (N, NU), S (NS,)) of a SimParams, as the numpy path derives them (Wires, AttitudeLoop)."""
    P = params
    n = P.n_uav
    U = np.zeros((n, NU))
    U[:, U_INV_M] = 1.0 / P.mass
    U[:, U_DM:U_DM + 3] = P.drag / P.mass[:, None]
    c0 = 0.5 * P.baumgarte_omega ** 2
    U[:, U_C0L2] = c0 * P.wire_length ** 2
    U[:, U_KR] = P.att_natural_frequency ** 2
    U[:, U_KW] = 2.0 * P.att_damping_ratio * P.att_natural_frequency
    U[:, U_J:U_J + 3] = P.inertia
    S = np.array([2.0 * P.baumgarte_zeta * P.baumgarte_omega, c0, P.load_mass, 1.0 / P.load_mass, P.gravity])
    return U, S


# Input arrays are declared read-only: a writable array converts to that, so both are taken.
_RO1 = 'Array(float64, 1, "C", readonly=True)'
_RO2 = 'Array(float64, 2, "C", readonly=True)'
_ROB = 'Array(boolean, 1, "C", readonly=True)'
# wire_outputs(mu, Lv, L2, Lw, taut, released, any_released, tau, tension, residual, slack, load_force)
_OUT_SIG = (f'void({_RO1}, {_RO2}, {_RO1}, {_RO1}, {_ROB}, {_ROB}, boolean, '
            'float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[::1])')
# feasible_forces(f, max_thrust2, tan_tilt2, fl, b3d, mag, tilt) -> bool
_FEAS_SIG = (f'boolean({_RO2}, {_RO1}, {_RO1}, float64[:, ::1], float64[:, ::1], boolean[::1], '
             'boolean[::1])')
# distances(x, out)
_DIST_SIG = f'void({_RO1}, float64[::1])'
# wires_free(x, flm, mact, U, S, ext_u, ext_l, has_ext, Lv, ac, mu, L2, tm)
_WIRES_SIG = (f'void({_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, boolean, '
              'float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64[::1])')
# rk4_free(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, xn, mu0)
_RK4_SIG = (f'void({_RO1}, float64, {_RO2}, {_RO2}, {_RO1}, {_RO1}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, '
            'boolean, float64[::1], float64[::1])')


@njit(_OUT_SIG)
def wire_outputs(mu, Lv, L2, Lw, taut, released, any_released, tau, tension, residual, slack, load_force):
    """StepInfo's wire fields from the multipliers mu (N,), L (N,3) [m], |L|^2 (N,) [m^2] and the
    wires' lengths Lw (N,) [m]: tau = mu L [N] (the wire's force on its UAV), tension =
    max(0, -mu |L|) [N], residual = | |L| - Lw | on a taut wire and max(0, |L| - Lw) on a slack one
    [m], slack = max(0, Lw - |L|) on a slack wire [m], load_force = -sum tau [N]. A released wire
    (``released``, read only if any_released) is no wire: all of its fields are 0."""
    n = mu.shape[0]
    fx = fy = fz = 0.0
    for i in range(n):
        if any_released and released[i]:
            tau[i, 0] = tau[i, 1] = tau[i, 2] = 0.0
            tension[i] = residual[i] = slack[i] = 0.0
            continue
        m = mu[i]
        tx, ty, tz = m * Lv[i, 0], m * Lv[i, 1], m * Lv[i, 2]
        tau[i, 0], tau[i, 1], tau[i, 2] = tx, ty, tz
        fx += tx
        fy += ty
        fz += tz
        d = math.sqrt(L2[i])
        t = -m * d                       # 'x <= 0: 0' is np.maximum(x, 0.0): -0.0 -> 0.0, NaN kept
        tension[i] = 0.0 if t <= 0.0 else t
        off = d - Lw[i]
        if taut[i]:
            residual[i] = abs(off)
            slack[i] = 0.0
        else:
            residual[i] = 0.0 if off <= 0.0 else off
            s = -off
            slack[i] = 0.0 if s <= 0.0 else s
    load_force[0], load_force[1], load_force[2] = -fx, -fy, -fz


@njit(_FEAS_SIG)
def feasible_forces(f, max_thrust2, tan_tilt2, fl, b3d, mag, tilt):
    """The fast path of ``attitude.limit_forces``: mag (N,) = |f|^2 > max_thrust^2, tilt (N,) =
    the horizontal part beyond up tan(max_tilt), or no upward part. Returns True if no limit is
    active; then fl = f and b3d = f / -|f| (the same operations as the numpy expression, so the
    same bits), else fl and b3d are not written."""
    n = f.shape[0]
    ok = True
    for i in range(n):
        f0, f1, f2 = f[i, 0], f[i, 1], f[i, 2]
        up = -f2
        h2 = f0 * f0 + f1 * f1
        n2 = h2 + f2 * f2
        mag[i] = n2 > max_thrust2[i]
        tilt[i] = h2 > (up * up) * tan_tilt2[i] or up <= 0.0
        if mag[i] or tilt[i]:
            ok = False
    if ok:
        for i in range(n):
            m = -math.sqrt(f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1] + f[i, 2] * f[i, 2])
            for k in range(3):
                fl[i, k] = f[i, k]
                b3d[i, k] = f[i, k] / m
    return ok


@njit(_DIST_SIG)
def distances(x, out):
    """out (N,) = ||p_i - p_l|| [m] at flat x (``Wires.distances``)."""
    n = out.shape[0]
    il = 3 * n
    for i in range(n):
        lx = x[3 * i] - x[il]
        ly = x[3 * i + 1] - x[il + 1]
        lz = x[3 * i + 2] - x[il + 2]
        out[i] = math.sqrt(lx * lx + ly * ly + lz * lz)


@njit(_WIRES_SIG)
def wires_free(x, flm, mact, U, S, ext_u, ext_l, has_ext, Lv, ac, mu, L2, tm):
    """The wires at flat x with no body on the ground (``Wires.targets`` and ``Wires.woodbury``):
    fills Lv (N,3) = p_i - p_l [m], ac (N,3) the UAVs' accelerations from thrust, drag and the
    external force [m/s^2], mu (N,) the multipliers of the taut wires (mact = m * taut, 0 on the
    others), L2 (N,) = |L_i|^2 [m^2] and tm (N,) = -T/m [m/s^2]."""
    n = flm.shape[0]
    ip = 0
    il = 3 * n
    iv = 3 * n + 3
    ivl = 6 * n + 3
    iR = 6 * n + 6
    c1, c0, ml = S[0], S[1], S[2]
    plx, ply, plz = x[il], x[il + 1], x[il + 2]
    vlx, vly, vlz = x[ivl], x[ivl + 1], x[ivl + 2]
    elx, ely, elz = 0.0, 0.0, 0.0
    if has_ext:
        elx, ely, elz = ext_l[0], ext_l[1], ext_l[2]
    dinv = np.empty(n)
    w00 = w01 = w02 = w11 = w12 = w22 = 0.0
    r0 = r1 = r2 = 0.0
    for i in range(n):
        b0 = x[iR + 9 * i + 2]
        b1 = x[iR + 9 * i + 5]
        b2 = x[iR + 9 * i + 8]
        t = flm[i, 0] * b0 + flm[i, 1] * b1 + flm[i, 2] * b2
        if t > 0.0:
            t = 0.0
        tm[i] = t
        vx, vy, vz = x[iv + 3 * i], x[iv + 3 * i + 1], x[iv + 3 * i + 2]
        ax = t * b0 - U[i, U_DM] * vx
        ay = t * b1 - U[i, U_DM + 1] * vy
        az = t * b2 - U[i, U_DM + 2] * vz
        if has_ext:
            ax += ext_u[i, 0]
            ay += ext_u[i, 1]
            az += ext_u[i, 2]
        ac[i, 0], ac[i, 1], ac[i, 2] = ax, ay, az
        lx = x[ip + 3 * i] - plx
        ly = x[ip + 3 * i + 1] - ply
        lz = x[ip + 3 * i + 2] - plz
        dx, dy, dz = vx - vlx, vy - vly, vz - vlz
        Lv[i, 0], Lv[i, 1], Lv[i, 2] = lx, ly, lz
        l2 = lx * lx + ly * ly + lz * lz
        tx = (c1 * dx + ax - elx) * lx + dx * dx
        ty = (c1 * dy + ay - ely) * ly + dy * dy
        tz = (c1 * dz + az - elz) * lz + dz * dz
        L2[i] = l2
        rhs = U[i, U_C0L2] - c0 * l2 - (tx + ty + tz)
        di = mact[i] / (l2 + 1e-300)
        dinv[i] = di
        yi = rhs * di
        mu[i] = yi
        w00 += lx * lx * di
        w01 += lx * ly * di
        w02 += lx * lz * di
        w11 += ly * ly * di
        w12 += ly * lz * di
        w22 += lz * lz * di
        r0 += lx * yi
        r1 += ly * yi
        r2 += lz * yi
    a, b, c, d, e, f = w00 + ml, w01, w02, w11 + ml, w12, w22 + ml
    A11 = d * f - e * e
    A12 = c * e - b * f
    A13 = b * e - c * d
    A22 = a * f - c * c
    A23 = b * c - a * e
    A33 = a * d - b * b
    inv = 1.0 / (a * A11 + b * A12 + c * A13)
    z0 = (A11 * r0 + A12 * r1 + A13 * r2) * inv
    z1 = (A12 * r0 + A22 * r1 + A23 * r2) * inv
    z2 = (A13 * r0 + A23 * r1 + A33 * r2) * inv
    for i in range(n):
        mu[i] -= dinv[i] * (Lv[i, 0] * z0 + Lv[i, 1] * z1 + Lv[i, 2] * z2)


@njit()
def _stage(x, K, n, flm, mact, U, S, ext_u, ext_l, has_ext, rdt, wdk, mu_out):
    """dx/dt at flat x into K with no body on the ground (``Dynamics._rhs``); rdt (N,3,3): R_d^T
    at the stage's time; wdk (N,): kW w_d,z [1/s^2]; mu_out (N,): the multipliers."""
    ip = 0
    il = 3 * n
    iv = 3 * n + 3
    ivl = 6 * n + 3
    iR = 6 * n + 6
    iw = iR + 9 * n
    inv_ml, g = S[3], S[4]
    vlx, vly, vlz = x[ivl], x[ivl + 1], x[ivl + 2]
    elx, ely, elz = 0.0, 0.0, 0.0
    if has_ext:
        elx, ely, elz = ext_l[0], ext_l[1], ext_l[2]
    Lv = np.empty((n, 3))
    ac = np.empty((n, 3))
    L2 = np.empty(n)
    tm = np.empty(n)
    wires_free(x, flm, mact, U, S, ext_u, ext_l, has_ext, Lv, ac, mu_out, L2, tm)
    fx = fy = fz = 0.0                                   # sum of mu_i L_i
    for i in range(n):
        lx, ly, lz = Lv[i, 0], Lv[i, 1], Lv[i, 2]
        mu = mu_out[i]
        tx, ty, tz = mu * lx, mu * ly, mu * lz
        fx += tx
        fy += ty
        fz += tz
        im = U[i, U_INV_M]
        K[ip + 3 * i] = x[iv + 3 * i]
        K[ip + 3 * i + 1] = x[iv + 3 * i + 1]
        K[ip + 3 * i + 2] = x[iv + 3 * i + 2]
        K[iv + 3 * i] = tx * im + ac[i, 0]
        K[iv + 3 * i + 1] = ty * im + ac[i, 1]
        K[iv + 3 * i + 2] = tz * im + g + ac[i, 2]
    K[il], K[il + 1], K[il + 2] = vlx, vly, vlz
    K[ivl] = -fx * inv_ml + elx
    K[ivl + 1] = -fy * inv_ml + ely
    K[ivl + 2] = -fz * inv_ml + g + elz
    # attitude: R' = R S(w); w' = -kR e_R + wdk E[2,:] - (w x Jw)/J - kW w
    for i in range(n):
        o = iR + 9 * i
        w0, w1, w2 = x[iw + 3 * i], x[iw + 3 * i + 1], x[iw + 3 * i + 2]
        E = np.empty((3, 3))
        for j in range(3):
            for k in range(3):
                E[j, k] = rdt[i, j, 0] * x[o + k] + rdt[i, j, 1] * x[o + 3 + k] + rdt[i, j, 2] * x[o + 6 + k]
        for j in range(3):
            R0, R1, R2 = x[o + 3 * j], x[o + 3 * j + 1], x[o + 3 * j + 2]
            K[o + 3 * j] = R1 * w2 - R2 * w1
            K[o + 3 * j + 1] = R2 * w0 - R0 * w2
            K[o + 3 * j + 2] = R0 * w1 - R1 * w0
        kR, kW = U[i, U_KR], U[i, U_KW]
        J0, J1, J2 = U[i, U_J], U[i, U_J + 1], U[i, U_J + 2]
        wd = wdk[i]
        K[iw + 3 * i] = -kR * 0.5 * (E[2, 1] - E[1, 2]) + wd * E[2, 0] - (w1 * J2 * w2 - w2 * J1 * w1) / J0 - kW * w0
        K[iw + 3 * i + 1] = -kR * 0.5 * (E[0, 2] - E[2, 0]) + wd * E[2, 1] - (w2 * J0 * w0 - w0 * J2 * w2) / J1 - kW * w1
        K[iw + 3 * i + 2] = -kR * 0.5 * (E[1, 0] - E[0, 1]) + wd * E[2, 2] - (w0 * J1 * w1 - w1 * J0 * w0) / J2 - kW * w2


@njit(_RK4_SIG)
def rk4_free(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, xn, mu0):
    """One RK4 step of length h [s] from the flat state x into xn (no body on the ground, the taut set
    fixed: mact = m * taut (N,) [kg]), the commands held: flm = f_lim / m (N,3) [m/s^2], b3d (N,3)
    the desired thrust axes, yaw0 (N,) [rad] the yaw setpoints at the start, r (N,) [rad/s] their
    rates; ext_u (N,3), ext_l (3,) [m/s^2] the external forces / mass (read only if has_ext). mu0
    (N,) receives the wire multipliers of the first stage (the force on UAV i is mu_i L_i)."""
    n = b3d.shape[0]
    m = x.shape[0]
    rdt = np.empty((3, n, 3, 3))
    wdk = np.empty((3, n))
    for i in range(n):
        bx, by, bz = b3d[i, 0], b3d[i, 1], b3d[i, 2]
        for st in range(3):
            yaw = yaw0[i] + (0.0, 0.5 * h, h)[st] * r[i]
            c, s = math.cos(yaw), math.sin(yaw)
            hb = c * bx + s * by
            nu2 = 1.0 / (hb * hb + bz * bz)
            nu = math.sqrt(nu2)
            cn, sn = c * nu, s * nu
            rdt[st, i, 0, 0] = cn * bz
            rdt[st, i, 0, 1] = sn * bz
            rdt[st, i, 0, 2] = -(cn * bx + sn * by)
            rdt[st, i, 1, 0] = cn * (-bx * by) + sn * (-(by * by + bz * bz))
            rdt[st, i, 1, 1] = cn * (bx * bx + bz * bz) + sn * (bx * by)
            rdt[st, i, 1, 2] = cn * (-by * bz) + sn * (bx * bz)
            rdt[st, i, 2, 0] = bx
            rdt[st, i, 2, 1] = by
            rdt[st, i, 2, 2] = bz
            wdk[st, i] = nu2 * U[i, U_KW] * r[i] * bz
    K1 = np.empty(m)
    K2 = np.empty(m)
    K3 = np.empty(m)
    K4 = np.empty(m)
    xs = np.empty(m)
    mu = np.empty(n)
    _stage(x, K1, n, flm, mact, U, S, ext_u, ext_l, has_ext, rdt[0], wdk[0], mu0)
    for k in range(m):
        xs[k] = x[k] + K1[k] * (0.5 * h)
    _stage(xs, K2, n, flm, mact, U, S, ext_u, ext_l, has_ext, rdt[1], wdk[1], mu)
    for k in range(m):
        xs[k] = x[k] + K2[k] * (0.5 * h)
    _stage(xs, K3, n, flm, mact, U, S, ext_u, ext_l, has_ext, rdt[1], wdk[1], mu)
    for k in range(m):
        xs[k] = x[k] + K3[k] * h
    _stage(xs, K4, n, flm, mact, U, S, ext_u, ext_l, has_ext, rdt[2], wdk[2], mu)
    h6 = h / 6.0
    for k in range(m):
        xn[k] = ((K1[k] + K4[k]) + 2.0 * (K2[k] + K3[k])) * h6 + x[k]
    iR = 6 * n + 6
    for i in range(n):                                   # R <- 1.5 R - 0.5 R R^T R
        o = iR + 9 * i
        M = np.empty((3, 3))                             # R^T R
        for j in range(3):
            for k in range(3):
                M[j, k] = xn[o + j] * xn[o + k] + xn[o + 3 + j] * xn[o + 3 + k] + xn[o + 6 + j] * xn[o + 6 + k]
        Rn = np.empty((3, 3))
        for j in range(3):
            for k in range(3):
                Rn[j, k] = 1.5 * xn[o + 3 * j + k] - 0.5 * (xn[o + 3 * j] * M[0, k] + xn[o + 3 * j + 1] * M[1, k]
                                                            + xn[o + 3 * j + 2] * M[2, k])
        for j in range(3):
            for k in range(3):
                xn[o + 3 * j + k] = Rn[j, k]

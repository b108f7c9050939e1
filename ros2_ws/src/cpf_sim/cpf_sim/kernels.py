"""The compiled kernels of the physics (issue 31, "physics at the cost of its arithmetic"), in
numba, on the flat state of ``cpf_sim.state``:

* ``rk4_free``: one RK4 step with no body on the ground: what ``Dynamics._rk4_numpy`` computes
  (the stages of ``Dynamics._rhs``: ``Wires.targets``, ``Wires.woodbury``,
  ``AttitudeLoop.targets`` and ``AttitudeLoop.rates``, and the re-orthonormalisation of R);
* ``rk4_rigid``: the same with a rigid load (``cpf_sim.rigid.solve``'s stages: its K by Cholesky,
  the quaternion's rate and Euler's equations), sharing the UAVs' part;
* ``wires_free``: ``Wires.targets`` and ``Wires.woodbury`` (the multipliers StepInfo and the push
  test take); ``rigid_wires``, ``cpf_sim.rigid.solve``'s;
* ``wire_outputs``: StepInfo's tensions, wire forces, residuals and slack;
* ``feasible_forces``: ``attitude.limit_forces`` when no limit is active;
* ``distances``: ``Wires.distances``; ``rigid_geometry``, ``RigidWires.distances`` and ``inside_box``.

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

__all__ = ['rk4_free', 'rk4_rigid', 'wires_free', 'rigid_wires', 'rigid_geometry', 'distances', 'wire_outputs', 'feasible_forces', 'constants', 'U_INV_M', 'U_DM', 'U_C0L2', 'U_KR', 'U_KW', 'U_J', 'NU']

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
# rigid_geometry(x, attach, half, dist, inside)
_RGEO_SIG = f'void({_RO1}, {_RO2}, {_RO1}, float64[::1], boolean[::1], boolean[::1])'
THROUGH_TOL = 1e-3          # [m] a wire with more than this of its length inside the load's box passes through it
SURFACE_TOL = 1e-9          # [m] an attachment point this close to a face is on the box's surface
# wires_free(x, flm, mact, U, S, ext_u, ext_l, has_ext, Lv, ac, mu, L2, tm)
_WIRES_SIG = (f'void({_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, boolean, '
              'float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64[::1])')
# rk4_free(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, xn, mu0)
_RK4_SIG = (f'void({_RO1}, float64, {_RO2}, {_RO2}, {_RO1}, {_RO1}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, '
            'boolean, float64[::1], float64[::1])')
# rigid_wires(x, flm, mact, U, S, ext_u, ext_l, has_ext, attach, J, Ji, Lw, Lv, ac, mu, L2, tm, wdot)
_RIGID_SIG = (f'void({_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, boolean, {_RO2}, {_RO2}, {_RO2}, {_RO1}, '
              'float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[::1])')
# rk4_rigid(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, attach, J, Ji, Lw, xn, mu0)
_RK4_RIGID_SIG = (f'void({_RO1}, float64, {_RO2}, {_RO2}, {_RO1}, {_RO1}, {_RO1}, {_RO2}, {_RO1}, {_RO2}, {_RO1}, '
                  f'boolean, {_RO2}, {_RO2}, {_RO2}, {_RO1}, float64[::1], float64[::1])')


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


@njit()
def _uav_accel(x, i, iR, flm, U, ext_u, has_ext, ac, tm):
    """UAV i's acceleration from its thrust, drag and the external force at flat x (``Wires.accel``):
    -T/m into tm[i], the acceleration into ac[i] and returned as (ax, ay, az) [m/s^2]."""
    b0 = x[iR + 9 * i + 2]
    b1 = x[iR + 9 * i + 5]
    b2 = x[iR + 9 * i + 8]
    t = flm[i, 0] * b0 + flm[i, 1] * b1 + flm[i, 2] * b2
    if t > 0.0:
        t = 0.0
    tm[i] = t
    iv = 3 * flm.shape[0] + 3
    ax = t * b0 - U[i, U_DM] * x[iv + 3 * i]
    ay = t * b1 - U[i, U_DM + 1] * x[iv + 3 * i + 1]
    az = t * b2 - U[i, U_DM + 2] * x[iv + 3 * i + 2]
    if has_ext:
        ax += ext_u[i, 0]
        ay += ext_u[i, 1]
        az += ext_u[i, 2]
    ac[i, 0], ac[i, 1], ac[i, 2] = ax, ay, az
    return ax, ay, az


@njit()
def _quat_matrix(x, iq):
    """(3,3) body-to-world rotation of the unit quaternion (x, y, z, w) at x[iq:iq + 4]
    (``rigid.quat_to_matrix``'s arithmetic)."""
    qx, qy, qz, qw = x[iq], x[iq + 1], x[iq + 2], x[iq + 3]
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    R[0, 1] = 2.0 * (qx * qy - qz * qw)
    R[0, 2] = 2.0 * (qx * qz + qy * qw)
    R[1, 0] = 2.0 * (qx * qy + qz * qw)
    R[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    R[1, 2] = 2.0 * (qy * qz - qx * qw)
    R[2, 0] = 2.0 * (qx * qz - qy * qw)
    R[2, 1] = 2.0 * (qy * qz + qx * qw)
    R[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
    return R


@njit(_RGEO_SIG)
def rigid_geometry(x, attach, half, dist, inside, through):
    """With a rigid load at flat x: dist (N,) = |p_i - p_l - R r_i| [m], each wire's length to its
    attachment point r_i (attach (N,3), body frame), inside (N,) UAV i inside the load's box of
    half sides ``half`` (3,) [m], and through (N,) wire i, straight from its attachment point on
    the box's surface to its UAV, has more than THROUGH_TOL of its length inside the box (the
    segment clipped to the box's slabs; an attachment point inside the box is never counted)
    (``RigidWires.distances``, ``inside_box``, ``through_box``)."""
    n = dist.shape[0]
    il = 3 * n
    iq = 18 * n + 6
    R = _quat_matrix(x, iq)
    b = np.empty(3)
    for i in range(n):
        d2 = 0.0
        ins = True
        for j in range(3):
            rel = x[3 * i + j] - x[il + j]
            l = rel - (R[j, 0] * attach[i, 0] + R[j, 1] * attach[i, 1] + R[j, 2] * attach[i, 2])
            d2 += l * l
            local = R[0, j] * (x[3 * i] - x[il]) + R[1, j] * (x[3 * i + 1] - x[il + 1]) + R[2, j] * (x[3 * i + 2] - x[il + 2])
            if not abs(local) < half[j]:
                ins = False
            b[j] = local
        dist[i] = math.sqrt(d2)
        inside[i] = ins
        surface = False
        t0, t1, ab2 = 0.0, 1.0, 0.0
        for j in range(3):                               # the segment r_i -> b clipped to |c_j| < half_j
            a = attach[i, j]
            if abs(a) >= half[j] - SURFACE_TOL:
                surface = True
            d = b[j] - a
            ab2 += d * d
            if d == 0.0:
                if not abs(a) < half[j]:
                    t1 = -1.0
            else:
                lo, hi = (-half[j] - a) / d, (half[j] - a) / d
                if lo > hi:
                    lo, hi = hi, lo
                t0, t1 = max(t0, lo), min(t1, hi)
        through[i] = surface and (t1 - t0) * math.sqrt(ab2) > THROUGH_TOL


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
        vx, vy, vz = x[iv + 3 * i], x[iv + 3 * i + 1], x[iv + 3 * i + 2]
        ax, ay, az = _uav_accel(x, i, iR, flm, U, ext_u, has_ext, ac, tm)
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


@njit(_RIGID_SIG)
def rigid_wires(x, flm, mact, U, S, ext_u, ext_l, has_ext, attach, J, Ji, Lw, Lv, ac, mu, L2, tm, wdot):
    """``wires_free`` with a rigid load (``cpf_sim.rigid.solve``, no outside torque): fills Lv (N,3)
    = p_i - p_l - R r_i [m], ac, tm and L2 as ``wires_free`` does, mu (N,) the multipliers of the
    taut wires (mact > 0; every UAV with a mass: K is then positive definite, solved by Cholesky)
    and wdot (3,) the load's body angular acceleration [rad/s^2]. attach (N,3) [m] r_i in the body
    frame, J and Ji (3,3) the inertia [kg m^2] and its inverse, Lw (N,) the wires' lengths [m]."""
    n = flm.shape[0]
    il = 3 * n
    iv = 3 * n + 3
    ivl = 6 * n + 3
    iR = 6 * n + 6
    iq = 18 * n + 6
    c1, c0, ml, g = S[0], S[1], S[2], S[4]
    R = _quat_matrix(x, iq)                              # body -> world (rigid.quat_to_matrix)
    W = np.empty(3)
    for j in range(3):
        W[j] = x[iq + 4 + j]
    JW = J @ W
    cw = np.array((W[1] * JW[2] - W[2] * JW[1], W[2] * JW[0] - W[0] * JW[2], W[0] * JW[1] - W[1] * JW[0]))
    alpha = R @ (Ji @ -cw)                               # the body's angular acceleration without the wires, world
    w = R @ W                                            # its angular velocity, world
    pl = np.array((x[il], x[il + 1], x[il + 2]))
    vl = np.array((x[ivl], x[ivl + 1], x[ivl + 2]))
    al = np.array((0.0, 0.0, g))                         # the load's acceleration without the wires
    if has_ext:
        for j in range(3):
            al[j] += ext_l[j]
    C = np.empty((n, 3))
    rhs = np.empty(n)
    for i in range(n):
        v = np.array((x[iv + 3 * i], x[iv + 3 * i + 1], x[iv + 3 * i + 2]))
        ax, ay, az = _uav_accel(x, i, iR, flm, U, ext_u, has_ext, ac, tm)
        a = np.array((ax, ay, az + g))                   # the UAV's acceleration without its wire
        sv = R @ attach[i]                               # s_i = R r_i
        ws = np.array((w[1] * sv[2] - w[2] * sv[1], w[2] * sv[0] - w[0] * sv[2], w[0] * sv[1] - w[1] * sv[0]))
        aw = np.array((alpha[1] * sv[2] - alpha[2] * sv[1], alpha[2] * sv[0] - alpha[0] * sv[2],
                       alpha[0] * sv[1] - alpha[1] * sv[0]))
        wws = np.array((w[1] * ws[2] - w[2] * ws[1], w[2] * ws[0] - w[0] * ws[2], w[0] * ws[1] - w[1] * ws[0]))
        dd = vv = va = ll = 0.0
        for j in range(3):
            lj = x[3 * i + j] - pl[j] - sv[j]
            dj = v[j] - vl[j] - ws[j]
            Lv[i, j] = lj
            dd += dj * dj
            va += lj * (a[j] - (al[j] + aw[j] + wws[j]))
            vv += lj * dj
            ll += lj * lj
        C[i, 0] = sv[1] * Lv[i, 2] - sv[2] * Lv[i, 1]
        C[i, 1] = sv[2] * Lv[i, 0] - sv[0] * Lv[i, 2]
        C[i, 2] = sv[0] * Lv[i, 1] - sv[1] * Lv[i, 0]
        L2[i] = ll
        rhs[i] = -dd - va - c1 * vv - c0 * (ll - Lw[i] * Lw[i])
    Jwi = R @ Ji @ R.T
    idx = np.empty(n, dtype=np.int64)
    na = 0
    for i in range(n):
        mu[i] = 0.0
        if mact[i] > 0.0:
            idx[na] = i
            na += 1
    if na > 0:                                           # K mu = rhs on the taut wires (rigid.solve's K)
        K = np.empty((na, na))
        for a_ in range(na):
            i = idx[a_]
            Ci = Jwi @ C[i]
            for b_ in range(a_ + 1):
                k = idx[b_]
                v = (Lv[i, 0] * Lv[k, 0] + Lv[i, 1] * Lv[k, 1] + Lv[i, 2] * Lv[k, 2]) / ml \
                    + Ci[0] * C[k, 0] + Ci[1] * C[k, 1] + Ci[2] * C[k, 2]
                if a_ == b_:
                    v += U[i, U_INV_M] * L2[i]
                K[a_, b_] = v
        for a_ in range(na):                             # Cholesky, K = G G^T in the lower triangle
            for b_ in range(a_ + 1):
                v = K[a_, b_]
                for c_ in range(b_):
                    v -= K[a_, c_] * K[b_, c_]
                K[a_, b_] = math.sqrt(v) if a_ == b_ else v / K[b_, b_]
        y = np.empty(na)
        for a_ in range(na):
            v = rhs[idx[a_]]
            for c_ in range(a_):
                v -= K[a_, c_] * y[c_]
            y[a_] = v / K[a_, a_]
        for a_ in range(na - 1, -1, -1):
            v = y[a_]
            for c_ in range(a_ + 1, na):
                v -= K[c_, a_] * y[c_]
            y[a_] = v / K[a_, a_]
        for a_ in range(na):
            mu[idx[a_]] = y[a_]
    tw = np.zeros(3)                                     # the wires' torque, world: -sum mu_i C_i
    for i in range(n):
        for j in range(3):
            tw[j] -= mu[i] * C[i, j]
    wd = Ji @ (R.T @ tw - cw)
    for j in range(3):
        wdot[j] = wd[j]


@njit()
def _attitude_rates(x, K, n, U, rdt, wdk):
    """The UAVs' attitude rates at flat x into K (``AttitudeLoop.rates``): R' = R S(w);
    w' = -kR e_R + wdk E[2,:] - (w x Jw)/J - kW w, rdt (N,3,3) R_d^T, wdk (N,) kW w_d,z [1/s^2]."""
    iR = 6 * n + 6
    iw = iR + 9 * n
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


@njit()
def _stage(x, K, n, flm, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, rdt, wdk, mu_out):
    """dx/dt at flat x into K with no body on the ground (``Dynamics._rhs``); rdt (N,3,3): R_d^T
    at the stage's time; wdk (N,): kW w_d,z [1/s^2]; mu_out (N,): the multipliers. ``rigid``: the
    load is a rigid body (``rigid_wires``: attach (N,3) [m], J and J^-1 (3,3), the wires' lengths Lw
    (N,) [m]), and its quaternion's rate and Euler's equations follow the UAVs'."""
    wdl = np.zeros(3)
    ip = 0
    il = 3 * n
    iv = 3 * n + 3
    ivl = 6 * n + 3
    inv_ml, g = S[3], S[4]
    vlx, vly, vlz = x[ivl], x[ivl + 1], x[ivl + 2]
    elx, ely, elz = 0.0, 0.0, 0.0
    if has_ext:
        elx, ely, elz = ext_l[0], ext_l[1], ext_l[2]
    Lv = np.empty((n, 3))
    ac = np.empty((n, 3))
    L2 = np.empty(n)
    tm = np.empty(n)
    if rigid:
        rigid_wires(x, flm, mact, U, S, ext_u, ext_l, has_ext, attach, J, Ji, Lw, Lv, ac, mu_out, L2, tm, wdl)
    else:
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
    _attitude_rates(x, K, n, U, rdt, wdk)
    if rigid:                                            # dq/dt = q (x) (W, 0) / 2; W' (rigid_wires)
        iq = 18 * n + 6
        qx, qy, qz, qw = x[iq], x[iq + 1], x[iq + 2], x[iq + 3]
        p, r_, s = x[iq + 4], x[iq + 5], x[iq + 6]
        K[iq] = 0.5 * (qw * p + qy * s - qz * r_)
        K[iq + 1] = 0.5 * (qw * r_ + qz * p - qx * s)
        K[iq + 2] = 0.5 * (qw * s + qx * r_ - qy * p)
        K[iq + 3] = 0.5 * (-qx * p - qy * r_ - qz * s)
        K[iq + 4], K[iq + 5], K[iq + 6] = wdl[0], wdl[1], wdl[2]


@njit()
def _attitude_targets(h, b3d, yaw0, r, U):
    """(rdt (3,N,3,3), wdk (3,N)): R_d^T and kW w_d,z at the RK4 step's start, middle and end
    (``AttitudeLoop.targets``) for the desired thrust axes b3d (N,3), the yaw setpoints yaw0 (N,)
    [rad] and their rates r (N,) [rad/s] over a step of h [s]."""
    n = b3d.shape[0]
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
    return rdt, wdk


@njit()
def _orthonormalise(xn, n):
    """The UAVs' R in flat xn back to a rotation: one Newton step of the polar decomposition."""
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


@njit()
def _rk4(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, xn, mu0):
    """One RK4 step from flat x into xn: ``rk4_free``'s, and with ``rigid`` ``rk4_rigid``'s."""
    n = b3d.shape[0]
    m = x.shape[0]
    rdt, wdk = _attitude_targets(h, b3d, yaw0, r, U)
    K1 = np.empty(m)
    K2 = np.empty(m)
    K3 = np.empty(m)
    K4 = np.empty(m)
    xs = np.empty(m)
    mu = np.empty(n)
    _stage(x, K1, n, flm, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, rdt[0], wdk[0], mu0)
    for k in range(m):
        xs[k] = x[k] + K1[k] * (0.5 * h)
    _stage(xs, K2, n, flm, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, rdt[1], wdk[1], mu)
    for k in range(m):
        xs[k] = x[k] + K2[k] * (0.5 * h)
    _stage(xs, K3, n, flm, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, rdt[1], wdk[1], mu)
    for k in range(m):
        xs[k] = x[k] + K3[k] * h
    _stage(xs, K4, n, flm, mact, U, S, ext_u, ext_l, has_ext, rigid, attach, J, Ji, Lw, rdt[2], wdk[2], mu)
    h6 = h / 6.0
    for k in range(m):
        xn[k] = ((K1[k] + K4[k]) + 2.0 * (K2[k] + K3[k])) * h6 + x[k]
    _orthonormalise(xn, n)
    if rigid:                                            # the load's quaternion back to unit length
        iq = 18 * n + 6
        qn = math.sqrt(xn[iq] * xn[iq] + xn[iq + 1] * xn[iq + 1] + xn[iq + 2] * xn[iq + 2] + xn[iq + 3] * xn[iq + 3])
        for k in range(4):
            xn[iq + k] /= qn


@njit(_RK4_SIG)
def rk4_free(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, xn, mu0):
    """One RK4 step of length h [s] from the flat state x into xn (no body on the ground, the taut set
    fixed: mact = m * taut (N,) [kg]), the commands held: flm = f_lim / m (N,3) [m/s^2], b3d (N,3)
    the desired thrust axes, yaw0 (N,) [rad] the yaw setpoints at the start, r (N,) [rad/s] their
    rates; ext_u (N,3), ext_l (3,) [m/s^2] the external forces / mass (read only if has_ext). mu0
    (N,) receives the wire multipliers of the first stage (the force on UAV i is mu_i L_i)."""
    no = np.zeros((1, 3))
    _rk4(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, False, no, no, no, no[0], xn, mu0)


@njit(_RK4_RIGID_SIG)
def rk4_rigid(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, attach, J, Ji, Lw, xn, mu0):
    """``rk4_free`` with a rigid load (``cpf_sim.rigid``; no body on the ground, every UAV with a
    mass): attach (N,3) [m] the attachment points in the body frame, J and J^-1 (3,3) [kg m^2] the
    load's inertia about its centre of mass and its inverse, Lw (N,) [m] the wires' lengths; the
    flat state has the load's quaternion and body rates after the UAVs' (``state.RIGID_BLOCKS``)."""
    _rk4(x, h, flm, b3d, yaw0, r, mact, U, S, ext_u, ext_l, has_ext, True, attach, J, Ji, Lw, xn, mu0)

"""A rigid-body load on N wires (issue 32), numpy: the wires' multipliers by Udwadia-Kalaba on
the body's six degrees of freedom, the body's equations of motion with a unit quaternion, the
re-tightening impact, and the wires' interface for ``cpf_sim.dynamics.Dynamics``. The load's
parameters are ``cpf_core.payload.RigidLoad``.

The model and its derivation: docs/rigid_load.md. In short, wire i runs from UAV i at p_i to the
attachment point p_l + s_i of the load, s_i = R r_i (r_i fixed in the body). While it is taut it
holds g_i = (|L_i|^2 - d_i^2) / 2 = 0, L_i = p_i - p_l - s_i, and pulls UAV i with mu_i L_i and
the load with -mu_i L_i at s_i (mu_i = -T_i / |L_i| <= 0). The multipliers solve

    (diag(b_i |L_i|^2) + L L^T / m_l + C J_w^-1 C^T) mu = rhs,     C_i = s_i x L_i,

b_i = 1 / m_i (0: a UAV held where it is), J_w = R J R^T, rhs the constraints' second derivative
with Baumgarte's terms (``solve``). Where the wires are redundant (anchored ends only: a UAV's
mass makes the matrix positive definite) the solve takes the minimum-norm multipliers. With every r_i = 0 the last term vanishes and this is the
point-mass system of ``cpf_sim.wires.Wires.woodbury``: test_rigid.py checks that they agree.

A slack wire that comes taut again is an impact (``retighten``): the positions are projected back
onto the wires' lengths and an inelastic impulse stops the taut wires' stretching, both through
the same matrix K. ``Dynamics`` integrates with the compiled ``cpf_sim.kernels.rk4_rigid``, whose
reference ``solve`` is. A box on the ground is ``cpf_sim.rigid_ground``. Frames: world NED, body
axes x forward, y right, z down; quaternions (x, y, z, w), body to world, as in cpf_msgs.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from cpf_core.payload import RigidLoad

from . import kernels
from .state import layout
from .wires import REST_SPEED, STRETCH_TOL, Wires, pulling_set

__all__ = ['Accelerations', 'Bodies', 'RigidWires', 'solve', 'retighten', 'quat_to_matrix', 'quat_rate', 'quat_turn']

class Accelerations(NamedTuple):
    """What ``solve`` returns: ``mu`` (N,) the multipliers (0 on a slack wire; force on UAV i =
    mu_i L_i); ``tension`` (N,) [N] = -mu_i |L_i|; ``a_uav`` (N,3) [m/s^2] and ``a_load`` (3,)
    the translational accelerations with the wires; ``omega_dot`` (3,) [rad/s^2] the load's body
    angular acceleration; ``L`` (N,3) [m] the wire vectors p_i - (p_l + s_i)."""
    mu: np.ndarray
    tension: np.ndarray
    a_uav: np.ndarray
    a_load: np.ndarray
    omega_dot: np.ndarray
    L: np.ndarray


def quat_to_matrix(q) -> np.ndarray:
    """(3,3) body-to-world rotation of the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]])


def quat_rate(q, omega) -> np.ndarray:
    """dq/dt = q (x) (omega, 0) / 2 for q = (x, y, z, w) and the body angular velocity omega [rad/s]."""
    x, y, z, w = (float(c) for c in q)
    p, r_, s = (float(c) for c in omega)
    return 0.5 * np.array([w * p + y * s - z * r_,
                           w * r_ + z * p - x * s,
                           w * s + x * r_ - y * p,
                           -x * p - y * r_ - z * s])


def _cross(a, b) -> np.ndarray:
    """a x b over the last axis, broadcast: np.cross's arithmetic (the same products and
    differences), without its axis handling, which cost a quarter of a rigid step."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _solve_set(load, R, Lv, C, L2, bi, act, rhs) -> np.ndarray:
    """mu (N,): K mu = rhs on the wires of ``act`` (K of the module's docstring), 0 on the others."""
    mu = np.zeros(len(act))
    if act.any():
        Jw_inv = R @ load.inv_inertia @ R.T
        La, Ca = Lv[act], C[act]
        K = np.diag(bi[act] * L2[act]) + (La @ La.T) / load.mass + Ca @ Jw_inv @ Ca.T
        # positive definite when every taut wire's UAV has a mass; with anchors (b_i = 0) the
        # wires can be redundant (a self-stress: four wires symmetric about the centre) and K
        # singular: the minimum-norm multipliers are then the even share among them
        if np.all(bi[act] > 0.0):
            mu[act] = np.linalg.solve(K, rhs[act])
        else:
            mu[act] = np.linalg.lstsq(K, rhs[act], rcond=None)[0]
    return mu


def solve(load: RigidLoad, p_uav, v_uav, a_uav, inv_mass, p_load, v_load, a_load, q, omega, taut,
          lengths, c1: float, c0: float, torque=None) -> Accelerations:
    """The wires' multipliers and every body's acceleration at one instant.

    p_uav, v_uav (N,3): the UAVs' positions [m] and velocities [m/s], world; a_uav (N,3) their
    accelerations without the wires (thrust, drag, gravity, outside forces) [m/s^2]; inv_mass
    (N,) 1 / m_i [1/kg] (0: a UAV held where it is, an anchor); p_load, v_load (3,) the centre
    of mass's position and velocity; a_load (3,) its acceleration without the wires (gravity,
    outside forces); q the load's attitude (x, y, z, w), omega (3,) its body angular velocity
    [rad/s]; torque (3,) an outside torque on it [N m], body frame (None: none); taut (N,) bool,
    the wires held at their length; lengths (N,) [m]; c1 = 2 zeta w [1/s], c0 = w^2 / 2 [1/s^2]
    Baumgarte's constants (cpf_sim.wires.Wires: the same)."""
    n = load.n
    pu = np.asarray(p_uav, dtype=float).reshape(n, 3)
    vu = np.asarray(v_uav, dtype=float).reshape(n, 3)
    au = np.asarray(a_uav, dtype=float).reshape(n, 3)
    bi = np.asarray(inv_mass, dtype=float).reshape(n)
    pl = np.asarray(p_load, dtype=float).reshape(3)
    vl = np.asarray(v_load, dtype=float).reshape(3)
    al = np.asarray(a_load, dtype=float).reshape(3)
    W = np.asarray(omega, dtype=float).reshape(3)
    act = np.asarray(taut, dtype=bool).reshape(n)
    d = np.asarray(lengths, dtype=float).reshape(n)
    R = quat_to_matrix(q)
    J, Ji = load.inertia, load.inv_inertia
    tau = np.zeros(3) if torque is None else np.asarray(torque, dtype=float).reshape(3)
    s = load.attach @ R.T                                # s_i = R r_i, world
    w = R @ W                                            # angular velocity, world
    Lv = pu - pl - s
    Ld = vu - vl - _cross(w, s)
    Wd_free = Ji @ (tau - _cross(W, J @ W))            # Euler's equations without the wires
    alpha_free = R @ Wd_free
    a_att = al + _cross(alpha_free, s) + _cross(w, _cross(w, s))   # attachment points, free
    C = _cross(s, Lv)
    L2 = np.einsum('ij,ij->i', Lv, Lv)
    rhs = (-np.einsum('ij,ij->i', Ld, Ld) - np.einsum('ij,ij->i', Lv, au - a_att)
           - c1 * np.einsum('ij,ij->i', Lv, Ld) - c0 * (L2 - d * d))
    mu = _solve_set(load, R, Lv, C, L2, bi, act, rhs)
    F = mu[:, None] * Lv                                 # the wires' forces on the UAVs, world
    a_u = au + bi[:, None] * F
    a_l = al - F.sum(axis=0) / load.mass
    torque_w = -(mu[:, None] * C).sum(axis=0)            # sum of s_i x (-mu_i L_i)
    Wd = Ji @ (tau + R.T @ torque_w - _cross(W, J @ W))
    return Accelerations(mu=mu, tension=-mu * np.sqrt(L2), a_uav=a_u, a_load=a_l, omega_dot=Wd, L=Lv)


def quat_turn(q, rotvec) -> np.ndarray:
    """q turned by the rotation vector ``rotvec`` [rad] about world axes: exp(rotvec) (x) q, unit."""
    x, y, z, w = (float(c) for c in q)
    a = np.asarray(rotvec, dtype=float).reshape(3)
    angle = float(np.linalg.norm(a))
    if angle < 1e-300:
        return np.array([x, y, z, w])
    u = a * (math.sin(0.5 * angle) / angle)
    c = math.cos(0.5 * angle)
    ux, uy, uz = (float(v) for v in u)
    out = np.array([c * x + ux * w + uy * z - uz * y,
                    c * y + uy * w + uz * x - ux * z,
                    c * z + uz * w + ux * y - uy * x,
                    c * w - ux * x - uy * y - uz * z])
    return out / np.linalg.norm(out)


class Bodies(NamedTuple):
    """The positions and velocities of the UAVs as the wires see them and of the load: p_uav,
    v_uav (N,3) [m, m/s, world]; p_load, v_load (3,); q (4,) (x, y, z, w); omega (3,) [rad/s, body]."""
    p_uav: np.ndarray
    v_uav: np.ndarray
    p_load: np.ndarray
    v_load: np.ndarray
    q: np.ndarray
    omega: np.ndarray


def _geometry(load, b):
    R = quat_to_matrix(b.q)
    s = load.attach @ R.T
    Lv = b.p_uav - b.p_load - s
    return R, s, Lv, _cross(s, Lv), np.einsum('ij,ij->i', Lv, Lv)


def retighten(load: RigidLoad, bodies: Bodies, inv_mass, taut, lengths, released=None):
    """The re-tightening impact of the rigid load, as ``cpf_sim.wires.Wires.retighten`` is the point
    mass's: the positions are projected onto the lengths of the wires in the set (mass-weighted
    Gauss-Newton through K: the UAVs and the load move and the load turns, the centre of mass of
    the whole does not move), a slack wire left longer than its length joins the set; then an
    inelastic impulse along the wires makes d/dt |L_i| = 0 on every wire of the set. A wire whose
    impulse would push is released, most-pushing first, unless the push changes its relative
    speed by less than REST_SPEED (resting contact, kept taut). The impulses are internal: the
    linear momentum and the angular momentum are unchanged, and the kinetic energy does not grow.
    ``released`` (N,) bool or None: wires never to join. Returns (the new Bodies, the set)."""
    n = load.n
    bi = np.asarray(inv_mass, dtype=float).reshape(n)
    d = np.asarray(lengths, dtype=float).reshape(n)
    act = np.array(taut, dtype=bool).reshape(n)
    attached = None if released is None else ~np.asarray(released, dtype=bool).reshape(n)
    if attached is not None:
        act &= attached
    b = Bodies(*(np.array(a, dtype=float) for a in bodies))
    stretched = (d + STRETCH_TOL) ** 2
    for _ in range(8):                                   # positions: g_i = (|L_i|^2 - d_i^2) / 2 = 0
        R, s, Lv, C, L2 = _geometry(load, b)
        over = L2 > stretched
        act |= over if attached is None else over & attached
        g = 0.5 * (L2 - d * d) * act
        if np.max(np.abs(g)) < 1e-14:
            break
        nu = _solve_set(load, R, Lv, C, L2, bi, act, -g)
        dp = nu[:, None] * Lv
        turn = -(R @ load.inv_inertia @ R.T) @ (nu[:, None] * C).sum(axis=0)
        b = b._replace(p_uav=b.p_uav + bi[:, None] * dp, p_load=b.p_load - dp.sum(axis=0) / load.mass,
                       q=quat_turn(b.q, turn))
    R, s, Lv, C, L2 = _geometry(load, b)
    w = R @ b.omega
    Ld = b.v_uav - b.v_load - _cross(w, s)
    rhs = -np.einsum('ij,ij->i', Lv, Ld)
    Jw_inv = R @ load.inv_inertia @ R.T
    # the push that changes wire i's relative speed by REST_SPEED on its own: K_ii nu / |L_i|
    K_ii = bi * L2 + L2 / load.mass + np.einsum('ij,jk,ik->i', C, Jw_inv, C)
    nu_tol = REST_SPEED * np.sqrt(L2) / K_ii
    nu = pulling_set(lambda a: _solve_set(load, R, Lv, C, L2, bi, a, rhs), act, nu_tol)
    imp = nu[:, None] * Lv                               # impulse on UAV i [N s], world
    w = w - Jw_inv @ (nu[:, None] * C).sum(axis=0)
    b = b._replace(v_uav=b.v_uav + bi[:, None] * imp, v_load=b.v_load - imp.sum(axis=0) / load.mass,
                   omega=R.T @ w)
    return b, act


class RigidWires(Wires):
    """``cpf_sim.wires.Wires``' interface for a SimParams with a rigid load (``params.rigid_load``),
    on the flat state of ``layout(n, rigid=True)``: the distances and rates to the attachment
    points, the multipliers (``solve_at``) and the impact (``retighten``); the candidates, the
    slack overshoot and the release of pushing wires are Wires' own, on these distances."""

    def __init__(self, params):
        super().__init__(params)
        self.body = params.rigid_load
        self._lay = lay = layout(self.n, True)
        self._inv_m = 1.0 / params.mass
        self._ge3 = params.gravity * np.array([0.0, 0.0, 1.0])
        self._sl = tuple(lay.blocks[k][0] for k in ('p', 'v', 'pl', 'vl', 'ql', 'wl'))
        self._attach = np.ascontiguousarray(self.body.attach, dtype=float)
        self._half = np.ascontiguousarray(0.5 * np.asarray(self.body.sides, dtype=float))

    def bodies(self, x) -> Bodies:
        """The Bodies of flat x (copies)."""
        sp, sv, spl, svl, sq, sw = self._sl
        n = self.n
        return Bodies(x[sp].reshape(n, 3).copy(), x[sv].reshape(n, 3).copy(), x[spl].copy(), x[svl].copy(),
                      x[sq].copy(), x[sw].copy())

    def _wires_at(self, x):
        b = self.bodies(np.asarray(x, dtype=float))
        R = quat_to_matrix(b.q)
        s = self.body.attach @ R.T
        Lv = b.p_uav - b.p_load - s
        Ld = b.v_uav - b.v_load - _cross(R @ b.omega, s)
        return Lv, Ld

    def _geometry(self, x):
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self._lay.size,):
            raise ValueError(f'state: expected a flat rigid-load state of {self._lay.size} values, got shape {x.shape}')
        dist, inside, through = np.empty(self.n), np.empty(self.n, dtype=bool), np.empty(self.n, dtype=bool)
        kernels.rigid_geometry(x, self._attach, self._half, dist, inside, through)
        return dist, inside, through

    def distances(self, x):
        """|p_i - p_l - s_i| (N,) at flat x: to each attachment point (a new array; the compiled
        ``kernels.rigid_geometry``, ``distances_numpy`` its reference)."""
        return self._geometry(x)[0]

    def distances_numpy(self, x):
        """``distances`` in numpy."""
        Lv, _ = self._wires_at(x)
        return np.sqrt(np.einsum('ij,ij->i', Lv, Lv))

    def rel_speed(self, x):
        """d/dt |L_i| (N,) at flat x."""
        Lv, Ld = self._wires_at(x)
        return np.einsum('ij,ij->i', Lv, Ld) / np.maximum(np.sqrt(np.einsum('ij,ij->i', Lv, Lv)), 1e-12)

    def solve_at(self, X, flm, act, ext_u, ext_l) -> tuple:
        """At buffer X (a rigid StateViews), flm = f_lim / m, the taut set ``act`` (N,) bool and the
        external forces / mass (or None): (a_c (N,3) as Wires.accel, -T/m (N,1), Accelerations)."""
        a_c, Tm = self.accel(X, flm, ext_u)
        a_l = self._ge3 if ext_l is None else self._ge3 + ext_l
        acc = solve(self.body, X.p, X.v, a_c + self._ge3, self._inv_m, X.pl, X.vl, a_l, X.ql, X.wl, act,
                    self._Lw, self._c1, self._c0)
        return a_c, Tm, acc

    def inside_box(self, x) -> np.ndarray:
        """(N,) bool: UAV i is inside the load's box at flat x (``kernels.rigid_geometry``)."""
        return self._geometry(x)[1]

    def inside_box_numpy(self, x) -> np.ndarray:
        """``inside_box`` in numpy."""
        b = self.bodies(np.asarray(x, dtype=float))
        local = (b.p_uav - b.p_load) @ quat_to_matrix(b.q)     # body-frame positions
        return np.all(np.abs(local) < 0.5 * self.body.sides, axis=1)

    def box_contacts(self, x):
        """(inside_box, through_box) at flat x, from one call of ``kernels.rigid_geometry``."""
        _, inside, through = self._geometry(x)
        return inside, through

    def through_box(self, x) -> np.ndarray:
        """(N,) bool: wire i passes through the load's box at flat x (``kernels.rigid_geometry``)."""
        return self._geometry(x)[2]

    def through_box_numpy(self, x) -> np.ndarray:
        """``through_box`` in numpy: the length of each wire inside the box, sampled finely."""
        b = self.bodies(np.asarray(x, dtype=float))
        B = (b.p_uav - b.p_load) @ quat_to_matrix(b.q)       # body-frame UAV positions
        A = self.body.attach
        half = 0.5 * self.body.sides
        t = (np.arange(20000) + 0.5) / 20000
        pts = A[:, None, :] + t[None, :, None] * (B - A)[:, None, :]
        inner = np.all(np.abs(pts) < half, axis=2).mean(axis=1) * np.linalg.norm(B - A, axis=1)
        surface = np.any(np.abs(A) >= half - kernels.SURFACE_TOL, axis=1)
        return surface & (inner > kernels.THROUGH_TOL)

    def retighten(self, x, act, released=None):
        """The impact (module function ``retighten``) on flat x, in place; returns the set."""
        b, act = retighten(self.body, self.bodies(x), self._inv_m, act, self._Lw, released)
        for sl, val in zip(self._sl, b):
            x[sl] = np.asarray(val).reshape(-1)
        return act

"""The wires of the physics (docs/physics.md, "Wires" and "Slack wires"), numpy: the
right-hand side of their constraints, the Udwadia-Kalaba multipliers solved through a 3 x 3
Woodbury system, the release of wires that would push, and the re-tightening impact.

``Wires(params)`` holds what these need of one ``SimParams``; ``cpf_sim.dynamics.Dynamics`` uses
it. The tolerances below are the model's (docs/physics.md lists them with their meaning)."""
from __future__ import annotations

import numpy as np

from . import kernels
from .params import SimParams
from .state import TINY, layout

__all__ = ['Wires', 'TENSION_TOL', 'RETAUT_TOL', 'REL_TOL', 'REST_SPEED', 'STRETCH_TOL']

TENSION_TOL = 1e-9          # [N] a wire whose tension is below -TENSION_TOL is pushing
RETAUT_TOL = 1e-6           # [m] a slack wire within this of its length is a taut candidate
REL_TOL = 1e-6              # [m/s] a wire at its length whose ends move apart or together slower
                            # than this is at rest along the wire (joins by the force sign alone)
REST_SPEED = 1e-3           # [m/s] re-tightening: a wire whose impulse would push is released only
                            # if it would then approach faster than this (else resting contact)
STRETCH_TOL = 1e-12         # [m] a slack wire longer than its length by more than this is taut


def pulling_set(solve, act, tol) -> np.ndarray:
    """The impulse's multipliers (N,) on the wires of ``act`` that pull: ``solve(act)`` gives them
    for a set; the wire pushing most (mu_i > tol_i) is released from ``act`` (modified in place)
    and the set solved again, until none pushes; zeros once the set is empty. The active-set loop
    of the re-tightening impact, the point mass's (Wires.retighten) and the rigid load's
    (cpf_sim.rigid.retighten)."""
    mu = np.zeros(len(act))
    while act.any():
        mu = solve(act)
        pushing = np.where(act, mu - tol, -np.inf)
        i = int(np.argmax(pushing))
        if pushing[i] <= 0.0:
            break
        act[i] = False
        mu = np.zeros(len(act))
    return mu


class Wires:
    """The N wires of one SimParams: lengths d_i, masses, Baumgarte constants, and the solves
    on them. Not thread-safe (a 3 x 3 work buffer)."""

    def __init__(self, params: SimParams):
        P = params
        self.n = n = P.n_uav
        self._m = P.mass
        self._m_col = P.mass[:, None]
        self._Dm = P.drag / P.mass[:, None]
        self._L2 = P.wire_length ** 2
        self._Lw = P.wire_length
        self._ml = P.load_mass
        self._inv_ml = 1.0 / P.load_mass
        self._c1 = 2.0 * P.baumgarte_zeta * P.baumgarte_omega
        self._c0 = 0.5 * P.baumgarte_omega ** 2
        self._c0L2 = (self._c0 * self._L2)[:, None]
        self._ones31 = np.ones((3, 1))
        self._z31 = np.zeros((3, 1))                     # work buffer of woodbury (3 x 3 solve)
        self._lay = layout(n)
        self._n3 = 3 * n

    def targets(self, X, flm, ext_u, ext_l):
        """The translational part of the right-hand side at buffer X, flm = f_lim / m; ext_u
        (N,3), ext_l (3,): external forces / mass [m/s^2] or None. Returns (a_c, Lv, L2, rhs, -T/m),
        per-UAV scalars as (N,1) columns: a_c (N,3) UAV accelerations from thrust, drag and the
        external force (no gravity, no wire), L_i = p_i - p_l, L2 = |L_i|^2, rhs = (b - A a_u)/2
        of the wire constraints with Baumgarte's terms, T the thrust."""
        a_c, Tm = self.accel(X, flm, ext_u)
        ones = self._ones31
        Lv, Ld = X.PVu - X.PVl                           # L, L'
        L2 = (Lv * Lv) @ ones
        # (b - A a_u)/2 = -|L'|^2 - 2 zeta w L.L' - w^2/2 (|L|^2 - d^2) - L.(a_u - g e3)
        t = self._c1 * Ld
        t += a_c
        if ext_u is not None:
            t -= ext_l                                   # external force on the load
        t *= Lv
        t += Ld * Ld
        rhs = self._c0L2 - self._c0 * L2 - t @ ones
        return a_c, Lv, L2, rhs, Tm

    def accel(self, X, flm, ext_u):
        """(a_c (N,3), -T/m (N,1)): the UAVs' accelerations from thrust, drag and the external force
        (no gravity, no wire) at buffer X, flm = f_lim / m, ext_u (N,3) [m/s^2] or None; T the thrust."""
        b3 = X.b3
        Tm = (flm * b3) @ self._ones31
        np.minimum(Tm, 0.0, out=Tm)                      # -T/m (T = max(0, -f_lim . b3))
        a_c = Tm * b3
        a_c -= self._Dm * X.v
        if ext_u is not None:
            a_c += ext_u                                 # external force on the UAVs
        return a_c, Tm

    def woodbury(self, Lv, L2, rhs, mact):
        """mu (N,1) solving (diag(|L|^2/m) + L L^T/m_l) mu = rhs on the active wires, 0 on the
        others; L2, rhs, mact = m * active are (N,1). Woodbury with U = active rows of L:
        K^-1 = D^-1 - D^-1 U (m_l I + U^T D^-1 U)^-1 U^T D^-1, a 3 x 3 solve (cost linear in N;
        the 3 x 3 matrix is symmetric positive definite for any wire geometry thanks to m_l I;
        solved in plain Python, far cheaper than np.linalg.solve at this size)."""
        Dinv = mact / (L2 + 1e-300)
        y = rhs * Dinv
        UD = Lv * Dinv
        LvT = Lv.T
        W = LvT @ UD
        (a, b, c), (_, d, e), (_, _, f) = W.tolist()
        (r0,), (r1,), (r2,) = (LvT @ y).tolist()
        ml = self._ml
        a += ml
        d += ml
        f += ml
        A11 = d * f - e * e
        A12 = c * e - b * f
        A13 = b * e - c * d
        A22 = a * f - c * c
        A23 = b * c - a * e
        A33 = a * d - b * b
        inv = 1.0 / (a * A11 + b * A12 + c * A13)
        z = self._z31                                    # (m_l I + U^T D^-1 U)^-1 U^T D^-1 rhs
        z[0, 0] = (A11 * r0 + A12 * r1 + A13 * r2) * inv
        z[1, 0] = (A12 * r0 + A22 * r1 + A23 * r2) * inv
        z[2, 0] = (A13 * r0 + A23 * r1 + A33 * r2) * inv
        y -= UD @ z
        return y

    def distances(self, x):
        """||p_i - p_l|| (N,) at flat x (a new array; the compiled ``kernels.distances``)."""
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape[0] < self._n3 + 3:
            raise ValueError(f'state: expected the positions of {self.n} UAVs and the load, got shape {x.shape}')
        out = np.empty(self.n)
        kernels.distances(x, out)
        return out

    def rel_speed(self, x):
        """d/dt ||L_i|| (N,) at flat x."""
        lay = self._lay
        L = lay.view(x, 'p') - x[lay.pl]
        Ld = lay.view(x, 'v') - x[lay.vl]
        return np.einsum('ij,ij->i', L, Ld) / np.maximum(np.sqrt(np.einsum('ij,ij->i', L, L)), TINY)

    def slack_over(self, x, slack):
        """max over the ``slack`` wires of ||L_i|| - d_i at flat x, and its wire."""
        g = np.where(slack, self.distances(x) - self._Lw, -np.inf)
        j = int(np.argmax(g))
        return float(g[j]), j

    def candidates(self, x, act, attached=None):
        """The slack wires at their length (within RETAUT_TOL) and not approaching at flat x, at a
        piece's start: (those (N,) bool, whether some of them is stretched or separating: an
        impact, else only Baumgarte would pull it back), or (None, False) if there is none.
        ``attached``: ~released (None: none released; a released wire never joins)."""
        d = self.distances(x)
        rs = self.rel_speed(x)
        join = ~act & (d >= self._Lw - RETAUT_TOL) & (rs >= -REL_TOL)
        if attached is not None:
            join &= attached
        if not join.any():
            return None, False
        return join, bool(np.count_nonzero(join & ((d > self._Lw + STRETCH_TOL) | (rs > REL_TOL))))

    def release_pushing(self, x, act, mu_at, mu=None):
        """Drop pushing wires from the constraint set ``act``, most-pushing first, re-solving each
        time: ``mu_at(act)`` gives the multipliers (N,) at x for a set. ``mu``: multipliers
        already computed at x with ``act`` (saves one evaluation). Returns the new set."""
        act = act.copy()
        d = self.distances(x)
        for _ in range(self.n):
            if not act.any():
                break
            if mu is None:
                mu = mu_at(act)
            tension = np.where(act, -mu * d, np.inf)
            i = int(np.argmin(tension))
            if tension[i] >= -TENSION_TOL:
                break
            act[i] = False
            mu = None
        return act

    def retighten(self, x, act, released=None):
        """The re-tightening impact (``Dynamics.retighten``, which documents it). Modifies x in
        place; returns the constraint set."""
        n = self.n
        lay = self._lay
        sp, sv, spl, svl = lay.p, lay.v, lay.pl, lay.vl
        act = act.copy()
        attached = None
        if released is not None and np.count_nonzero(released):
            attached = ~np.asarray(released, dtype=bool)
            act &= attached
        Lstr2 = (self._Lw + STRETCH_TOL) ** 2
        for _ in range(8):   # position projection onto g_i = (|L|^2 - d^2)/2 = 0
            p = x[sp].reshape(n, 3)
            Lv = p - x[spl]
            L2 = np.einsum('ij,ij->i', Lv, Lv)
            if attached is None:
                act |= L2 > Lstr2
            else:
                act |= (L2 > Lstr2) & attached
            g = 0.5 * (L2 - self._L2) * act
            if np.max(np.abs(g)) < 1e-14:
                break
            nu = self.woodbury(Lv, L2[:, None], -g[:, None], self._m_col * act[:, None])[:, 0]
            dp = nu[:, None] * Lv
            x[sp] = (p + dp / self._m_col).ravel()
            x[spl] = x[spl] - dp.sum(axis=0) / self._ml
        p = x[sp].reshape(n, 3)
        v = x[sv].reshape(n, 3)
        Lv = p - x[spl]
        Ld = v - x[svl]
        L2 = np.einsum('ij,ij->i', Lv, Lv)
        rhs = -np.einsum('ij,ij->i', Lv, Ld)
        # the push (mu > 0) that changes wire i's relative speed by REST_SPEED on its own
        mu_tol = REST_SPEED / (np.sqrt(L2) * (1.0 / self._m + self._inv_ml))
        mu = pulling_set(lambda a: self.woodbury(Lv, L2[:, None], rhs[:, None], self._m_col * a[:, None])[:, 0],
                         act, mu_tol)
        imp = mu[:, None] * Lv                          # impulse on UAV i [N s], world
        x[sv] = (v + imp / self._m_col).ravel()
        x[svl] = x[svl] - imp.sum(axis=0) / self._ml
        return act

"""The ground contact of a rigid-body load (issue 32, item 2), numpy: ``cpf_sim.ground.Ground``'s
interface and rules (contact set, Coulomb friction, inelastic impacts with resting contact,
event measures) on the contact points of a box: its eight corners, each a contact item of the
body's six degrees of freedom. The model: docs/rigid_load.md, "On the ground".

Items: rows 0..N-1 are the UAVs (as in ``Ground``), rows N..N+7 the corners of the load's box
(``cpf_core.payload.RigidLoad.corners``, body frame). Every constraint is a row on the generalised
velocity u = (v_1 .. v_N, v_l, w) (w the load's angular velocity, world), with the mass matrix
M = diag(m_i I, m_l I, J_w), J_w = R J R^T:

- a taut wire i: (L_i, -L_i, -C_i), C_i = s_i x L_i (``cpf_sim.rigid``);
- a corner c, its point's velocity v_l + w x rho_c (rho_c = R r_c) along a unit vector e:
  (e at the load, rho_c x e at w); a UAV's as in ``Ground``.

The dense solve, the contact set and the impact are then ``Ground``'s on these rows: a normal
row per item in contact, two tangential rows per item that sticks, a sliding item's normal
column carrying its kinetic friction at the corner (so the friction also turns the body). A box
lying flat has four corners on the ground for three degrees of freedom: the set is redundant and
is solved by least squares, the smallest multipliers; a corner whose share would pull leaves.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .ground import STICK_SPEED, Ground, GroundForces, impact_sets, leave_first
from .rigid import Accelerations, _cross, quat_to_matrix, quat_turn
from .state import E3, RIGID_GROUND_ITEMS, layout
from .wires import REST_SPEED, STRETCH_TOL

__all__ = ['RigidGround']

_AXES = np.eye(3)
RCOND = 1e-10       # [-] the least-squares solves' cutoff: a box lying flat is an exactly redundant set,
                    # whose smallest singular values are rounding; below this times the largest: none


class _Frame(NamedTuple):
    """The geometry of one flat state: R the load's attitude, w (3,) its angular velocity
    (world), rho (8,3) the corners from its centre (world), P and V (N+8,3) the items' positions
    and velocities, s (N,3) the attachment points from the centre, Lv, Ld (N,3) the wires and
    their rates, C (N,3) = s x L."""
    R: np.ndarray
    w: np.ndarray
    rho: np.ndarray
    P: np.ndarray
    V: np.ndarray
    s: np.ndarray
    Lv: np.ndarray
    Ld: np.ndarray
    C: np.ndarray


class RigidGround(Ground):
    """The plane z = ground_z under the UAVs and the corners of a rigid load's box (SimParams with
    ``rigid_load`` and ``ground_z``). The contact set's rules (``contact_set``, ``configuration``)
    are ``Ground``'s, on N + 8 items."""

    def __init__(self, params):
        P = params
        body = P.rigid_load
        self.body = body
        self.n = n = P.n_uav
        self.k = RIGID_GROUND_ITEMS
        self.nb = n + self.k
        self.gz = P.ground_z
        self.fric = P.friction
        self._m = P.mass
        self._ml = body.mass
        self._corners = body.corners()
        if self._corners.shape != (self.k, 3):
            raise AssertionError('RIGID_GROUND_ITEMS: a box has 8 corners')
        self._attach = np.asarray(body.attach, dtype=float)
        self._Ji = body.inv_inertia
        self._J = body.inertia
        self._L2 = P.wire_length ** 2
        self._Lstr2 = (P.wire_length + STRETCH_TOL) ** 2
        self._g = P.gravity
        self._c1 = 2.0 * P.baumgarte_zeta * P.baumgarte_omega       # the ground's rows and the wires' (Ground's, Wires')
        self._w2 = P.baumgarte_omega ** 2
        self._omega = P.baumgarte_omega
        self._wc0 = 0.5 * P.baumgarte_omega ** 2
        self._lay = lay = layout(n, True)
        self._sl = tuple(lay.blocks[b][0] for b in ('p', 'v', 'pl', 'vl', 'ql', 'wl'))
        self._dof = 3 * n + 6
        self._nostick = np.zeros(self.nb, dtype=bool)
        self._cache = None

    # -- geometry ----------------------------------------------------------------------
    def frame(self, x) -> _Frame:
        """The _Frame of flat x."""
        sp, sv, spl, svl, sq, sw = self._sl
        n = self.n
        pu, vu = x[sp].reshape(n, 3), x[sv].reshape(n, 3)
        pl, vl = x[spl], x[svl]
        R = quat_to_matrix(x[sq])
        w = R @ x[sw]
        rho = self._corners @ R.T
        P = np.concatenate([pu, pl + rho])
        V = np.concatenate([vu, vl + _cross(w, rho)])
        s = self._attach @ R.T
        Lv = pu - pl - s
        Ld = vu - vl - _cross(w, s)
        return _Frame(R, w, rho, P, V, s, Lv, Ld, _cross(s, Lv))

    def heights(self, x):
        """The items' z (N+8,) [m] at flat x."""
        return self.frame(x).P[:, 2]

    def _rates(self, x):
        """The items' dz/dt (N+8,) [m/s] at flat x."""
        return self.frame(x).V[:, 2]

    def item_velocities(self, x):
        """The items' velocities (N+8,3) [m/s] at flat x (a new array)."""
        return self.frame(x).V

    def velocities(self, X):
        """The items' velocities (N+8,3) at buffer X (for ``contact_set``)."""
        return self.frame(X.a).V

    def _halt(self, x, stop):
        """``Ground._halt`` for the UAVs in ``stop``: a corner's velocity is the body's, and is
        left as it is (below STICK_SPEED, the corner sticks at the next piece)."""
        if np.count_nonzero(stop[:self.n]):
            x[self._sl[1]].reshape(self.n, 3)[stop[:self.n], :2] = 0.0

    def _minv(self, R) -> np.ndarray:
        """M^-1 (3N+6, 3N+6) of the generalised velocity at attitude R."""
        n = self.n
        Mi = np.zeros((self._dof, self._dof))
        idx = np.arange(3 * n)
        Mi[idx, idx] = np.repeat(1.0 / self._m, 3)
        j = 3 * n + np.arange(3)
        Mi[j, j] = 1.0 / self._ml
        Mi[3 * n + 3:, 3 * n + 3:] = R @ self._Ji @ R.T
        return Mi

    def _item_rows(self, items, dirs, rho) -> np.ndarray:
        """Rows (len(items), 3N+6): item k's velocity along dirs[j] (unit (3,) each)."""
        n = self.n
        A = np.zeros((len(items), self._dof))
        for r, (k, e) in enumerate(zip(items, dirs)):
            if k < n:
                A[r, 3 * k:3 * k + 3] = e
            else:
                A[r, 3 * n:3 * n + 3] = e
                A[r, 3 * n + 3:] = np.cross(rho[k - n], e)
        return A

    def rows(self, f, act, con, stick):
        """Constraint rows A (m, 3N+6) at _Frame f: one per taut wire, one normal row (e3) per
        item in ``con``, two tangential rows (e1, e2) per item in ``stick``; and the rows' wires,
        contact items and stick items (index arrays)."""
        n = self.n
        w, c, s = np.nonzero(act)[0], np.nonzero(con)[0], np.nonzero(stick)[0]
        Aw = np.zeros((len(w), self._dof))
        for r, i in enumerate(w):
            Aw[r, 3 * i:3 * i + 3] = f.Lv[i]
            Aw[r, 3 * n:3 * n + 3] = -f.Lv[i]
            Aw[r, 3 * n + 3:] = -f.C[i]
        items = list(c) + [k for k in s for _ in range(2)]
        dirs = [_AXES[2]] * len(c) + [_AXES[j] for _ in s for j in range(2)]
        A = np.vstack([Aw, self._item_rows(items, dirs, f.rho)])
        return A, w, c, s

    def _spin(self, f, items, dirs):
        """e . (w x (w x rho)) of each item along each direction (0 for a UAV): the part of an
        item's acceleration that is not in the rows."""
        n = self.n
        out = np.zeros(len(items))
        for r, (k, e) in enumerate(zip(items, dirs)):
            if k >= n:
                out[r] = e @ np.cross(f.w, np.cross(f.w, f.rho[k - n]))
        return out

    # -- the dense solve ---------------------------------------------------------------
    def solve(self, x, gc, a_c, act, ext_l):
        """The wires and the ground together at flat x with some item on the ground (``gc``):
        (mu (N,1), GroundForces (per item, N + 8 rows), cpf_sim.rigid.Accelerations). ``Ground.solve``'s system on
        the rows of the module's docstring: (A M^-1 G) lam = b - A a_u, G = A^T except a sliding
        item's normal column, which carries its kinetic friction (its force at the corner lam (e3 +
        mu d), d the corner's tangential direction of motion, or D while it has stopped); solved
        by least squares. a_c (N,3) the UAVs' accelerations without the wires and gravity
        (``Wires.accel``), act (N,) bool the taut wires, ext_l (3,) the load's outside
        acceleration or None."""
        n = self.n
        f = self.frame(x)
        con, stick, D, sliding = gc
        A, w, c, s = self.rows(f, act, con, stick)
        nw, nc = len(w), len(c)
        Mi = self._minv(f.R)
        G = A.T.copy()
        if self.fric > 0.0 and np.count_nonzero(sliding):
            for j in np.nonzero(sliding[c])[0]:
                k = c[j]
                vt = f.V[k, :2]
                sp = float(np.hypot(vt[0], vt[1]))
                if sp > STICK_SPEED and vt @ D[k, :2] > 0.0:
                    d = np.array([vt[0] / sp, vt[1] / sp, 0.0])
                else:
                    d = D[k]
                G[:, nw + j] = self._item_rows([k], [E3 + self.fric * d], f.rho)[0]
        W = x[self._sl[5]]
        au = np.empty(self._dof)
        au[:3 * n] = (a_c + self._g * E3).reshape(-1)
        au[3 * n:3 * n + 3] = self._g * E3 if ext_l is None else self._g * E3 + ext_l
        au[3 * n + 3:] = f.R @ (self._Ji @ -np.cross(W, self._J @ W))
        L2 = np.einsum('ij,ij->i', f.Lv, f.Lv)
        bw = (-np.einsum('ij,ij->i', f.Ld, f.Ld) + np.einsum('ij,ij->i', f.Lv, _cross(f.w, _cross(f.w, f.s)))
              - self._c1 * np.einsum('ij,ij->i', f.Lv, f.Ld) - self._wc0 * (L2 - self._L2))[w]
        citems, cdirs = list(c), [_AXES[2]] * nc
        sitems = [k for k in s for _ in range(2)]
        sdirs = [_AXES[j] for _ in s for j in range(2)]
        bn = -self._c1 * f.V[c, 2] - self._w2 * (f.P[c, 2] - self.gz) - self._spin(f, citems, cdirs)
        bs = -self._omega * f.V[s, :2].reshape(-1) - self._spin(f, sitems, sdirs)
        b = np.concatenate([bw, bn, bs])
        S = A @ Mi @ G
        lam = np.linalg.lstsq(S, b - A @ au, rcond=RCOND)[0]
        acc = au + Mi @ (G @ lam)
        mu = np.zeros((n, 1))
        mu[w, 0] = lam[:nw]
        Q = G[:, nw:] @ lam[nw:]                         # the ground's generalised force
        force = np.zeros((self.nb, 3))
        for j, k in enumerate(c):
            col = G[:, nw + j]
            e = col[3 * k:3 * k + 3] if k < n else col[3 * n:3 * n + 3]
            force[k] += lam[nw + j] * e
        lt = lam[nw + nc:].reshape(-1, 2)
        force[s, :2] += lt
        nrm = np.zeros(self.nb)
        nrm[c] = -lam[nw:nw + nc]
        tang = np.zeros((self.nb, 2))
        tang[s] = lt
        Wd = f.R.T @ acc[3 * n + 3:]
        a = acc[:3 * n + 3].reshape(n + 1, 3)
        ten = -mu[:, 0] * np.sqrt(L2)
        return mu, GroundForces(force, nrm, tang), \
            Accelerations(mu[:, 0], ten, a[:n], a[n], Wd, f.Lv)

    # -- impacts -----------------------------------------------------------------------
    def _apply(self, x, du, positions):
        """Adds the generalised change du (3N+6,) to x's positions (the load turned by du's last
        three, world) or velocities (the body rates from w), in place."""
        sp, sv, spl, svl, sq, sw = self._sl
        n = self.n
        if positions:
            x[sp] += du[:3 * n]
            x[spl] += du[3 * n:3 * n + 3]
            x[sq] = quat_turn(x[sq], du[3 * n + 3:])
        else:
            R = quat_to_matrix(x[sq])
            x[sv] += du[:3 * n]
            x[svl] += du[3 * n:3 * n + 3]
            x[sw] = R.T @ (R @ x[sw] + du[3 * n + 3:])

    def _u(self, x, f):
        """The generalised velocity u (3N+6,) of flat x (f its _Frame)."""
        return np.concatenate([x[self._sl[1]], x[self._sl[3]], f.w])

    def impact(self, x, act, con, released=None, resting=None, h=0.0):
        """``Ground.impact`` on the items (its rules and docstring): the positions projected onto
        the taut wires' lengths and the items in contact onto the plane (mass-weighted Gauss-Newton
        in M), then the inelastic impulse, the mass-weighted projection of u onto the
        constraints' null space, with the active set of resting contact and friction. An item's
        speed change per unit impulse is its row's diagonal of A M^-1 A^T. Modifies x in place;
        returns (act, con), new arrays."""
        n, nb = self.n, self.nb
        act, con, attached = impact_sets(act, con, released)
        gz = self.gz
        for _ in range(8):
            f = self.frame(x)
            L2 = np.einsum('ij,ij->i', f.Lv, f.Lv)
            over = L2 > self._Lstr2
            if attached is not None:
                over &= attached
            act |= over
            con |= f.P[:, 2] > gz + STRETCH_TOL
            g = np.concatenate([0.5 * (L2 - self._L2)[act], f.P[con, 2] - gz])
            if not g.size or np.max(np.abs(g)) < 1e-14:
                break
            A = self.rows(f, act, con, self._nostick)[0]
            Mi = self._minv(f.R)
            nu = np.linalg.lstsq(A @ Mi @ A.T, -g, rcond=RCOND)[0]
            self._apply(x, Mi @ (A.T @ nu), True)
        f = self.frame(x)
        Mi = self._minv(f.R)
        L = np.sqrt(np.einsum('ij,ij->i', f.Lv, f.Lv))
        Aw_all = self.rows(f, np.ones(n, dtype=bool), np.zeros(nb, dtype=bool), self._nostick)[0]
        per_w = np.einsum('ij,jk,ik->i', Aw_all, Mi, Aw_all) / np.maximum(L, 1e-12)
        An = self._item_rows(range(nb), [_AXES[2]] * nb, f.rho)
        per_c = np.einsum('ij,jk,ik->i', An, Mi, An)
        per_t = np.empty((nb, 2))                        # along e1 and e2: a corner turns the box unevenly
        for j in range(2):
            At = self._item_rows(range(nb), [_AXES[j]] * nb, f.rho)
            per_t[:, j] = np.einsum('ij,jk,ik->i', At, Mi, At)
        hold = np.zeros(nb)
        if resting is not None and resting.config is not None and resting.normal is not None:
            hold = np.where(resting.config.contact, np.maximum(resting.normal, 0.0), 0.0) * h
        hold = np.maximum(hold * per_c, REST_SPEED)
        stick = self._nostick
        if self.fric > 0.0:
            stick = con & (np.hypot(f.V[:, 0], f.V[:, 1]) <= STICK_SPEED)
        u = self._u(x, f)
        while np.count_nonzero(act) + np.count_nonzero(con):
            stick &= con
            A, w, c, s = self.rows(f, act, con, stick)
            imp = np.linalg.lstsq(A @ Mi @ A.T, -(A @ u), rcond=RCOND)[0]
            if not leave_first(imp, w, c, s, per_w, per_c, per_t, hold, self.fric, act, con, stick):
                self._apply(x, Mi @ (A.T @ imp), False)
                break
        return act, con

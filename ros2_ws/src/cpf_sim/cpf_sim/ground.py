"""The ground contact of the physics (docs/physics.md, "Ground"), pure numpy: the contact set
(lift-off, stick or slide), the dense Udwadia-Kalaba solve of the wires and the ground together
with Coulomb friction, the inelastic impact with resting contact, and the ground's event
measures (touchdown, a sliding body's stop).

``Ground(params)`` holds what these need of one ``SimParams`` with ``ground_z`` set;
``cpf_sim.dynamics.Dynamics`` uses it. Rows 0..N-1 of the (N+1,) body arrays are the UAVs, row N
the load."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .events import LOCATE_TOL
from .params import SimParams
from .state import E3, layout
from .wires import REL_TOL, REST_SPEED, RETAUT_TOL, STRETCH_TOL, TENSION_TOL

__all__ = ['Ground', 'Configuration', 'GroundForces', 'Resting', 'STICK_SPEED', 'impact_sets', 'leave_first']

STICK_SPEED = 1e-6          # [m/s] a body on the ground slower than this (tangentially) may stick


class Configuration(NamedTuple):
    """The ground's part of a constraint set, fixed over a piece of a step (all (N+1,)):
    ``contact`` the bodies on the ground, ``stick`` those also held tangentially, ``direction``
    (N+1,3) the sliding directions D at the piece's start, ``sliding`` = contact & ~stick."""
    contact: np.ndarray
    stick: np.ndarray
    direction: np.ndarray
    sliding: np.ndarray


class GroundForces(NamedTuple):
    """What one dense solve gives besides the wire multipliers: ``force`` (N+1,3) [N] the ground's
    force on each body (normal and friction), ``normal`` (N+1,) [N] the normal forces (the
    contact multipliers, > 0 pushing up), ``stick`` (N+1,2) [N] the tangential stick forces."""
    force: np.ndarray
    normal: np.ndarray
    stick: np.ndarray


class Resting(NamedTuple):
    """What an impact's resting-contact rule needs of the step in progress, carried from piece to
    piece: ``config`` the Configuration in force (None: no body on the ground) and ``normal`` the
    normal forces (N+1,) [N] of the latest dense solve (None: none yet in this step)."""
    config: Configuration | None
    normal: np.ndarray | None

    def solved(self, forces):
        """This with the normal forces of a new solve (unchanged if ``forces`` is None)."""
        return self if forces is None else Resting(self.config, forces.normal)


def leave_first(imp, w, c, s, per_w, per_c, per_t, hold, fric, act, con, stick) -> bool:
    """An impact's active set (``Ground.impact``): of the impulses ``imp`` on the rows of taut
    wires ``w``, contact items ``c`` and stick items ``s`` (``Ground.rows``' order), the one that
    breaks its rule most leaves its set (``act``, ``con`` or ``stick``, in place): a wire's that
    pushes by more than REST_SPEED, a contact's that pulls its item down by more than its ``hold``
    [m/s], a stick pair's beyond friction. ``per_w``, ``per_c``, ``per_t``: the speed change per
    unit impulse of each wire, and of each item normally and tangentially ((nb,): the same along
    both tangents, a point's; (nb, 2): along e1 and e2, a rigid body's corner). Returns whether one
    left (False: the impulse is the impact's)."""
    nw, nc = len(w), len(c)
    dvn = imp[nw:nw + nc] * per_c[c]                     # > 0: the ground pulls the item down
    bad = [imp[:nw] * per_w[w] - REST_SPEED, dvn - hold[c]]
    if len(s):
        dvn_s = np.zeros(len(con))
        dvn_s[c] = dvn
        it = imp[nw + nc:].reshape(-1, 2)
        if per_t.ndim == 1:
            dvt = np.hypot(*it.T) * per_t[s]
        else:
            dvt = np.hypot(it[:, 0] * per_t[s, 0], it[:, 1] * per_t[s, 1])
        bad.append(dvt - fric * (hold[s] - dvn_s[s]))
    bad = np.concatenate(bad)
    i = int(np.argmax(bad))
    if bad[i] <= 0.0:
        return False
    if i < nw:
        act[w[i]] = False
    elif i < nw + nc:
        con[c[i - nw]] = False
    else:
        stick[s[i - nw - nc]] = False
    return True


def impact_sets(act, con, released):
    """An impact's starting sets: (act, con) copied, a released wire out of act, and attached =
    ~released (None: none released; released wires never join)."""
    act = act.copy()
    con = con.copy()
    attached = None
    if released is not None and np.count_nonzero(released):
        attached = ~np.asarray(released, dtype=bool)
        act &= attached
    return act, con, attached


class Ground:
    """The plane z = ground_z under every body, with Coulomb friction. Keeps one cache: the
    system of the last dense solve (``_cache``: the configuration, the taut wires, and the parts of
    the system fixed for them, among them whether it is solved by least squares, decided at its
    first solve); a configuration equal to the cached one is that same object, so that its system
    is reused."""

    def __init__(self, params: SimParams):
        P = params
        self.n = n = P.n_uav
        self.nb = nb = n + 1
        self.gz = P.ground_z
        self.fric = P.friction
        self._m = P.mass
        self._inv_ml = 1.0 / P.load_mass
        self._inv_mall = np.concatenate([1.0 / P.mass, [1.0 / P.load_mass]])
        self._minv3 = np.repeat(self._inv_mall, 3)          # (3(N+1),) [1/kg]
        self._L2 = P.wire_length ** 2
        self._Lstr2 = (P.wire_length + STRETCH_TOL) ** 2
        self._ge3 = P.gravity * E3
        self._c1 = 2.0 * P.baumgarte_zeta * P.baumgarte_omega
        self._w2 = P.baumgarte_omega ** 2
        self._omega = P.baumgarte_omega
        self._lay = layout(n)
        self._n3 = 3 * n
        self._nostick = np.zeros(nb, dtype=bool)
        self._zL = np.zeros((n, 3))
        self._cache = None         # (config, act, _system(config, act)) of the last dense solve

    # -- the items' geometry (RigidGround's are a rigid load's corners) -----------------
    def heights(self, x):
        """The bodies' z (N+1,) [m] at flat x (a view)."""
        return x[2:3 * self.nb:3]

    def _rates(self, x):
        """The bodies' dz/dt (N+1,) [m/s] at flat x (a view)."""
        return x[self._lay.vel.start + 2:self._lay.vel.stop:3]

    def item_velocities(self, x):
        """The bodies' velocities (N+1,3) [m/s] at flat x (a view)."""
        return x[self._lay.vel].reshape(self.nb, 3)

    def velocities(self, X):
        """The bodies' velocities (N+1,3) at buffer X (a view; for ``contact_set``)."""
        return X.vel

    def _halt(self, x, stop):
        """The tangential velocity of the bodies in ``stop`` (N+1,) bool set to 0 in flat x."""
        self.item_velocities(x)[stop, :2] = 0.0

    # -- the dense solve ---------------------------------------------------------------
    def rows(self, Lv, act, con, stick):
        """Constraint rows A (m, 3(N+1)) on the bodies' accelerations (or velocities): one per taut
        wire (L_i at UAV i, -L_i at the load), one normal row (e3) per body in ``con``, two
        tangential rows (e1, e2) per body in ``stick``; and the rows' wires, contact bodies and
        stick bodies (index arrays)."""
        n, nb = self.n, self.nb
        w, c, s = np.nonzero(act)[0], np.nonzero(con)[0], np.nonzero(stick)[0]
        nw, nc, ns = len(w), len(c), len(s)
        A = np.zeros((nw + nc + 2 * ns, nb, 3))
        if nw:
            rw = np.arange(nw)
            A[rw, w] = Lv[w]
            A[rw, n] = -Lv[w]
        A[nw + np.arange(nc), c, 2] = 1.0
        rs = nw + nc + 2 * np.arange(ns)
        A[rs, s, 0] = 1.0
        A[rs + 1, s, 1] = 1.0
        return A.reshape(-1, 3 * nb), w, c, s

    def _system(self, gc, act):
        """The parts of ``solve``'s system fixed for one configuration (``gc``, the taut wires
        ``act``): the row indices, A with its ground rows (the wire rows are filled per call), the
        friction part of G (None: no body slides, or no friction), and whether to solve by least
        squares (decided at the first solve: a redundant set, e.g. a taut wire between two
        sticking bodies)."""
        con, stick, D, sliding = gc
        A, w, c, s = self.rows(self._zL, act, con, stick)
        nw = len(w)
        slide = None
        if self.fric > 0.0 and np.count_nonzero(sliding):
            j = np.nonzero(sliding[c])[0]                # the sliding bodies' normal columns
            slide = (c[j], nw + j, D[c[j], :2])
        return [w, c, s, np.arange(nw), A, slide, None]

    def solve(self, X, gc, a_c, Lv, rhs, mact, ext_l):
        """Wire multipliers mu (N,1) and the GroundForces with some body on the ground (``gc``):
        the taut wires, the contact normals and the stick rows solved together (Udwadia-Kalaba,
        dense): (A M^-1 G) lam = b - A a_u, constraint forces G lam. A: ``rows``; G = A^T except
        that a sliding body's normal column carries its kinetic friction, force lam (e3 + mu d_k)
        (normal force n_k = -lam, friction -mu n_k d_k: linear in lam, so exact; G != A^T: the
        system is not symmetric), d_k the direction of the body's tangential velocity at X (or
        D_k, the sliding direction of the piece, while that velocity is below STICK_SPEED or does
        not point along D_k, i.e. once the body has stopped). Targets (Baumgarte): a normal row
        e3 . a_k = -2 zeta omega v_z - omega^2 (z - ground_z), a stick row a_t = -omega v_t. A
        redundant set is solved by least squares (the smallest solution). a_c, Lv, rhs: as
        ``Wires.targets`` gives them; mact (N,1) = m * taut; ext_l (3,) the load's external force
        / mass or None."""
        n, nb = self.n, self.nb
        act = mact[:, 0] > 0.0
        cache = self._cache
        if cache is None or cache[0] is not gc or not np.array_equal(cache[1], act):
            cache = self._cache = (gc, act, self._system(gc, act))
        sysm = cache[2]
        w, c, s, rw, A, slide, lsq = sysm
        nw, nc = len(w), len(c)
        if nw:
            A = A.copy()
            A3 = A.reshape(-1, nb, 3)
            A3[rw, w] = Lv[w]
            A3[rw, n] = -Lv[w]
        pos, vel = X.pos, X.vel
        if slide is None:
            G = A.T
        else:   # kinetic friction against the tangential velocity here (D_k while it points back)
            k, col, Dk = slide
            vt = vel[k, :2]
            sp = np.sqrt(np.einsum('ij,ij->i', vt, vt))
            ok = (sp > STICK_SPEED) & (np.einsum('ij,ij->i', vt, Dk) > 0.0)
            d = np.where(ok[:, None], vt / np.where(ok, sp, 1.0)[:, None], Dk)
            G = A.T.copy()
            G[3 * k, col] = self.fric * d[:, 0]
            G[3 * k + 1, col] = self.fric * d[:, 1]
        au = np.empty((nb, 3))                           # unconstrained accelerations
        au[:n] = a_c
        au[n] = 0.0 if ext_l is None else ext_l
        au += self._ge3
        b = np.concatenate([rhs[w, 0],
                            -self._c1 * vel[c, 2] - self._w2 * (pos[c, 2] - self.gz) - au[c, 2],
                            (-self._omega * vel[s, :2] - au[s, :2]).ravel()])
        S = A @ (self._minv3[:, None] * G)
        if lsq is None:
            sysm[6] = lsq = bool(np.linalg.cond(S) > 1e10)
        lam = np.linalg.lstsq(S, b, rcond=None)[0] if lsq else np.linalg.solve(S, b)
        mu = np.zeros((n, 1))
        mu[w, 0] = lam[:nw]
        force = (G[:, nw:] @ lam[nw:]).reshape(nb, 3)
        nrm = np.zeros(nb)
        nrm[c] = -lam[nw:nw + nc]
        tang = np.zeros((nb, 2))
        tang[s] = lam[nw + nc:].reshape(-1, 2)
        return mu, GroundForces(force, nrm, tang)

    # -- the contact set ---------------------------------------------------------------
    def configuration(self, con, stick, D):
        """The Configuration of these contact, stick and direction arrays (None if no body is on
        the ground): the cached one if it is the same, so that its system is reused, else a new
        one (the arrays are then copied)."""
        if not np.count_nonzero(con):
            return None
        cache = self._cache
        if cache is not None:
            old = cache[0]
            if np.array_equal(old[0], con) and np.array_equal(old[1], stick) and np.array_equal(old[2], D):
                return old
        return Configuration(con.copy(), stick.copy(), D.copy(), con & ~stick)

    def contact_set(self, vel, d, act, con, forces, drop=True):
        """The constraint set at a piece's start with some body on the ground (``con`` (N+1,)
        bool): wires that would push (tension < -TENSION_TOL) and contacts that would pull (normal
        force < -TENSION_TOL: lift-off) leave it, the worst first, re-solving each time (wires and
        ground together); then stick or slide: a body in contact moving tangentially faster than
        STICK_SPEED slides along its tangential velocity, the others stick, unless the stick force
        they need exceeds friction * normal force (then they slide along the force that drives
        them, the one exceeding it most first, re-solving each time). ``drop=False``: friction
        only (the sets as given). ``vel`` (N+1,3) the bodies' velocities, ``d`` (N,) the wires'
        distances, ``forces(config, act)`` -> (mu (N,), GroundForces or None) at the state.
        Returns (act, con, config, the GroundForces of the last solve or None), new arrays."""
        nb = self.nb
        act = act.copy()
        con = con.copy()
        vt = vel[:, :2]
        sp = np.hypot(vt[:, 0], vt[:, 1])
        D = np.zeros((nb, 3))
        moving = con & (sp > STICK_SPEED)
        D[moving, :2] = vt[moving] / sp[moving, None]
        stick = con & ~moving
        last = None
        for _ in range(self.n + 3 * nb + 1):
            gc = self.configuration(con, stick, D)
            if gc is None and not drop:
                break
            mu, gf = forces(gc, act)
            if gf is not None:
                last = gf
            if drop:
                tension = np.where(act, -mu * d, np.inf)
                i = int(np.argmin(tension))
                nrm = np.where(con, gf.normal, np.inf) if gc is not None else np.full(nb, np.inf)
                k = int(np.argmin(nrm))
                if min(tension[i], nrm[k]) < -TENSION_TOL:
                    if tension[i] <= nrm[k]:
                        act[i] = False
                    else:
                        con[k] = stick[k] = False
                        D[k] = 0.0
                    continue
                if gc is None:
                    break
            tang = gf.stick
            tn = np.hypot(tang[:, 0], tang[:, 1])
            excess = np.where(stick, tn - self.fric * np.maximum(gf.normal, 0.0), -np.inf)
            k = int(np.argmax(excess))
            if not excess[k] > TENSION_TOL:
                break
            stick[k] = False                             # starts to slide, along the force
            D[k, :2] = -tang[k] / tn[k]
        return act, con, self.configuration(con, stick, D), last

    def near(self, x, con):
        """Bodies off the ground at the plane (within RETAUT_TOL) at flat x, at a piece's start:
        (those not leaving it faster than REL_TOL (N+1,) bool, whether some of them is below the
        plane or moving into it: an impact), or (None, False) if no body is near it. A body at
        the plane but leaving it is in flight: joined, Baumgarte would hold it down."""
        gz = self.gz
        z = self.heights(x)
        near = ~con & (z >= gz - RETAUT_TOL)
        if not np.count_nonzero(near):
            return None, False
        vz = self._rates(x)
        near &= (z > gz + STRETCH_TOL) | (vz >= -REL_TOL)
        return near, bool(np.count_nonzero(near & ((z > gz + STRETCH_TOL) | (vz > REL_TOL))))

    # -- impacts -----------------------------------------------------------------------
    def impact(self, x, act, con, released=None, resting=None, h=0.0):
        """An impact with some body on the ground (``con``), the wires and the ground together
        (dense; ``Wires.retighten`` is the same without the ground): the positions are projected
        onto the taut wires' lengths and the contact bodies onto the plane (mass-weighted
        Gauss-Newton; a slack wire left stretched joins ``act``, a body left below the plane joins
        ``con``), then an inelastic, frictionless impulse makes the relative speed along every
        taut wire and the normal velocity of every body in contact zero (tangential velocities are
        kept). Active set, the worst first: a wire whose impulse would push it and a contact whose
        impulse would pull its body down leave, unless that changes the speed by less than
        REST_SPEED (resting contact, the force decides at the next piece); for a contact the limit
        is the larger of REST_SPEED and N h / m (N its normal force in ``resting``, over the
        sub-step h), and a sticking body is held tangentially too while the impulse that needs is
        within friction * (N h + its normal impulse), else it slides through the impact
        (docs/physics.md, "Resting contact at an impact"). The velocity change is the
        mass-weighted projection onto the constraints: the kinetic energy never grows. Released
        hooks never join. Modifies x in place; returns (act, con), new arrays."""
        n, nb = self.n, self.nb
        lay = self._lay
        act, con, attached = impact_sets(act, con, released)
        gz, minv3 = self.gz, self._minv3
        Lstr2 = self._Lstr2
        pos = x[lay.pos].reshape(nb, 3)                  # views into x
        vel = x[lay.vel].reshape(nb, 3)
        for _ in range(8):   # positions: (|L|^2 - d^2)/2 = 0 on the wires, z = ground_z in contact
            Lv = pos[:n] - pos[n]
            L2 = np.einsum('ij,ij->i', Lv, Lv)
            over = L2 > Lstr2
            if attached is not None:
                over &= attached
            act |= over
            con |= pos[:, 2] > gz + STRETCH_TOL
            g = np.concatenate([0.5 * (L2 - self._L2)[act], pos[con, 2] - gz])
            if not g.size or np.max(np.abs(g)) < 1e-14:
                break
            A = self.rows(Lv, act, con, self._nostick)[0]
            nu = np.linalg.lstsq((A * minv3) @ A.T, -g, rcond=None)[0]
            pos += (minv3 * (nu @ A)).reshape(nb, 3)
        Lv = pos[:n] - pos[n]
        # speed change per unit impulse: along a wire, of a body along the normal
        per_w = np.sqrt(np.einsum('ij,ij->i', Lv, Lv)) * (1.0 / self._m + self._inv_ml)
        per_c = self._inv_mall
        # resting contact: the impulse the normal force of the bodies in contact delivers over
        # the sub-step [N s] (the bodies' weight less the wires' lift; 0 for a touchdown)
        hold = np.zeros(nb)
        if resting is not None and resting.config is not None and resting.normal is not None:
            hold = np.where(resting.config.contact, np.maximum(resting.normal, 0.0), 0.0) * h
        hold = np.maximum(hold * per_c, REST_SPEED)      # as a speed of the body [m/s]
        stick = self._nostick
        if self.fric > 0.0:                              # sticking bodies: held tangentially too
            stick = con & (np.hypot(vel[:, 0], vel[:, 1]) <= STICK_SPEED)
        while np.count_nonzero(act) + np.count_nonzero(con):
            stick &= con
            A, w, c, s = self.rows(Lv, act, con, stick)
            imp = np.linalg.lstsq((A * minv3) @ A.T, -(A @ vel.ravel()), rcond=None)[0]
            if not leave_first(imp, w, c, s, per_w, per_c, per_c, hold, self.fric, act, con, stick):
                vel += (minv3 * (imp @ A)).reshape(nb, 3)
                break
        return act, con

    # -- event measures ----------------------------------------------------------------
    def over(self, x, con, gc):
        """The largest ground event measure at flat x and its item: z - ground_z of a body off the
        ground (> 0: below the plane, a touchdown; item N + k for body k) and -(v_k . D_k) of a
        body sliding in ``gc`` ([m/s] > 0: it has stopped and turns back; item N + nb + k, nb the
        number of items: N + 1 here, N + 8 for a rigid load's corners)."""
        n, nb = self.n, self.nb
        g = self.heights(x) - self.gz
        if gc is None:                                   # no body on the ground (the common case)
            k = int(np.argmax(g))
            return float(g[k]), n + k
        g[con] = -np.inf
        k = int(np.argmax(g))
        best, item = float(g[k]), n + k
        if np.count_nonzero(gc[3]):
            v = self.item_velocities(x)
            st = np.where(gc[3], -np.einsum('ij,ij->i', v, gc[2]), -np.inf)
            k = int(np.argmax(st))
            if st[k] > best:
                best, item = float(st[k]), n + nb + k
        return best, item

    def measure(self, x, k, gc):
        """(value, rate or None) of ground event item N + k at flat x (items as in ``over``)."""
        nb = self.nb
        if k < nb:
            return self.heights(x)[k] - self.gz, self._rates(x)[k]
        k -= nb
        v = self.item_velocities(x)[k]
        return -float(v @ gc[2][k]), None

    def event(self, xs, con, j, gc):
        """At a located event at flat xs (item j, ``over``): the bodies off the ground now at the
        plane (within RETAUT_TOL; body j - N if the event is its touchdown), returned as an (N+1,)
        mask of touchdowns. A body sliding in ``gc`` whose velocity no longer points along its
        sliding direction D (v . D <= LOCATE_TOL, or the event's) has stopped if its tangential
        speed is below STICK_SPEED: that is removed (in place; it then sticks or slides anew at the
        next piece's start); else it has turned by 90 degrees within the step, and the next piece
        only starts with its new direction."""
        n, nb = self.n, self.nb
        newc = ~con & (self.heights(xs) >= self.gz - RETAUT_TOL)
        newc &= self._rates(xs) >= -REL_TOL              # not leaving it
        if n <= j < n + nb:
            newc[j - n] = True
        if gc is not None and np.count_nonzero(gc[3]):
            v = self.item_velocities(xs)
            along = np.einsum('ij,ij->i', v, gc[2])
            stop = gc[3] & (along <= LOCATE_TOL)
            if j >= n + nb:
                stop[j - n - nb] = True
            stop &= np.hypot(v[:, 0], v[:, 1]) <= STICK_SPEED
            self._halt(xs, stop)
        return newc

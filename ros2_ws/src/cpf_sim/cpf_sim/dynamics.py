"""Physics of N multirotors carrying a point-mass load on N wires (paper Sec. III), numpy with a compiled hot path:
``Dynamics``, the integrator (RK4 with the commands held, sub-steps cut at events, error control
on the wires) and its public API. The model, its sources, assumptions, equations and
parameters are described in docs/physics.md.

The parts it is made of are modules of their own: the parameters (``cpf_sim.params``), the state
and its flat layout (``cpf_sim.state``), the low-level controller and attitude loop
(``cpf_sim.attitude``), the wires (``cpf_sim.wires``), the ground contact (``cpf_sim.ground``),
the events inside a step and their location (``cpf_sim.events``), the initial and rest
states (``cpf_sim.initial``), and the compiled kernels of the step with no body on the ground
(``cpf_sim.kernels``; docs/physics.md, "The compiled step").
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .attitude import AttitudeLoop, limit_forces
from .events import GROUND, WIRE, locate, record, transitions
from .ground import STICK_SPEED, Ground, Resting
from .kernels import constants, rigid_wires, rk4_free, rk4_rigid, wire_outputs, wires_free
from .params import SimParams
from .rigid import RigidWires, quat_rate
from .rigid_ground import RigidGround
from .state import E3, RIGID_GROUND_ITEMS, SimState, StateViews, StepInfo, layout
from .wires import REL_TOL, RETAUT_TOL, STRETCH_TOL, TENSION_TOL, Wires

__all__ = ['Dynamics', 'TENSION_TOL', 'RETAUT_TOL', 'RESIDUAL_TOL', 'CONTACT_FRACTION', 'STICK_SPEED']

RESIDUAL_TOL = 1e-7         # [m] a (sub-)step that leaves a taut wire's residual above this and
                            # above the residual it started with is integrated again in halves
MAX_REFINE = 6              # halvings at most (a sub-step in 2**6 pieces)
CONTACT_FRACTION = 0.1      # a UAV closer to the load than this fraction of its wire is in contact


class _Held(NamedTuple):
    """What a step holds over its sub-steps: the limited forces fl (N,3) [N], the thrust axes
    b3d (N,3), the yaw rates r (N,) [rad/s], the external forces / mass ext_u (N,3) and ext_l (3,)
    [m/s^2] (None: none), the released hooks rel (N,) bool and attached = ~rel (None: none
    released)."""
    fl: np.ndarray
    b3d: np.ndarray
    r: np.ndarray
    ext_u: np.ndarray | None
    ext_l: np.ndarray | None
    rel: np.ndarray | None = None
    attached: np.ndarray | None = None


class Dynamics:
    """Integrator for one SimParams. ``step(state, commands, dt=None) -> (new_state, info)``.

    Not thread-safe (it keeps work buffers and the ground's cache); use one instance per
    thread."""

    def __init__(self, params: SimParams):
        self.params = P = params
        self.n = n = P.n_uav
        self._rigid = rigid = P.rigid_load is not None   # a rigid-body load (cpf_sim.rigid): numpy stages
        self.wires = RigidWires(P) if rigid else Wires(P)
        self.ground = None if P.ground_z is None else RigidGround(P) if rigid else Ground(P)
        self._m = P.mass
        self._m_col = P.mass[:, None]
        self._inv_m_col = 1.0 / P.mass[:, None]
        self._ge3 = P.gravity * E3
        self._inv_ml = 1.0 / P.load_mass
        self._mu_tol = (TENSION_TOL / P.wire_length)[:, None]   # push test on mu, taut wires
        self._att = AttitudeLoop(P)
        self._lay = layout(n, rigid)
        # wire forces on all bodies: [mu_i L_i; -sum mu_i L_i] = gsum @ (mu L)
        self._gsum = np.vstack([np.eye(n), -np.ones((1, n))])
        self._inv_mall = np.concatenate([1.0 / P.mass, [1.0 / P.load_mass]])[:, None]
        self._X0 = StateViews(n, rigid=rigid)
        self._XS = StateViews(n, rigid=rigid)
        self._K = [StateViews(n, rigid=rigid) for _ in range(4)]
        self._XE = StateViews(n, rigid=rigid)
        self._contact = CONTACT_FRACTION * P.wire_length
        self._Lw = P.wire_length
        self._n3 = 3 * n
        self._gz = P.ground_z
        self._nb = n + (RIGID_GROUND_ITEMS if rigid else 1)   # the ground's items: the UAVs, the load or its corners
        self._max_events = 2 * n + 4 + (0 if P.ground_z is None else 3 * self._nb)
        lay = self._lay                                  # the compiled step's fixed offsets
        if (lay.pl.start, lay.v.start, lay.vl.start, lay.R.start, lay.w.start) != (
                3 * n, 3 * n + 3, 6 * n + 3, 6 * n + 6, 15 * n + 6):
            raise AssertionError('BLOCKS: cpf_sim.kernels needs p, pl, v, vl, R, w in this order')
        self._U, self._S = constants(P)
        self._no_ext_u, self._no_ext_l = np.zeros((n, 3)), np.zeros(3)
        self._mu0 = np.empty(n)
        self._no_release = np.zeros(n, dtype=bool)
        if rigid:                                        # the compiled rigid step's constants (kernels.rk4_rigid)
            body = P.rigid_load
            self._body = tuple(np.ascontiguousarray(a, dtype=float) for a in
                               (body.attach, body.inertia, body.inv_inertia, P.wire_length))

    # -- forces and the right-hand side --------------------------------------------------
    def _wires(self, X, flm, mact, gc, held):
        """Translational part at buffer X, flm = f_lim / m, mact = m * taut (N,1), ``gc`` the
        ground's Configuration (None: no body on the ground: the compiled ``kernels.wires_free``, with
        a rigid load ``kernels.rigid_wires``; else ``_wires_numpy``). Returns (a_c, mu, Lv, L2, -T/m,
        GroundForces or None), per-UAV scalars as (N,1) columns (``Wires.targets``); mu the wire
        multipliers (force on UAV i = mu_i L_i). A rigid load with an item on the ground:
        ``_wires_rigid_ground``."""
        if gc is not None:
            if self._rigid:
                return self._wires_rigid_ground(X, flm, mact, gc, held)[:6]
            return self._wires_numpy(X, flm, mact, gc, held)
        n = self.n
        a_c, Lv, mu, L2, Tm = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 1)), np.empty((n, 1)), np.empty((n, 1))
        has_ext = held.ext_l is not None
        ext = (held.ext_u, held.ext_l) if has_ext else (self._no_ext_u, self._no_ext_l)
        if self._rigid:                                  # the compiled rigid_wires (rigid.solve's)
            rigid_wires(X.a, flm, mact[:, 0], self._U, self._S, *ext, has_ext, *self._body, Lv, a_c, mu[:, 0],
                        L2[:, 0], Tm[:, 0], np.empty(3))
        else:
            wires_free(X.a, flm, mact[:, 0], self._U, self._S, *ext, has_ext, Lv, a_c, mu[:, 0], L2[:, 0], Tm[:, 0])
        return a_c, mu, Lv, L2, Tm, None

    def _wires_numpy(self, X, flm, mact, gc, held):
        """``_wires`` in numpy: ``Wires.targets``, then ``Ground.solve`` with a body on the ground,
        else ``Wires.woodbury`` (the reference of the compiled ``wires_free``)."""
        a_c, Lv, L2, rhs, Tm = self.wires.targets(X, flm, held.ext_u, held.ext_l)
        if gc is not None:                               # some body on the ground
            mu, gf = self.ground.solve(X, gc, a_c, Lv, rhs, mact, held.ext_l)
            return a_c, mu, Lv, L2, Tm, gf
        return a_c, self.wires.woodbury(Lv, L2, rhs, mact), Lv, L2, Tm, None

    def _wires_rigid(self, X, flm, mact, held):
        """``_wires`` with a rigid load in numpy (``RigidWires.solve_at``; no ground), the numpy stages'
        (the reference of ``kernels.rigid_wires``): (a_c, mu, Lv, L2, -T/m, None, the
        cpf_sim.rigid.Accelerations)."""
        a_c, Tm, acc = self.wires.solve_at(X, flm, mact[:, 0] > 0.0, held.ext_u, held.ext_l)
        Lv = acc.L
        return a_c, acc.mu[:, None], Lv, np.einsum('ij,ij->i', Lv, Lv)[:, None], Tm, None, acc

    def _wires_rigid_ground(self, X, flm, mact, gc, held):
        """``_wires`` with a rigid load and some item on the ground (``cpf_sim.rigid_ground``,
        numpy): (a_c, mu, Lv, L2, -T/m, GroundForces per item, the cpf_sim.rigid.Accelerations)."""
        a_c, Tm = self.wires.accel(X, flm, held.ext_u)
        mu, gf, acc = self.ground.solve(X.a, gc, a_c, mact[:, 0] > 0.0, held.ext_l)
        Lv = acc.L
        return a_c, mu, Lv, np.einsum('ij,ij->i', Lv, Lv)[:, None], Tm, gf, acc

    def _rhs(self, X, K, flm, mact, RdT, Mt, gc, held):
        """dx/dt at buffer X into buffer K. Returns (mu (N,1), a new array, GroundForces or None).
        RdT: R_d^T (N,3,3); Mt (N,3,9): Mt @ vec(R_d^T R) = -kR e_R + kW R^T R_d w_d. A rigid
        load's attitude and body rates too (cpf_sim.rigid: the quaternion's rate, Euler's equations)."""
        if self._rigid:
            if gc is not None:                           # an item on the ground: every acceleration
                _, mu, _, _, _, gf, acc = self._wires_rigid_ground(X, flm, mact, gc, held)
                np.copyto(K.pos, X.vel)
                K.velu[:] = acc.a_uav
                K.vl[:] = acc.a_load
                K.ql[:] = quat_rate(X.ql, X.wl)
                K.wl[:] = acc.omega_dot
                self._att.rates(X, K, RdT, Mt)
                return mu, gf
            a_c, mu, Lv, _, _, gf, acc = self._wires_rigid(X, flm, mact, held)
            K.ql[:] = quat_rate(X.ql, X.wl)
            K.wl[:] = acc.omega_dot
        else:
            a_c, mu, Lv, _, _, gf = self._wires_numpy(X, flm, mact, gc, held)
        np.copyto(K.pos, X.vel)
        vel = K.vel
        np.matmul(self._gsum, mu * Lv, out=vel)          # wire forces on UAVs and load
        if gf is not None:
            vel += gf.force                              # the ground's forces
        vel *= self._inv_mall
        vel += self._ge3
        K.velu += a_c
        if held.ext_l is not None:
            K.vl += held.ext_l
        self._att.rates(X, K, RdT, Mt)                   # attitude: PD on SO(3)
        return mu, gf

    def _rk4(self, x, act, yaw0, h, gc, held):
        """One RK4 step of length h from flat x with a fixed constraint set (``act``, ``gc``).
        Returns (x_new (new array), mu (N,1) at x: the wire multipliers of the first stage, the
        GroundForces of the last stage or None). With no body on the ground (gc None) it is the
        compiled ``cpf_sim.kernels.rk4_free`` (with a rigid load ``rk4_rigid``); else the numpy
        stages (``_rk4_numpy``)."""
        if gc is not None:
            return self._rk4_numpy(x, act, yaw0, h, gc, held)
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self._lay.size,):
            raise ValueError(f'state: expected a flat state of {self._lay.size} values, got shape {x.shape}')
        xn = np.empty(x.shape)
        mu = self._mu0
        has_ext = held.ext_l is not None
        args = (x, float(h), held.fl * self._inv_m_col, np.ascontiguousarray(held.b3d, dtype=float),
                np.ascontiguousarray(yaw0, dtype=float), np.ascontiguousarray(held.r, dtype=float), self._m * act,
                self._U, self._S, held.ext_u if has_ext else self._no_ext_u, held.ext_l if has_ext else self._no_ext_l,
                has_ext)
        if self._rigid:
            rk4_rigid(*args, *self._body, xn, mu)
        else:
            rk4_free(*args, xn, mu)
        return xn, mu[:, None].copy(), None

    def _rk4_numpy(self, x, act, yaw0, h, gc, held):
        """``_rk4`` with the numpy stages (``_rhs``): the reference of the compiled step, and the
        path with a body on the ground."""
        RdT, Mt = self._att.targets(held.b3d, yaw0, held.r, h)
        mact = self._m_col * act[:, None]
        fl = held.fl * self._inv_m_col
        X0, XS = self._X0, self._XS
        K1, K2, K3, K4 = self._K
        np.copyto(X0.a, x)
        mu, _ = self._rhs(X0, K1, fl, mact, RdT[0], Mt[0], gc, held)
        np.multiply(K1.a, 0.5 * h, out=XS.a)
        XS.a += X0.a
        self._rhs(XS, K2, fl, mact, RdT[1], Mt[1], gc, held)
        np.multiply(K2.a, 0.5 * h, out=XS.a)
        XS.a += X0.a
        self._rhs(XS, K3, fl, mact, RdT[1], Mt[1], gc, held)
        np.multiply(K3.a, h, out=XS.a)
        XS.a += X0.a
        _, gf = self._rhs(XS, K4, fl, mact, RdT[2], Mt[2], gc, held)
        K2.a += K3.a
        K1.a += K4.a
        K2.a *= 2.0
        K1.a += K2.a
        K1.a *= h / 6.0
        xn = K1.a + X0.a
        # re-orthonormalise R (one Newton step of the polar decomposition)
        R = self._lay.view(xn, 'R')
        R2 = np.matmul(R, np.matmul(R.transpose(0, 2, 1), R))
        R *= 1.5
        R2 *= 0.5
        R -= R2
        if self._rigid:                                  # the load's quaternion back to unit length
            q = self._lay.view(xn, 'ql')
            q /= np.sqrt(q @ q)
        return xn, mu, gf

    def _mu_at(self, x, act, held):
        """The wire multipliers mu (N,) at flat x with the taut set ``act``, no body on the ground."""
        X = self._XE
        np.copyto(X.a, x)
        return self._wires(X, held.fl * self._inv_m_col, self._m_col * act[:, None], None, held)[1][:, 0]

    def _release_pushing(self, x, act, held, mu=None):
        """``Wires.release_pushing`` at flat x with no body on the ground."""
        return self.wires.release_pushing(x, act, lambda a: self._mu_at(x, a, held), mu)

    def _contact_set(self, x, fl, act, con, held, drop=True):
        """``Ground.contact_set`` at flat x: returns (act, con, config, the GroundForces of its
        last solve or None)."""
        X = self._XE
        np.copyto(X.a, x)
        flm = fl * self._inv_m_col

        def forces(gc, a):
            got = self._wires(X, flm, self._m_col * a[:, None], gc, held)
            return got[1][:, 0], got[5]
        return self.ground.contact_set(self.ground.velocities(X), self.wires.distances(x), act, con, forces, drop)

    # -- impacts and events ------------------------------------------------------------
    def retighten(self, x, act, released=None):
        """Re-tightening (a rigid load's: cpf_sim.rigid.retighten, the same at its attachment points):
        first the positions are projected onto the constraints of ``act``
        (mass-weighted Gauss-Newton; the centre of mass does not move), then an inelastic
        impulse along the wires makes L_i . (v_i - v_l) = 0 on every wire of the returned
        constraint set; the impulses on the UAVs and on the load cancel, so the total momentum
        is unchanged. A wire that the projection leaves longer than its length (by STRETCH_TOL)
        joins ``act``: the projection moves the load, and a slack wire cannot end up stretched.
        A wire whose impulse would push is released (active-set loop, most-pushing first), unless
        the push changes its relative speed by less than REST_SPEED: such a wire would come back
        taut within a fraction of a millisecond, again and again (a Zeno cascade of impacts that
        converges to the wire being taut), so it is kept taut (resting contact) and the force
        decides at the next (sub-)step. ``released`` (N,) bool or None: wires whose hook has
        released (``SimState.released``) never join. Modifies x in place; returns the
        constraint set."""
        return self.wires.retighten(x, act, released)

    def _impulse(self, x, act, con, released, resting, h):
        """An impact: ``retighten`` while no body is on the ground (or without a ground; con is
        None then), else ``Ground.impact``. Modifies x in place; returns (act, con)."""
        if con is None or not np.count_nonzero(con):
            return self.wires.retighten(x, act, released), con
        return self.ground.impact(x, act, con, released, resting, h)

    def _over(self, x, slack, con, gc):
        """The largest event measure at flat x and its item: a slack wire's overshoot (item i <
        N, ``Wires.slack_over``) or, with a ground, a ground event (``Ground.over``)."""
        g, j = self.wires.slack_over(x, slack)
        if con is not None:
            gg, k = self.ground.over(x, con, gc)
            if gg > g:
                return gg, k
        return g, j

    def _measure(self, x, j, gc):
        """(value, rate or None) of event item j at flat x (items as in ``_over``)."""
        if j < self.n:
            return self.wires.distances(x)[j] - self._Lw[j], self.wires.rel_speed(x)[j]
        return self.ground.measure(x, j - self.n, gc)

    # -- one sub-step ------------------------------------------------------------------
    def _piece_start(self, x, owned, act, con, t, h, held, events, resting):
        """The constraint set at the start of a piece of a sub-step (of length h; the piece is
        the sub-step or what an event left of it). Slack wires at their length and not
        approaching are candidates: stretched or separating, an impact (projection and impulse,
        else only Baumgarte would pull the wire back), then all join by the sign of their
        force. With a ground, bodies at the plane join the contact set by the sign of their
        force, those below it or moving into it after an impact; with some body on the ground
        the wires and the ground decide together (``Ground.contact_set``). Impacts are recorded
        in ``events``. Returns (x, owned, act, con, resting, prev, cprev, any_slack): x a new
        array if an impact changed it (``owned``: x may be modified), prev and cprev the sets the
        piece's other transitions are counted from, any_slack whether some wire is slack."""
        prev, cprev = act, con
        any_slack = np.count_nonzero(act) != self.n
        join = None
        if any_slack:
            join, hit = self.wires.candidates(x, act, held.attached)
            if hit:
                if not owned:
                    x, owned = x.copy(), True
                act, con = self._impulse(x, act | join, con, held.rel, resting, h)
                record(t, prev, act, WIRE, events)
                if self._gz is not None:
                    record(t, cprev, con, GROUND, events)
                prev, cprev = act, con
                join &= act
            if join is not None:
                join = act | join                        # the candidates: by the force sign
                if self._gz is None:
                    act = self._release_pushing(x, join, held)
        if self._gz is not None:
            cand = act if join is None else join
            near, hit = self.ground.near(x, con)
            if hit:
                if not owned:
                    x, owned = x.copy(), True
                cand, con = self.ground.impact(x, cand, con | near, held.rel, resting, h)
                record(t, prev, cand, WIRE, events)
                record(t, cprev, con, GROUND, events)
                prev, cprev = cand, con
            elif near is not None:
                con = con | near
            if np.count_nonzero(con):
                act, con, gc, gf = self._contact_set(x, held.fl, cand, con, held)
                resting = Resting(gc, resting.normal).solved(gf)
                any_slack = any_slack or np.count_nonzero(act) != self.n
            else:
                resting = Resting(None, resting.normal)
                if join is not None:
                    act = self._release_pushing(x, cand, held)
        return x, owned, act, con, resting, prev, cprev, any_slack

    def _integrate(self, x, act, yaw, h, held, resting):
        """RK4 over h from flat x, optimistic: with no body on the ground, the pull/push sign of
        the first stage (same set, same x) is checked after, and a wire that would push is
        released and the piece integrated again (with a body on the ground the set was decided
        at x already). Returns (x1, act, resting, whether a wire was released)."""
        gc = resting.config
        x1, mu0, gf = self._rk4(x, act, yaw, h, gc, held)
        resting = resting.solved(gf)
        if gc is None and np.count_nonzero(mu0 > self._mu_tol):
            act = self._release_pushing(x, act, held, mu0[:, 0])
            x1, _, _ = self._rk4(x, act, yaw, h, None, held)
            return x1, act, resting, True
        return x1, act, resting, False

    def _at_event(self, xs, j, act, con, slack, ts, h, held, events, resting):
        """The impact at a located event at flat xs (item j, ``_over``; time ts): the slack wires
        now at their length and, with a ground, the bodies now at the plane (``Ground.event``)
        join through an impact; with a body on the ground, a wire near its length whose ends
        approach is not part of it (else the projection would snap it to its length). Records the
        transitions. Modifies xs in place; returns (act, con)."""
        newly = slack & (self.wires.distances(xs) >= self._Lw - RETAUT_TOL)
        if self._gz is None:
            newly[j] = True
            after, cafter = self._impulse(xs, act | newly, con, held.rel, resting, h)
        else:
            newc = self.ground.event(xs, con, j, resting.config)
            if np.count_nonzero(con) or np.count_nonzero(newc):
                newly &= self.wires.rel_speed(xs) >= -REL_TOL
            if j < self.n:
                newly[j] = True
            if np.count_nonzero(newly) + np.count_nonzero(newc):
                after, cafter = self._impulse(xs, act | newly, con | newc, held.rel, resting, h)
            else:
                after, cafter = act, con
            record(ts, con, cafter, GROUND, events)
        record(ts, act, after, WIRE, events)
        return after, cafter

    def _finish(self, x, yaw, act, t, con, remaining, h, held, events, resting):
        """The fall-back after too many events in one sub-step: the rest of it with the current
        set, then one impact for what it left stretched or below the plane. Returns
        ((x, yaw, taut, t, con), resting)."""
        x1, _, gf = self._rk4(x, act, yaw, remaining, resting.config, held)
        resting = resting.solved(gf)
        over = ~act & (self.wires.distances(x1) > self._Lw + STRETCH_TOL)
        if held.attached is not None:
            over &= held.attached
        gz = self._gz
        below = None if gz is None else ~con & (self.ground.heights(x1) > gz + STRETCH_TOL)
        if over.any() or (below is not None and below.any()):
            after, cafter = self._impulse(x1, act | over, con if below is None else con | below,
                                          held.rel, resting, h)
            record(t + remaining, act, after, WIRE, events)
            if gz is not None:
                record(t + remaining, con, cafter, GROUND, events)
            act, con = after, cafter
        return (x1, yaw + held.r * remaining, act, t + remaining, con), resting

    def _substep(self, x, yaw, taut, t, con, h, held, events, resting):
        """Advance one sub-step of length h, handling slack/taut and (with a ground, ``con`` (N+1,)
        bool, else None) ground events: piece by piece, each from its start's constraint set
        (``_piece_start``) to the first event in it (``cpf_sim.events.locate``) and its impact
        (``_at_event``). ``x`` is not modified; transitions go to ``events``. ``resting``: the
        ground's Resting carried from the previous piece. Returns ((x, yaw, taut, t, con),
        resting)."""
        r = held.r
        remaining = h
        act = taut
        owned = False                                    # x is a new array (may be modified)
        for _ in range(self._max_events):
            x, owned, act, con, resting, prev, cprev, any_slack = self._piece_start(
                x, owned, act, con, t, h, held, events, resting)
            x1, act, resting, pushed = self._integrate(x, act, yaw, remaining, held, resting)
            any_slack = any_slack or pushed
            if con is not cprev:
                record(t, cprev, con, GROUND, events)
            gc = resting.config
            if not any_slack and (self._gz is None or not self.ground.over(x1, con, gc)[0] > STRETCH_TOL):
                return (x1, yaw + r * remaining, act, t + remaining, con), resting
            record(t, prev, act, WIRE, events)
            slack = ~act
            if held.attached is not None:
                slack &= held.attached                   # released wires are no wires
            g_hi, j = self._over(x1, slack, con, gc)
            if not g_hi > STRETCH_TOL:
                return (x1, yaw + r * remaining, act, t + remaining, con), resting

            def integrate(s, x=x, act=act, yaw=yaw, remaining=remaining):
                got = self._rk4(x, act, yaw, s * remaining, gc, held)
                return got[0], got[2]
            s, xs, j, gf = locate(g_hi, j, x, x1, remaining, integrate,
                                  lambda xs: self._over(xs, slack, con, gc),
                                  lambda xl, j: self._measure(xl, j, gc))
            resting = resting.solved(gf)
            ts = t + s * remaining
            act, con = self._at_event(xs, j, act, con, slack, ts, h, held, events, resting)
            x, owned = xs, True
            yaw = yaw + r * (s * remaining)
            t = ts
            remaining = remaining * (1.0 - s)
            if remaining <= 1e-12:
                return (x, yaw, act, t, con), resting
        return self._finish(x, yaw, act, t, con, remaining, h, held, events, resting)

    def _taut_residual(self, x, taut):
        """(max over the taut wires of | ||L_i|| - d_i | at flat x (0 if none is taut), the
        distances ||L_i|| (N,))."""
        dist = self.wires.distances(x)
        d = dist - self._Lw
        np.abs(d, out=d)
        return float(d.max(where=taut, initial=0.0)), dist

    def _advance(self, x, yaw, taut, t, con, h, held, events, failed, resting, depth=0, first=None):
        """One sub-step of length h (``_substep``) with error control on the wires: if it leaves a
        taut wire's residual above RESIDUAL_TOL and above the residual it started with, the
        sub-step is also integrated as two halves; where the two results differ on the wires'
        lengths by more than RESIDUAL_TOL / 10 (or in their events), each half is treated the
        same way (MAX_REFINE halvings at most), else the halves are kept. RK4's error grows with
        the wires' stiffness (tension / length) and with the rate at which they turn, and
        Baumgarte cannot remove a drift that every step renews. ``first``: the result of
        ``_substep`` for these arguments and its events, if known. Appends to ``failed`` the
        residual when the limit is reached with the residual still growing above RESIDUAL_TOL.
        ``con``: the contact set (N+1,) bool, None without a ground. ``resting``: the ground's
        Resting of the latest sub-step computed. Returns ((x, yaw, taut, t, con), resting, the
        wires' distances at x or None if they were not computed)."""
        if first is None:
            ev = []
            out, resting = self._substep(x, yaw, taut, t, con, h, held, ev, resting)
        else:
            out, ev = first
        res1, dist = self._taut_residual(out[0], out[2])
        if res1 > RESIDUAL_TOL:
            res0 = self._taut_residual(x, taut)[0]
            if res1 > res0:
                if depth >= MAX_REFINE:
                    failed.append(res1)
                else:
                    hh = 0.5 * h
                    ev_a, ev_b = [], []
                    mid, resting = self._substep(x, yaw, taut, t, con, hh, held, ev_a, resting)
                    end, resting = self._substep(*mid, hh, held, ev_b, resting)
                    err = np.inf
                    if (np.array_equal(end[2], out[2]) and not ev and not ev_a and not ev_b
                            and (con is None or np.array_equal(end[4], out[4]))):
                        err = float(np.max(np.abs(self.wires.distances(end[0])
                                                  - self.wires.distances(out[0]))[out[2]], initial=0.0))
                    if err > 0.1 * RESIDUAL_TOL:
                        got, resting, _ = self._advance(x, yaw, taut, t, con, hh, held, events,
                                                        failed, resting, depth + 1, (mid, ev_a))
                        return self._advance(*got, hh, held, events, failed, resting, depth + 1,
                                             (end, ev_b) if got is mid else None)
                    events.extend(ev_a)
                    events.extend(ev_b)
                    return end, resting, None
        events.extend(ev)
        return out, resting, dist

    # -- public API ----------------------------------------------------------------------
    def release(self, state: SimState, ids) -> SimState:
        """Hook release (a vehicle failure): a new state equal to ``state`` with the wires of the
        UAVs in ``ids`` detached from the load for good: ``released[i] = True`` and
        ``taut[i] = False``. ``ids``: 0-based UAV rows (an int or a sequence of ints, 0..N-1),
        or an (N,) bool mask. Positions, velocities and everything else are unchanged (the
        UAV and the load keep their momenta; whatever force the wire exerted stops); it is not a
        slack transition (``slack_transitions`` unchanged). Releasing a released hook again
        changes nothing. ``state`` is not modified. Raises ValueError for a row outside 0..N-1
        or a state of another N."""
        if state.n != self.n:
            raise ValueError(f'release: state of {state.n} UAVs, dynamics of {self.n}')
        a = np.asarray(ids)
        if a.dtype == bool:
            if a.shape != (self.n,):
                raise ValueError(f'release: a bool mask must have shape ({self.n},), got {a.shape}')
            rows = np.nonzero(a)[0]
        else:
            rows = a.reshape(-1)
            if rows.size and not np.issubdtype(rows.dtype, np.integer):
                raise ValueError(f'release: ids must be integer rows, got {a.tolist()}')
            rows = rows.astype(int)
            if rows.size and (rows.min() < 0 or rows.max() >= self.n):
                raise ValueError(f'release: rows must be in 0..{self.n - 1} (0-based), got {rows.tolist()}')
        new = state.copy()
        new.released[rows] = True
        new.taut[rows] = False
        return new

    def _check_commands(self, commands):
        force, yaw_rate = commands
        f = np.asarray(force, dtype=float)
        r = np.asarray(yaw_rate, dtype=float)
        if f.shape != (self.n, 3) or r.shape != (self.n,):
            raise ValueError(f'commands: expected force ({self.n}, 3) and yaw_rate ({self.n},), '
                             f'got {f.shape} and {r.shape}')
        if np.count_nonzero(np.isfinite(f)) + np.count_nonzero(np.isfinite(r)) != 4 * self.n:
            raise ValueError('commands: non-finite value')
        return f, r

    def _check_state(self, state):
        if state.x.shape != (self._lay.size,):
            raise ValueError(f'state: {state.x.shape[0]} values, the dynamics\' layout has {self._lay.size} '
                             f'({"a rigid" if self._rigid else "a point-mass"} load)')

    def _external(self, external):
        """The external forces (uav_forces (N,3), load_force (3,)) [N, world] (None: none) as
        accelerations (ext_u (N,3), ext_l (3,)) [m/s^2], or (None, None)."""
        if external is None:
            return None, None
        fu, fl = external
        fu = np.asarray(fu, dtype=float).reshape(self.n, 3)
        fl = np.asarray(fl, dtype=float).reshape(3)
        if not (np.all(np.isfinite(fu)) and np.all(np.isfinite(fl))):
            raise ValueError('external forces: non-finite value')
        return fu * self._inv_m_col, fl * self._inv_ml

    def step(self, state: SimState, commands, dt: float | None = None, external=None):
        """Integrate ``dt`` (default params.dt) with the commands held. Returns (new state, info).

        ``commands`` is (force (N,3) [N, world], yaw_rate (N,) [rad/s]); raises ValueError on
        wrong shapes or non-finite values (nothing is integrated then). ``state`` is not modified.
        ``external``: (uav_forces (N,3), load_force (3,)) [N, world], external forces (wind, gusts)
        held over the step, or None; ``info`` is evaluated with them. ``info.model_break`` is ''
        or why the new state is outside the model (docs/physics.md, "Where the model ends");
        the new state's ``model_breaks`` counts such steps. ``state.released``: hooks released
        (``release``): their wires stay out of the constraint set and exert no force, their UAVs
        fly free under their commands; carried into the new state. With a ground
        (``params.ground_z``): ``state.contact`` is the contact set at the start; the new state's
        ``contact`` is the one at its end and ``contact_events`` counts the step's touchdowns and
        lift-offs (``info.contact_transitions``; docs/physics.md, "Ground")."""
        f, r = self._check_commands(commands)
        ext_u, ext_l = self._external(external)
        self._check_state(state)
        if dt is None:
            dt = self.params.dt
        elif not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f'dt: must be positive and finite, got {dt}')
        fl, b3d, mag, tilt = limit_forces(self.params, f)
        ymax = self.params.max_yaw_rate
        over = np.abs(r) > ymax
        if np.count_nonzero(over):
            mag = mag | over
            r = np.clip(r, -ymax, ymax)
        x, yaw, taut, t = state.x, state.yaw_sp, state.taut, state.t
        released = state.released
        if np.count_nonzero(released):
            attached = ~released
            held = _Held(fl, b3d, r, ext_u, ext_l, released, attached)
            taut = taut & attached
        else:
            held = _Held(fl, b3d, r, ext_u, ext_l)
            released = None
        events = []
        failed = []
        nsub = self.params.substeps
        h = dt / nsub
        resting = Resting(None, None)
        con = None if self._gz is None else state.contact
        for _ in range(nsub):
            (x, yaw, taut, t, con), resting, dist = self._advance(x, yaw, taut, t, con, h, held,
                                                                  events, failed, resting)
        yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        why = self._model_break(x, taut, held.attached, bool(failed), dist)
        wire = transitions(events, WIRE)
        if con is None:
            cevents, cnt = [], state.contact_events.copy()
        else:
            cevents = transitions(events, GROUND)
            if cevents:
                cnt = state.contact_events + np.bincount([e[1] for e in cevents], minlength=self._nb)
            else:
                cnt = state.contact_events.copy()
            con = con.copy()
        new = SimState(x=x, yaw_sp=yaw, taut=taut.copy(), t=state.t + dt, step=state.step + 1,
                       slack_transitions=state.slack_transitions + len(wire),
                       model_breaks=state.model_breaks + bool(why),
                       released=None if released is None else released.copy(),
                       contact=con, contact_events=cnt)
        info = self._info(new, fl, mag, tilt, wire, held, released, cevents)
        info.model_break = why
        return new, info

    def _model_break(self, x, taut, attached, refine_failed, d=None) -> str:
        """'' if the new state x is one of the modelled system, else the reason (docs/physics.md,
        "Where the model ends"). ``attached``: ~released (None: none released); ``refine_failed``:
        the error control reached its limit in the step; ``d``: the wires' distances at x if
        known."""
        if not math.isfinite(float(x.sum())):
            return 'non-finite state'
        if d is None:
            d = self.wires.distances(x)
        Lw = self.params.wire_length
        why = []
        close = d < self._contact
        if attached is not None:
            close &= attached                            # a released UAV is not in contact
        if np.count_nonzero(close):
            i = int(np.argmin(d / Lw if attached is None else np.where(attached, d / Lw, np.inf)))
            why.append(f'contact: UAV {i + 1} is {d[i]:.3g} m from the load (less than '
                       f'{CONTACT_FRACTION:g} of its {Lw[i]:.3g} m wire); bodies are points here '
                       f'and do not collide')
        if self._rigid:                                  # a UAV inside the rigid load's box, a wire through it
            inside, through = self.wires.box_contacts(x)
            through &= taut                              # a slack wire's shape is not modelled: it may drape
            if attached is not None:
                inside &= attached
                through &= attached
            if np.count_nonzero(inside):
                i = int(np.nonzero(inside)[0][0])
                why.append(f'contact: UAV {i + 1} is inside the load\'s box; the bodies do not collide here')
            if np.count_nonzero(through):
                i = int(np.nonzero(through)[0][0])
                why.append(f'contact: the wire of UAV {i + 1} passes through the load\'s box; wires are straight '
                           f'and do not wrap around it here')
        if refine_failed:
            res = np.where(taut, np.abs(d - Lw), np.maximum(d - Lw, 0.0))
            if attached is not None:
                res = np.where(attached, res, 0.0)
            i = int(np.argmax(res))
            why.append(f'integration: wire of UAV {i + 1} off its length by {res[i]:.3g} m after '
                       f'{2 ** MAX_REFINE} sub-steps (tensions or turn rates beyond what RK4 '
                       f'resolves)')
        return '; '.join(why)

    def evaluate(self, state: SimState, commands, external=None) -> StepInfo:
        """StepInfo at ``state`` with ``commands`` (and ``external`` forces, as in ``step``)
        applied (no integration), e.g. for step 0. Released hooks (``state.released``) are
        no wires: tension, cable force, residual and slack 0, not taut. With a ground, the
        ground's forces of the contact set ``state.contact`` (as it is: no lift-off decided here;
        stick or slide decided as at a step start)."""
        f, _ = self._check_commands(commands)
        ext_u, ext_l = self._external(external)
        self._check_state(state)
        fl, b3d, mag, tilt = limit_forces(self.params, f)
        return self._info(state, fl, mag, tilt, [], _Held(fl, b3d, None, ext_u, ext_l))

    def _info(self, state, fl, mag, tilt, transitions, held, released=False, cevents=()):
        """StepInfo at ``state``. ``transitions``, ``cevents``: the step's wire and contact
        transitions as (t, row, after). ``released``: the state's released hooks if any is
        released, None if none is (known to the caller), False: look at ``state.released``."""
        X = self._XE
        taut = state.taut
        if released is False:
            released = state.released if np.count_nonzero(state.released) else None
        if released is not None:
            taut = taut & ~released                      # a released wire is no wire
        nb = self._nb
        gc = None
        con = state.contact if self._gz is not None else None
        if con is not None and np.count_nonzero(con):
            gc = self._contact_set(state.x, fl, taut, con, held, drop=False)[2]   # stick or slide
        np.copyto(X.a, state.x)
        _, mu, Lv, L2, Tm, gf = self._wires(X, fl * self._inv_m_col, self._m_col * taut[:, None], gc, held)
        if gc is None:
            normal, friction, sliding = np.zeros(nb), np.zeros((nb, 3)), np.zeros(nb, dtype=bool)
        else:
            normal = np.where(gc[0], np.maximum(gf.normal, 0.0), 0.0)
            friction = gf.force.copy()
            friction[:, 2] = 0.0
            sliding = gc[3].copy()
        n = self.n
        tau, tension, residual, slack, load_force = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n), np.empty(3)
        wire_outputs(np.ascontiguousarray(mu[:, 0]), Lv, np.ascontiguousarray(L2[:, 0]), self._Lw,
                     np.ascontiguousarray(taut, dtype=bool),
                     self._no_release if released is None else np.ascontiguousarray(released, dtype=bool),
                     released is not None,
                     tau, tension, residual, slack, load_force)
        acc = self._ge3 + load_force * self._inv_ml + (0.0 if held.ext_l is None else held.ext_l)
        if gc is not None:
            acc += gf.force[self.n:].sum(axis=0) * self._inv_ml   # the ground's force on the load (its corners')
        return StepInfo(
            cable_force=tau, tension=tension, taut=taut.copy(), residual=residual, slack=slack,
            thrust=-Tm[:, 0] * self._m,
            commanded_force=fl, saturated=mag | tilt, magnitude_saturated=mag, tilt_limited=tilt,
            load_force=load_force, load_acceleration=acc,
            transitions=transitions, normal_force=normal, friction_force=friction,
            contact=np.zeros(nb, dtype=bool) if con is None else con.copy(), sliding=sliding,
            contact_transitions=list(cevents))

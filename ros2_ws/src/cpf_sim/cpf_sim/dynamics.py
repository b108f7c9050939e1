"""Physics of N multirotors carrying a point-mass load on N wires (paper Sec. III), pure numpy:
``Dynamics``, the Udwadia-Kalaba wires, slack and re-tightening, RK4.

The parts it is made of are modules of their own: the parameters (``cpf_sim.params.SimParams``),
the state and the layout of its flat vector (``cpf_sim.state``: ``SimState``, ``StepInfo``), the
low-level controller and attitude loop inside each UAV (``cpf_sim.attitude``), and the initial
and rest states (``cpf_sim.initial``: ``make_state``, ``hover_state``, ``tensions_at_rest``).

Frames and units
----------------
SI units and radians throughout. The world frame is NED (x north, y east, z down), gravity is
``+m g e3``. Body frames are FRD. ``R`` maps body (FRD) vectors to the world (NED).

Model
-----
* UAV i (eqs. 1-5): a rigid body with mass m_i, inertia J_i = diag(inertia_i) (body FRD),
  collective thrust T_i >= 0 along body -z (FRD: the rotors push "up", i.e. along -b3),
  linear drag ``-D_i v_i`` with D_i = diag(drag_i) in the world frame (the paper's tau_a and
  the D v of eq. 18; the same for the paper's isotropic D = 0.3 I), gravity ``m_i g e3`` and
  the wire force tau_L,i::

      p_i' = v_i                                    (world-frame velocity, see below)
      m_i v_i' = -T_i b3_i + m_i g e3 - D_i v_i + tau_L,i
      R_i' = R_i S(w_i)                             (eq. 2 written with body rates)
      J_i w_i' = S(J_i w_i) w_i + tau_M,i            (eq. 5, w_i = body rates FRD)

  T_i and tau_M,i come from the low-level controller (``cpf_sim.attitude``).

  The translational velocity is integrated in the world frame. That is eq. (4) rotated into
  the world: with v = R v_b and R' = R S(w), v' = R (v_b' + S(w) v_b), so
  M v' = R (M v_b' + S(w) M v_b) = R (forces in the body frame): the same dynamics, and the
  world form needs no rotation per RHS evaluation.
* Load (eq. 6): m_l p_l'' = m_l g e3 + tau_l, tau_l = -sum_i tau_L,i. No aerodynamic drag.
* External forces (``step(..., external=(F_uav (N,3), F_load (3,)))``, the scenario's
  ``disturbance:`` section, cpf_core.disturbance): added to the right-hand sides of the UAVs and
  the load (and so to the wires' unconstrained accelerations), held over the step.
* Wires (eqs. 8-15): g_i = ||L_i||^2 - d_i^2 = 0 with L_i = p_i - p_l. The constraint forces are
  the Udwadia-Kalaba forces ``tau = A^T (A M^-1 A^T)^-1 (b - A a_u)`` (ERRATA, the cheap exact
  form of (15); A has full row rank while every L_i != 0), with Baumgarte drift
  stabilisation ``b <- b - 2 zeta omega g' - omega^2 g`` (omega = 20 rad/s, zeta = 1 in the
  paper scenario: the residual stays at 1e-12 to 1e-8 m; it is not zero because the RK4 stage
  points leave the constraint at O(h^2) and the Baumgarte term reacts to that). With
  mu_i = 2 lambda_i the force on UAV i is ``tau_L,i = mu_i L_i`` and the tension is
  ``-mu_i ||L_i||`` (positive when the wire pulls the UAV towards the load).
  ``A M^-1 A^T / 4 = diag(||L_i||^2 / m_i) + L L^T / m_l`` is diagonal plus rank 3, so it is
  solved with the Woodbury identity through a 3 x 3 system: the cost is linear in N
  (``Dynamics._woodbury``).
* Slack wires: a real cable cannot push. At the start of each (sub-)step the wire forces are
  evaluated with the current constraint set; a wire that would push (tension < -1e-9 N) is
  dropped (one at a time, the most-pushing first, re-solving each time). A slack wire
  exerts no force; the two bodies fly free. When its length reaches d_i again, the time of
  the event is located inside the step (secant on the distance), an inelastic, momentum
  conserving impulse along the wire(s) is applied (the relative velocity along every taut wire
  becomes zero; see ``retighten``), the positions are projected back onto the constraints (centre
  of mass preserved), and the integration continues for the rest of the step. Each taut <-> slack
  change is reported in ``StepInfo.transitions`` and counted in ``SimState.slack_transitions``.
  A pull/push decision is taken at (sub-)step starts only: a wire can push for at most one
  step (10 ms) before it is released.
* Integration: classical RK4 at ``dt`` (0.01 s) with the command held (zero-order hold).
  ``StepInfo`` (wire forces, tensions, thrust, ...) is evaluated at the new state with the
  command that was held during the step.
  Internal sub-steps: ``substeps`` (0 = automatic: enough that ``max(omega_n, omega_B) h <= 0.5``;
  with the paper's 25 rad/s and 20 rad/s that is 1). ``R`` is re-orthonormalised after every
  sub-step (one Newton step of the polar decomposition).
"""
from __future__ import annotations

import math

import numpy as np

from .attitude import AttitudeLoop, limit_forces
from .params import SimParams
from .state import E3, TINY, SimState, StateViews, StepInfo, layout

__all__ = ['Dynamics', 'TENSION_TOL', 'RETAUT_TOL']

TENSION_TOL = 1e-9          # [N] a wire whose tension is below -TENSION_TOL is pushing
RETAUT_TOL = 1e-6           # [m] a slack wire within this of its length is a taut candidate


class Dynamics:
    """Integrator for one SimParams. ``step(state, commands, dt=None) -> (new_state, info)``.

    Not thread-safe (it keeps work buffers); use one instance per thread."""

    def __init__(self, params: SimParams):
        self.params = P = params
        self.n = n = P.n_uav
        self._m = P.mass
        self._m_col = P.mass[:, None]
        self._inv_m_col = 1.0 / P.mass[:, None]
        self._Dm = P.drag / P.mass[:, None]
        self._ge3 = P.gravity * E3
        self._L2 = P.wire_length ** 2
        self._ml = P.load_mass
        self._inv_ml = 1.0 / P.load_mass
        self._mlI = P.load_mass * np.eye(3)
        self._c1 = 2.0 * P.baumgarte_zeta * P.baumgarte_omega
        self._c0 = 0.5 * P.baumgarte_omega ** 2
        self._c0L2 = (self._c0 * self._L2)[:, None]
        self._mu_tol = (TENSION_TOL / P.wire_length)[:, None]   # push test on mu, taut wires
        self._att = AttitudeLoop(P)
        self._lay = layout(n)
        # wire forces on all bodies: [mu_i L_i; -sum mu_i L_i] = gsum @ (mu L)
        self._gsum = np.vstack([np.eye(n), -np.ones((1, n))])
        self._inv_mall = np.concatenate([1.0 / P.mass, [1.0 / P.load_mass]])[:, None]
        self._ones31 = np.ones((3, 1))
        self._z31 = np.zeros((3, 1))                     # work buffer of _woodbury (3 x 3 solve)
        self._X0 = StateViews(n)
        self._XS = StateViews(n)
        self._K = [StateViews(n) for _ in range(4)]
        self._XE = StateViews(n)
        self._ext_u = None        # external forces / mass of the step in progress (N,3) [m/s^2]
        self._ext_l = None        # the same for the load (3,) [m/s^2]; None: no external force

    # -- wire forces -------------------------------------------------------------------
    def _woodbury(self, Lv, L2, rhs, mact):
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

    def _wires(self, X, flm, mact):
        """Translational part at buffer X, flm = f_lim / m. Returns (a_c, mu, Lv, L2, -T/m),
        per-UAV scalars as (N,1) columns: a_c (N,3) UAV accelerations from thrust and drag (no
        gravity, no wire), mu wire multipliers (force on UAV i = mu_i L_i), L_i = p_i - p_l,
        L2 = |L_i|^2, T the thrust."""
        b3 = X.b3
        ones = self._ones31
        Tm = (flm * b3) @ ones
        np.minimum(Tm, 0.0, out=Tm)                      # -T/m (T = max(0, -f_lim . b3))
        a_c = Tm * b3
        a_c -= self._Dm * X.v
        ext_u = self._ext_u
        if ext_u is not None:
            a_c += ext_u                                 # external force on the UAVs
        Lv, Ld = X.PVu - X.PVl                           # L, L'
        L2 = (Lv * Lv) @ ones
        # (b - A a_u)/2 = -|L'|^2 - 2 zeta w L.L' - w^2/2 (|L|^2 - d^2) - L.(a_u - g e3)
        t = self._c1 * Ld
        t += a_c
        if ext_u is not None:
            t -= self._ext_l                             # external force on the load
        t *= Lv
        t += Ld * Ld
        rhs = self._c0L2 - self._c0 * L2 - t @ ones
        return a_c, self._woodbury(Lv, L2, rhs, mact), Lv, L2, Tm

    # -- right-hand side -----------------------------------------------------------------
    def _rhs(self, X, K, flm, mact, RdT, Mt):
        """dx/dt at buffer X into buffer K. Returns the wire multipliers mu (N,1) (a new array).
        RdT: R_d^T (N,3,3); Mt (N,3,9): Mt @ vec(R_d^T R) = -kR e_R + kW R^T R_d w_d."""
        a_c, mu, Lv, _, _ = self._wires(X, flm, mact)
        np.copyto(K.pos, X.vel)
        vel = K.vel
        np.matmul(self._gsum, mu * Lv, out=vel)          # wire forces on UAVs and load
        vel *= self._inv_mall
        vel += self._ge3
        K.velu += a_c
        if self._ext_l is not None:
            K.vl += self._ext_l
        self._att.rates(X, K, RdT, Mt)                   # attitude: PD on SO(3)
        return mu

    def _rk4(self, x, act, fl, b3d, yaw0, r, h):
        """One RK4 step of length h from flat x with a fixed constraint set.
        Returns (x_new (new array), mu (N,1) at x: the wire multipliers of the first stage)."""
        RdT, Mt = self._att.targets(b3d, yaw0, r, h)
        mact = self._m_col * act[:, None]
        fl = fl * self._inv_m_col
        X0, XS = self._X0, self._XS
        K1, K2, K3, K4 = self._K
        np.copyto(X0.a, x)
        mu = self._rhs(X0, K1, fl, mact, RdT[0], Mt[0])
        np.multiply(K1.a, 0.5 * h, out=XS.a)
        XS.a += X0.a
        self._rhs(XS, K2, fl, mact, RdT[1], Mt[1])
        np.multiply(K2.a, 0.5 * h, out=XS.a)
        XS.a += X0.a
        self._rhs(XS, K3, fl, mact, RdT[1], Mt[1])
        np.multiply(K3.a, h, out=XS.a)
        XS.a += X0.a
        self._rhs(XS, K4, fl, mact, RdT[2], Mt[2])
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
        return xn, mu

    def _tensions_at(self, x, fl, act):
        """(mu, tension, Lv, thrust) at flat x (translational part of the RHS only)."""
        X = self._XE
        np.copyto(X.a, x)
        _, mu, Lv, L2, Tm = self._wires(X, fl * self._inv_m_col, self._m_col * act[:, None])
        mu = mu[:, 0]
        return mu, -mu * np.sqrt(L2[:, 0]), Lv.copy(), -Tm[:, 0] * self._m

    def _distances(self, x):
        lay = self._lay
        L = lay.view(x, 'p') - x[lay.pl]
        return np.sqrt(np.einsum('ij,ij->i', L, L))

    def _rel_speed(self, x):
        """d/dt ||L_i|| (N,)."""
        lay = self._lay
        L = lay.view(x, 'p') - x[lay.pl]
        Ld = lay.view(x, 'v') - x[lay.vl]
        return np.einsum('ij,ij->i', L, Ld) / np.maximum(np.sqrt(np.einsum('ij,ij->i', L, L)), TINY)

    # -- slack handling ----------------------------------------------------------------
    def _release_pushing(self, x, fl, act, mu=None):
        """Drop pushing wires from the constraint set, most-pushing first, re-solving each time.
        ``mu``: multipliers already computed at x with ``act`` (saves one evaluation)."""
        act = act.copy()
        d = self._distances(x)
        for _ in range(self.n):
            if not act.any():
                break
            if mu is None:
                mu = self._tensions_at(x, fl, act)[0]
            tension = np.where(act, -mu * d, np.inf)
            i = int(np.argmin(tension))
            if tension[i] >= -TENSION_TOL:
                break
            act[i] = False
            mu = None
        return act

    def retighten(self, x, act):
        """Re-tightening: first the positions are projected onto the constraints of ``act``
        (mass-weighted Gauss-Newton; the centre of mass does not move), then an inelastic
        impulse along the wires makes L_i . (v_i - v_l) = 0 on every wire of the returned
        constraint set; the impulses on the UAVs and on the load cancel, so the total momentum
        is unchanged. A wire whose impulse would push is released (active-set loop,
        most-pushing first). Modifies x in place; returns the constraint set."""
        n = self.n
        lay = self._lay
        sp, sv, spl, svl = lay.p, lay.v, lay.pl, lay.vl
        act = act.copy()
        for _ in range(4):   # position projection onto g_i = (|L|^2 - d^2)/2 = 0
            p = x[sp].reshape(n, 3)
            Lv = p - x[spl]
            L2 = np.einsum('ij,ij->i', Lv, Lv)
            g = 0.5 * (L2 - self._L2) * act
            if np.max(np.abs(g)) < 1e-14:
                break
            nu = self._woodbury(Lv, L2[:, None], -g[:, None], self._m_col * act[:, None])[:, 0]
            dp = nu[:, None] * Lv
            x[sp] = (p + dp / self._m_col).ravel()
            x[spl] = x[spl] - dp.sum(axis=0) / self._ml
        p = x[sp].reshape(n, 3)
        v = x[sv].reshape(n, 3)
        Lv = p - x[spl]
        Ld = v - x[svl]
        L2 = np.einsum('ij,ij->i', Lv, Lv)
        rhs = -np.einsum('ij,ij->i', Lv, Ld)
        mu = np.zeros(n)
        while act.any():
            mu = self._woodbury(Lv, L2[:, None], rhs[:, None], self._m_col * act[:, None])[:, 0]
            pushing = np.where(act, mu, -np.inf)
            i = int(np.argmax(pushing))
            if pushing[i] <= 1e-12 * max(1.0, float(np.max(np.abs(mu)))):
                break
            act[i] = False
            mu = np.zeros(n)
        imp = mu[:, None] * Lv                          # impulse on UAV i [N s], world
        x[sv] = (v + imp / self._m_col).ravel()
        x[svl] = x[svl] - imp.sum(axis=0) / self._ml
        return act

    @staticmethod
    def _events(t, before, after, events):
        for i in np.nonzero(before != after)[0]:
            events.append((t, int(i), bool(after[i])))

    def _substep(self, x, yaw, taut, t, h, fl, b3d, r, events):
        """Advance one sub-step of length h, handling slack/taut events."""
        Lw = self.params.wire_length
        remaining = h
        act = taut
        for _ in range(2 * self.n + 4):
            prev = act
            any_slack = np.count_nonzero(act) != self.n
            if any_slack:   # slack wires at full length, not approaching, are candidates
                join = ~act & (self._distances(x) >= Lw - RETAUT_TOL) & (self._rel_speed(x) >= -1e-6)
                if join.any():
                    act = self._release_pushing(x, fl, act | join)
            # optimistic: integrate, then check the pull/push sign of k1 (same set, same x)
            x1, mu0 = self._rk4(x, act, fl, b3d, yaw, r, remaining)
            if np.count_nonzero(mu0 > self._mu_tol):
                act = self._release_pushing(x, fl, act, mu0[:, 0])
                x1, _ = self._rk4(x, act, fl, b3d, yaw, r, remaining)
                any_slack = True
            if not any_slack:
                return x1, yaw + r * remaining, act, t + remaining
            self._events(t, prev, act, events)
            slack = ~act
            d1 = self._distances(x1)
            over = slack & (d1 > Lw)
            if not over.any():
                return x1, yaw + r * remaining, act, t + remaining
            # locate the first re-tightening in (0, remaining]: secant on the distance
            d0 = self._distances(x)
            idx = np.nonzero(over)[0]
            frac = np.clip((Lw[idx] - d0[idx]) / np.maximum(d1[idx] - d0[idx], TINY), 0.0, 1.0)
            j = idx[int(np.argmin(frac))]
            s_lo, g_lo = 0.0, d0[j] - Lw[j]
            s_hi, g_hi = 1.0, d1[j] - Lw[j]
            s = float(np.min(frac))
            for it in range(3):
                xs = x1 if s >= 1.0 else self._rk4(x, act, fl, b3d, yaw, r, s * remaining)[0]
                gs = self._distances(xs)[j] - Lw[j]
                if abs(gs) < 1e-7 or it == 2 or s >= 1.0:
                    break
                if gs > 0:
                    s_hi, g_hi = s, gs
                else:
                    s_lo, g_lo = s, gs
                s = min(1.0, s_lo + (s_hi - s_lo) * (-g_lo) / max(g_hi - g_lo, TINY))
            newly = slack & (self._distances(xs) >= Lw - RETAUT_TOL)
            newly[j] = True
            ts = t + s * remaining
            after = self.retighten(xs, act | newly)
            self._events(ts, act, after, events)
            act = after
            x = xs
            yaw = yaw + r * (s * remaining)
            t = ts
            remaining = remaining * (1.0 - s)
            if remaining <= 1e-12:
                return x, yaw, act, t
        # fall-back after too many events: finish the sub-step with the current set
        x1, _ = self._rk4(x, act, fl, b3d, yaw, r, remaining)
        over = ~act & (self._distances(x1) > Lw)
        if over.any():
            after = self.retighten(x1, act | over)
            self._events(t + remaining, act, after, events)
            act = after
        return x1, yaw + r * remaining, act, t + remaining

    # -- public API ----------------------------------------------------------------------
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

    def _set_external(self, external) -> None:
        """Hold the external forces (uav_forces (N,3), load_force (3,)) [N, world] (None: none)."""
        if external is None:
            self._ext_u = self._ext_l = None
            return
        fu, fl = external
        fu = np.asarray(fu, dtype=float).reshape(self.n, 3)
        fl = np.asarray(fl, dtype=float).reshape(3)
        if not (np.all(np.isfinite(fu)) and np.all(np.isfinite(fl))):
            raise ValueError('external forces: non-finite value')
        self._ext_u = fu * self._inv_m_col
        self._ext_l = fl * self._inv_ml

    def step(self, state: SimState, commands, dt: float | None = None, external=None):
        """Integrate ``dt`` (default params.dt) with the commands held. Returns (new state, info).

        ``commands`` is (force (N,3) [N, world], yaw_rate (N,) [rad/s]); raises ValueError on
        wrong shapes or non-finite values (nothing is integrated then). ``state`` is not modified.
        ``external``: (uav_forces (N,3), load_force (3,)) [N, world], external forces (wind, gusts)
        held over the step, or None; ``info`` is evaluated with them."""
        f, r = self._check_commands(commands)
        self._set_external(external)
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
        events = []
        nsub = self.params.substeps
        h = dt / nsub
        for _ in range(nsub):
            x, yaw, taut, t = self._substep(x, yaw, taut, t, h, fl, b3d, r, events)
        yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        new = SimState(x=x, yaw_sp=yaw, taut=taut.copy(), t=state.t + dt, step=state.step + 1,
                       slack_transitions=state.slack_transitions + len(events))
        return new, self._info(new, fl, mag, tilt, events)

    def evaluate(self, state: SimState, commands, external=None) -> StepInfo:
        """StepInfo at ``state`` with ``commands`` (and ``external`` forces, as in ``step``)
        applied (no integration), e.g. for step 0."""
        f, _ = self._check_commands(commands)
        self._set_external(external)
        fl, _, mag, tilt = limit_forces(self.params, f)
        return self._info(state, fl, mag, tilt, [])

    def _info(self, state, fl, mag, tilt, events):
        X = self._XE
        np.copyto(X.a, state.x)
        _, mu, Lv, L2, Tm = self._wires(X, fl * self._inv_m_col, self._m_col * state.taut[:, None])
        tau = mu * Lv
        d = np.sqrt(L2[:, 0])
        tension = -mu[:, 0] * d
        np.maximum(tension, 0.0, out=tension)
        load_force = -tau.sum(axis=0)
        return StepInfo(
            cable_force=tau, tension=tension, taut=state.taut.copy(),
            residual=np.abs(d - self.params.wire_length), thrust=-Tm[:, 0] * self._m,
            commanded_force=fl, saturated=mag | tilt, magnitude_saturated=mag, tilt_limited=tilt,
            load_force=load_force, load_acceleration=self._ge3 + load_force * self._inv_ml
            + (0.0 if self._ext_l is None else self._ext_l),
            transitions=events)

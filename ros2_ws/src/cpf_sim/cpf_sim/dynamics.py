"""Physics of N multirotors carrying a point-mass load on N wires (paper Sec. III), pure numpy:
``Dynamics``, the Udwadia-Kalaba wires, slack and re-tightening, ground contact, RK4.

The parts it is made of are modules of their own: the parameters (``cpf_sim.params.SimParams``),
the state and the layout of its flat vector (``cpf_sim.state``: ``SimState``, ``StepInfo``), the
low-level controller and attitude loop inside each UAV (``cpf_sim.attitude``), and the initial
and rest states (``cpf_sim.initial``: ``make_state``, ``hover_state``, ``tensions_at_rest``,
``ground_state``).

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
  the event is located inside the step (the wire's distance bracketed between a time before
  and one after its upward crossing, quadratic guesses from the distance and its rate, with
  bisection as safeguard, to an overshoot below 1e-7 m: a distance that first falls and then
  rises within the step is followed to where it crosses), an inelastic, momentum conserving
  impulse along the wire(s) is applied (the relative velocity along every taut wire becomes
  zero; see ``retighten``), the positions are projected back onto the constraints (centre of
  mass preserved; a slack wire that the projection would stretch joins them), and the
  integration continues for the rest of the step. A slack wire found at its length at a
  (sub-)step start joins by the sign of its force if its ends are at rest along it (within
  1e-6 m/s), and through ``retighten`` (impulse and projection) if they move apart: never by
  Baumgarte alone. A wire whose re-tightening impulse would push only slightly (by less than
  1 mm/s) stays taut (resting contact) instead of starting a cascade of ever smaller impacts.
  Each taut <-> slack change is reported in ``StepInfo.transitions`` and counted in
  ``SimState.slack_transitions``. A pull/push decision is taken at (sub-)step starts only: a
  wire can push for at most one step (10 ms) before it is released.
* Hook release (a vehicle failure): ``Dynamics.release(state, ids)`` detaches the wires of the
  UAVs in rows ``ids`` (0-based) from the load for good (``SimState.released``; its taut flag is
  cleared, positions and velocities are unchanged, and it is not a slack transition). A
  released wire is no longer a wire: it never joins the constraint set again (neither at its
  length, nor by a re-tightening event, nor by a projection that would stretch it), exerts no
  force, and in ``StepInfo`` has tension 0, cable force 0, taut False, residual 0 and slack 0.
  The released UAV is integrated as a free rigid body under its command (the caller chooses
  it), and the load under the remaining wires. ``step`` carries ``released`` into the new state.
  With nothing released every result is the same, bit for bit, as without the feature (the
  masks are applied only when some hook is released).
* Integration: classical RK4 at ``dt`` (0.01 s) with the command held (zero-order hold).
  ``StepInfo`` (wire forces, tensions, thrust, ...) is evaluated at the new state with the
  command that was held during the step.
  Internal sub-steps: ``substeps`` (0 = automatic: enough that ``max(omega_n, omega_B) h <= 0.5``;
  with the paper's 25 rad/s and 20 rad/s that is 1). ``R`` is re-orthonormalised after every
  sub-step (one Newton step of the polar decomposition).
  Error control on the wires: a sub-step that leaves a taut wire's residual above
  ``RESIDUAL_TOL`` (1e-7 m) and above the residual it started with is also integrated as two
  halves, and where the two differ by more than 1e-8 m each half is treated the same way (up to
  2**6 pieces). RK4's error on the wires grows with their stiffness (tension / length over the
  masses) and their turn rate: with hundreds of newtons in a wire or a wire turning at
  5 rad/s, one 10 ms step leaves 1e-6 m, which Baumgarte cannot remove when every step renews it.
  In the paper's scenario the residual stays far below the threshold, so these runs are
  integrated exactly as without it.

Ground
------
With ``SimParams.ground_z`` set, a horizontal plane z = ground_z (NED: a body is above it while
z < ground_z) with Coulomb friction, coefficient ``friction`` (static = kinetic), under every
body: UAVs and load alike, all points (``SimState.contact`` (N+1,), rows 0..N-1 the UAVs, row N
the load). With ``ground_z`` None none of this runs and every result is the same, bit for bit,
as without the feature; with a ground that no body touches, the free-flight results are also
identical, bit for bit (only the checks for a touchdown are added, about 4 % of a step).

* Contact: a body on the ground is one more constraint row, z = ground_z, with the wires'
  Baumgarte stabilisation (e3 . a = -2 zeta omega v_z - omega^2 (z - ground_z)); its multiplier
  is the normal force (upward, reported >= 0, ``StepInfo.normal_force``). Whenever some body is
  on the ground, the taut wires and the ground rows are solved together, Udwadia-Kalaba as for
  the wires, by a dense solve (``_ground_solve``: LU, or least squares for a redundant set such
  as a taut wire between two bodies that both stick); with no body on the ground the Woodbury
  path of the wires runs unchanged. Cost: about 1.5 ms per step with the load on the ground on
  three taut wires (free flight: unchanged).
* Lift-off: like a wire that would push, a contact whose normal force would be negative (the body
  pulled up by its wires or lifted by its thrust) leaves the set; decided at (sub-)step starts,
  together with the wires (the worst first, re-solving each time; ``_contact_set``). A body at
  the plane (within 1e-6 m) and at rest along its normal (within 1e-6 m/s, REL_TOL, as a wire)
  joins by the sign of its force; one leaving it faster is in flight. (Until this rule, a body at
  the plane joined whatever its speed away from it, and the ground's Baumgarte row held a load
  hopping up at 6 mm/s in contact while it rose, to be snapped back by the next impact.)
* Touchdown: a body crossing the plane downwards is an event located inside the step like a
  re-tightening (same bracket, quadratic guesses from z - ground_z and v_z, bisection), then an
  inelastic impact solved together with the taut wires (``_impact``): positions projected onto
  the plane and the wires' lengths, then the impulse that makes every contact body's normal
  velocity and every taut wire's relative speed zero (a wire that would push goes slack, a
  contact that would pull lifts off, as in ``retighten``). It is the mass-weighted projection of
  the velocities onto the constraints, so the kinetic energy never grows. A body found below the
  plane, or at it and moving into it, at a (sub-)step start gets the same impact. A body at the
  plane but leaving it, or a slack wire near its length whose ends approach, is not part of an
  impact (the projection would snap it onto the plane or the length).
* Resting contact at an impact (the ground's REST_SPEED rule): a body in contact is held through
  an impact whose impulse on it is less than what its normal force N (the normal force of the
  (sub-)step in progress: weight less the wires' lift; 0 for a body touching down) delivers over
  the (sub-)step h: a pull off the plane below N h stays (REST_SPEED at least, as for a wire), and
  a sticking body (tangential speed below STICK_SPEED) is also held tangentially if that impulse
  is within friction * (N h + the impact's normal impulse) (Coulomb, with the same budget); else
  it lifts off or slides through the impact, frictionless (its tangential velocity kept, friction
  acting as a force only). The forces decide at the next (sub-)step start, as everywhere: the
  impact stands in for the weight and friction acting during the wire's jerk, which a real
  (elastic) wire spreads over milliseconds. Why: wires reaching their lengths at 8 mm/s around a
  1 kg load resting on the ground (the pickup's PRETENSION, 4 kg UAVs) jerk the load with ~6 mm/s
  up and sideways; a rigid, instantaneous, frictionless impact let it hop and slide, the next
  wire's jerk made the first one push, and three wires and the ground cascaded through 47 taut
  <-> slack transitions and 32 load touchdowns and lift-offs in 40 ms (66 and 32 for six UAVs).
  Held, each wire's impact stops its own UAV along the wire: one transition per wire, the load
  unmoved.
* Friction (Coulomb). Stick: a body in contact whose tangential speed is below STICK_SPEED
  (1e-6 m/s) is also held tangentially (two rows, a_t = -omega v_t), if the tangential force this
  needs is within friction * normal force. Slide: otherwise kinetic friction -friction N d, with
  d the direction of the tangential velocity (at every RK4 stage, so that a curved slide is
  integrated to RK4's order) and N the normal force of the same solve: for a given d the friction
  is linear in the normal multiplier, so it is part of the same (now not symmetric) linear system
  and exact. Where a stuck body breaks free, d starts along the force that drives it. Slide ->
  stick: the stop is an event located inside the step (as a touchdown, a secant on v . D with D
  the sliding direction at the (sub-)step start; until the stop is located d stays D once the
  velocity no longer points along it); where the tangential speed is then below STICK_SPEED it is
  removed (the stop), otherwise the body has only turned and slides on. Whether a stopped body
  sticks or slides on is decided as at any (sub-)step start. Stick -> slide and lift-off are
  decided at (sub-)step starts.
* Touchdowns and lift-offs are ``StepInfo.contact_transitions`` and ``SimState.contact_events``
  (per body), not slack transitions. ``StepInfo`` reports normal_force, friction_force, contact
  and sliding per body; load_acceleration includes the ground's force.
* Not modelled: the ground acts on points. UAV attitude is not constrained by the ground (no legs,
  no tipping, no ground effect on the rotors): a UAV on its pad is held by the ground's force on
  its centre like the load, until its thrust lifts it. No rolling, no restitution (impacts are
  perfectly inelastic), no difference of static and kinetic coefficient, no tangential impulse
  at an impact beyond resting contact. Why this model: Coulomb is the standard dry-friction
  model, and what the mission needs from the ground is whether the load drags before it lifts
  off and whether it sticks once set down, which it decides exactly (the stick test against
  friction * normal force, with the normal force of the coupled solve).

Residual
--------
``StepInfo.residual`` is how far the state violates a wire's constraint ||p_i - p_l|| <= d_i:
| ||p_i - p_l|| - d_i | on a taut wire, max(0, ||p_i - p_l|| - d_i) on a slack one. A slack wire
shorter than its length is a state of the model, not a violation: how slack it is is
``StepInfo.slack`` (d_i - ||p_i - p_l|| on a slack wire). (Until the two were split, the
residual of a slack wire was its slack: a UAV 0.27 m from the load on a 3 m wire showed a
"residual" of 2.73 m.) With any admissible commands (thrust <= max_thrust, tilt <= max_tilt;
held, jumping, late) the residual stays below 1e-6 m (``test_physics_property.py``), or the step
reports why the model no longer applies:

Where the model ends
--------------------
``StepInfo.model_break`` is '' while the new state is one of the modelled system, and otherwise
the reason (several joined by '; '); ``SimState.model_breaks`` counts the steps that reported
one. The reasons:

* ``contact: ...``: a UAV is closer to the load than ``CONTACT_FRACTION`` (0.1) of its wire. The
  bodies are points and do not collide: in the model a UAV flies through the load (harmless to
  the numerics, since the wire of a UAV that close is slack, but not what a real vehicle does).
  A UAV whose hook has released is not checked (it no longer belongs to the load).
* ``integration: ...``: the error control reached 2**6 pieces of a sub-step with a taut wire's
  residual still growing above RESIDUAL_TOL (tensions or turn rates far beyond any in the
  scenarios).
* ``non-finite state``: a value of the state is NaN or infinite.

Wires that would push are not a break (they go slack), and the constraint solve cannot be
singular (every taut wire has length d_i > 0 and the 3 x 3 Woodbury system is positive definite;
with a body on the ground a redundant set is solved by least squares).
Collisions between UAVs are not checked.
"""
from __future__ import annotations

import math

import numpy as np

from .attitude import AttitudeLoop, limit_forces
from .params import SimParams
from .state import E3, TINY, SimState, StateViews, StepInfo, layout

__all__ = ['Dynamics', 'TENSION_TOL', 'RETAUT_TOL', 'RESIDUAL_TOL', 'CONTACT_FRACTION', 'STICK_SPEED']

TENSION_TOL = 1e-9          # [N] a wire whose tension is below -TENSION_TOL is pushing
RETAUT_TOL = 1e-6           # [m] a slack wire within this of its length is a taut candidate
REL_TOL = 1e-6              # [m/s] a wire at its length whose ends move apart or together slower
                            # than this is at rest along the wire (joins by the force sign alone)
REST_SPEED = 1e-3           # [m/s] re-tightening: a wire whose impulse would push is released only
                            # if it would then approach faster than this (else resting contact)
STRETCH_TOL = 1e-12         # [m] a slack wire longer than its length by more than this is taut
LOCATE_TOL = 1e-7           # [m] re-tightening event: the wire's overshoot at the located time
LOCATE_ITERS = 40           # iterations at most to locate one re-tightening
RESIDUAL_TOL = 1e-7         # [m] a (sub-)step that leaves a taut wire's residual above this and
                            # above the residual it started with is integrated again in halves
MAX_REFINE = 6              # halvings at most (a sub-step in 2**6 pieces)
CONTACT_FRACTION = 0.1      # a UAV closer to the load than this fraction of its wire is in contact
STICK_SPEED = 1e-6          # [m/s] a body on the ground slower than this (tangentially) may stick
_GROUND = 'ground'          # marks a contact transition in the events list of a step in progress


def _first_crossing(g0, dg0, g1):
    """Smallest s in (0, 1) where the quadratic through g(0) = g0 <= 0, g'(0) = dg0 and
    g(1) = g1 > 0 crosses zero (the first guess of the re-tightening time)."""
    c = g1 - g0 - dg0
    if abs(c) <= 1e-12 * (abs(g1) + abs(g0) + abs(dg0)):
        return -g0 / max(dg0, TINY) if dg0 > 0 else 0.5
    disc = dg0 * dg0 - 4.0 * c * g0
    if disc < 0.0:
        return 0.5
    q = math.sqrt(disc)
    roots = [r for r in ((-dg0 - q) / (2.0 * c), (-dg0 + q) / (2.0 * c)) if 0.0 < r < 1.0]
    return min(roots) if roots else 0.5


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
        self._refine_failed = 0.0  # residual left by a sub-step refined MAX_REFINE times (step)
        self._rel = None          # released hooks (N,) bool of the step in progress; None: none
        self._attached = None     # ~_rel (None: none released)
        self._last_d = (None, None)  # (flat x, its wire distances) last computed by _taut_residual
        self._contact = CONTACT_FRACTION * P.wire_length
        self._Lw = P.wire_length
        self._n3 = 3 * n
        # ground (None: none): the configuration of the piece being integrated, ``_gc``, is None
        # while no body is on the ground (then nothing below runs), else (contact (N+1,),
        # stick (N+1,), sliding directions D (N+1,3), sliding (N+1,)); the dense solve leaves the
        # ground's forces in _Fc (N+1,3), normal forces in _nrm (N+1,) and stick forces in _tang
        self._gz = P.ground_z
        self._fric = P.friction
        self._nb = nb = n + 1
        self._minv3 = np.repeat(self._inv_mall[:, 0], 3)    # (3(N+1),) [1/kg]
        self._w2 = P.baumgarte_omega ** 2
        self._gc = None
        self._Fc = self._nrm = self._tang = None
        self._h = P.dt                 # the sub-step in progress (resting contact in _impact)
        self._nostick = np.zeros(nb, dtype=bool)
        self._zL = np.zeros((n, 3))
        self._gcache = None        # (gc, act, _ground_system(gc, act)) of the last dense solve
        self._max_events = 2 * n + 4 + (0 if P.ground_z is None else 3 * nb)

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
        if self._gc is not None:                         # some body on the ground
            return a_c, self._ground_solve(X, a_c, Lv, rhs, mact), Lv, L2, Tm
        return a_c, self._woodbury(Lv, L2, rhs, mact), Lv, L2, Tm

    # -- ground ------------------------------------------------------------------------
    def _rows(self, Lv, act, con, stick):
        """Constraint rows A (m, 3(N+1)) on the bodies' accelerations (or velocities): one per taut
        wire (L_i at UAV i, -L_i at the load), one normal row (e3) per body in ``con``, two
        tangential rows (e1, e2) per body in ``stick``; and the rows' wires, contact bodies and
        stick bodies (index arrays)."""
        n, nb = self.n, self._nb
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

    def _ground_system(self, gc, act):
        """The parts of ``_ground_solve``'s system fixed for one configuration (``gc``, the taut
        wires ``act``): the row indices, A with its ground rows (the wire rows are filled per
        call), the friction part of G (None: no body slides, or no friction), and whether to solve
        by least squares (decided at the first solve: a redundant set, e.g. a taut wire between
        two sticking bodies)."""
        con, stick, D, sliding = gc
        A, w, c, s = self._rows(self._zL, act, con, stick)
        nw = len(w)
        slide = None
        if self._fric > 0.0 and np.count_nonzero(sliding):
            j = np.nonzero(sliding[c])[0]                # the sliding bodies' normal columns
            slide = (c[j], nw + j, D[c[j], :2])
        return [w, c, s, np.arange(nw), A, slide, None]

    def _ground_solve(self, X, a_c, Lv, rhs, mact):
        """Wire multipliers mu (N,1) with some body on the ground (``self._gc``): the taut wires,
        the contact normals and the stick rows solved together (Udwadia-Kalaba, dense):
        (A M^-1 G) lam = b - A a_u, constraint forces G lam. A: ``_rows``; G = A^T except that a
        sliding body's normal column carries its kinetic friction, force lam (e3 + mu d_k) (normal
        force n_k = -lam, friction -mu n_k d_k: linear in lam, so exact; G != A^T: the system is
        not symmetric), d_k the direction of the body's tangential velocity at X (or D_k, the
        sliding direction of the (sub-)step, while that velocity is below STICK_SPEED or does not
        point along D_k, i.e. once the body has stopped). Targets (Baumgarte): a normal row e3 . a_k = -2 zeta omega v_z -
        omega^2 (z - ground_z), a stick row a_t = -omega v_t. A redundant set (many solutions,
        e.g. a taut wire between two sticking bodies) is solved by least squares (the smallest
        solution). Leaves the ground's forces in ``_Fc`` (N+1,3) [N], the normal forces in
        ``_nrm`` (N+1,) [N] and the stick forces in ``_tang`` (N+1,2) [N]."""
        n, nb = self.n, self._nb
        gc = self._gc
        act = mact[:, 0] > 0.0
        cache = self._gcache
        if cache is None or cache[0] is not gc or not np.array_equal(cache[1], act):
            cache = self._gcache = (gc, act, self._ground_system(gc, act))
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
            G[3 * k, col] = self._fric * d[:, 0]
            G[3 * k + 1, col] = self._fric * d[:, 1]
        au = np.empty((nb, 3))                           # unconstrained accelerations
        au[:n] = a_c
        au[n] = 0.0 if self._ext_l is None else self._ext_l
        au += self._ge3
        b = np.concatenate([rhs[w, 0],
                            -self._c1 * vel[c, 2] - self._w2 * (pos[c, 2] - self._gz) - au[c, 2],
                            (-self.params.baumgarte_omega * vel[s, :2] - au[s, :2]).ravel()])
        S = A @ (self._minv3[:, None] * G)
        if lsq is None:
            sysm[6] = lsq = bool(np.linalg.cond(S) > 1e10)
        lam = np.linalg.lstsq(S, b, rcond=None)[0] if lsq else np.linalg.solve(S, b)
        mu = np.zeros((n, 1))
        mu[w, 0] = lam[:nw]
        self._Fc = (G[:, nw:] @ lam[nw:]).reshape(nb, 3)
        self._nrm = nrm = np.zeros(nb)
        nrm[c] = -lam[nw:nw + nc]
        self._tang = tang = np.zeros((nb, 2))
        tang[s] = lam[nw + nc:].reshape(-1, 2)
        return mu

    # -- right-hand side -----------------------------------------------------------------
    def _rhs(self, X, K, flm, mact, RdT, Mt):
        """dx/dt at buffer X into buffer K. Returns the wire multipliers mu (N,1) (a new array).
        RdT: R_d^T (N,3,3); Mt (N,3,9): Mt @ vec(R_d^T R) = -kR e_R + kW R^T R_d w_d."""
        a_c, mu, Lv, _, _ = self._wires(X, flm, mact)
        np.copyto(K.pos, X.vel)
        vel = K.vel
        np.matmul(self._gsum, mu * Lv, out=vel)          # wire forces on UAVs and load
        if self._gc is not None:
            vel += self._Fc                              # the ground's forces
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
        """||p_i - p_l|| (N,) at flat x."""
        n3 = self._n3
        L = x[:n3].reshape(self.n, 3) - x[n3:n3 + 3]
        L *= L
        return np.sqrt(L.sum(axis=1))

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

    def retighten(self, x, act, released=None):
        """Re-tightening: first the positions are projected onto the constraints of ``act``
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
        n = self.n
        lay = self._lay
        sp, sv, spl, svl = lay.p, lay.v, lay.pl, lay.vl
        act = act.copy()
        attached = None
        if released is not None and np.count_nonzero(released):
            attached = ~np.asarray(released, dtype=bool)
            act &= attached
        Lstr2 = (self.params.wire_length + STRETCH_TOL) ** 2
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
        # the push (mu > 0) that changes wire i's relative speed by REST_SPEED on its own
        mu_tol = REST_SPEED / (np.sqrt(L2) * (1.0 / self._m + self._inv_ml))
        mu = np.zeros(n)
        while act.any():
            mu = self._woodbury(Lv, L2[:, None], rhs[:, None], self._m_col * act[:, None])[:, 0]
            pushing = np.where(act, mu - mu_tol, -np.inf)
            i = int(np.argmax(pushing))
            if pushing[i] <= 0.0:
                break
            act[i] = False
            mu = np.zeros(n)
        imp = mu[:, None] * Lv                          # impulse on UAV i [N s], world
        x[sv] = (v + imp / self._m_col).ravel()
        x[svl] = x[svl] - imp.sum(axis=0) / self._ml
        return act

    def _contact_set(self, x, fl, act, con, drop=True):
        """The constraint set at a (sub-)step start with some body on the ground (``con`` (N+1,)
        bool): wires that would push (tension < -TENSION_TOL) and contacts that would pull (normal
        force < -TENSION_TOL: lift-off) leave it, the worst first, re-solving each time (wires and
        ground together); then stick or slide: a body in contact moving tangentially faster than
        STICK_SPEED slides along its tangential velocity, the others stick, unless the stick force
        they need exceeds friction * normal force (then they slide along the force that drives
        them, the one exceeding it most first, re-solving each time). ``drop=False``: friction
        only (the sets as given, for ``_info``). Sets ``self._gc`` (None if no body is left on the
        ground); returns (act, con), new arrays."""
        nb = self._nb
        X = self._XE
        np.copyto(X.a, x)
        flm = fl * self._inv_m_col
        act = act.copy()
        con = con.copy()
        vt = X.vel[:, :2]
        sp = np.hypot(vt[:, 0], vt[:, 1])
        D = np.zeros((nb, 3))
        moving = con & (sp > STICK_SPEED)
        D[moving, :2] = vt[moving] / sp[moving, None]
        stick = con & ~moving
        d = self._distances(x)
        for _ in range(self.n + 3 * nb + 1):
            self._gc = self._configuration(con, stick, D)
            if self._gc is None and not drop:
                break
            mu = self._wires(X, flm, self._m_col * act[:, None])[1][:, 0]
            if drop:
                tension = np.where(act, -mu * d, np.inf)
                i = int(np.argmin(tension))
                nrm = np.where(con, self._nrm, np.inf) if self._gc is not None else np.full(nb, np.inf)
                k = int(np.argmin(nrm))
                if min(tension[i], nrm[k]) < -TENSION_TOL:
                    if tension[i] <= nrm[k]:
                        act[i] = False
                    else:
                        con[k] = stick[k] = False
                        D[k] = 0.0
                    continue
                if self._gc is None:
                    break
            tang = self._tang
            tn = np.hypot(tang[:, 0], tang[:, 1])
            excess = np.where(stick, tn - self._fric * np.maximum(self._nrm, 0.0), -np.inf)
            k = int(np.argmax(excess))
            if not excess[k] > TENSION_TOL:
                break
            stick[k] = False                             # starts to slide, along the force
            D[k, :2] = -tang[k] / tn[k]
        self._gc = self._configuration(con, stick, D)
        return act, con

    def _configuration(self, con, stick, D):
        """``self._gc`` for these contact, stick and direction arrays (None if no body is on the
        ground): the last one solved (``_gcache``) if it is the same, so that its system is
        reused, else a new one (the arrays are then copied)."""
        if not np.count_nonzero(con):
            return None
        cache = self._gcache
        if cache is not None:
            old = cache[0]
            if np.array_equal(old[0], con) and np.array_equal(old[1], stick) and np.array_equal(old[2], D):
                return old
        return (con.copy(), stick.copy(), D.copy(), con & ~stick)

    def _impact(self, x, act, con, released=None):
        """An impact with some body on the ground (``con``), the wires and the ground together
        (dense; ``retighten`` is the same without the ground): the positions are projected onto
        the taut wires' lengths and the contact bodies onto the plane (mass-weighted Gauss-Newton;
        a slack wire left stretched joins ``act``, a body left below the plane joins ``con``), then
        an inelastic, frictionless impulse makes the relative speed along every taut wire and the
        normal velocity of every body in contact zero (tangential velocities are kept). Active
        set, the worst first: a wire whose impulse would push it and a contact whose impulse would
        pull its body down leave, unless that changes the speed by less than REST_SPEED (resting
        contact, the force decides at the next (sub-)step); for a contact the limit is the larger
        of REST_SPEED and N h / m (its normal force over the sub-step), and a sticking body is
        held tangentially too while the impulse that needs is within friction * (N h + its normal
        impulse), else it slides through the impact (module docstring, "Resting contact at an
        impact"). The velocity change is the
        mass-weighted projection onto the constraints: the kinetic energy never grows. Released
        hooks never join. Modifies x in place; returns (act, con), new arrays."""
        n, nb = self.n, self._nb
        lay = self._lay
        act = act.copy()
        con = con.copy()
        attached = None
        if released is not None and np.count_nonzero(released):
            attached = ~np.asarray(released, dtype=bool)
            act &= attached
        gz, minv3 = self._gz, self._minv3
        Lstr2 = (self.params.wire_length + STRETCH_TOL) ** 2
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
            A = self._rows(Lv, act, con, self._nostick)[0]
            nu = np.linalg.lstsq((A * minv3) @ A.T, -g, rcond=None)[0]
            pos += (minv3 * (nu @ A)).reshape(nb, 3)
        Lv = pos[:n] - pos[n]
        # speed change per unit impulse: along a wire, of a body along the normal
        per_w = np.sqrt(np.einsum('ij,ij->i', Lv, Lv)) * (1.0 / self._m + self._inv_ml)
        per_c = self._inv_mall[:, 0]
        # resting contact: the impulse the normal force of the bodies in contact delivers over
        # the sub-step [N s] (the bodies' weight less the wires' lift; 0 for a touchdown)
        hold = np.zeros(nb)
        gc = self._gc
        if gc is not None and self._nrm is not None:
            hold = np.where(gc[0], np.maximum(self._nrm, 0.0), 0.0) * self._h
        hold = np.maximum(hold * per_c, REST_SPEED)      # as a speed of the body [m/s]
        stick = self._nostick
        if self._fric > 0.0:                             # sticking bodies: held tangentially too
            stick = con & (np.hypot(vel[:, 0], vel[:, 1]) <= STICK_SPEED)
        while np.count_nonzero(act) + np.count_nonzero(con):
            stick &= con
            A, w, c, s = self._rows(Lv, act, con, stick)
            imp = np.linalg.lstsq((A * minv3) @ A.T, -(A @ vel.ravel()), rcond=None)[0]
            nw, nc = len(w), len(c)
            dvn = imp[nw:nw + nc] * per_c[c]             # > 0: the ground pulls the body down
            bad = [imp[:nw] * per_w[w] - REST_SPEED, dvn - hold[c]]
            if len(s):
                dvn_s = np.zeros(nb)
                dvn_s[c] = dvn
                dvt = np.hypot(*imp[nw + nc:].reshape(-1, 2).T) * per_c[s]
                bad.append(dvt - self._fric * (hold[s] - dvn_s[s]))
            bad = np.concatenate(bad)
            i = int(np.argmax(bad))
            if bad[i] <= 0.0:
                vel += (minv3 * (imp @ A)).reshape(nb, 3)
                break
            if i < nw:
                act[w[i]] = False
            elif i < nw + nc:
                con[c[i - nw]] = False
            else:
                stick[s[i - nw - nc]] = False
        return act, con

    def _impulse(self, x, act, con, released=None):
        """An impact: ``retighten`` while no body is on the ground (or without a ground; con is
        None then), else ``_impact``. Modifies x in place; returns (act, con)."""
        if con is None or not np.count_nonzero(con):
            return self.retighten(x, act, released), con
        return self._impact(x, act, con, released)

    def _ground_over(self, x, con):
        """The largest ground event measure at flat x and its item: z - ground_z of a body off the
        ground (> 0: below the plane, a touchdown; item N + k for body k) and -(v_k . D_k) of a
        sliding body ([m/s] > 0: it has stopped and turns back; item 2N + 1 + k)."""
        n, nb = self.n, self._nb
        g = x[2:3 * nb:3] - self._gz
        gc = self._gc
        if gc is None:                                   # no body on the ground (the common case)
            k = int(np.argmax(g))
            return float(g[k]), n + k
        g[con] = -np.inf
        k = int(np.argmax(g))
        best, item = float(g[k]), n + k
        if np.count_nonzero(gc[3]):
            v = x[self._lay.vel].reshape(nb, 3)
            st = np.where(gc[3], -np.einsum('ij,ij->i', v, gc[2]), -np.inf)
            k = int(np.argmax(st))
            if st[k] > best:
                best, item = float(st[k]), n + nb + k
        return best, item

    def _over(self, x, slack, con):
        """The largest event measure at flat x and its item: a slack wire's overshoot (item i <
        N, ``_slack_over``) or, with a ground, a ground event (``_ground_over``)."""
        g, j = self._slack_over(x, slack)
        if con is not None:
            gg, k = self._ground_over(x, con)
            if gg > g:
                return gg, k
        return g, j

    def _measure(self, x, j):
        """(value, rate or None) of event item j at flat x (items as in ``_over``)."""
        n, nb = self.n, self._nb
        if j < n:
            return self._distances(x)[j] - self._Lw[j], self._rel_speed(x)[j]
        k = j - n
        if k < nb:
            return x[3 * k + 2] - self._gz, x[self._lay.vel.start + 3 * k + 2]
        k -= nb
        v = x[self._lay.vel].reshape(nb, 3)[k]
        return -float(v @ self._gc[2][k]), None

    @staticmethod
    def _cevents(t, before, after, events):
        """Contact transitions (touchdowns, lift-offs) into ``events``, marked _GROUND."""
        for k in np.nonzero(before != after)[0]:
            events.append((t, int(k), bool(after[k]), _GROUND))

    @staticmethod
    def _events(t, before, after, events):
        for i in np.nonzero(before != after)[0]:
            events.append((t, int(i), bool(after[i])))

    def _slack_over(self, x, slack):
        """max over the slack wires of ||L_i|| - L_i at flat x, and its wire."""
        g = np.where(slack, self._distances(x) - self.params.wire_length, -np.inf)
        j = int(np.argmax(g))
        return float(g[j]), j

    def _substep(self, x, yaw, taut, t, con, h, fl, b3d, r, events):
        """Advance one sub-step of length h, handling slack/taut and (with a ground, ``con`` (N+1,)
        bool, else None) ground events. ``x`` is not modified. Returns (x, yaw, taut, t, con)."""
        Lw = self.params.wire_length
        gz = self._gz
        remaining = h
        self._h = h
        act = taut
        owned = False                                    # x is a new array (may be modified)
        rel, attached = self._rel, self._attached         # released hooks (None: none)
        for _ in range(self._max_events):
            prev, cprev = act, con
            any_slack = np.count_nonzero(act) != self.n
            join = None
            if any_slack:   # slack wires at full length, not approaching, are candidates
                d = self._distances(x)
                rs = self._rel_speed(x)
                join = ~act & (d >= Lw - RETAUT_TOL) & (rs >= -REL_TOL)
                if attached is not None:
                    join &= attached                     # a released wire never joins
                if join.any():
                    if np.count_nonzero(join & ((d > Lw + STRETCH_TOL) | (rs > REL_TOL))):
                        # stretched or separating: an impact (projection and impulse), not a
                        # gentle join, else only Baumgarte would pull the wire back
                        if not owned:
                            x, owned = x.copy(), True
                        act, con = self._impulse(x, act | join, con, rel)
                        self._events(t, prev, act, events)
                        if gz is not None:
                            self._cevents(t, cprev, con, events)
                        prev, cprev = act, con
                        join &= act
                    join = act | join                    # the candidates: by the force sign
                    if gz is None:
                        act = self._release_pushing(x, fl, join)
                else:
                    join = None
            if gz is not None:
                # bodies at the plane join the contact set (by the sign of their force), those
                # below it or moving into it: an impact; with some body on the ground, the wires
                # and the ground decide together (``_contact_set``)
                cand = act if join is None else join
                z = x[2:self._n3 + 3:3]
                near = ~con & (z >= gz - RETAUT_TOL)
                if np.count_nonzero(near):
                    vz = x[self._lay.vel.start + 2:self._lay.vel.stop:3]
                    # a body at the plane but leaving it (faster than REL_TOL, as a wire whose
                    # ends approach) is in flight: joined, Baumgarte would hold it down
                    near &= (z > gz + STRETCH_TOL) | (vz >= -REL_TOL)
                    if np.count_nonzero(near & ((z > gz + STRETCH_TOL) | (vz > REL_TOL))):
                        if not owned:
                            x, owned = x.copy(), True
                        cand, con = self._impact(x, cand, con | near, rel)
                        self._events(t, prev, cand, events)
                        self._cevents(t, cprev, con, events)
                        prev, cprev = cand, con
                    else:
                        con = con | near
                if np.count_nonzero(con):
                    act, con = self._contact_set(x, fl, cand, con)
                    any_slack = any_slack or np.count_nonzero(act) != self.n
                else:
                    self._gc = None
                    if join is not None:
                        act = self._release_pushing(x, fl, cand)
            # optimistic: integrate, then check the pull/push sign of k1 (same set, same x; with
            # a body on the ground the set was decided at x already)
            x1, mu0 = self._rk4(x, act, fl, b3d, yaw, r, remaining)
            if self._gc is None and np.count_nonzero(mu0 > self._mu_tol):
                act = self._release_pushing(x, fl, act, mu0[:, 0])
                x1, _ = self._rk4(x, act, fl, b3d, yaw, r, remaining)
                any_slack = True
            if con is not cprev:
                self._cevents(t, cprev, con, events)
            if not any_slack and (gz is None or not self._ground_over(x1, con)[0] > STRETCH_TOL):
                return x1, yaw + r * remaining, act, t + remaining, con
            self._events(t, prev, act, events)
            slack = ~act
            if attached is not None:
                slack &= attached                        # released wires are no wires
            g_hi, j = self._over(x1, slack, con)
            if not g_hi > STRETCH_TOL:
                return x1, yaw + r * remaining, act, t + remaining, con
            # locate the first event in (0, remaining]: the largest overshoot g(s) (of a slack
            # wire; with a ground also of a body below the plane or a sliding body turning back),
            # bracketed by g(s_lo) <= 0 < g(s_hi), so that a distance that first falls and then
            # rises is followed to where it crosses upwards. Each guess is the crossing of the
            # quadratic through g_j(s_lo), g_j'(s_lo) (the relative speed; a secant for a sliding
            # body) and g_j(s_hi) of the item over; bisection whenever the bracket did not halve
            # in two.
            s_lo, x_lo = 0.0, x
            s_hi, x_hi = 1.0, x1
            widths = [2.0, 2.0]
            for _ in range(LOCATE_ITERS):
                w = s_hi - s_lo
                if g_hi <= LOCATE_TOL or w * remaining <= 1e-12:
                    break
                if w > 0.5 * widths[-2]:
                    s = s_lo + 0.5 * w
                elif j < self.n:
                    u = _first_crossing(min(self._distances(x_lo)[j] - Lw[j], 0.0),
                                        self._rel_speed(x_lo)[j] * remaining * w, g_hi)
                    s = s_lo + w * min(max(u, 1e-3), 1.0 - 1e-3)
                else:
                    g_lo, rate = self._measure(x_lo, j)
                    g_lo = min(g_lo, 0.0)
                    u = _first_crossing(g_lo, g_hi - g_lo if rate is None else rate * remaining * w, g_hi)
                    s = s_lo + w * min(max(u, 1e-3), 1.0 - 1e-3)
                widths.append(w)
                xs = self._rk4(x, act, fl, b3d, yaw, r, s * remaining)[0]
                gs, js = self._over(xs, slack, con)
                if gs > STRETCH_TOL:
                    s_hi, x_hi, g_hi, j = s, xs, gs, js
                else:
                    s_lo, x_lo = s, xs
            s, xs = s_hi, x_hi
            newly = slack & (self._distances(xs) >= Lw - RETAUT_TOL)
            ts = t + s * remaining
            if gz is None:
                newly[j] = True
                after, cafter = self._impulse(xs, act | newly, con, rel)
            else:
                newc = self._ground_event(xs, con, j)
                if np.count_nonzero(con) or np.count_nonzero(newc):
                    # with a body on the ground, a wire near its length whose ends approach
                    # is not part of the impact (else the projection snaps it to its length)
                    newly &= self._rel_speed(xs) >= -REL_TOL
                if j < self.n:
                    newly[j] = True
                if np.count_nonzero(newly) + np.count_nonzero(newc):
                    after, cafter = self._impulse(xs, act | newly, con | newc, rel)
                else:
                    after, cafter = act, con
                self._cevents(ts, con, cafter, events)
            self._events(ts, act, after, events)
            act, con = after, cafter
            x, owned = xs, True
            yaw = yaw + r * (s * remaining)
            t = ts
            remaining = remaining * (1.0 - s)
            if remaining <= 1e-12:
                return x, yaw, act, t, con
        # fall-back after too many events: finish the sub-step with the current set
        x1, _ = self._rk4(x, act, fl, b3d, yaw, r, remaining)
        over = ~act & (self._distances(x1) > Lw + STRETCH_TOL)
        if attached is not None:
            over &= attached
        below = None if gz is None else ~con & (x1[2:self._n3 + 3:3] > gz + STRETCH_TOL)
        if over.any() or (below is not None and below.any()):
            after, cafter = self._impulse(x1, act | over, con if below is None else con | below, rel)
            self._events(t + remaining, act, after, events)
            if gz is not None:
                self._cevents(t + remaining, con, cafter, events)
            act, con = after, cafter
        return x1, yaw + r * remaining, act, t + remaining, con

    def _ground_event(self, xs, con, j):
        """At a located event at flat xs (item j, ``_over``): the bodies off the ground now at the
        plane (within RETAUT_TOL; body j - N if the event is its touchdown), returned as an (N+1,)
        mask of touchdowns. A sliding body whose velocity no longer points along its sliding
        direction D (v . D <= LOCATE_TOL, or the event's) has stopped if its tangential speed is
        below STICK_SPEED: that is removed (in place; it then sticks or slides anew at the next
        (sub-)step start); else it has turned by 90 degrees within the step, and the next piece
        only starts with its new direction."""
        n, nb = self.n, self._nb
        newc = ~con & (xs[2:self._n3 + 3:3] >= self._gz - RETAUT_TOL)
        newc &= xs[self._lay.vel.start + 2:self._lay.vel.stop:3] >= -REL_TOL   # not leaving it
        if n <= j < n + nb:
            newc[j - n] = True
        gc = self._gc
        if gc is not None and np.count_nonzero(gc[3]):
            v = xs[self._lay.vel].reshape(nb, 3)
            along = np.einsum('ij,ij->i', v, gc[2])
            stop = gc[3] & (along <= LOCATE_TOL)
            if j >= n + nb:
                stop[j - n - nb] = True
            stop &= np.hypot(v[:, 0], v[:, 1]) <= STICK_SPEED
            v[stop, :2] = 0.0
        return newc

    def _taut_residual(self, x, taut):
        """max over the taut wires of | ||L_i|| - L_i | at flat x (0 if none is taut). Keeps the
        distances in ``self._last_d`` (for ``_model_break``)."""
        d = self._distances(x)
        self._last_d = (x, d)
        d = d - self._Lw
        np.abs(d, out=d)
        return float(d.max(where=taut, initial=0.0))

    def _advance(self, x, yaw, taut, t, con, h, fl, b3d, r, events, depth=0, first=None):
        """One sub-step of length h (``_substep``) with error control on the wires: if it leaves a
        taut wire's residual above RESIDUAL_TOL and above the residual it started with, the
        sub-step is also integrated as two halves; where the two results differ on the wires'
        lengths by more than RESIDUAL_TOL / 10 (or in their events), each half is treated the
        same way (MAX_REFINE halvings at most), else the halves are kept. RK4's error grows with
        the wires' stiffness (tension / length) and with the rate at which they turn, and
        Baumgarte cannot remove a drift that every step renews. ``first``: the result of
        ``_substep`` for these arguments, if known. Sets ``self._refine_failed`` (the residual)
        when the limit is reached with the residual still growing above RESIDUAL_TOL. ``con``: the
        contact set (N+1,) bool, None without a ground. Returns (x, yaw, taut, t, con)."""
        if first is None:
            ev = []
            out = self._substep(x, yaw, taut, t, con, h, fl, b3d, r, ev)
        else:
            out, ev = first
        res1 = self._taut_residual(out[0], out[2])
        if res1 > RESIDUAL_TOL:
            res0 = self._taut_residual(x, taut)
            if res1 > res0:
                if depth >= MAX_REFINE:
                    self._refine_failed = max(self._refine_failed, res1)
                else:
                    hh = 0.5 * h
                    ev_a, ev_b = [], []
                    mid = self._substep(x, yaw, taut, t, con, hh, fl, b3d, r, ev_a)
                    end = self._substep(*mid, hh, fl, b3d, r, ev_b)
                    err = np.inf
                    if (np.array_equal(end[2], out[2]) and not ev and not ev_a and not ev_b
                            and (con is None or np.array_equal(end[4], out[4]))):
                        err = float(np.max(np.abs(self._distances(end[0]) - self._distances(out[0]))[out[2]],
                                           initial=0.0))
                    if err > 0.1 * RESIDUAL_TOL:
                        got = self._advance(x, yaw, taut, t, con, hh, fl, b3d, r, events, depth + 1,
                                            (mid, ev_a))
                        return self._advance(*got, hh, fl, b3d, r, events, depth + 1,
                                             (end, ev_b) if got is mid else None)
                    events.extend(ev_a)
                    events.extend(ev_b)
                    return end
        events.extend(ev)
        return out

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
        held over the step, or None; ``info`` is evaluated with them. ``info.model_break`` is ''
        or why the new state is outside the model (module docstring, "Where the model ends");
        the new state's ``model_breaks`` counts such steps. ``state.released``: hooks released
        (``release``): their wires stay out of the constraint set and exert no force, their UAVs
        fly free under their commands; carried into the new state. With a ground
        (``params.ground_z``): ``state.contact`` is the contact set at the start; the new state's
        ``contact`` is the one at its end and ``contact_events`` counts the step's touchdowns and
        lift-offs (``info.contact_transitions``; module docstring, "Ground")."""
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
        released = state.released
        if np.count_nonzero(released):
            self._rel = released
            self._attached = ~released
            taut = taut & self._attached
        else:
            self._rel = self._attached = None
            released = None
        events = []
        nsub = self.params.substeps
        h = dt / nsub
        self._refine_failed = 0.0
        self._gc = None
        con = None if self._gz is None else state.contact
        for _ in range(nsub):
            x, yaw, taut, t, con = self._advance(x, yaw, taut, t, con, h, fl, b3d, r, events)
        yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        why = self._model_break(x, taut)
        if con is None:
            cevents, cnt = [], state.contact_events.copy()
        else:
            cevents = [e[:3] for e in events if len(e) == 4]
            if cevents:
                events = [e for e in events if len(e) == 3]
                cnt = state.contact_events + np.bincount([e[1] for e in cevents], minlength=self._nb)
            else:
                cnt = state.contact_events.copy()
            con = con.copy()
        new = SimState(x=x, yaw_sp=yaw, taut=taut.copy(), t=state.t + dt, step=state.step + 1,
                       slack_transitions=state.slack_transitions + len(events),
                       model_breaks=state.model_breaks + bool(why),
                       released=None if released is None else released.copy(),
                       contact=con, contact_events=cnt)
        info = self._info(new, fl, mag, tilt, events, released, cevents)
        info.model_break = why
        return new, info

    def _model_break(self, x, taut) -> str:
        """'' if the new state x is one of the modelled system, else the reason (module
        docstring, "Where the model ends")."""
        if not math.isfinite(float(x.sum())):
            return 'non-finite state'
        last_x, d = self._last_d
        if last_x is not x:
            d = self._distances(x)
        Lw = self.params.wire_length
        why = []
        close = d < self._contact
        attached = self._attached
        if attached is not None:
            close &= attached                            # a released UAV is not in contact
        if np.count_nonzero(close):
            i = int(np.argmin(d / Lw if attached is None else np.where(attached, d / Lw, np.inf)))
            why.append(f'contact: UAV {i + 1} is {d[i]:.3g} m from the load (less than '
                       f'{CONTACT_FRACTION:g} of its {Lw[i]:.3g} m wire); bodies are points here '
                       f'and do not collide')
        if self._refine_failed > 0.0:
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
        self._set_external(external)
        fl, _, mag, tilt = limit_forces(self.params, f)
        return self._info(state, fl, mag, tilt, [])

    def _info(self, state, fl, mag, tilt, events, released=False, cevents=()):
        """StepInfo at ``state``. ``released``: the state's released hooks if any is released,
        None if none is (known to the caller), False: look at ``state.released``. ``cevents``:
        the step's contact transitions."""
        X = self._XE
        taut = state.taut
        if released is False:
            released = state.released if np.count_nonzero(state.released) else None
        if released is not None:
            taut = taut & ~released                      # a released wire is no wire
        nb = self._nb
        self._gc = None
        con = state.contact if self._gz is not None else None
        if con is not None and np.count_nonzero(con):
            self._contact_set(state.x, fl, taut, con, drop=False)   # stick or slide
        np.copyto(X.a, state.x)
        _, mu, Lv, L2, Tm = self._wires(X, fl * self._inv_m_col, self._m_col * taut[:, None])
        gc = self._gc
        self._gc = None
        if gc is None:
            normal, friction, sliding = np.zeros(nb), np.zeros((nb, 3)), np.zeros(nb, dtype=bool)
        else:
            normal = np.where(gc[0], np.maximum(self._nrm, 0.0), 0.0)
            friction = self._Fc.copy()
            friction[:, 2] = 0.0
            sliding = gc[3].copy()
        tau = mu * Lv
        d = np.sqrt(L2[:, 0])
        tension = -mu[:, 0] * d
        np.maximum(tension, 0.0, out=tension)
        if released is not None:
            tau[released] = 0.0
            tension[released] = 0.0
        load_force = -tau.sum(axis=0)
        off = d - self.params.wire_length
        residual = np.abs(off)
        if np.count_nonzero(taut) != self.n:             # a slack wire violates d <= L only
            residual = np.where(taut, residual, np.maximum(off, 0.0))
            slack = np.where(taut, 0.0, np.maximum(-off, 0.0))
            if released is not None:
                residual[released] = 0.0
                slack[released] = 0.0
        else:
            slack = np.zeros(self.n)
        acc = self._ge3 + load_force * self._inv_ml + (0.0 if self._ext_l is None else self._ext_l)
        if gc is not None:
            acc += self._Fc[self.n] * self._inv_ml      # the ground's force on the load
        return StepInfo(
            cable_force=tau, tension=tension, taut=taut.copy(), residual=residual, slack=slack,
            thrust=-Tm[:, 0] * self._m,
            commanded_force=fl, saturated=mag | tilt, magnitude_saturated=mag, tilt_limited=tilt,
            load_force=load_force, load_acceleration=acc,
            transitions=events, normal_force=normal, friction_force=friction,
            contact=np.zeros(nb, dtype=bool) if con is None else con.copy(), sliding=sliding,
            contact_transitions=list(cevents))

"""Physics of N multirotors carrying a point-mass load on N wires (paper Sec. III), pure numpy.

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
  becomes zero; see ``_retighten``), the positions are projected back onto the constraints (centre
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

Low-level controller (inside each simulated UAV, paper Sec. IV)
----------------------------------------------------------------
Input: a desired force f_d [N, world NED] and a yaw rate r [rad/s] (eqs. 16-18: f_d is tau).
Both are held constant over a step (zero-order hold).

1. Magnitude: if ||f_d|| > max_thrust, f_d is scaled to max_thrust; |r| is clipped to
   max_yaw_rate (both reported as saturated, ``magnitude_saturated``).
2. Tilt: keep the vertical ("up", -z) component, cap the horizontal one at up * tan(max_tilt)
   (``tilt_limited``). If f_d has no upward component the UAV cannot produce it: the limited
   force is 0 (thrust 0) and the desired attitude is tilted by max_tilt towards the horizontal
   part of f_d (level if there is none). Steps 1-2 give f_lim (``commanded_force``).
3. Desired attitude R_d: body z axis b3_d = -f_lim/||f_lim|| (so the tilt is <= max_tilt) and ZYX
   (Euler) yaw equal to the yaw setpoint psi_sp: b1_d is orthogonal to b3_d in the vertical plane
   of the heading [cos psi_sp, sin psi_sp, 0] (``desired_attitude``). psi_sp is integrated from
   r (one setpoint per UAV, kept in the state): within a step psi_sp(t) = psi_sp(t_k) + r (t - t_k),
   so in steady state the UAV's yaw is the integral of r (eq. 17), angles about NED z
   (north -> east positive).
4. Collective thrust ``T = max(0, f_lim . (-b3))``, the projection on the actual thrust axis (as
   in Lee et al.): with the attitude settled the thrust force is exactly f_lim; while the
   attitude lags, only the component along the actual thrust axis is produced.
5. Attitude loop, PD on SO(3) with the geometric errors of Lee et al.:
   ``e_R = vee(R_d^T R - R^T R_d) / 2``, ``e_w = w - R^T R_d w_d``, w_d = [0, 0, r bz nu^2] the
   desired body rate (R_d turns about b3_d while psi_sp moves; nu: see ``_heading_basis``),
   ``tau_M = J (-omega_n^2 e_R - 2 zeta omega_n e_w)`` into eq. (5).
   Linearised, each axis is a 2nd-order loop with natural frequency omega_n and damping
   ratio zeta (25 rad/s and 0.9 in the paper scenario: 90 % of a tilt step in 0.15 s, overshoot
   0.15 %). The gyroscopic term of (5) is integrated, not cancelled (it is small at these rates).
   There is no feed-forward of the rate of change of b3_d, so a change of the commanded
   direction is followed with the lag of this loop; a yaw-rate ramp is tracked without lag.
   Limits: no torque or rotor-speed saturation; thrust in [0, max_thrust]; the tilt of the
   *desired* attitude is <= max_tilt (the actual tilt can overshoot it by the loop's overshoot);
   max_tilt < 90 deg (no inverted flight), so a UAV cannot accelerate downward faster than g.

State (``SimState``)
--------------------
``x`` is one flat float64 vector of length 18 N + 6 with this layout (row-major blocks):

========================  =======  ==================================================
slice                     shape    meaning
========================  =======  ==================================================
x[0 : 3N]                 (N, 3)   p_i, UAV positions [m, world NED]
x[3N : 3N+3]              (3,)     p_l, load position [m, world NED]
x[3N+3 : 6N+3]            (N, 3)   v_i, UAV velocities [m/s, world NED]
x[6N+3 : 6N+6]            (3,)     v_l, load velocity [m/s, world NED]
x[6N+6 : 15N+6]           (N,3,3)  R_i, attitude body FRD -> world NED, row-major
x[15N+6 : 18N+6]          (N, 3)   w_i, body rates p, q, r [rad/s, body FRD]
========================  =======  ==================================================

plus ``yaw_sp`` (N,) [rad] (the low-level controller's yaw setpoints), ``taut`` (N,) bool
(wire in the constraint set), ``t`` [s], ``step`` (count), ``slack_transitions`` (count).
Properties ``p, v, R, w, pl, vl`` are views into ``x``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cpf_core.geometry import formation_offsets, yaw_from_rotation  # noqa: F401 (part of this module's API)

__all__ = [
    'SimParams', 'SimState', 'StepInfo', 'Commands', 'Dynamics',
    'make_state', 'hover_state', 'tensions_at_rest', 'formation_offsets',
    'limit_forces', 'desired_attitude', 'rotation_to_quaternion', 'quaternion_to_rotation',
    'yaw_from_rotation', 'state_size', 'TENSION_TOL',
]

E3 = np.array([0.0, 0.0, 1.0])
TENSION_TOL = 1e-9          # [N] a wire whose tension is below -TENSION_TOL is pushing
RETAUT_TOL = 1e-6           # [m] a slack wire within this of its length is a taut candidate
_TINY = 1e-12

# flat indices of a row-major 3x3 matrix used by vee() and S()
_VEE_A = np.array([7, 2, 3])          # E21, E02, E10
_VEE_B = np.array([5, 6, 1])          # E12, E20, E01
_SKEW_IDX = np.array([1, 2, 3, 5, 6, 7])
_SKEW_SRC = np.array([2, 1, 2, 0, 1, 0])
_SKEW_SGN = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0])


def state_size(n: int) -> int:
    """Length of the flat state vector for n UAVs."""
    return 18 * n + 6


# ----------------------------------------------------------------------------- parameters
def _per_uav(name, value, n, tail=()):
    arr = np.array(value, dtype=float)
    want = (n,) + tail
    if arr.shape == want:
        out = arr.copy()
    elif arr.ndim == 0:
        out = np.full(want, float(arr))
    elif tail and arr.shape == tail:
        out = np.broadcast_to(arr, want).copy()
    else:
        raise ValueError(f'{name}: expected a scalar, {list(tail) or ""} or shape {list(want)}, '
                         f'got shape {list(arr.shape)}')
    if not np.all(np.isfinite(out)):
        raise ValueError(f'{name}: must be finite, got {out.tolist()}')
    return out


def _positive(name, arr, allow_zero=False):
    bad = (arr < 0) if allow_zero else (arr <= 0)
    if np.any(bad):
        what = 'non-negative' if allow_zero else 'positive'
        raise ValueError(f'{name}: must be {what}, got {np.asarray(arr).tolist()}')


@dataclass(frozen=True, eq=False)
class SimParams:
    """Physical and numerical parameters (immutable). Per-UAV fields accept a scalar (all UAVs)
    or an array; they are stored as arrays of the shapes below.

    n_uav: N. mass (N,) [kg]. inertia (N,3) [kg m^2], diagonal of J_i in body FRD.
    drag (N,3) [N s/m], diagonal of D_i in world NED (may be 0). max_tilt (N,) [rad], roll/pitch
    limit of the low-level controller, in (0, pi/2). max_thrust (N,) [N].
    att_natural_frequency (N,) [rad/s] and att_damping_ratio (N,) [-] of the attitude loop.
    max_yaw_rate (N,) [rad/s]: commanded yaw rates are clipped to it (saturation).
    load_mass [kg]. wire_length (N,) [m]. gravity [m/s^2]. dt [s], physics step.
    baumgarte_omega [rad/s], baumgarte_zeta [-]: constraint drift stabilisation.
    substeps: RK4 sub-steps per step, 0 = automatic.
    """
    n_uav: int
    mass: np.ndarray = 4.0
    inertia: np.ndarray = (0.08, 0.08, 0.14)
    drag: np.ndarray = (0.3, 0.3, 0.3)
    max_tilt: np.ndarray = math.radians(30.0)
    max_thrust: np.ndarray = 120.0
    att_natural_frequency: np.ndarray = 25.0
    att_damping_ratio: np.ndarray = 0.9
    max_yaw_rate: np.ndarray = math.pi
    load_mass: float = 1.0
    wire_length: np.ndarray = 3.0
    gravity: float = 9.81
    dt: float = 0.01
    baumgarte_omega: float = 20.0
    baumgarte_zeta: float = 1.0
    substeps: int = 0

    def __post_init__(self):
        n = self.n_uav
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f'n_uav: must be an integer >= 1, got {n!r}')
        object.__setattr__(self, 'n_uav', int(n))
        s = object.__setattr__
        s(self, 'mass', _per_uav('mass', self.mass, n))
        s(self, 'inertia', _per_uav('inertia', self.inertia, n, (3,)))
        s(self, 'drag', _per_uav('drag', self.drag, n, (3,)))
        s(self, 'max_tilt', _per_uav('max_tilt', self.max_tilt, n))
        s(self, 'max_thrust', _per_uav('max_thrust', self.max_thrust, n))
        s(self, 'att_natural_frequency', _per_uav('att_natural_frequency', self.att_natural_frequency, n))
        s(self, 'att_damping_ratio', _per_uav('att_damping_ratio', self.att_damping_ratio, n))
        s(self, 'wire_length', _per_uav('wire_length', self.wire_length, n))
        s(self, 'max_yaw_rate', _per_uav('max_yaw_rate', self.max_yaw_rate, n))
        _positive('max_yaw_rate', self.max_yaw_rate)
        _positive('mass', self.mass)
        _positive('inertia', self.inertia)
        _positive('drag', self.drag, allow_zero=True)
        _positive('max_thrust', self.max_thrust)
        _positive('att_natural_frequency', self.att_natural_frequency)
        _positive('att_damping_ratio', self.att_damping_ratio)
        _positive('wire_length', self.wire_length)
        if np.any(self.max_tilt <= 0) or np.any(self.max_tilt >= 0.5 * math.pi - 1e-6):
            raise ValueError(f'max_tilt: must be in (0, 90) deg, got {np.degrees(self.max_tilt).tolist()} deg')
        for name in ('load_mass', 'gravity', 'dt', 'baumgarte_omega', 'baumgarte_zeta'):
            val = getattr(self, name)
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ValueError(f'{name}: must be a number, got {val!r}') from None
            if not math.isfinite(val):
                raise ValueError(f'{name}: must be finite, got {val}')
            s(self, name, val)
        for name in ('load_mass', 'dt'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name}: must be positive, got {getattr(self, name)}')
        for name in ('gravity', 'baumgarte_omega', 'baumgarte_zeta'):
            if getattr(self, name) < 0:
                raise ValueError(f'{name}: must be non-negative, got {getattr(self, name)}')
        sub = self.substeps
        if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 0:
            raise ValueError(f'substeps: must be an integer >= 0, got {sub!r}')
        if sub == 0:
            w = max(float(np.max(self.att_natural_frequency)), self.baumgarte_omega)
            sub = max(1, math.ceil(w * self.dt / 0.5 - 1e-9))
        s(self, 'substeps', int(sub))
        s(self, '_tan_tilt', np.tan(self.max_tilt))
        s(self, '_tan_tilt2', np.tan(self.max_tilt) ** 2)
        s(self, '_max_thrust2', self.max_thrust ** 2)
        for name in ('mass', 'inertia', 'drag', 'max_tilt', 'max_thrust', 'att_natural_frequency',
                     'att_damping_ratio', 'wire_length', 'max_yaw_rate'):
            getattr(self, name).setflags(write=False)

    @classmethod
    def from_scenario(cls, scenario, **overrides) -> 'SimParams':
        """Build from a ``cpf_core.scenario.Scenario`` (duck-typed: uavs[i].mass, .inertia,
        .drag, .max_tilt, .max_thrust, .att_natural_frequency, .att_damping_ratio; load_mass,
        wire_lengths, rate, gravity, baumgarte_omega, baumgarte_zeta)."""
        uavs = list(scenario.uavs)
        kw = dict(
            n_uav=len(uavs),
            mass=[u.mass for u in uavs],
            inertia=[list(u.inertia) for u in uavs],
            drag=[list(u.drag) for u in uavs],
            max_tilt=[u.max_tilt for u in uavs],
            max_thrust=[u.max_thrust for u in uavs],
            att_natural_frequency=[u.att_natural_frequency for u in uavs],
            att_damping_ratio=[u.att_damping_ratio for u in uavs],
            load_mass=scenario.load_mass,
            wire_length=list(scenario.wire_lengths),
            gravity=scenario.gravity,
            dt=1.0 / float(scenario.rate),
            baumgarte_omega=scenario.baumgarte_omega,
            baumgarte_zeta=scenario.baumgarte_zeta,
        )
        kw.update(overrides)
        return cls(**kw)


# ----------------------------------------------------------------------------- state
@dataclass(eq=False)
class SimState:
    """Full state of the system; see the module docstring for the layout of ``x``."""
    x: np.ndarray
    yaw_sp: np.ndarray
    taut: np.ndarray
    t: float = 0.0
    step: int = 0
    slack_transitions: int = 0

    @property
    def n(self) -> int:
        return self.yaw_sp.shape[0]

    @property
    def p(self):
        n = self.n
        return self.x[:3 * n].reshape(n, 3)

    @property
    def pl(self):
        n = self.n
        return self.x[3 * n:3 * n + 3]

    @property
    def v(self):
        n = self.n
        return self.x[3 * n + 3:6 * n + 3].reshape(n, 3)

    @property
    def vl(self):
        n = self.n
        return self.x[6 * n + 3:6 * n + 6]

    @property
    def R(self):
        n = self.n
        return self.x[6 * n + 6:15 * n + 6].reshape(n, 3, 3)

    @property
    def w(self):
        n = self.n
        return self.x[15 * n + 6:18 * n + 6].reshape(n, 3)

    def copy(self) -> 'SimState':
        return SimState(self.x.copy(), self.yaw_sp.copy(), self.taut.copy(), self.t, self.step,
                        self.slack_transitions)

    def distances(self) -> np.ndarray:
        """||p_i - p_l|| [m], (N,)."""
        d = self.p - self.pl
        return np.sqrt(np.einsum('ij,ij->i', d, d))


class Commands(NamedTuple):
    """Inputs of the low-level controllers: force (N,3) [N, world NED], yaw_rate (N,) [rad/s]."""
    force: np.ndarray
    yaw_rate: np.ndarray


@dataclass(eq=False)
class StepInfo:
    """Outputs of a step, evaluated at the new state with the command held during the step.

    cable_force (N,3) [N, world NED]: force of wire i on UAV i (tau_L,i). tension (N,) [N] >= 0.
    taut (N,) bool. residual (N,) [m]: | ||p_i - p_l|| - L_i |. thrust (N,) [N] along -b3.
    commanded_force (N,3) [N, world]: f_lim after magnitude and tilt limits. saturated (N,) bool:
    some limit active; magnitude_saturated (thrust magnitude or yaw rate), tilt_limited (N,)
    bool separately.
    load_force (3,) [N, world]: tau_l, the wires' force on the load. load_acceleration (3,) [m/s^2].
    transitions: list of (t [s], uav index 0..N-1, taut_after: bool), in time order.
    max_residual [m].
    """
    cable_force: np.ndarray
    tension: np.ndarray
    taut: np.ndarray
    residual: np.ndarray
    thrust: np.ndarray
    commanded_force: np.ndarray
    saturated: np.ndarray
    magnitude_saturated: np.ndarray
    tilt_limited: np.ndarray
    load_force: np.ndarray
    load_acceleration: np.ndarray
    transitions: list = field(default_factory=list)

    @property
    def max_residual(self) -> float:
        return float(np.max(self.residual)) if self.residual.size else 0.0


# ----------------------------------------------------------------------------- helpers
def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(N,3,3) rotation matrices -> (N,4) unit quaternions (x, y, z, w), w >= 0 (vectorised)."""
    R = np.asarray(R, dtype=float)
    single = R.ndim == 2
    R = R.reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    # squared magnitudes of the four components (all >= 0 up to rounding)
    q2 = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22,
                   1 + m00 + m11 + m22], axis=1) / 4.0
    k = np.argmax(q2, axis=1)
    big = np.sqrt(np.maximum(q2[np.arange(len(k)), k], _TINY))
    # off-diagonal combinations
    s21, s12 = R[:, 2, 1] - R[:, 1, 2], R[:, 2, 1] + R[:, 1, 2]
    s02, s20 = R[:, 0, 2] - R[:, 2, 0], R[:, 0, 2] + R[:, 2, 0]
    s10, s01 = R[:, 1, 0] - R[:, 0, 1], R[:, 1, 0] + R[:, 0, 1]
    q = np.empty((len(k), 4))
    f = 0.25 / big
    cand = [
        np.stack([big, s01 * f, s20 * f, s21 * f], 1),   # x largest
        np.stack([s01 * f, big, s12 * f, s02 * f], 1),   # y largest
        np.stack([s20 * f, s12 * f, big, s10 * f], 1),   # z largest
        np.stack([s21 * f, s02 * f, s10 * f, big], 1),   # w largest
    ]
    for j in range(4):
        sel = k == j
        q[sel] = cand[j][sel]
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q[0] if single else q


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """(N,4) quaternions (x, y, z, w) -> (N,3,3) rotation matrices (normalises q)."""
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q = q.reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R[0] if single else R


def limit_forces(params: SimParams, force: np.ndarray):
    """Low-level controller steps 1-2 (module docstring): desired forces (N,3) ->
    (f_lim (N,3), b3_d (N,3) desired body z axis, magnitude_saturated (N,), tilt_limited (N,)).
    tilt_limited is also true for a non-zero force without an upward component."""
    f = np.asarray(force, dtype=float)
    up = -f[:, 2]
    with np.errstate(over='ignore'):        # absurd (finite) values: inf here means saturated
        sq = f * f
        h2 = sq[:, 0] + sq[:, 1]
        n2 = h2 + sq[:, 2]
        mag_sat = n2 > params._max_thrust2
        tilt_lim = h2 > (up * up) * params._tan_tilt2
    tilt_lim |= up <= 0.0
    if not np.count_nonzero(mag_sat | tilt_lim):        # fast path: feasible as it is
        return f.copy(), f / -np.sqrt(n2)[:, None], mag_sat, tilt_lim
    hn = np.hypot(f[:, 0], f[:, 1])                     # overflow-safe for absurd values
    norm = np.hypot(hn, f[:, 2])
    tan_t = params._tan_tilt
    tilt_lim = (hn > np.maximum(up, 0.0) * tan_t * (1.0 + 1e-12) + _TINY) | (up <= 0.0)
    if mag_sat.any():
        scale = np.where(mag_sat, params.max_thrust / np.maximum(norm, _TINY), 1.0)
        f = f * scale[:, None]
        norm, hn, up = norm * scale, hn * scale, up * scale
    up_c = np.maximum(up, 0.0)
    cap = up_c * tan_t
    scale = np.where(tilt_lim, cap / np.maximum(hn, _TINY), 1.0)
    fl = np.empty_like(f)
    fl[:, :2] = f[:, :2] * scale[:, None]
    fl[:, 2] = -up_c
    fln = np.sqrt(np.einsum('ij,ij->i', fl, fl))
    # desired thrust direction n = -b3_d
    n = np.empty_like(f)
    st, ct = np.sin(params.max_tilt), np.cos(params.max_tilt)
    has_h = hn > _TINY
    hdir = f[:, :2] / np.where(has_h, hn, 1.0)[:, None]
    n[:, :2] = np.where(has_h[:, None], hdir * st[:, None], 0.0)
    n[:, 2] = np.where(has_h, -ct, -1.0)
    ok = fln > 1e-9
    n[ok] = fl[ok] / fln[ok, None]
    return fl, -n, mag_sat, tilt_lim & (norm > 1e-9)


def _make_heading_map():
    """Q (12, 18): [vec(b b^T), b] @ Q = [vec(A), vec(B)] for ``_heading_basis``."""
    Q = np.zeros((12, 18))
    Q[11, 0], Q[9, 2] = 1.0, -1.0                          # A row 0 = (bz, 0, -bx)
    Q[1, 3], Q[0, 4], Q[8, 4], Q[5, 5] = -1.0, 1.0, 1.0, -1.0   # A row 1 = b3 x row 0
    Q[11, 10], Q[10, 11] = 1.0, -1.0                       # B row 0 = (0, bz, -by)
    Q[4, 12], Q[8, 12], Q[1, 13], Q[2, 14] = -1.0, -1.0, 1.0, 1.0   # B row 1 = b3 x row 0
    return Q


_HEADING_MAP = _make_heading_map()


def _heading_basis(b3d):
    """(A, B) (..., 3, 3) with R_d^T = nu (cos psi A + sin psi B) + [0; 0; b3_d] (rows), for unit
    b3_d (..., 3): b1_d = nu (bz h - (h.b3) e3) with h = [cos psi, sin psi, 0],
    b2_d = b3_d x b1_d, nu = 1 / sqrt(bz^2 + (h.b3)^2). (Quadratic in b3_d: one matmul.)"""
    shape = b3d.shape[:-1]
    b = b3d.reshape(-1, 3)
    feats = np.concatenate([(b[:, :, None] * b[:, None, :]).reshape(-1, 9), b], axis=1)
    AB = feats @ _HEADING_MAP
    return AB[:, :9].reshape(shape + (3, 3)), AB[:, 9:].reshape(shape + (3, 3))


def _desired_rows(b3d, yaw):
    """R_d^T (..., N, 3, 3) (rows b1_d, b2_d, b3_d) from b3_d (..., N, 3) and yaw (..., N)."""
    b3d, yaw = np.broadcast_arrays(np.asarray(b3d, dtype=float), np.asarray(yaw, dtype=float)[..., None])
    yaw = yaw[..., 0]
    c, s = np.cos(yaw), np.sin(yaw)
    A, B = _heading_basis(b3d)
    nu = 1.0 / np.sqrt(b3d[..., 2] ** 2 + (c * b3d[..., 0] + s * b3d[..., 1]) ** 2)
    rows = (nu * c)[..., None, None] * A + (nu * s)[..., None, None] * B
    rows[..., 2, :] = b3d
    return rows


def desired_attitude(b3d: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Desired rotation R_d (..., N, 3, 3) with body z axis b3_d (..., N, 3) and ZYX (Euler) yaw
    ``yaw`` (..., N): b1_d is the unit vector orthogonal to b3_d in the vertical plane of the
    heading [cos yaw, sin yaw, 0], so that yaw_from_rotation(R_d) == yaw exactly. (Lee et al. project the
    heading onto the plane orthogonal to b3_d instead; that yaw differs at second order in the tilt.)"""
    return np.swapaxes(_desired_rows(b3d, yaw), -1, -2)


def tensions_at_rest(params: SimParams, uav_positions, load_position, max_imbalance=1e-9,
                    return_residual=False):
    """Wire tensions [N] holding the load at rest (min-norm least squares for N != 3).

    Raises ValueError if a wire would have to push, or if the force balance on the load cannot
    be met within ``max_imbalance`` [fraction of m_l g] (e.g. two wires not in a vertical plane).
    ``return_residual``: also return the unbalanced force [N] on the load."""
    p = np.asarray(uav_positions, dtype=float).reshape(params.n_uav, 3)
    pl = np.asarray(load_position, dtype=float).reshape(3)
    L = p - pl
    d = np.linalg.norm(L, axis=1)
    if np.any(d < 1e-6):
        raise ValueError('tensions_at_rest: a UAV sits on the load')
    U = (L / d[:, None]).T                       # (3, N) unit vectors load -> UAV
    weight = params.load_mass * params.gravity
    target = -weight * E3
    T, *_ = np.linalg.lstsq(U, target, rcond=None)
    res = float(np.linalg.norm(U @ T - target))
    if res > max(max_imbalance, 1e-12) * weight:
        raise ValueError(f'tensions_at_rest: the wires cannot hold the load at rest in this '
                         f'formation (force balance residual {res:.3g} N)')
    if np.any(T < -1e-9):
        bad = [int(i) + 1 for i in np.nonzero(T < -1e-9)[0]]
        raise ValueError(f'tensions_at_rest: wire(s) of UAV {bad} would have to push to hold '
                         f'the load at rest (tensions {np.round(T, 4).tolist()} N)')
    T = np.maximum(T, 0.0)
    return (T, res) if return_residual else T


def make_state(params: SimParams, uav_positions, load_position, *, uav_velocities=None,
               load_velocity=None, rotations=None, body_rates=None, yaw_sp=None, t=0.0,
               tol=1e-3, allow_slack=False) -> SimState:
    """Assemble a state. Wire i is taut if | ||p_i - p_l|| - L_i | <= tol. A wire longer than
    L_i + tol is always an error; a shorter one is an error unless ``allow_slack`` (then slack).
    rotations default to level with yaw_sp (default 0)."""
    n = params.n_uav
    p = _per_uav('uav_positions', uav_positions, n, (3,))
    pl = np.array(load_position, dtype=float).reshape(-1)
    if pl.shape != (3,) or not np.all(np.isfinite(pl)):
        raise ValueError(f'load_position: expected 3 finite numbers, got {pl.tolist()}')
    v = np.zeros((n, 3)) if uav_velocities is None else _per_uav('uav_velocities', uav_velocities, n, (3,))
    vl = np.zeros(3) if load_velocity is None else np.array(load_velocity, dtype=float).reshape(3)
    w = np.zeros((n, 3)) if body_rates is None else _per_uav('body_rates', body_rates, n, (3,))
    yaw = np.zeros(n) if yaw_sp is None else _per_uav('yaw_sp', yaw_sp, n)
    if rotations is None:
        R = desired_attitude(np.broadcast_to(E3, (n, 3)), yaw)
    else:
        R = np.array(rotations, dtype=float).reshape(n, 3, 3)
        err = np.max(np.abs(np.einsum('nji,njk->nik', R, R) - np.eye(3)))
        if err > 1e-6 or np.any(np.linalg.det(R) < 0):
            raise ValueError(f'rotations: not rotation matrices (orthogonality error {err:.3g})')
    d = np.linalg.norm(p - pl, axis=1)
    err = d - params.wire_length
    if np.any(err > tol):
        i = int(np.argmax(err))
        raise ValueError(f'initial state: wire of UAV {i + 1} is stretched by {err[i]:.6g} m '
                         f'(distance {d[i]:.6g} m, length {params.wire_length[i]:.6g} m, tolerance {tol} m)')
    if not allow_slack and np.any(err < -tol):
        i = int(np.argmin(err))
        raise ValueError(f'initial state: wire of UAV {i + 1} violates its constraint by {-err[i]:.6g} m '
                         f'(distance {d[i]:.6g} m, length {params.wire_length[i]:.6g} m, tolerance {tol} m)')
    x = np.concatenate([p.ravel(), pl, v.ravel(), vl, R.ravel(), w.ravel()])
    return SimState(x=x, yaw_sp=yaw.copy(), taut=np.abs(err) <= tol, t=float(t))


def hover_state(params: SimParams, uav_positions, load_position, yaw=0.0, max_imbalance=1e-9):
    """State at rest with the load hanging under static thrust, and the hover commands.

    Returns (state, hover_forces (N,3) [N, world]): f_i = -m_i g e3 + T_i u_i with the static
    tensions T_i and u_i the unit vector load -> UAV i; each UAV's thrust axis is aligned with f_i
    (so the thrust reproduces f_i exactly) and its yaw is ``yaw``. Raises ValueError if the
    formation cannot hold the load (within ``max_imbalance`` of m_l g, see tensions_at_rest; the
    least-squares tensions are used, so the load may start with a small acceleration), or if
    hovering exceeds max_thrust or max_tilt."""
    n = params.n_uav
    p = _per_uav('uav_positions', uav_positions, n, (3,))
    pl = np.asarray(load_position, dtype=float).reshape(3)
    yaw = _per_uav('yaw', yaw, n)
    T = tensions_at_rest(params, p, pl, max_imbalance=max_imbalance)
    L = p - pl
    u = L / np.linalg.norm(L, axis=1, keepdims=True)
    f = -params.mass[:, None] * params.gravity * E3 + T[:, None] * u
    fl, b3d, mag, tilt = limit_forces(params, f)
    if np.any(mag | tilt):
        i = int(np.nonzero(mag | tilt)[0][0])
        raise ValueError(f'initial state: UAV {i + 1} cannot hover here: hover force '
                         f'{np.round(f[i], 4).tolist()} N exceeds max_thrust or max_tilt')
    R = desired_attitude(b3d, yaw)
    state = make_state(params, p, pl, rotations=R, yaw_sp=yaw)
    return state, f


# ----------------------------------------------------------------------------- dynamics
class _StateViews:
    """A flat state vector with precomputed views (see the layout in the module docstring)."""
    __slots__ = ('a', 'p', 'v', 'R', 'w', 'pl', 'vl', 'b3', 'wc', 'pos', 'vel', 'PVu', 'PVl', 'velu')

    def __init__(self, n, a=None):
        self.a = a = np.zeros(state_size(n)) if a is None else a
        self.pos = a[:3 * n + 3].reshape(n + 1, 3)          # [p_1 .. p_N, p_l]
        self.vel = a[3 * n + 3:6 * n + 6].reshape(n + 1, 3)  # [v_1 .. v_N, v_l]
        self.p = self.pos[:n]
        self.pl = a[3 * n:3 * n + 3]
        self.v = self.vel[:n]
        self.velu = self.vel[:n]
        self.vl = a[6 * n + 3:6 * n + 6]
        self.R = a[6 * n + 6:15 * n + 6].reshape(n, 3, 3)
        self.w = a[15 * n + 6:18 * n + 6].reshape(n, 3)
        self.wc = a[15 * n + 6:18 * n + 6].reshape(n, 3, 1)
        self.b3 = self.R[:, :, 2]
        PV = a[:6 * n + 6].reshape(2, n + 1, 3)
        self.PVu = PV[:, :n]                                 # [p; v] of the UAVs
        self.PVl = PV[:, n:]                                 # [p_l; v_l]


class Dynamics:
    """Integrator for one SimParams. ``step(state, commands, dt=None) -> (new_state, info)``.

    Not thread-safe (it keeps work buffers); use one instance per thread."""

    def __init__(self, params: SimParams):
        self.params = P = params
        self.n = n = P.n_uav
        self._m = P.mass
        self._m_col = P.mass[:, None]
        self._inv_m_col = 1.0 / P.mass[:, None]
        kR = (P.att_natural_frequency ** 2)
        self._kWc = (2.0 * P.att_damping_ratio * P.att_natural_frequency)[:, None, None]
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
        vee = np.zeros((3, 9))                           # e_R = vee @ vec(E) = vee(E - E^T)/2
        vee[0, 7], vee[0, 5] = 0.5, -0.5
        vee[1, 2], vee[1, 6] = 0.5, -0.5
        vee[2, 3], vee[2, 1] = 0.5, -0.5
        self._mkR_vee = -kR[:, None, None] * vee        # (N,3,9)
        gs = np.zeros((3, 9))                            # vec(S(w)) = w @ gs
        gs[2, 1], gs[1, 2], gs[2, 3], gs[0, 5], gs[1, 6], gs[0, 7] = -1, 1, 1, -1, -1, 1
        self._gs = gs
        zsel = np.zeros((3, 9))                          # (E^T e3)_i = vec(E)[6 + i]
        zsel[0, 6], zsel[1, 7], zsel[2, 8] = 1.0, 1.0, 1.0
        self._zsel = zsel
        # p, v, R, w, p_l, v_l
        self._sl = [slice(0, 3 * n), slice(3 * n + 3, 6 * n + 3), slice(6 * n + 6, 15 * n + 6),
                    slice(15 * n + 6, 18 * n + 6), slice(3 * n, 3 * n + 3), slice(6 * n + 3, 6 * n + 6)]
        # wire forces on all bodies: [mu_i L_i; -sum mu_i L_i] = gsum @ (mu L)
        self._gsum = np.vstack([np.eye(n), -np.ones((1, n))])
        self._inv_mall = np.concatenate([1.0 / P.mass, [1.0 / P.load_mass]])[:, None]
        self._JJ = P.inertia[:, None, :] / P.inertia[:, :, None]      # J_j / J_i
        self._kWI = self._kWc * np.eye(3)
        self._kW = 2.0 * P.att_damping_ratio * P.att_natural_frequency
        self._ones31 = np.ones((3, 1))
        self._z31 = np.zeros((3, 1))                     # work buffer of _woodbury (3 x 3 solve)
        self._X0 = _StateViews(n)
        self._XS = _StateViews(n)
        self._K = [_StateViews(n) for _ in range(4)]
        self._XE = _StateViews(n)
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
        # attitude: PD on SO(3); J w' = -w x J w + tau_M, tau_M = J (-kR e_R - kW e_w)
        n = self.n
        R = X.R
        E = np.matmul(RdT, R)                            # R_d^T R
        tq = np.matmul(Mt, E.reshape(n, 9, 1))           # (N,3,1)
        S3 = (X.w @ self._gs).reshape(n, 3, 3)           # S(w)
        np.matmul(R, S3, out=K.R)                        # R' = R S(w)
        Gw = S3 * self._JJ                               # J^-1 S(w) J: w x Jw / J = Gw w
        Gw += self._kWI
        np.subtract(tq, np.matmul(Gw, X.wc), out=K.wc)
        return mu

    def _stage_targets(self, b3d, yaw0, r, h):
        """R_d^T (3,N,3,3) and the attitude-error matrices Mt (3,N,3,9) at the three RK4 stage
        times (t, t+h/2, t+h). Within the step b3_d is fixed and the yaw setpoint moves at r, so
        R_d turns about its own z axis: w_d = [0, 0, r bz nu^2] (body)."""
        yaws = np.multiply.outer((0.0, 0.5 * h, h), r)
        yaws += yaw0                                            # (3,N)
        c, s = np.cos(yaws), np.sin(yaws)
        A, B = _heading_basis(b3d)
        bz = b3d[:, 2]
        hb = c * b3d[:, 0]
        hb += s * b3d[:, 1]
        hb *= hb
        hb += bz * bz
        nu2 = 1.0 / hb
        nu = np.sqrt(nu2)
        c *= nu
        s *= nu
        RdT = c[:, :, None, None] * A
        RdT += s[:, :, None, None] * B
        RdT[:, :, 2, :] = b3d
        nu2 *= self._kW * r * bz                               # kW w_d,z
        Mt = nu2[:, :, None, None] * self._zsel
        Mt += self._mkR_vee
        return RdT, Mt

    def _rk4(self, x, act, fl, b3d, yaw0, r, h):
        """One RK4 step of length h from flat x with a fixed constraint set.
        Returns (x_new (new array), mu (N,1) at x: the wire multipliers of the first stage)."""
        RdT, Mt = self._stage_targets(b3d, yaw0, r, h)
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
        R = xn[self._sl[2]].reshape(self.n, 3, 3)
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
        n = self.n
        L = x[self._sl[0]].reshape(n, 3) - x[self._sl[4]]
        return np.sqrt(np.einsum('ij,ij->i', L, L))

    def _rel_speed(self, x):
        """d/dt ||L_i|| (N,)."""
        n = self.n
        L = x[self._sl[0]].reshape(n, 3) - x[self._sl[4]]
        Ld = x[self._sl[1]].reshape(n, 3) - x[self._sl[5]]
        return np.einsum('ij,ij->i', L, Ld) / np.maximum(np.sqrt(np.einsum('ij,ij->i', L, L)), _TINY)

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

    def _retighten(self, x, act):
        """Re-tightening: first the positions are projected onto the constraints of ``act``
        (mass-weighted Gauss-Newton; the centre of mass does not move), then an inelastic
        impulse along the wires makes L_i . (v_i - v_l) = 0 on every wire of the returned
        constraint set; the impulses on the UAVs and on the load cancel, so the total momentum
        is unchanged. A wire whose impulse would push is released (active-set loop,
        most-pushing first). Modifies x in place; returns the constraint set."""
        n = self.n
        sp, sv, _, _, spl, svl = self._sl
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
            frac = np.clip((Lw[idx] - d0[idx]) / np.maximum(d1[idx] - d0[idx], _TINY), 0.0, 1.0)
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
                s = min(1.0, s_lo + (s_hi - s_lo) * (-g_lo) / max(g_hi - g_lo, _TINY))
            newly = slack & (self._distances(xs) >= Lw - RETAUT_TOL)
            newly[j] = True
            ts = t + s * remaining
            after = self._retighten(xs, act | newly)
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
            after = self._retighten(x1, act | over)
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

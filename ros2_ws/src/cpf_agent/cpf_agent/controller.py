"""Backstepping path-following controller of one UAV (paper Sec. IV, eqs. 19-45, with the ERRATA).

Pure numpy, no rclpy. Everything is in the WORLD frame (NED, z down, gravity +m g e3): the plant
the controller is designed for is eqs. (16)-(18) with the world velocity v,

    p_dot = v,    psi_dot = r,    M v_dot = tau + tau_L - D v + m g e3,

with M = m I and D = diag(drag). The paper's yaw-rotated body frame R(psi) drops out (R = I), so
the split of alpha_dot is the world-frame one of ERRATA (37)-(38). With ' = d/dgamma:

    z1     = p - p_d(gamma)                       z_psi = wrap(psi - psi_d(gamma))
    eta    = gamma_dot - v_L(gamma)
    alpha  = -Kp z1 + p_d' v_L                    z2    = v - alpha
    r      = -k_psi z_psi + psi_d' v_L                                        (31)
    alpha_dot     = alpha_hat_dot + h2 eta                                    (36)
    alpha_hat_dot = -Kp z2 + Kp^2 z1 + (p_d'' v_L + p_d' v_L') v_L            (37) errata
    h2            = Kp p_d' + p_d'' v_L + p_d' v_L'                           (38) errata
    h1  = -z1^T p_d' - z_psi psi_d'                                           (33)
    h3  = h1 - z2^T M h2                                                      (41)
    tau = -tau_L - z1 + D alpha - m g e3 + M alpha_hat_dot - Kd z2            (39)
          with tau_L the designed cable force of the slot instead of the measured one when the
          reference carries it (tension sharing, see TENSION_YIELD and docs/tension_sharing.md)
    gamma_ddot = -k_eta eta - h3 + v_L' gamma_dot + v_tilde                   (44) errata: -h3
    V3  = 1/2 |z1|^2 + 1/2 z_psi^2 + 1/2 z2^T M z2 + 1/2 eta^2                (42)
    V3_dot = -z1^T Kp z1 - k_psi z_psi^2 - z2^T (Kd + D) z2 - k_eta eta^2 + eta v_tilde   (45)

Derivation check (world frame): z1_dot = v - p_d' gamma_dot = z2 - Kp z1 - p_d' eta, so
V1_dot = -z1'Kp z1 - k_psi z_psi^2 + z1'z2 + h1 eta; then with (39)
M z2_dot = -z1 - (Kd + D) z2 - M h2 eta, giving V2_dot = ... - z2'(Kd + D) z2 + h3 eta; finally
eta_dot = gamma_ddot - v_L' gamma_dot and (44) give (45). The unit tests check this numerically.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

E3 = np.array([0.0, 0.0, 1.0])


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Gains:
    """Controller and coordination gains, from the scenario's ``gains:`` section (no defaults here:
    the paper's Sec. VIII values are paper.yaml's, ``Gains.from_scenario(load_scenario(None))``).

    kp: K_p = kp I [1/s]; kd: K_d = kd I [N s/m]; k_psi [1/s]; k_eta [1/s];
    k1, k2: coordination gains K1 = k1 I, K2 = k2 I of eq. (50) (>= 0, as the scenario allows:
    0 turns that term of the coordination off; the others > 0).
    """

    kp: float
    kd: float
    k_psi: float
    k_eta: float
    k1: float
    k2: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'gain {f.name} must be a number, got {value!r}')
            if f.name in ('k1', 'k2'):
                if not math.isfinite(value) or value < 0.0:
                    raise ValueError(f'gain {f.name} must be finite and >= 0, got {value!r}')
            elif not math.isfinite(value) or value <= 0.0:
                raise ValueError(f'gain {f.name} must be finite and > 0, got {value!r}')

    @classmethod
    def from_mapping(cls, mapping: Any) -> 'Gains':
        """Build from an object or dict with attributes/keys kp, kd, k_psi, k_eta, k1, k2."""
        values = {}
        for f in fields(cls):
            if isinstance(mapping, dict):
                values[f.name] = float(mapping[f.name])
            else:
                values[f.name] = float(getattr(mapping, f.name))
        return cls(**values)

    @classmethod
    def from_scenario(cls, scn: Any) -> 'Gains':
        """The gains of a cpf_core Scenario or MissionSpec (its ``gains`` mapping)."""
        return cls.from_mapping(scn.gains)


@dataclass(frozen=True)
class ControlOutput:
    """Result of one controller evaluation.

    force: desired control force tau [N, world] (3,); yaw_rate: r [rad/s];
    gamma_ddot: second derivative of the path parameter [m/s^2], eq. (44) with -h3;
    z1 (3,) [m], z_psi [rad], z2 (3,) [m/s], eta [m/s], h3, V3: backstepping errors and Lyapunov value.
    alpha (3,) [m/s], alpha_hat_dot (3,) [m/s^2], h2 (3,) [m/s^2 per m/s]: intermediate terms, so that
    alpha_dot = alpha_hat_dot + h2 * eta. With a shift (PathFollower.compute's ``shift``) every field
    but ``force`` is the unshifted law's, on p_d: the force tracks p_d + s, as if s were held (no
    feed-forward of its rate), and V3, v3_dot are not the Lyapunov function of that force.
    """

    force: np.ndarray
    yaw_rate: float
    gamma_ddot: float
    z1: np.ndarray
    z_psi: float
    z2: np.ndarray
    eta: float
    h3: float
    V3: float
    alpha: np.ndarray
    alpha_hat_dot: np.ndarray
    h2: np.ndarray
    v_tilde: float

    def v3_dot(self, gains: Gains, drag: np.ndarray) -> float:
        """The closed-loop V3_dot of eq. (45) (ERRATA), evaluated at this point."""
        d = np.asarray(drag, dtype=float)
        return float(-gains.kp * self.z1 @ self.z1 - gains.k_psi * self.z_psi ** 2
                     - self.z2 @ ((gains.kd + d) * self.z2) - gains.k_eta * self.eta ** 2
                     + self.eta * self.v_tilde)


def _vec3(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f'{name} must have 3 components, got shape {np.shape(value)}')
    return arr


def xyz(value: Any) -> tuple[float, float, float]:
    """A 3-vector (array of shape (3,), list or tuple of 3 numbers) as 3 Python floats.

    The per-step code works on floats: numpy's per-call overhead dominates for 3-vectors."""
    if type(value) is np.ndarray and value.shape == (3,):
        x, y, z = value.tolist()
        return float(x), float(y), float(z)
    if isinstance(value, (list, tuple)) and len(value) == 3:
        x, y, z = value
        return float(x), float(y), float(z)
    x, y, z = np.asarray(value, dtype=float).reshape(3).tolist()
    return x, y, z


# Tension sharing (docs/tension_sharing.md): the controller cancels the designed cable force of its
# slot, tau_L,d = -T_i u_i, plus TENSION_YIELD times the measured excess tension along its wire:
#     tau_c = tau_L,d - TENSION_YIELD (T_meas - T_i) u_i      (dimensionless gain)
# 0: pure feed-forward; > 0: the UAV yields more along its wire to an excess tension; < 0 (the tilt
# law's load_control.tension_yield, docs/load_control.md "Stiff or yielding"): it holds against it,
# -1 cancelling the measured force along u_i. PathFollower.tension_yield is the value in use.
TENSION_YIELD = 0.5


class PathFollower:
    """World-frame backstepping path follower of one UAV with mass m and diagonal drag D.

    `compute` is a pure function of its arguments; the object only holds the model and gains.
    """

    def __init__(self, mass: float, drag: Any, gains: Gains, gravity: float):
        """mass [kg], drag: the diagonal of D [N s/m], gains, gravity [m/s^2]: the mission's (the
        agent's model, cpf_agent.agent_mission); none has a default."""
        if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not math.isfinite(mass) \
                or mass <= 0.0:
            raise ValueError(f'mass must be finite and > 0 kg, got {mass!r}')
        d = _vec3('drag', drag)
        if not np.all(np.isfinite(d)) or np.any(d < 0.0):
            raise ValueError(f'drag must be finite and >= 0 N s/m, got {d.tolist()}')
        if not math.isfinite(gravity) or gravity < 0.0:
            raise ValueError(f'gravity must be finite and >= 0 m/s^2, got {gravity!r}')
        self.mass = float(mass)
        self.drag = d
        self.gains = gains
        if not isinstance(self.gains, Gains):
            raise ValueError(f'gains must be a Gains instance, got {type(self.gains).__name__}')
        self.gravity = float(gravity)
        self._drag = tuple(d.tolist())         # per-step constants, as floats
        self._mg = self.mass * self.gravity
        # [kg] the load's mass for the designed cable force (docs/tension_sharing.md); None:
        # identified from the first taut measurement by observe_load()
        self.load_mass: float | None = None
        self.tension_yield = TENSION_YIELD

    def observe_load(self, tau_L: Any, model: Any) -> None:
        """Learn the load's mass [kg] once, for the designed cable force (docs/tension_sharing.md).

        ``model`` is the agent's reference function (agent_mission.agent_reference) with the
        attributes ``load_mass`` (from the mission, or None) and ``start_tension_per_kg`` (the
        slot's tension per kg of load with the load at rest in the start pose). Without a mission
        value, m_l = |tau_L| / start_tension_per_kg from the first measurement of a taut wire: a run
        starts with the load at rest in the formation's first pose (cpf_sim.initial). No-op once
        known, or when the model has neither."""
        if self.load_mass is not None:
            return
        m = getattr(model, 'load_mass', None)
        if m is not None:
            self.load_mass = float(m)
            return
        s = getattr(model, 'start_tension_per_kg', None)
        if s is None or not s > 0.0:
            return
        tx, ty, tz = xyz(tau_L)
        t = math.sqrt(tx * tx + ty * ty + tz * tz)
        if t > 0.0 and math.isfinite(t):
            self.load_mass = t / float(s)

    def compute(self, p: Any, v: Any, psi: float, tau_L: Any, gamma: float, gamma_dot: float,
                ref: Any, v_tilde: float = 0.0, shift: Any = None) -> ControlOutput:
        """Evaluate the control law.

        p, v: UAV position [m] and velocity [m/s], world (NED); psi: yaw [rad];
        tau_L: measured cable force on the UAV [N, world]; gamma, gamma_dot: the agent's path
        parameter state; ref: FormationRef at gamma (fields p, dp, ddp, psi, dpsi, v, dv);
        v_tilde: coordination input of eq. (50) [m/s^2]; shift: None, or a move s [m, world] of the
        reference that the force tracks, p_d + s, while gamma's h1 and h3 and every reported error stay
        on p_d (the tilt law's shift, cpf_agent.load_law.TiltLaw.shift).
        """
        g = self.gains
        m = self.mass
        kp = g.kp
        px, py, pz = xyz(p)
        vx, vy, vz = xyz(v)
        tx, ty, tz = xyz(tau_L)
        s_d = getattr(ref, 'tension_per_kg', None)
        if s_d is not None and self.load_mass is not None:
            # the designed cable force of the slot instead of the measured one (tension sharing)
            ux, uy, uz = ref.wire_dir
            t_d = self.load_mass * s_d
            ky = self.tension_yield
            if getattr(ref, 'capped', False):
                # setting the load down (cpf_core.phases): never more than the wire carries, so that
                # a wire that goes slack as the load touches the ground does not fling the UAV out
                t_m = -(tx * ux + ty * uy + tz * uz)
                t_d = min(t_d, max(t_m, 0.0))
            elif ky:
                t_m = -(tx * ux + ty * uy + tz * uz)            # measured tension along u_i
                t_d -= ky * (t_m - t_d)
            tx, ty, tz = -t_d * ux, -t_d * uy, -t_d * uz
        pdx, pdy, pdz = xyz(ref.p)
        dpx, dpy, dpz = xyz(ref.dp)
        ddx, ddy, ddz = xyz(ref.ddp)
        vl = float(ref.v)
        dvl = float(ref.dv)
        dpsi = float(ref.dpsi)
        gamma_dot = float(gamma_dot)
        v_tilde = float(v_tilde)
        # The formulas of the module docstring, one component at a time (Python floats: numpy's
        # per-call cost dominates for 3-vectors), in numpy's order of operations; the dot
        # products are summed x + y + z (numpy's BLAS dot may round the last bit differently).
        z1x, z1y, z1z = px - pdx, py - pdy, pz - pdz
        z_psi = wrap_angle(float(psi) - float(ref.psi))
        eta = gamma_dot - vl
        ax, ay, az = -kp * z1x + dpx * vl, -kp * z1y + dpy * vl, -kp * z1z + dpz * vl     # alpha
        z2x, z2y, z2z = vx - ax, vy - ay, vz - az
        yaw_rate = -g.k_psi * z_psi + dpsi * vl                                       # (31)
        cx, cy, cz = ddx * vl + dpx * dvl, ddy * vl + dpy * dvl, ddz * vl + dpz * dvl  # (p_d' v_L)'
        kp2 = kp * kp
        hx = -kp * z2x + kp2 * z1x + cx * vl                                          # alpha_hat_dot (37)
        hy = -kp * z2y + kp2 * z1y + cy * vl
        hz = -kp * z2z + kp2 * z1z + cz * vl
        h2x, h2y, h2z = kp * dpx + cx, kp * dpy + cy, kp * dpz + cz                     # h2 (38)
        h1 = -(z1x * dpx + z1y * dpy + z1z * dpz) - z_psi * dpsi                      # (33)
        h3 = h1 - m * (z2x * h2x + z2y * h2y + z2z * h2z)                             # (41)
        dx, dy, dz = self._drag
        kd = g.kd
        fz1, fa, fz2, fh = (z1x, z1y, z1z), (ax, ay, az), (z2x, z2y, z2z), (hx, hy, hz)
        if shift is not None:                      # the force tracks p_d + s: (39) on its z1, alpha, z2, alpha_hat_dot
            sx, sy, sz = shift
            fz1 = (z1x - sx, z1y - sy, z1z - sz)
            fa = tuple(-kp * e + d * vl for e, d in zip(fz1, (dpx, dpy, dpz)))
            fz2 = (vx - fa[0], vy - fa[1], vz - fa[2])
            fh = tuple(-kp * e2 + kp2 * e1 + c * vl for e2, e1, c in zip(fz2, fz1, (cx, cy, cz)))
        force = np.array((-tx - fz1[0] + dx * fa[0] + m * fh[0] - kd * fz2[0],        # (39); e3 = z
                          -ty - fz1[1] + dy * fa[1] + m * fh[1] - kd * fz2[1],
                          -tz - fz1[2] + dz * fa[2] - self._mg + m * fh[2] - kd * fz2[2]))
        gamma_ddot = -g.k_eta * eta - h3 + dvl * gamma_dot + v_tilde                 # (44)
        V3 = (0.5 * (z1x * z1x + z1y * z1y + z1z * z1z) + 0.5 * z_psi * z_psi         # (42)
              + 0.5 * m * (z2x * z2x + z2y * z2y + z2z * z2z) + 0.5 * eta * eta)
        return ControlOutput(force=force, yaw_rate=yaw_rate, gamma_ddot=gamma_ddot,
                             z1=np.array((z1x, z1y, z1z)), z_psi=z_psi, z2=np.array((z2x, z2y, z2z)),
                             eta=eta, h3=h3, V3=V3, alpha=np.array((ax, ay, az)),
                             alpha_hat_dot=np.array((hx, hy, hz)), h2=np.array((h2x, h2y, h2z)),
                             v_tilde=v_tilde)

"""Formation paths p_d,i(gamma) of the paper's Sec. VI, eqs. (51)-(56) (pure module, no rclpy).

UAV i flies at a fixed offset rho_i^l = Rz(l_i) Ry(mu_i) [L_i, 0, 0] (51) in the load frame {l},
which follows the load path p_L(gamma) and is oriented by R_l^n = Rz(psi_L) Rx(phi_L) Ry(theta_L)
(52); the UAV's path is p_d,i = p_L + R_l^n rho_i^l (56), and its desired yaw is the path's
tangent angle psi_d = atan2(p_L,y', p_L,x') (53).

The tilt (see ``../shared/ERRATA.md``): R_l^n must turn the frame's z axis onto the load's
effective gravity w = g e3 - a_load, where a_load = p_L'' v_L^2 + p_L' v_L v_L' is the load's
acceleration while it follows p_L at speed v_L(gamma). Then, for a symmetric formation, every wire
carries the same tension, which is the purpose of Sec. VI. Written in the path-tangent frame
Rz(psi_L) (x along the track, y to the right), w = [wx, wy, wz] and

    phi_L   = atan2(-wy, wz)                    = +atan(kappa v_L^2 / g)   on a horizontal path
    theta_L = atan2(wx, sqrt(wy^2 + wz^2))      = -atan(v_L v_L' / sqrt(g^2 + (kappa v_L^2)^2))

The second is the exact form of the errata's theta_L = -atan(v_L v_L' / g) (the errata's form
leaves 0.7 % of tension spread while accelerating on the paper's circle; this one leaves none),
and both reduce to the paper's (54)-(55) with (55)'s missing v_L restored. With ``tilt=False``
phi_L = theta_L = 0 (a level, yaw-following frame).

Derivatives with respect to gamma are exact (chain rule through atan2, with p_L up to its fourth
derivative and v_L up to its third); ``eval`` costs a few tens of microseconds.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .paths import Path, make_path
from .profile import SpeedProfile

__all__ = ['FormationRef', 'FormationPath', 'LoadFrame', 'formation_paths', 'formation_offset',
           'static_tensions', 'tension_spread']


class FormationRef(NamedTuple):
    p: np.ndarray        # p_d,i(gamma) [m, ned]
    dp: np.ndarray       # p_d,i'(gamma)
    ddp: np.ndarray      # p_d,i''(gamma)
    psi: float           # psi_d(gamma) [rad], in (-pi, pi]
    dpsi: float          # psi_d'(gamma) [rad/m]
    v: float             # v_L(gamma) [m/s]
    dv: float            # v_L'(gamma) [1/s]
    ddpsi: float = 0.0   # psi_d''(gamma)
    ddv: float = 0.0     # v_L''(gamma)


def formation_offset(mu: float, l: float, wire_length: float) -> np.ndarray:
    """rho_i^l = Rz(l) Ry(mu) [L, 0, 0] = L [cos mu cos l, cos mu sin l, -sin mu] (51)."""
    cm = math.cos(mu)
    return wire_length * np.array([cm * math.cos(l), cm * math.sin(l), -math.sin(mu)])


def _atan2_jet(Y, Y1, Y2, X, X1, X2):
    """atan2(Y, X) and its first two derivatives."""
    D = X * X + Y * Y
    N = X * Y1 - Y * X1
    d1 = N / D
    N1 = X * Y2 - Y * X2
    D1 = 2.0 * (X * X1 + Y * Y1)
    d2 = (N1 * D - N * D1) / (D * D)
    return math.atan2(Y, X), d1, d2


class LoadFrame:
    """The load path, speed profile and tilted load frame shared by all UAVs of a formation.

    ``state(gamma)`` caches the last gamma it was asked for, so N formation paths evaluated at
    the same gamma compute the frame once.
    """

    def __init__(self, path, profile, gravity: float = 9.81, tilt: bool = True):
        self.path: Path = make_path(path) if not isinstance(path, Path) else path
        self.profile: SpeedProfile = profile if isinstance(profile, SpeedProfile) else SpeedProfile(profile)
        g = float(gravity)
        if not (math.isfinite(g) and g > 0):
            raise ValueError(f'gravity must be a finite number > 0, got {gravity!r}')
        self.gravity = g
        self.tilt = bool(tilt)
        self._last_gamma = None
        self._last = None

    def state(self, gamma: float):
        gamma = float(gamma)
        if gamma == self._last_gamma:
            return self._last
        P = self.path.jet_list(gamma)
        v, v1, v2, v3 = self.profile.eval3(gamma)
        p1, p2, p3, p4 = P[1], P[2], P[3], P[4]
        # psi_L = atan2(p'_y, p'_x) and its derivatives (53)
        if p1[0] * p1[0] + p1[1] * p1[1] < 1e-12:
            raise ValueError(f'the load path is vertical at gamma = {gamma:g}: its heading is undefined')
        psi, psi1, psi2 = _atan2_jet(p1[1], p2[1], p3[1], p1[0], p2[0], p3[0])
        if self.tilt:
            g = self.gravity
            # load acceleration a = p'' v^2 + p' v v' and its gamma-derivatives
            vv, vv1 = v * v, v * v1
            k1 = v1 * v1 + v * v2
            k2 = 3.0 * v1 * v2 + v * v3
            a0 = [p2[i] * vv + p1[i] * vv1 for i in range(3)]
            a1 = [p3[i] * vv + 3.0 * p2[i] * vv1 + p1[i] * k1 for i in range(3)]
            a2 = [p4[i] * vv + 5.0 * p3[i] * vv1 + 4.0 * p2[i] * k1 + p1[i] * k2 for i in range(3)]
            # w = g e3 - a in the tangent frame Rz(psi)
            c, s = math.cos(psi), math.sin(psi)
            WX, WY, WZ = -a0[0], -a0[1], g - a0[2]
            wx = c * WX + s * WY
            wy = -s * WX + c * WY
            wz = WZ
            u1x = -(c * a1[0] + s * a1[1])
            u1y = -(-s * a1[0] + c * a1[1])
            u2x = -(c * a2[0] + s * a2[1])
            u2y = -(-s * a2[0] + c * a2[1])
            wx1 = u1x + psi1 * wy
            wy1 = u1y - psi1 * wx
            wx2 = u2x + psi1 * u1y + psi2 * wy + psi1 * wy1
            wy2 = u2y - psi1 * u1x - psi2 * wx - psi1 * wx1
            wz1 = -a1[2]
            wz2 = -a2[2]
            if wz <= 0.0:
                raise ValueError(f'at gamma = {gamma:g} the load would need a downward acceleration '
                                 f'beyond g: the wires cannot carry it')
            phi, phi1, phi2 = _atan2_jet(-wy, -wy1, -wy2, wz, wz1, wz2)
            h = math.sqrt(wy * wy + wz * wz)
            h1 = (wy * wy1 + wz * wz1) / h
            h2 = (wy1 * wy1 + wy * wy2 + wz1 * wz1 + wz * wz2 - h1 * h1) / h
            th, th1, th2 = _atan2_jet(wx, wx1, wx2, h, h1, h2)
        else:
            phi = phi1 = phi2 = th = th1 = th2 = 0.0
        st = (P, (v, v1, v2, v3), (psi, psi1, psi2), (phi, phi1, phi2), (th, th1, th2))
        self._last_gamma, self._last = gamma, st
        return st

    def matrix(self, gamma: float) -> np.ndarray:
        """R_l^n(gamma) = Rz(psi_L) Rx(phi_L) Ry(theta_L) (52)."""
        _, _, (psi, _, _), (phi, _, _), (th, _, _) = self.state(gamma)
        cz, sz = math.cos(psi), math.sin(psi)
        cx, sx = math.cos(phi), math.sin(phi)
        cy, sy = math.cos(th), math.sin(th)
        Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
        Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
        return Rz @ Rx @ Ry

    def angles(self, gamma: float):
        """(psi_L, phi_L, theta_L) [rad]."""
        _, _, (psi, _, _), (phi, _, _), (th, _, _) = self.state(gamma)
        return psi, phi, th

    def load_acceleration(self, gamma: float) -> np.ndarray:
        """a_load = p_L'' v_L^2 + p_L' v_L v_L' while the load follows p_L at speed v_L."""
        P, (v, v1, _, _), _, _, _ = self.state(gamma)
        return np.array([P[2][i] * v * v + P[1][i] * v * v1 for i in range(3)])


class FormationPath:
    """Path of one UAV: p_d,i(gamma) = p_L(gamma) + R_l^n(gamma) rho_i^l, eqs. (51)-(56).

    ``path`` is a Path or a path dict, ``profile`` a SpeedProfile or its phases, ``mu``/``l`` [rad],
    ``wire_length`` [m]. ``frame`` lets several UAVs share one LoadFrame (see formation_paths).
    """

    def __init__(self, path, profile, mu: float, l: float, wire_length: float,
                 gravity: float = 9.81, tilt: bool = True, frame: LoadFrame | None = None):
        self.frame = frame if frame is not None else LoadFrame(path, profile, gravity, tilt)
        self.mu, self.l, self.wire_length = float(mu), float(l), float(wire_length)
        for name, x in (('mu', self.mu), ('l', self.l), ('wire_length', self.wire_length)):
            if not math.isfinite(x):
                raise ValueError(f'{name} must be finite, got {x!r}')
        if not self.wire_length > 0:
            raise ValueError(f'wire_length must be > 0, got {self.wire_length!r}')
        self.rho = formation_offset(self.mu, self.l, self.wire_length)
        self._rho = self.rho.tolist()

    @property
    def path(self) -> Path:
        return self.frame.path

    @property
    def profile(self) -> SpeedProfile:
        return self.frame.profile

    @property
    def gravity(self) -> float:
        return self.frame.gravity

    @property
    def tilt(self) -> bool:
        return self.frame.tilt

    def eval(self, gamma: float) -> FormationRef:
        P, (v, v1, v2, _), (psi, s1, s2), (phi, f1, f2), (th, t1, t2) = self.frame.state(gamma)
        qx, qy, qz = self._rho
        # y = Rz(psi) Rx(phi) Ry(theta) rho and its gamma-derivatives, one rotation at a time:
        # (R(a) x)' = R(a) (x' + a' K x), (R(a) x)'' = R(a) (x'' + 2 a' K x' + a'' K x + a'^2 K K x)
        # --- Ry(theta), K_y u = (u_z, 0, -u_x); x = rho is constant
        cy, sy = math.cos(th), math.sin(th)
        ux, uz = t1 * qz, -t1 * qx                            # theta' K rho
        wx, wz = t2 * qz - t1 * t1 * qx, -t2 * qx - t1 * t1 * qz  # theta'' K rho + theta'^2 K K rho
        c0 = (cy * qx + sy * qz, qy, -sy * qx + cy * qz)
        c1 = (cy * ux + sy * uz, 0.0, -sy * ux + cy * uz)
        c2 = (cy * wx + sy * wz, 0.0, -sy * wx + cy * wz)
        # --- Rx(phi), K_x u = (0, -u_z, u_y), K_x K_x u = (0, -u_y, -u_z)
        cx, sx = math.cos(phi), math.sin(phi)
        y1 = c1[1] - f1 * c0[2]
        z1 = c1[2] + f1 * c0[1]
        y2 = c2[1] - 2.0 * f1 * c1[2] - f2 * c0[2] - f1 * f1 * c0[1]
        z2 = c2[2] + 2.0 * f1 * c1[1] + f2 * c0[1] - f1 * f1 * c0[2]
        b0 = (c0[0], cx * c0[1] - sx * c0[2], sx * c0[1] + cx * c0[2])
        b1 = (c1[0], cx * y1 - sx * z1, sx * y1 + cx * z1)
        b2 = (c2[0], cx * y2 - sx * z2, sx * y2 + cx * z2)
        # --- Rz(psi), K_z u = (-u_y, u_x, 0), K_z K_z u = (-u_x, -u_y, 0)
        cz, sz = math.cos(psi), math.sin(psi)
        x1 = b1[0] - s1 * b0[1]
        y1 = b1[1] + s1 * b0[0]
        x2 = b2[0] - 2.0 * s1 * b1[1] - s2 * b0[1] - s1 * s1 * b0[0]
        y2 = b2[1] + 2.0 * s1 * b1[0] + s2 * b0[0] - s1 * s1 * b0[1]
        p0, p1, p2 = P[0], P[1], P[2]
        return FormationRef(
            np.array((p0[0] + cz * b0[0] - sz * b0[1], p0[1] + sz * b0[0] + cz * b0[1], p0[2] + b0[2])),
            np.array((p1[0] + cz * x1 - sz * y1, p1[1] + sz * x1 + cz * y1, p1[2] + b1[2])),
            np.array((p2[0] + cz * x2 - sz * y2, p2[1] + sz * x2 + cz * y2, p2[2] + b2[2])),
            psi, s1, v, v1, s2, v2)

    def __call__(self, gamma: float) -> FormationRef:
        return self.eval(gamma)

    def position(self, gamma: float) -> np.ndarray:
        return self.eval(gamma).p

    def load_frame(self, gamma: float) -> np.ndarray:
        """R_l^n(gamma) (3x3)."""
        return self.frame.matrix(gamma)

    def load_position(self, gamma: float) -> np.ndarray:
        """p_L(gamma)."""
        return np.array(self.frame.path.jet_list(gamma)[0])

    def load_acceleration(self, gamma: float) -> np.ndarray:
        return self.frame.load_acceleration(gamma)


def _get(obj, name):
    if isinstance(obj, dict):
        return obj[name]
    return getattr(obj, name)


def formation_paths(scenario_or_spec, tilt: bool | None = None) -> list:
    """One FormationPath per UAV (ordered by id) from a Scenario, a MissionSpec or a dict with
    path, profile, mu, l, wire_lengths, gravity, tilt. They share one LoadFrame.
    ``tilt`` overrides the scenario's setting (for comparisons)."""
    s = scenario_or_spec
    path = _get(s, 'path')
    profile = _get(s, 'profile')
    mu = np.atleast_1d(np.asarray(_get(s, 'mu'), dtype=float))
    ll = np.atleast_1d(np.asarray(_get(s, 'l'), dtype=float))
    L = np.atleast_1d(np.asarray(_get(s, 'wire_lengths'), dtype=float))
    if not (len(mu) == len(ll) == len(L)) or len(mu) == 0:
        raise ValueError(f'mu, l and wire_lengths must have one entry per UAV, got {len(mu)}, {len(ll)}, {len(L)}')
    g = float(_get(s, 'gravity'))
    t = bool(_get(s, 'tilt')) if tilt is None else bool(tilt)
    frame = LoadFrame(path, profile, g, t)
    return [FormationPath(None, None, mu[k], ll[k], L[k], frame=frame) for k in range(len(mu))]


def static_tensions(fpaths, gamma: float, load_mass: float, gravity: float | None = None,
                    positions=None) -> np.ndarray:
    """Wire tensions T_i [N] that carry the load while it follows p_L at speed v_L.

    Solves sum_i T_i u_i = m_l (a_load - g e3), u_i the unit vector from the load to UAV i at
    its formation position p_d,i(gamma) (or at ``positions``); the minimum-norm solution for
    N > 3 (least squares for N < 3).
    """
    fr = fpaths[0].frame
    g = fr.gravity if gravity is None else float(gravity)
    pL = np.array(fr.path.jet_list(gamma)[0])
    P = np.array([f.eval(gamma).p for f in fpaths]) if positions is None else np.asarray(positions, float)
    U = P - pL
    U /= np.linalg.norm(U, axis=1)[:, None]
    rhs = float(load_mass) * (fr.load_acceleration(gamma) - np.array([0.0, 0.0, g]))
    T, *_ = np.linalg.lstsq(U.T, rhs, rcond=None)
    return T


def tension_spread(T) -> float:
    """(max - min) / mean of the tensions."""
    T = np.asarray(T, dtype=float)
    return float((T.max() - T.min()) / T.mean())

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
derivative and v_L up to its third). Everything is computed on Python floats (numpy's per-call
cost dominates for 3-vectors); ``eval_dp`` (p_d' alone) needs p_L only to its third derivative
and is cheaper than ``eval``.
"""

from __future__ import annotations

import math

import numpy as np

from .formation_ref import FormationRef
from .geometry import formation_offsets
from .paths import Path, make_path
from .profile import SpeedProfile

__all__ = ['FormationRef', 'FormationPath', 'LoadFrame', 'formation_paths', 'set_tension_shares',
           'tensions_along_path', 'tension_spread']


def _atan2_jet(Y, Y1, Y2, X, X1, X2):
    """atan2(Y, X) and its first two derivatives."""
    D = X * X + Y * Y
    N = X * Y1 - Y * X1
    d1 = N / D
    N1 = X * Y2 - Y * X2
    D1 = 2.0 * (X * X1 + Y * Y1)
    d2 = (N1 * D - N * D1) / (D * D)
    return math.atan2(Y, X), d1, d2


def _atan2_jet1(Y, Y1, X, X1):
    """atan2(Y, X) and its first derivative (the same arithmetic as _atan2_jet)."""
    return math.atan2(Y, X), (X * Y1 - Y * X1) / (X * X + Y * Y)


class LoadFrame:
    """The load path, speed profile and tilted load frame shared by all UAVs of a formation.

    ``state(gamma)`` caches the last gamma it was asked for, so N formation paths evaluated at
    the same gamma compute the frame once. ``first_order_state(gamma)`` is its first-order part only (what
    p_d,i' needs), without the fourth path derivative and the second derivatives of the angles.
    """

    def __init__(self, path, profile, gravity: float, tilt: bool = True):
        self.path: Path = make_path(path) if not isinstance(path, Path) else path
        self.profile: SpeedProfile = profile if isinstance(profile, SpeedProfile) else SpeedProfile(profile)
        g = float(gravity)
        if not (math.isfinite(g) and g > 0):
            raise ValueError(f'gravity must be a finite number > 0, got {gravity!r}')
        self.gravity = g
        self.tilt = bool(tilt)
        self.bias = None          # [m/s^2, ned] added to w (set_bias); None: the paper's frame
        self._last_gamma = None
        self._last = None

    def set_bias(self, b) -> None:
        """Tilt the frame for an outside force on the load too: w = g e3 - a_load + b, b = F / m_l
        [m/s^2, world] (a load-aware law's estimate, held constant in gamma: its derivatives are
        not in the frame's). None or zero: the paper's frame, the same numbers as without."""
        b = None if b is None or not any(b) else tuple(float(x) for x in b)
        if b != self.bias:
            self.bias, self._last_gamma = b, None

    def state(self, gamma: float):
        """(P, (v, v1, v2, v3), (psi, psi1, psi2), (phi, phi1, phi2), (th, th1, th2)) at gamma.

        P: p_L and its first four derivatives (5 lists [x, y, z]); v..v3: v_L and its first three
        gamma-derivatives; psi, phi, th: the angles psi_L, phi_L, theta_L of R_l^n (52), each
        with its first two gamma-derivatives."""
        gamma = float(gamma)
        if gamma == self._last_gamma:
            return self._last
        st = self._state(gamma, True)
        self._last_gamma, self._last = gamma, st
        return st

    def first_order_state(self, gamma: float):
        """The first-order part of ``state``: (P, (v, v1, v2), (psi, psi1), (phi, phi1), (th, th1)),
        P holding p_L to its third derivative; the same numbers as state's (not cached)."""
        return self._state(float(gamma), False)

    def _state(self, gamma: float, second: bool):
        if second:
            P = self.path.jet_list(gamma)
        else:
            P = self.path.jet_list_third_order(gamma)
        v, v1, v2, v3 = self.profile.eval_third_order(gamma)
        p1x, p1y, p1z = P[1]
        p2x, p2y, p2z = P[2]
        p3x, p3y, p3z = P[3]
        # psi_L = atan2(p'_y, p'_x) and its derivatives (53)
        if p1x * p1x + p1y * p1y < 1e-12:
            raise ValueError(f'the load path is vertical at gamma = {gamma:g}: its heading is undefined')
        if second:
            psi, psi1, psi2 = _atan2_jet(p1y, p2y, p3y, p1x, p2x, p3x)
        else:
            psi, psi1 = _atan2_jet1(p1y, p2y, p1x, p2x)
        if self.tilt:
            g = self.gravity
            # load acceleration a = p'' v^2 + p' v v' and its gamma-derivatives a1 (and a2)
            vv, vv1 = v * v, v * v1
            k1 = v1 * v1 + v * v2
            a0x, a0y, a0z = p2x * vv + p1x * vv1, p2y * vv + p1y * vv1, p2z * vv + p1z * vv1
            a1x = p3x * vv + 3.0 * p2x * vv1 + p1x * k1
            a1y = p3y * vv + 3.0 * p2y * vv1 + p1y * k1
            a1z = p3z * vv + 3.0 * p2z * vv1 + p1z * k1
            # w = g e3 - a in the tangent frame Rz(psi)
            c, s = math.cos(psi), math.sin(psi)
            WX, WY, WZ = -a0x, -a0y, g - a0z
            if self.bias is not None:
                WX, WY, WZ = WX + self.bias[0], WY + self.bias[1], WZ + self.bias[2]
            wx = c * WX + s * WY
            wy = -s * WX + c * WY
            wz = WZ
            u1x = -(c * a1x + s * a1y)
            u1y = -(-s * a1x + c * a1y)
            wx1 = u1x + psi1 * wy
            wy1 = u1y - psi1 * wx
            wz1 = -a1z
            if wz <= 0.0:
                raise ValueError(f'at gamma = {gamma:g} the load would need a downward acceleration '
                                 f'beyond g: the wires cannot carry it')
            h = math.sqrt(wy * wy + wz * wz)
            h1 = (wy * wy1 + wz * wz1) / h
            if second:
                p4x, p4y, p4z = P[4]
                k2 = 3.0 * v1 * v2 + v * v3
                a2x = p4x * vv + 5.0 * p3x * vv1 + 4.0 * p2x * k1 + p1x * k2
                a2y = p4y * vv + 5.0 * p3y * vv1 + 4.0 * p2y * k1 + p1y * k2
                a2z = p4z * vv + 5.0 * p3z * vv1 + 4.0 * p2z * k1 + p1z * k2
                u2x = -(c * a2x + s * a2y)
                u2y = -(-s * a2x + c * a2y)
                wx2 = u2x + psi1 * u1y + psi2 * wy + psi1 * wy1
                wy2 = u2y - psi1 * u1x - psi2 * wx - psi1 * wx1
                wz2 = -a2z
                phi, phi1, phi2 = _atan2_jet(-wy, -wy1, -wy2, wz, wz1, wz2)
                h2 = (wy1 * wy1 + wy * wy2 + wz1 * wz1 + wz * wz2 - h1 * h1) / h
                th, th1, th2 = _atan2_jet(wx, wx1, wx2, h, h1, h2)
            else:
                phi, phi1 = _atan2_jet1(-wy, -wy1, wz, wz1)
                th, th1 = _atan2_jet1(wx, wx1, h, h1)
        else:
            phi = phi1 = phi2 = th = th1 = th2 = 0.0
        if second:
            return P, (v, v1, v2, v3), (psi, psi1, psi2), (phi, phi1, phi2), (th, th1, th2)
        return P, (v, v1, v2), (psi, psi1), (phi, phi1), (th, th1)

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
                 gravity: float | None = None, tilt: bool = True, frame: LoadFrame | None = None,
                 attach=None):
        if frame is None and gravity is None:
            raise ValueError('gravity [m/s^2] is required without a shared LoadFrame')
        self.frame = frame if frame is not None else LoadFrame(path, profile, gravity, tilt)
        self.mu, self.l, self.wire_length = float(mu), float(l), float(wire_length)
        for name, x in (('mu', self.mu), ('l', self.l), ('wire_length', self.wire_length)):
            if not math.isfinite(x):
                raise ValueError(f'{name} must be finite, got {x!r}')
        if not self.wire_length > 0:
            raise ValueError(f'wire_length must be > 0, got {self.wire_length!r}')
        self.rho = formation_offsets(self.mu, self.l, self.wire_length)[0]
        # a rigid load (docs/rigid_load.md): the wire starts at its attachment point r_i, fixed in
        # the load frame, and the UAV flies at r_i + rho_i; None (or 0): the point mass
        a = None if attach is None else np.asarray(attach, dtype=float).reshape(3)
        self.attach = None if a is None or not np.any(a) else a
        self._rho = self.rho.tolist() if self.attach is None else (self.rho + self.attach).tolist()
        # k_i: row i of -C^+ (C = [rho_1/L_1 .. rho_N/L_N], load frame), so that the designed
        # tension is T_i = m_l k_i . (R_l^n^T w); None until formation_paths sets it
        self.share: tuple | None = None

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
        """p_d,i, its first two gamma-derivatives, psi_d, v_L (and derivatives) at gamma [m]."""
        P, (v, v1, v2, _), (psi, s1, s2), (phi, f1, f2), (th, t1, t2) = self.frame.state(gamma)
        qx, qy, qz = self._rho
        # y = Rz(psi) Rx(phi) Ry(theta) rho and its gamma-derivatives, one rotation at a time:
        # (R(a) x)' = R(a) (x' + a' K x), (R(a) x)'' = R(a) (x'' + 2 a' K x' + a'' K x + a'^2 K K x)
        # --- Ry(theta), K_y u = (u_z, 0, -u_x); x = rho is constant; c0, c1, c2 = Ry (rho, ', '')
        cy, sy = math.cos(th), math.sin(th)
        ux, uz = t1 * qz, -t1 * qx                            # theta' K rho
        wx, wz = t2 * qz - t1 * t1 * qx, -t2 * qx - t1 * t1 * qz  # theta'' K rho + theta'^2 K K rho
        c0x, c0y, c0z = cy * qx + sy * qz, qy, -sy * qx + cy * qz
        c1x, c1y, c1z = cy * ux + sy * uz, 0.0, -sy * ux + cy * uz
        c2x, c2y, c2z = cy * wx + sy * wz, 0.0, -sy * wx + cy * wz
        # --- Rx(phi), K_x u = (0, -u_z, u_y), K_x K_x u = (0, -u_y, -u_z); b0, b1, b2
        cx, sx = math.cos(phi), math.sin(phi)
        y1 = c1y - f1 * c0z
        z1 = c1z + f1 * c0y
        y2 = c2y - 2.0 * f1 * c1z - f2 * c0z - f1 * f1 * c0y
        z2 = c2z + 2.0 * f1 * c1y + f2 * c0y - f1 * f1 * c0z
        b0x, b0y, b0z = c0x, cx * c0y - sx * c0z, sx * c0y + cx * c0z
        b1x, b1y, b1z = c1x, cx * y1 - sx * z1, sx * y1 + cx * z1
        b2x, b2y, b2z = c2x, cx * y2 - sx * z2, sx * y2 + cx * z2
        # --- Rz(psi), K_z u = (-u_y, u_x, 0), K_z K_z u = (-u_x, -u_y, 0)
        cz, sz = math.cos(psi), math.sin(psi)
        x1 = b1x - s1 * b0y
        y1 = b1y + s1 * b0x
        x2 = b2x - 2.0 * s1 * b1y - s2 * b0y - s1 * s1 * b0x
        y2 = b2y + 2.0 * s1 * b1x + s2 * b0x - s1 * s1 * b0y
        (p0x, p0y, p0z), (p1x, p1y, p1z), (p2x, p2y, p2z) = P[0], P[1], P[2]
        ox, oy = cz * b0x - sz * b0y, sz * b0x + cz * b0y          # R_l^n rho
        wire_dir = tension = None
        k = self.share
        if k is not None:
            # designed tension T_i / m_l = k_i . (R_l^n^T w), w = g e3 - a_load (docs/tension_sharing.md)
            vv, vv1 = v * v, v * v1
            Wx = -(p2x * vv + p1x * vv1)
            Wy = -(p2y * vv + p1y * vv1)
            Wz = self.frame.gravity - (p2z * vv + p1z * vv1)
            bias = self.frame.bias
            if bias is not None:
                Wx, Wy, Wz = Wx + bias[0], Wy + bias[1], Wz + bias[2]
            tx, ty = cz * Wx + sz * Wy, -sz * Wx + cz * Wy                 # Rz^T w
            ty, tz = cx * ty + sx * Wz, -sx * ty + cx * Wz                  # Rx^T
            tx, tz = cy * tx - sy * tz, sy * tx + cy * tz                   # Ry^T
            tension = k[0] * tx + k[1] * ty + k[2] * tz
            il = 1.0 / self.wire_length
            if self.attach is None:
                wire_dir = (ox * il, oy * il, b0z * il)
            else:                                        # R (rho + r) - R r
                ax, ay, az = self._rotated_attach(cz, sz, cx, sx, cy, sy)
                wire_dir = ((ox - ax) * il, (oy - ay) * il, (b0z - az) * il)
        return FormationRef(
            np.array((p0x + ox, p0y + oy, p0z + b0z)),
            np.array((p1x + cz * x1 - sz * y1, p1y + sz * x1 + cz * y1, p1z + b1z)),
            np.array((p2x + cz * x2 - sz * y2, p2y + sz * x2 + cz * y2, p2z + b2z)),
            psi, s1, v, v1, s2, v2, wire_dir, tension)

    def _rotated_attach(self, cz: float, sz: float, cx: float, sx: float, cy: float, sy: float) -> tuple:
        """R_l^n r_i, R_l^n = Rz(psi) Rx(phi) Ry(theta) (52), from eval's cosines and sines of psi,
        phi and theta, as 3 floats."""
        rx, ry, rz = (float(v) for v in self.attach)
        x, y, z = cy * rx + sy * rz, ry, -sy * rx + cy * rz
        y, z = cx * y - sx * z, sx * y + cx * z
        return cz * x - sz * y, sz * x + cz * y, z

    def eval_dp(self, gamma: float) -> tuple[float, float, float]:
        """p_d,i'(gamma) only, as 3 floats: the dp of ``eval`` (the same operations on the same
        numbers, so equal to it), from the first-order frame (LoadFrame.first_order_state) at about half
        the cost. For the p_d'' averaging of cpf_agent.agent_mission.smoothed_reference."""
        P, _, (psi, s1), (phi, f1), (th, t1) = self.frame.first_order_state(gamma)
        qx, qy, qz = self._rho
        # the first-derivative lines of eval
        cy, sy = math.cos(th), math.sin(th)
        ux, uz = t1 * qz, -t1 * qx
        c0x, c0y, c0z = cy * qx + sy * qz, qy, -sy * qx + cy * qz
        c1x, c1y, c1z = cy * ux + sy * uz, 0.0, -sy * ux + cy * uz
        cx, sx = math.cos(phi), math.sin(phi)
        y1 = c1y - f1 * c0z
        z1 = c1z + f1 * c0y
        b0x, b0y = c0x, cx * c0y - sx * c0z
        b1x, b1y, b1z = c1x, cx * y1 - sx * z1, sx * y1 + cx * z1
        cz, sz = math.cos(psi), math.sin(psi)
        x1 = b1x - s1 * b0y
        y1 = b1y + s1 * b0x
        p1x, p1y, p1z = P[1]
        return p1x + cz * x1 - sz * y1, p1y + sz * x1 + cz * y1, p1z + b1z

    def rest_tension_per_kg(self, gamma: float) -> float | None:
        """T_i / m_l [N/kg] with the load hanging at rest in the pose of ``gamma`` (w = g e3):
        the minimum-norm tensions of that pose, as cpf_sim's tensions_at_rest gives them."""
        if self.share is None:
            return None
        r3 = self.frame.matrix(gamma)[2]                      # R_l^n^T e3
        return float(self.frame.gravity * np.dot(self.share, r3))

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


def _has(obj, name) -> bool:
    return name in obj if isinstance(obj, dict) else hasattr(obj, name)


def formation_paths(scenario_or_spec, tilt: bool | None = None) -> list:
    """One FormationPath per UAV (ordered by id) from a Scenario, a MissionSpec or a dict with
    path, profile, mu, l, wire_lengths, gravity, tilt (and attach, (N,3) on a rigid load: a
    MissionSpec's attach, a Scenario's load_body; and its load_heading_fixed and load_heading). They
    share one LoadFrame. On a rigid load they are cpf_core.level_formation's, which hold it level.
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
    attach = _get(s, 'attach') if _has(s, 'attach') else None
    if attach is None and _has(s, 'load_body') and _get(s, 'load_body') is not None:
        attach = _get(s, 'load_body').attach              # a Scenario with a rigid load
    fpaths = [FormationPath(None, None, mu[k], ll[k], L[k], frame=frame,
                            attach=None if attach is None else attach[k]) for k in range(len(mu))]
    set_tension_shares(fpaths)
    if any(f.attach is not None for f in fpaths):         # a rigid load: held level (level_formation)
        from .level_formation import level_paths
        fixed = bool(_get(s, 'load_heading_fixed')) if _has(s, 'load_heading_fixed') else False
        heading = float(_get(s, 'load_heading')) if _has(s, 'load_heading') else 0.0
        return level_paths(fpaths, fixed, heading)
    return fpaths


def set_tension_shares(fpaths) -> None:
    """Give each path its share k_i of the load (docs/tension_sharing.md): with C the 3 x N matrix
    of the unit wire directions rho_i / L_i in the load frame, the designed tensions are the
    minimum-norm solution of R_l^n C T = -m_l w, T = -m_l C^+ R_l^n^T w, so k_i = -(C^+)_i."""
    C = np.array([f.rho / f.wire_length for f in fpaths]).T
    K = -np.linalg.pinv(C)
    for f, k in zip(fpaths, K):
        f.share = tuple(float(x) for x in k)


def tensions_along_path(fpaths, gamma: float, load_mass: float, gravity: float | None = None,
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

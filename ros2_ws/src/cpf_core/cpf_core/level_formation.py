"""The formation that holds a rigid load level (issue 32, item 3; docs/rigid_load.md, "Holding the
load level"), pure Python and numpy.

The point mass's formation (cpf_core.formation, eqs. 51-56) turns the whole formation, attachment
points included, with the load frame R_l^n, which tilts with the load's acceleration: a rigid load
flown that way tilts with it (5.2 deg on the paper's circle at 3 m/s). Here the load's desired
attitude is level, R_d = Rz(psi_h), psi_h its heading (the path's tangent), and each UAV's slot
comes from a wrench allocation at gamma, per kilogram of load, all in the world frame:

1. the even share along the point mass's designed wires: t0_i = T R_l^n rho_i / L_i, T the mean of
   the formation's designed tensions T_i (its shares, docs/tension_sharing.md). Where the T_i are
   even (a symmetric formation) these carry the force, sum t0_i = -w with w = g e3 - a_L (+ the
   load law's bias); but about the level load's centre of mass their moment sum a_i x t0_i,
   a_i = R_d r_i the attachment points, is not zero. Where they are not (three corners of a box,
   after a loss: the one off the diagonal would carry nothing), the force is not carried either;
2. the smallest correction dt (N x 3) that makes the wrench the load needs, with the change of
   each wire's tension weighted WEIGHT times more than a turn of its direction (so the even
   share is kept where the wires are redundant):

       min sum_i dt_i^T W_i dt_i,  W_i = I + WEIGHT u0_i u0_i^T,
       subject to  sum_i dt_i = -w - sum_i t0_i,   sum_i a_i x dt_i = -sum_i a_i x t0_i,

   whose solution is dt_i = Q_i A_i^T lam, Q_i = W_i^-1, (A Q A^T) lam = b (A the 6 x 3N wrench
   matrix of the attachment points; a 6 x 6 solve);
3. t_i = t0_i + dt_i; the wire's direction u_i = t_i / |t_i|, its designed tension per kg |t_i|;
   the UAV's path p_d,i = p_L + a_i + L_i u_i.

The moment the load needs is zero: level and with its body z axis (a principal axis of a box)
vertical, J alpha + omega x J omega = J_zz psi_h'' e3, which is left out (it is a heading change's
and small). p_d,i' and p_d,i'' are central differences of a_i + L_i u_i in gamma, step FD_STEP,
added to p_L's exact derivatives; the UAV's yaw and the speed are the point mass's (the path's).
"""
from __future__ import annotations

import math

import numpy as np

from . import level_kernel
from .formation_ref import FormationRef

__all__ = ['LevelSlots', 'LevelFormationPath', 'LevelTransition', 'level_paths', 'desired_heading', 'WEIGHT',
           'FD_STEP']

WEIGHT = 1.0e2      # [-] a change of tension costs this much more than a turn of the wire (step 2)
FD_STEP = 1.0e-2    # [m of gamma] the central differences' step for p_d' and p_d''


def desired_heading(tangent, fixed: bool, angle: float) -> float:
    """psi_h [rad]: ``angle`` if ``fixed``, else the heading of the path's ``tangent`` p_L' plus it."""
    return float(angle) if fixed else math.atan2(tangent[1], tangent[0]) + float(angle)


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


class LevelSlots:
    """The N slots of a level rigid load at gamma (the module doc), shared by the N paths of one
    formation: ``slots(gamma)`` -> (offsets (N,3) [m] a_i + L_i u_i from p_L, u (N,3), tensions
    (N,) [N/kg]), the last few gammas cached."""

    def __init__(self, fpaths, heading_fixed: bool = False, heading: float = 0.0):
        self.frame = fpaths[0].frame
        self.heading_fixed = bool(heading_fixed)    # True: psi_h = heading; False: the tangent's + heading
        self.heading_angle = float(heading)         # [rad]
        if not math.isfinite(self.heading_angle):
            raise ValueError(f'the load heading must be finite, got {heading!r}')
        c = np.ascontiguousarray
        self.rho_hat = c([f.rho / f.wire_length for f in fpaths], dtype=float)     # (N,3) load frame
        self.lengths = c([f.wire_length for f in fpaths], dtype=float)
        self.attach = c([np.zeros(3) if f.attach is None else f.attach for f in fpaths], dtype=float)
        self.share = c([f.share for f in fpaths], dtype=float)                     # (N,3) k_i
        # attachment points on one line (the bar's): its direction and a point (level_kernel), else 0
        self.line_point = c(self.attach.mean(axis=0))
        spread = self.attach - self.line_point
        collinear = np.any(spread) and np.linalg.matrix_rank(spread, tol=1e-9) < 2
        self.line_dir = c(np.linalg.svd(spread)[2][0]) if collinear else np.zeros(3)
        self._cache: dict = {}

    def heading(self, gamma: float) -> float:
        """psi_h(gamma) [rad]: the load's desired heading, fixed or the path tangent's plus an angle."""
        return self._heading(self.frame.path.jet_list_third_order(float(gamma))[1])

    def _heading(self, p1) -> float:
        return desired_heading(p1, self.heading_fixed, self.heading_angle)

    def attitude(self, gamma: float) -> np.ndarray:
        """R_d(gamma) = Rz(psi_h): the load's desired attitude, body -> world."""
        return _rz(self.heading(gamma))

    def slots(self, gamma: float, w=None):
        """(offsets, u, tensions per kg) at gamma; ``w`` [m/s^2] overrides the load's effective
        gravity g e3 - a_L + bias (rest_tension_per_kg's: g e3)."""
        gamma = float(gamma)
        key = (gamma, None if w is None else tuple(w), self.frame.bias)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        fr = self.frame
        P = fr.path.jet_list_third_order(gamma)
        if w is None:
            v, v1, _, _ = fr.profile.eval_third_order(gamma)
            w = np.array([-(P[2][i] * v * v + P[1][i] * v * v1) for i in range(3)])
            w[2] += fr.gravity
            if fr.bias is not None:
                w = w + np.asarray(fr.bias)
        else:
            w = np.asarray(w, dtype=float)
        out = level_kernel.slots(self.share, self.rho_hat, self.attach, self.lengths,   # steps 1-3, compiled
                                 np.ascontiguousarray(w, dtype=float), self._heading(P[1]), bool(fr.tilt),
                                 self.line_dir, self.line_point, WEIGHT)
        if len(self._cache) > 16:
            self._cache.clear()
        self._cache[key] = out
        return out


    def slots_at(self, gammas):
        """``slots`` at several gammas in one compiled call (``level_kernel.slots_many``), uncached,
        the same numbers: (offsets (K,N,3), u (K,N,3), tensions (K,N))."""
        fr = self.frame
        K = len(gammas)
        W = np.empty((K, 3))
        psi = np.empty(K)
        g, bias = fr.gravity, fr.bias
        for k, gamma in enumerate(gammas):
            P = fr.path.jet_list_third_order(gamma)
            v, v1, _, _ = fr.profile.eval_third_order(gamma)
            p1, p2 = P[1], P[2]
            w0, w1, w2 = (-(p2[0] * v * v + p1[0] * v * v1), -(p2[1] * v * v + p1[1] * v * v1),
                          -(p2[2] * v * v + p1[2] * v * v1) + g)
            if bias is not None:
                w0, w1, w2 = w0 + float(bias[0]), w1 + float(bias[1]), w2 + float(bias[2])
            W[k, 0], W[k, 1], W[k, 2] = w0, w1, w2
            psi[k] = self._heading(p1)
        return level_kernel.slots_many(self.share, self.rho_hat, self.attach, self.lengths, W, psi, bool(fr.tilt),
                                       self.line_dir, self.line_point, WEIGHT)


class LevelFormationPath:
    """UAV ``index``'s path on a level rigid load: a cpf_core.formation.FormationPath's interface
    (what it does not define is its ``base``'s: frame, mu, l, wire_length, rho, attach, share, ...),
    its p_d,i from the shared LevelSlots (the module doc)."""

    def __init__(self, base, index: int, slots: LevelSlots):
        self.base = base
        self.index = int(index)
        self.level = slots

    def __getattr__(self, name):
        if name == 'base':
            raise AttributeError(name)
        return getattr(self.base, name)

    def __call__(self, gamma: float) -> FormationRef:
        return self.eval(gamma)

    def position(self, gamma: float) -> np.ndarray:
        return self.eval(gamma).p

    def _offset(self, gamma: float) -> np.ndarray:
        return self.level.slots(gamma)[0][self.index]

    def eval(self, gamma: float) -> FormationRef:
        gamma = float(gamma)
        P, (v, v1, v2, _), (psi, s1, s2), _, _ = self.frame.state(gamma)
        off, u, T = self.level.slots(gamma)
        o, u, T = off[self.index], u[self.index], float(T[self.index])
        h = FD_STEP
        op, om = self._offset(gamma + h), self._offset(gamma - h)
        d1 = (op - om) / (2.0 * h)
        d2 = (op - 2.0 * o + om) / (h * h)
        return FormationRef(np.array(P[0]) + o, np.array(P[1]) + d1, np.array(P[2]) + d2,
                            psi, s1, v, v1, s2, v2, tuple(float(x) for x in u), T)

    def eval_smoothed(self, gamma: float, window: float) -> FormationRef:
        """``eval`` with p_d'' averaged over +-``window`` [m of gamma], (eval_dp(gamma + window) -
        eval_dp(gamma - window)) / (2 window), as cpf_agent.agent_mission.smoothed_reference takes
        it: the same numbers, its seven allocations in one compiled call (LevelSlots.slots_at)."""
        gamma = float(gamma)
        h, w = FD_STEP, float(window)
        gp, gm = gamma + w, gamma - w
        off, u, T = self.level.slots_at((gamma, gamma + h, gamma - h, gp + h, gp - h, gm + h, gm - h))
        i = self.index
        o = off[:, i]
        P, (v, v1, v2, _), (psi, s1, s2), _, _ = self.frame.state(gamma)
        d1 = (o[1] - o[2]) / (2.0 * h)
        dp_p = (o[3] - o[4]) / (2.0 * h)                 # eval_dp's at gamma + window and - window
        dp_m = (o[5] - o[6]) / (2.0 * h)
        jets = self.frame.path.jet_list_third_order
        a, b = jets(gp)[1], jets(gm)[1]
        two_w = 2.0 * w
        ax, ay, az = a[0] + float(dp_p[0]), a[1] + float(dp_p[1]), a[2] + float(dp_p[2])
        bx, by, bz = b[0] + float(dp_m[0]), b[1] + float(dp_m[1]), b[2] + float(dp_m[2])
        ddp = np.array(((ax - bx) / two_w, (ay - by) / two_w, (az - bz) / two_w))
        return FormationRef(np.array(P[0]) + o[0], np.array(P[1]) + d1, ddp, psi, s1, v, v1, s2, v2,
                            tuple(float(x) for x in u[0, i]), float(T[0, i]))

    def eval_dp(self, gamma: float) -> tuple[float, float, float]:
        gamma = float(gamma)
        h = FD_STEP
        d1 = (self._offset(gamma + h) - self._offset(gamma - h)) / (2.0 * h)
        p1 = self.frame.path.jet_list_third_order(gamma)[1]
        return p1[0] + float(d1[0]), p1[1] + float(d1[1]), p1[2] + float(d1[2])

    def rest_tension_per_kg(self, gamma: float) -> float:
        """T_i / m_l [N/kg] with the load hanging level at rest in gamma's heading."""
        return float(self.level.slots(gamma, w=(0.0, 0.0, self.frame.gravity))[2][self.index])

    def load_attitude(self, gamma: float) -> np.ndarray:
        """R_d(gamma): the load's desired attitude, level with the path's heading."""
        return self.level.attitude(gamma)

    def attach_offset(self, gamma: float) -> np.ndarray:
        """[m] R_d(gamma) r_i: where this UAV's wire should meet the load, from its centre p_L(gamma)."""
        return self.level.attitude(gamma) @ self.level.attach[self.index]


def level_paths(fpaths, heading_fixed: bool = False, heading: float = 0.0) -> list:
    """The LevelFormationPaths of formation_paths' FormationPaths (with their shares set); the
    load's heading as LevelSlots takes it."""
    slots = LevelSlots(fpaths, heading_fixed, heading)
    return [LevelFormationPath(f, k, slots) for k, f in enumerate(fpaths)]


def _smooth(x: float):
    """(s, s', s'') of the quintic smoothstep s = 10 x^3 - 15 x^4 + 6 x^5 on [0, 1], held outside."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return (x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


class LevelTransition:
    """A survivor's path on a rigid load after a loss (cpf_agent.team): from ``before`` (its path
    in the formation before the loss) to ``after`` (its LevelFormationPath of the survivors'),
    p_d = (1 - s) p_a + s p_b with s the quintic smoothstep of (gamma - gamma_start) /
    gamma_length, and its gamma-derivatives by the product rule; the designed tension per kg
    blended alike, the wire's direction the blend's, normalised. From gamma_start + gamma_length
    on it is ``after``."""

    def __init__(self, before, after, gamma_start: float, gamma_length: float, uav_count: int):
        self.before, self.after = before, after
        self.gamma_start, self.gamma_length = float(gamma_start), max(float(gamma_length), 1e-9)
        self.uav_count = int(uav_count)

    def __getattr__(self, name):
        if name in ('before', 'after'):
            raise AttributeError(name)
        return getattr(self.after, name)

    def blend(self, gamma: float):
        """(s, s', s'') at gamma: s [-] how far the move has got, its gamma-derivatives [1/m, 1/m^2]."""
        s, s1, s2 = _smooth((float(gamma) - self.gamma_start) / self.gamma_length)
        return s, s1 / self.gamma_length, s2 / self.gamma_length ** 2

    def eval(self, gamma: float) -> FormationRef:
        s, s1, s2 = self.blend(gamma)
        b = self.after.eval(gamma)
        if s >= 1.0:
            return b
        a = self.before.eval(gamma)
        d0, d1 = b.p - a.p, b.dp - a.dp
        u = (1.0 - s) * np.asarray(a.wire_dir) + s * np.asarray(b.wire_dir)
        u = tuple(float(x) for x in u / np.linalg.norm(u))
        return b._replace(p=a.p + s * d0, dp=a.dp + s * d1 + s1 * d0,
                          ddp=a.ddp + s * (b.ddp - a.ddp) + 2.0 * s1 * d1 + s2 * d0, wire_dir=u,
                          tension_per_kg=(1.0 - s) * a.tension_per_kg + s * b.tension_per_kg)

    def eval_dp(self, gamma: float) -> tuple[float, float, float]:
        s, s1, _ = self.blend(gamma)
        if s >= 1.0:
            return self.after.eval_dp(gamma)
        pa, pb = self.before.eval(gamma).p, self.after.eval(gamma).p
        da, db = np.asarray(self.before.eval_dp(gamma)), np.asarray(self.after.eval_dp(gamma))
        return tuple(float(x) for x in da + s * (db - da) + s1 * (pb - pa))

    def rest_tension_per_kg(self, gamma: float) -> float:
        return self.after.rest_tension_per_kg(gamma)

    def __call__(self, gamma: float) -> FormationRef:
        return self.eval(gamma)

    def position(self, gamma: float) -> np.ndarray:
        return self.eval(gamma).p

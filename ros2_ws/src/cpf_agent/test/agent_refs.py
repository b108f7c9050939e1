"""Small analytic references for the cpf_agent unit tests (independent of cpf_core), and the
paper's gains (``paper_gains``: the built-in scenario's, cpf_core/scenarios/paper.yaml).

Each reference is a callable gamma -> Ref with the fields of cpf_core.formation.FormationRef:
p, dp, ddp (p_d and its first/second gamma-derivatives), psi, dpsi (psi_d and d/dgamma), v, dv
(v_L and dv_L/dgamma).
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np


@functools.lru_cache(maxsize=1)
def paper_gains():
    """The paper's Sec. VIII gains, as the agents of the paper scenario take them (Gains is frozen)."""
    from cpf_agent.controller import Gains
    from cpf_core.scenario import load_scenario
    return Gains.from_scenario(load_scenario(None))


class Ref(NamedTuple):
    p: np.ndarray
    dp: np.ndarray
    ddp: np.ndarray
    psi: float
    dpsi: float
    v: float
    dv: float


def smoothstep5(tau):
    """Sum_{k=3..5} b_k^5(tau) = 10 t^3 - 15 t^4 + 6 t^5, and its derivative."""
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 * (1 - tau)**2


class PhaseProfile:
    """Speed profile of eq. (57): phases (gamma_start, gamma_end, v_start, v_end), quintic blends."""

    def __init__(self, phases):
        self.phases = [tuple(map(float, ph)) for ph in phases]

    def __call__(self, gamma: float) -> tuple[float, float]:
        first = self.phases[0]
        if gamma <= first[0]:
            return first[2], 0.0
        for a, b, v0, vf in self.phases:
            if a <= gamma <= b:
                s, ds = smoothstep5((gamma - a) / (b - a))
                return v0 + (vf - v0) * s, (vf - v0) * ds / (b - a)
        return self.phases[-1][3], 0.0

    def vectorised(self, gammas):
        out = np.array([self(float(g)) for g in np.asarray(gammas).reshape(-1)])
        return out[:, 0], out[:, 1]


PAPER_R = 10.0
PAPER_PROFILE = PhaseProfile([(0.0, 2 * math.pi * PAPER_R / 3, 0.5, 3.0),
                              (2 * math.pi * PAPER_R / 3, 4 * math.pi * PAPER_R / 3, 3.0, 3.0),
                              (4 * math.pi * PAPER_R / 3, 2 * math.pi * PAPER_R, 3.0, 0.0)])


def circle_ref(radius=10.0, center=(0.0, 0.0, -10.0), speed=2.0, offset=(0.0, 0.0, 0.0)):
    c = np.asarray(center, float)
    off = np.asarray(offset, float)

    def ref(gamma: float) -> Ref:
        th = gamma / radius
        ct, st = math.cos(th), math.sin(th)
        return Ref(p=c + off + radius * np.array([ct, st, 0.0]),
                   dp=np.array([-st, ct, 0.0]),
                   ddp=-np.array([ct, st, 0.0]) / radius,
                   psi=th + math.pi / 2, dpsi=1.0 / radius, v=speed, dv=0.0)
    return ref


def line_ref(start=(1.0, -2.0, -5.0), heading=0.7, climb=-0.2, profile=None):
    profile = profile or PhaseProfile([(0.0, 8.0, 0.5, 2.5), (8.0, 16.0, 2.5, 1.0)])
    u = np.array([math.cos(heading), math.sin(heading), climb])
    u /= np.linalg.norm(u)
    p0 = np.asarray(start, float)

    def ref(gamma: float) -> Ref:
        v, dv = profile(gamma)
        return Ref(p=p0 + gamma * u, dp=u.copy(), ddp=np.zeros(3), psi=heading, dpsi=0.0, v=v, dv=dv)
    return ref


def helix_ref(radius=6.0, pitch=0.3, profile=None):
    """A climbing helix with a yaw reference that follows the tangent and a varying speed."""
    profile = profile or PhaseProfile([(0.0, 10.0, 1.0, 3.0), (10.0, 30.0, 3.0, 0.5)])
    k = 1.0 / math.sqrt(radius**2 + pitch**2)   # arc-length parameter

    def ref(gamma: float) -> Ref:
        th = k * gamma
        ct, st = math.cos(th), math.sin(th)
        v, dv = profile(gamma)
        return Ref(p=np.array([radius * ct, radius * st, -pitch * th - 3.0]),
                   dp=k * np.array([-radius * st, radius * ct, -pitch]),
                   ddp=k * k * np.array([-radius * ct, -radius * st, 0.0]),
                   psi=th + math.pi / 2, dpsi=k, v=v, dv=dv)
    return ref


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


_S3 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])   # S(e3)


def paper_formation_ref(index: int, radius=PAPER_R, center=(0.0, 0.0, -10.0), wire=3.0,
                        mu_deg=60.0, l_deg=(0.0, 120.0, -120.0), profile=PAPER_PROFILE):
    """UAV `index` (0-based) of the paper's circle formation, without the load-frame tilt:
    p_d,i = p_L + Rz(psi_L) rho_i, rho_i = Rz(l_i) Ry(mu_i) [L, 0, 0] (eqs. 51-53, 56)."""
    c = np.asarray(center, float)
    rho = _rz(math.radians(l_deg[index])) @ _ry(math.radians(mu_deg)) @ np.array([wire, 0.0, 0.0])

    def ref(gamma: float) -> Ref:
        th = gamma / radius
        ct, st = math.cos(th), math.sin(th)
        psi = th + math.pi / 2
        w = 1.0 / radius                        # psi_L'
        rr = _rz(psi) @ rho
        v, dv = profile(gamma)
        return Ref(p=c + radius * np.array([ct, st, 0.0]) + rr,
                   dp=np.array([-st, ct, 0.0]) + w * _S3 @ rr,
                   ddp=-np.array([ct, st, 0.0]) / radius + w * w * _S3 @ _S3 @ rr,
                   psi=psi, dpsi=w, v=v, dv=dv)
    return ref

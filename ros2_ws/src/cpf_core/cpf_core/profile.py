"""Speed profile v_L(gamma) of the paper's Sec. VII (pure module, no rclpy).

Each phase [gamma_a, gamma_b] goes from V0 to Vf along the quintic Bernstein blend (57)

    v_L = sum_{k=0..2} V0 b_k^5(tau) + sum_{k=3..5} Vf b_k^5(tau),  tau = (gamma - gamma_a) / T,

T = gamma_b - gamma_a, with the derivatives (59) and (60) (with respect to gamma):

    v_L'  = 5/T (Vf - V0) b_2^4(tau)
    v_L'' = 20/T^2 (Vf - V0) (b_1^3(tau) - b_2^3(tau))

Acceleration, cruise (V0 = Vf) and deceleration phases are the same polynomial. Before the first
phase v_L is the first V0; after the last it is the last Vf (the stop phase when that is 0); in
a gap between phases it holds the previous Vf. v_L' and v_L'' vanish at both ends of every phase,
so the profile is C^2. ``eval_third_order`` also gives v_L''' (needed for the exact second derivative of
the tilted formation path).
"""

from __future__ import annotations

import bisect
import math
from math import comb

import numpy as np

__all__ = ['SpeedProfile', 'bernstein']


def bernstein(k: int, n: int, tau):
    """b_k^n(tau) = C(n, k) (1 - tau)^(n - k) tau^k, eq. (58)."""
    return comb(n, k) * (1.0 - tau) ** (n - k) * tau ** k


def _phase_tuple(ph, k: int):
    if isinstance(ph, dict):
        try:
            vals = (ph['gamma_start'], ph['gamma_end'], ph['v_start'], ph['v_end'])
        except KeyError as e:
            raise ValueError(f'profile phase {k} lacks {e.args[0]!r}') from None
    elif hasattr(ph, 'gamma_start'):
        vals = (ph.gamma_start, ph.gamma_end, ph.v_start, ph.v_end)
    else:
        try:
            vals = tuple(ph)
        except TypeError:
            raise ValueError(f'profile phase {k} must be (gamma_start, gamma_end, v_start, v_end), got {ph!r}') from None
        if len(vals) != 4:
            raise ValueError(f'profile phase {k} must be (gamma_start, gamma_end, v_start, v_end), got {ph!r}')
    try:
        vals = tuple(float(v) for v in vals)
    except (TypeError, ValueError):
        raise ValueError(f'profile phase {k} must hold numbers, got {vals!r}') from None
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f'profile phase {k} has a non-finite value: {vals!r}')
    return vals


class SpeedProfile:
    """Piecewise quintic-Bernstein speed profile; ``phases`` = [(gamma_a, gamma_b, V0, Vf), ...].

    Phases must be increasing (gamma_b > gamma_a, each starting at or after the previous end),
    speeds >= 0 and continuous (each V0 equal to the previous Vf).
    """

    def __init__(self, phases):
        try:
            phases = list(phases)
        except TypeError:
            raise ValueError(f'profile must be a list of phases, got {phases!r}') from None
        if not phases:
            raise ValueError('profile must have at least one phase')
        ph = [_phase_tuple(p, k) for k, p in enumerate(phases)]
        for k, (ga, gb, va, vb) in enumerate(ph):
            if not gb > ga:
                raise ValueError(f'profile phase {k}: gamma_end ({gb:g}) must be > gamma_start ({ga:g})')
            if va < 0 or vb < 0:
                raise ValueError(f'profile phase {k}: speeds must be >= 0, got {va:g} -> {vb:g}')
            if k:
                if ga < ph[k - 1][1] - 1e-9:
                    raise ValueError(f'profile phase {k}: gamma_start ({ga:g}) is before the previous '
                                     f'phase\'s gamma_end ({ph[k - 1][1]:g}); phases must be increasing')
                if abs(va - ph[k - 1][3]) > 1e-9:
                    raise ValueError(f'profile phase {k}: v_start ({va:g}) differs from the previous '
                                     f'v_end ({ph[k - 1][3]:g}); the speed must be continuous')
        self.phases = tuple(ph)
        self._starts = [p[0] for p in ph]
        # per phase, for eval_third_order: (gamma_a, gamma_b, V0, Vf, T, 5/T dV, 20/T^2 dV, 60/T^3 dV)
        self._coef = tuple((ga, gb, va, vb, gb - ga, 5.0 / (gb - ga) * (vb - va),
                            20.0 / (gb - ga) ** 2 * (vb - va), 60.0 / (gb - ga) ** 3 * (vb - va))
                           for ga, gb, va, vb in ph)
        self.gamma_end = ph[-1][1]
        self.v_max = max(max(p[2], p[3]) for p in ph)

    def __repr__(self):
        return f'SpeedProfile({list(self.phases)!r})'

    def _locate(self, gamma: float):
        """The phase containing gamma, or the speed held outside all phases."""
        k = bisect.bisect_right(self._starts, gamma) - 1
        if k < 0:
            return None, self.phases[0][2]
        ga, gb, va, vb = self.phases[k]
        if gamma <= gb:
            return self.phases[k], None
        return None, vb

    def eval_third_order(self, gamma: float):
        """(v, v', v'', v''') at gamma (derivatives with respect to gamma)."""
        gamma = float(gamma)
        k = bisect.bisect_right(self._starts, gamma) - 1          # as _locate
        if k < 0:
            return self.phases[0][2], 0.0, 0.0, 0.0
        ga, gb, v0, vf, T, c1, c2, c3 = self._coef[k]
        if not gamma <= gb:                                       # held after the phase
            return vf, 0.0, 0.0, 0.0
        tau = (gamma - ga) / T
        t, u = tau, 1.0 - tau
        t2, u2 = t * t, u * u
        # (57): b_0^5 + b_1^5 + b_2^5 = u^5 + 5 u^4 t + 10 u^3 t^2, and the rest sums to 1 minus it
        low = u2 * u * (u2 + 5.0 * u * t + 10.0 * t2)
        v = v0 * low + vf * (1.0 - low)
        v1 = c1 * (6.0 * u2 * t2)                           # (59): 5/T dV b_2^4
        v2 = c2 * (3.0 * u2 * t - 3.0 * u * t2)             # (60): 20/T^2 dV (b_1^3 - b_2^3)
        v3 = c3 * (1.0 - 6.0 * t + 6.0 * t2)               # d/dgamma of (60): 60/T^3 dV (...)
        return v, v1, v2, v3

    def eval(self, gamma: float):
        """(v_L, dv_L/dgamma, d2v_L/dgamma2) at gamma."""
        v, v1, v2, _ = self.eval_third_order(gamma)
        return v, v1, v2

    def __call__(self, gamma: float) -> float:
        return self.eval_third_order(gamma)[0]

    def eval_array(self, gammas):
        """Vectorised eval: three arrays shaped like ``gammas``."""
        g = np.asarray(gammas, dtype=float)
        v = np.full(g.shape, self.phases[0][2])
        v1 = np.zeros(g.shape)
        v2 = np.zeros(g.shape)
        for k, (ga, gb, v0, vf) in enumerate(self.phases):
            nxt = self.phases[k + 1][0] if k + 1 < len(self.phases) else np.inf
            # hold the end speed after this phase (up to the next one)
            v = np.where((g > gb) & (g < nxt), vf, v)
            m = (g >= ga) & (g <= gb)
            if not np.any(m):
                continue
            T = gb - ga
            tau = (g[m] - ga) / T
            d = vf - v0
            v[m] = v0 + d * (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)
            v1[m] = 30.0 / T * d * tau ** 2 * (1 - tau) ** 2
            v2[m] = 60.0 / T ** 2 * d * tau * (1 - tau) * (1 - 2 * tau)
        return v, v1, v2

"""The largest link delay the coordination law (50) tolerates, from its characteristic equation.

    python analysis/comm_theory.py [--k1 K1 --k2 K2 --k-eta K]

Linearised about coordination, the gamma dynamics of the agents are (Sec. V, with the erratum's
gamma form of (50)) gamma_i'' = -(k_eta + K2) eta_i - K1 (1 + K2) (L gamma)_i. A disagreement
mode of the complete graph of three (eigenvalue -1 of the adjacency, degree 2) with every
neighbour's gamma delayed by tau and predicted to first order (gamma_j(t - tau) + tau
gamma_j'(t - tau), what the receivers do) has the characteristic equation

    s^2 + (k_eta + K2) s + K1 (1 + K2) (2 + e^{-s tau} (1 + tau s)) = 0.

It prints, for the paper's gains and a few smaller ones, the delay at which a root crosses into
the right half-plane, with and without the prediction (without it, the delayed neighbours weigh
less than the agent's own undelayed term, and the loop is stable for every delay, at the price
of a lag of gamma_dot tau). A bisection over tau on roots found by Newton's method from a grid.
"""
from __future__ import annotations

import argparse
import cmath


def rightmost_root(c: float, g: float, tau: float, predict: bool) -> float:
    def f(s):
        return s * s + c * s + g * (2.0 + cmath.exp(-s * tau) * ((1.0 + tau * s) if predict else 1.0))
    best = -float('inf')
    for re in range(-60, 41, 4):
        for im in range(0, 401, 10):
            z = complex(re, im)
            try:
                for _ in range(60):
                    fz = f(z)
                    d = (f(z + 1e-6) - fz) / 1e-6
                    if d == 0 or abs(z) > 1e4 or z.real < -500:
                        break
                    z -= fz / d
                if abs(z) < 1e4 and z.real > -500 and abs(f(z)) < 1e-6:
                    best = max(best, z.real)
            except (OverflowError, ZeroDivisionError):
                continue
    return best


def delay_margin(k1: float, k2: float, k_eta: float = 20.0, predict: bool = True, tau_max: float = 2.0):
    """[s] the delay at which the coordination loses stability (None: stable up to tau_max)."""
    c, g = k_eta + k2, k1 * (1.0 + k2)
    if rightmost_root(c, g, tau_max, predict) < 0:
        return None
    lo, hi = 1e-4, tau_max
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rightmost_root(c, g, mid, predict) < 0 else (lo, mid)
    return lo


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--k1', type=float, action='append')
    ap.add_argument('--k2', type=float, action='append')
    ap.add_argument('--k-eta', type=float, default=20.0)
    a = ap.parse_args(argv)
    pairs = list(zip(a.k1, a.k2)) if a.k1 and a.k2 else [(30.0, 30.0), (5.0, 5.0), (3.0, 10.0), (2.0, 10.0)]
    print('| K1 | K2 | largest delay, with the first-order prediction [s] | without it [s] |')
    print('|---|---|---|---|')
    for k1, k2 in pairs:
        m1, m0 = delay_margin(k1, k2, a.k_eta, True), delay_margin(k1, k2, a.k_eta, False)
        fmt = lambda m: '> 2' if m is None else f'{m:.3f}'  # noqa: E731
        print(f'| {k1:g} | {k2:g} | {fmt(m1)} | {fmt(m0)} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

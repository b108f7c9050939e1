"""The load's swing under today's law and under a load-aware outer loop: a linearised model of one
horizontal axis about hover (docs/load_control.md derives it; issue 30). Pure numpy/scipy.

    python analysis/load_swing_theory.py [--scenario FILE] [--figure] [--out PNG]

Numbers: the scenario (paper.yaml by default, load_scenario), the controller's TENSION_YIELD,
config/gust.yaml's push. Models of the axis e (east, the issue's push): ``reduced``, the load's x and
the UAVs' y across their wires, rigid attitude loop (ds: the references' shift, dt: the formation's tilt),
    Mx x'' + Cx x' + Ks (x - ds) + Kg (x - y) = F,   m y'' + c y' + k (y - ds) + kw (y - x) = (k + kw) nu dt;
``full``, the N UAVs and the load in 3-D, the wires as constraints, optionally each UAV's attitude loop
as a 2nd-order lag on its horizontal force (without it, its e-axis modes are the reduced model's).
The outer loop: delta = -(kP e + kD e' + kI int e) [m of UAV motion], e the load's error along e, routed
('channel') to the shift, the tilt (every UAV moves delta horizontally, its designed wire direction
turns with it), 'mixed' (the design: P and D shift, I tilts), or 'both' (gains a pair of (kP, kD, kI),
the shift's and the tilt's: the agents' tilt law with its shift, agent_gains). Prints the table of the doc.
"""
from __future__ import annotations

import argparse
import math
import os

import numpy as np
from scipy.linalg import block_diag, eig, expm, null_space
from scipy.optimize import brentq

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIGURE = os.path.join(ROOT, 'analysis', 'results', 'load_swing_theory.png')
EAST = np.array([0.0, 1.0, 0.0])
STEADY_PUSH = 0.5            # [N] issue 30's steady push on the load (its targets' second row)
CROSSOVER_FRACTION = 0.2     # the design rule: crossover at this fraction of the attitude loop's frequency,
PHASE_MARGIN_DEG = 60.0      # this phase margin there,
INTEGRAL_FACTOR = 5.0        # and kI = kP wc / this (the integral's corner a factor 5 below the crossover)


def model_params(scenario=None, axis=EAST, uav_count=None) -> dict:
    """The model's numbers from a Scenario, a scenario file or None (paper.yaml)."""
    from cpf_agent.controller import TENSION_YIELD
    from cpf_core.scenario import Scenario, load_scenario
    s = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, uav_count=uav_count)
    u = s.uavs[0]
    if any((v.mass, tuple(v.drag), v.att_natural_frequency) != (u.mass, tuple(u.drag), u.att_natural_frequency)
           for v in s.uavs) or np.ptp(u.drag) > 0 or np.ptp(s.wire_lengths) > 0 or np.ptp(s.mu) > 0:
        raise ValueError('the model needs equal UAVs with isotropic drag, equal wires at one elevation')
    return derived(dict(N=s.n, m=u.mass, d=float(u.drag[0]), kp=s.gains['kp'], kd=s.gains['kd'],
                        kappa=TENSION_YIELD, ml=s.load_mass, L=float(s.wire_lengths[0]), mu=float(s.mu[0]),
                        l=np.array(s.l, float), g=s.gravity, wn=u.att_natural_frequency,
                        zeta_att=u.att_damping_ratio, dt=s.dt, axis=np.asarray(axis, float)))


def derived(P: dict) -> dict:
    """The constants of the reduced model (docs/load_control.md, "The model")."""
    P = dict(P)
    n, mu, L = P['N'], P['mu'], P['L']
    P['U'] = U = np.array([[math.cos(mu) * math.cos(a), math.cos(mu) * math.sin(a), -math.sin(mu)] for a in P['l']])
    P['a'] = U @ P['axis']                               # u_i . e
    if np.linalg.norm(U[:, :2].sum(0)) > 1e-9 or np.linalg.norm(np.cross(P['a'] @ U, P['axis'])) > 1e-9:
        raise ValueError('the formation must hold equal tensions in hover and move the load along e only')
    P['k'] = 1.0 + P['kp'] * (P['kd'] + P['d'])          # [N/m] each UAV's spring to its reference
    P['c'] = P['m'] * P['kp'] + P['kd'] + P['d']         # [N s/m] its damper
    P['T0'] = P['ml'] * P['g'] / (n * math.sin(mu))      # [N] the hover tension
    P['kw'] = P['T0'] / L                                # [N/m] a wire's lateral (gravity) stiffness
    P['S'] = float(np.sum(P['a'] ** 2))                  # sum (u_i . e)^2 = N cos^2(mu) / 2 for N >= 3
    y = 1.0 + P['kappa']
    P['Mx'] = P['ml'] + P['S'] * P['m'] / y              # [kg] the load and the UAVs it drags along the wires
    P['Cx'], P['Ks'] = P['S'] * P['c'] / y, P['S'] * P['k'] / y    # [N s/m], [N/m]: the UAVs along the wires
    P['Kg'] = (n - P['S']) * P['kw']                     # [N/m] gravity, through the wires' angles
    P['nu'], P['h'] = n / (n - P['S']), L * math.sin(mu)          # h [m]: the UAVs' height above the load
    P['K'] = P['Ks'] + P['Kg'] * P['k'] / (P['k'] + P['kw'])     # [N/m] the load's static stiffness
    P['L_eff'] = P['ml'] * P['g'] / P['K']                      # [m] lean = L_eff F / (m_l g)
    return P


def reduced(P: dict, channel: str = 'shift'):
    """(A, b_delta, b_F, c_x, c_v) on the state [x, x', y, y'], the outer loop open."""
    m, c, k, kw, Mx = P['m'], P['c'], P['k'], P['kw'], P['Mx']
    A = np.array([[0, 1, 0, 0],
                  [-(P['Ks'] + P['Kg']) / Mx, -P['Cx'] / Mx, P['Kg'] / Mx, 0],
                  [0, 0, 0, 1],
                  [kw / m, 0, -(k + kw) / m, -c / m]], float)
    b = {'shift': [0, P['Ks'] / Mx, 0, k / m], 'tilt': [0, 0, 0, (k + kw) * P['nu'] / m], 'none': [0] * 4}
    return A, np.array(b[channel], float), np.array([0, 1 / Mx, 0, 0]), np.eye(4)[0], np.eye(4)[1]


def full(P: dict, channel: str = 'shift', lag: bool = False):
    """(A, b_delta, b_F, c_x, c_v) of the 3-D model on the constraint set; with lag, each UAV's
    horizontal control force follows its command through the attitude loop (state: forces, rates)."""
    N, m, ml, U, L, kap = P['N'], P['m'], P['ml'], P['U'], P['L'], P['kappa']
    e, n = P['axis'], 3 * N + 3
    Mi = np.diag([1 / m] * 3 * N + [1 / ml] * 3)
    Kg, G = np.zeros((n, n)), np.zeros((N, n))           # T0 (I - u u^T) / L; u_i . (dp_i - dp_l) = 0
    Bw, Bk = np.zeros((n, N)), np.zeros((n, N))          # a tension change dT_i on the bodies; the yield's
    R = np.zeros(n)                                      # the UAVs' reference move per metre of delta
    for i in range(N):
        ui, a, b = U[i], slice(3 * i, 3 * i + 3), slice(3 * N, n)
        W = (np.eye(3) - np.outer(ui, ui)) * P['kw']
        Kg[a, a] += W; Kg[a, b] -= W; Kg[b, a] -= W; Kg[b, b] += W
        G[i, a], G[i, b] = ui, -ui
        Bw[a, i], Bw[b, i], Bk[a, i] = -ui, ui, -kap * ui
        if channel == 'shift':
            R[a] = e
        elif channel == 'tilt':                          # about the horizontal axis e3 x e, through the load
            R[a] = -np.cross(np.cross([0.0, 0.0, 1.0], e), L * ui) / P['h']
    uav = np.diag([1.0] * 3 * N + [0.0] * 3)
    Fc = np.hstack([-P['k'] * uav, -P['c'] * uav])       # -k q_i - c q_i'
    Fd = (P['k'] + (P['kw'] if channel == 'tilt' else 0.0)) * R    # + k R delta (+ the turned wire force)
    H = np.eye(n)[[3 * i + j for i in range(N) for j in (0, 1)]]   # the UAVs' horizontal forces
    Fe = np.zeros(n); Fe[3 * N:] = e
    nf = 2 * N if lag else 0
    imm = np.eye(n) - H.T @ H if lag else np.eye(n)      # the part of the control force that acts at once
    Bi = Bw + imm @ Bk
    S = np.linalg.solve(G @ Mi @ Bi, G @ Mi)             # dT = -S f: the constraints' multipliers
    X = np.hstack([np.hstack([-Kg, 0 * Kg]) + imm @ Fc, H.T if lag else np.zeros((n, 0)), np.zeros((n, nf))])
    nx = 2 * n + 2 * nf
    A = np.zeros((nx, nx)); A[:n, n:2 * n] = np.eye(n); A[n:2 * n] = Mi @ (X - Bi @ S @ X)

    def inp(f):                                          # a force f (n,) that acts at once
        v = np.zeros(nx); v[n:2 * n] = Mi @ (f - Bi @ S @ f); return v
    bF, bd = inp(Fe), inp(imm @ Fd)
    if lag:
        w2 = P['wn'] ** 2
        A[2 * n:2 * n + nf, 2 * n + nf:] = np.eye(nf)
        A[2 * n + nf:] = w2 * H @ (np.hstack([Fc, np.zeros((n, 2 * nf))]) - Bk @ S @ X)
        A[2 * n + nf:, 2 * n:2 * n + nf] -= w2 * np.eye(nf)
        A[2 * n + nf:, 2 * n + nf:] -= 2 * P['zeta_att'] * P['wn'] * np.eye(nf)
        bF[2 * n + nf:] = -w2 * H @ Bk @ S @ Fe
        bd[2 * n + nf:] = w2 * H @ (Fd - Bk @ S @ imm @ Fd)
    T = block_diag(null_space(G), null_space(G), np.eye(2 * nf))
    cx, cv = np.eye(nx)[3 * N:n].T @ e, np.eye(nx)[n + 3 * N:2 * n].T @ e    # the load's position, velocity
    return T.T @ A @ T, T.T @ bd, T.T @ bF, cx @ T, cv @ T


def split(gains, channel):
    """((kP, kD, kI) on the shift, on the tilt) for the channel."""
    z = (0.0, 0.0, 0.0)
    if channel == 'both':
        return tuple(gains[0]), tuple(gains[1])
    return {'shift': (tuple(gains), z), 'tilt': (z, tuple(gains)), 'none': (z, z),
            'mixed': ((gains[0], gains[1], 0.0), (0.0, 0.0, gains[2]))}[channel]


def closed_loop(P, gains=(0.0, 0.0, 0.0), channel='mixed', model='reduced', lag=False, high_pass=0.0):
    """(A, b_F, c_x) of the closed loop on [plant state, int e, slow(e)] (int e only with kI; slow(e), a
    low-pass of time constant ``high_pass`` [s], only with high_pass > 0: the shift's kP then acts on
    e - slow(e), as the agents' shift does with ``share``)."""
    mk = (lambda ch: reduced(P, ch)) if model == 'reduced' else (lambda ch: full(P, ch, lag))
    A, _, bF, cx, cv = mk('none')
    n = len(A)
    Acl = np.zeros((n + 2,) * 2)
    Acl[:n, :n], Acl[n, :n] = A, cx
    if high_pass > 0.0:
        Acl[n + 1, :n], Acl[n + 1, n + 1] = cx / high_pass, -1.0 / high_pass
    for ch, (kP, kD, kI) in zip(('shift', 'tilt'), split(gains, channel)):
        b = mk(ch)[1]
        Acl[:n, :n] -= np.outer(b, kP * cx + kD * cv)
        Acl[:n, n] -= kI * b
        if ch == 'shift' and high_pass > 0.0:
            Acl[:n, n + 1] += kP * b
    keep = list(range(n)) + ([n] if any(g[2] for g in split(gains, channel)) else []) + \
        ([n + 1] if high_pass > 0.0 else [])
    extra = [0.0] * (len(keep) - n)
    return Acl[np.ix_(keep, keep)], np.append(bF, extra), np.append(cx, extra)


def modes(A, b=None, c=None, tol=1e-7):
    """The eigenvalues, slowest first; with b and c only those that b excites and c sees (residue
    above tol of the largest): the axis's modes, not the other axis's or the formation's other motions."""
    ev, W, V = eig(A, left=True, right=True)
    if b is not None:
        r = np.abs(c @ V) * np.abs(W.conj().T @ b) / np.abs(np.sum(W.conj() * V, axis=0))
        ev = ev[r > tol * r.max()]
    return ev[np.argsort(-ev.real)]


def swing(A, b=None, c=None):
    """(natural frequency [rad/s], damping ratio, damped period [s]) of the slowest oscillatory mode."""
    z = max([z for z in modes(A, b, c) if z.imag > 1e-9], key=lambda v: v.real)
    return abs(z), -z.real / abs(z), 2 * math.pi / z.imag


def tensions(P, x, xd, xdd, ds=0.0):
    """The tension changes dT_i [N] (reduced model) for the load's x, x', x'' and the shift ds."""
    y = 1.0 + P['kappa']
    return -np.multiply.outer(np.asarray(P['m'] / y * xdd + P['c'] / y * xd + P['k'] / y * (x - ds)), P['a'])


def plant_tf(P, channel, model='reduced', lag=False):
    """s -> x(s) / delta(s) of the channel, the outer loop open."""
    A, b, _, cx, _ = reduced(P, channel) if model == 'reduced' else full(P, channel, lag)
    return lambda s: complex(cx @ np.linalg.solve(s * np.eye(len(A)) - A, b))


def loop_tf(P, gains, channel='mixed', model='reduced', lag=False, high_pass=0.0):
    """s -> L(s): the sum over the channels of C(s) P(s), C = kP + kD s + kI / s; with ``high_pass`` T > 0
    the shift's kP is kP T s / (1 + T s) (closed_loop's)."""
    parts = [(plant_tf(P, ch, model, lag), g, ch == 'shift' and high_pass > 0.0)
             for ch, g in zip(('shift', 'tilt'), split(gains, channel)) if any(g)]
    hp = lambda s, on: high_pass * s / (1.0 + high_pass * s) if on else 1.0
    return lambda s: sum((g[0] * hp(s, on) + g[1] * s + g[2] / s) * p(s) for p, g, on in parts)


def margins(L, w=np.logspace(-3, 3, 4000)):
    """(phase margin [deg], crossover [rad/s], delay margin [s], gain margin [-]): the least delay PM/wc
    over the gain crossovers; the least 1/|L| over the crossings of the negative real axis inside it."""
    Lw = np.array([L(1j * v) for v in w])
    dm = (math.inf, math.nan, math.inf)
    for i in np.nonzero(np.diff(np.sign(np.abs(Lw) - 1.0)))[0]:
        wc = brentq(lambda v: abs(L(1j * v)) - 1.0, w[i], w[i + 1])
        pm = (math.pi + np.angle(L(1j * wc))) % (2 * math.pi)
        dm = min(dm, (math.degrees(pm), wc, pm / wc), key=lambda r: r[2])
    gm = math.inf
    for i in np.nonzero(np.diff(np.sign(Lw.imag)) * (Lw.real[:-1] < 0))[0]:
        v = brentq(lambda s: L(1j * s).imag, w[i], w[i + 1])
        if abs(L(1j * v)) < 1.0:
            gm = min(gm, 1.0 / abs(L(1j * v)))
    return dm + (gm,)


def routh_stable(coef) -> bool:
    """Routh-Hurwitz on a0 s^n + ... + an: every coefficient and every leading minor of the Hurwitz
    matrix > 0 (s scaled by (an/a0)^(1/n) first, so that the minors stay in range)."""
    a, n = np.asarray(coef, float) / coef[0], len(coef) - 1
    if not np.all(a > 0):
        return False
    a = a / (a[-1] ** (1.0 / n)) ** np.arange(n + 1)
    H = np.array([[a[2 * j - i + 1] if 0 <= 2 * j - i + 1 <= n else 0.0 for j in range(n)] for i in range(n)])
    return all(np.linalg.det(H[:i, :i]) > 0 for i in range(1, n + 1))


routh = lambda A: routh_stable(np.real(np.poly(A)))                 # the stability of A, two ways
eig_stable = lambda A: max(np.linalg.eigvals(A).real) < 0


def bound(stable, lo, hi, tol=1e-7):
    """The largest value in [lo, hi] that keeps stable(value) (stable(lo) holds), by bisection."""
    if stable(hi):                                       # no limit in [lo, hi]
        return math.inf
    while hi - lo > tol * max(1.0, hi):
        lo, hi = ((lo + hi) / 2, hi) if stable((lo + hi) / 2) else (lo, (lo + hi) / 2)
    return lo


def p_limit(P, channel, model='reduced', lag=False, how='eig', hi=200.0):
    """The proportional-only outer gain kP [m/m] at which the closed loop loses stability."""
    ok = routh if how == 'routh' else eig_stable
    return bound(lambda kP: ok(closed_loop(P, (kP, 0.0, 0.0), channel, model, lag)[0]), 0.0, hi)


def p_limit_freq(P, channel, model='reduced', lag=False, tau=0.0, w=np.logspace(-2, 3, 10000)):
    """The same from P(jw) e^(-jw tau): min 1/|P| where it crosses the negative real axis (or inf)."""
    p = plant_tf(P, channel, model, lag)
    Pw = np.array([p(1j * v) for v in w]) * np.exp(-1j * w * tau)
    i = np.nonzero(np.diff(np.sign(Pw.imag)) * (Pw.real[:-1] < 0))[0]
    return float(np.min(1.0 / np.abs(Pw[i]))) if len(i) else math.inf


def p_limit_tilt_formula(P) -> float:
    """The tilt's P-only limit: Routh-Hurwitz on Delta(s) + N kw (k + kw) kP, b3 b2 b1 = b1^2 b4 + b3^2 b0."""
    D = np.polymul([P['Mx'], P['Cx'], P['Ks'] + P['Kg']], [P['m'], P['c'], P['k'] + P['kw']])
    D[-1] -= P['Kg'] * P['kw']
    b4, b3, b2, b1, b0 = D
    return ((b3 * b2 * b1 - b1 ** 2 * b4) / b3 ** 2 - b0) / (P['N'] * P['kw'] * (P['k'] + P['kw']))


def agent_gains(P, kp, kd, ki, shift_kp=0.0, shift_kd=0.0) -> tuple:
    """The 'both' channel's gains of the agents' tilt law (load_control's kp [1/s^2], kd [1/s], ki [1/s^3],
    b = kp e + kd e' + ki int e, a tilt b / g: k = (h / g) x each) with its shift (shift_kp [m/m] and
    shift_kd [s] move the references by -(shift_kp e + shift_kd e'): the shift channel's kP and kD)."""
    r = P['h'] / P['g']
    return (float(shift_kp), float(shift_kd), 0.0), (r * kp, r * kd, r * ki)


def sensitivity(L, w: float) -> float:
    """|1 / (1 + L(j w))|: how much of an outside force at w [rad/s] the loop leaves of the load's open-loop lean."""
    return abs(1.0 / (1.0 + L(1j * w)))


def design(P, channel='mixed', model='full', lag=True):
    """The rule: wc = CROSSOVER_FRACTION x the attitude loop's natural frequency, kI = kP wc /
    INTEGRAL_FACTOR, and kP, kD from L(j wc) = -exp(j PM). Returns (kP [m/m], kD [s], kI [1/s])."""
    wc, r = CROSSOVER_FRACTION * P['wn'], CROSSOVER_FRACTION * P['wn'] / INTEGRAL_FACTOR
    ps, pt = (plant_tf(P, ch, model, lag)(1j * wc) for ch in ('shift', 'tilt'))
    p, q = {'mixed': (ps, pt), 'shift': (ps, ps), 'tilt': (pt, pt)}[channel]   # (P of kP, kD; P of kI)
    c0, c1 = p - 1j * q * r / wc, 1j * wc * p                                   # L = kP c0 + kD c1
    t = -np.exp(1j * math.radians(PHASE_MARGIN_DEG))
    kP, kD = np.linalg.solve([[c0.real, c1.real], [c0.imag, c1.imag]], [t.real, t.imag])
    return float(kP), float(kD), float(kP * r)


def response(A, bF, t, f):
    """The states (len(t), n) under the force f(t) [N] (held over each step of the uniform t), from rest."""
    n, X = len(A), [np.zeros(len(A))]
    E = expm(np.block([[A, bF[:, None]], [np.zeros((1, n + 1))]]) * (t[1] - t[0]))
    for fk in f[:-1]:
        X.append(E[:n, :n] @ X[-1] + E[:n, n] * fk)
    return np.array(X)


def settle(t, x, frac=0.05):
    """(peak |x| [m], its time [s], the time after which |x - x_end| < frac x peak [s])."""
    i = int(np.argmax(np.abs(x)))
    out = np.nonzero(np.abs(x - x[-1]) > frac * abs(x[i]))[0]
    return abs(x[i]), t[i], t[out[-1] + 1] if len(out) else 0.0


# The pair after a loss (docs/load_control.md, "Two after a loss"): the agents' b = pair_kp e [m/s^2] on
# the pair's frame is the tilt channel with kP = (h / g) pair_kp. Its rule: the most negative pair_kp
# on a grid of PAIR_STEP whose slowest mode decays at least at ln(LOSS_PEAK / LOSS_BOUND) / LOSS_AFTER,
# the rate that takes the first swing of a loss within the bound 10 s after it.
LOSS_PEAK, LOSS_BOUND, LOSS_AFTER = 1.5, 0.05, 10.0   # [m] the first swing, [m] the bound, [s] after
PAIR_STEP = 0.5                                         # [1/s^2]


def pair_decays(P2, pair_kp: float) -> tuple:
    """(the swing mode's decay rate, the slowest mode's) [1/s] of the pair P2 (model_params with
    uav_count=2, the axis across the pair) under the agents' b = pair_kp e, attitude lag in."""
    A, b, c = closed_loop(P2, (pair_kp * P2['h'] / P2['g'], 0.0, 0.0), 'tilt', 'full', True)
    ev = modes(A, b, c)
    return -max(z.real for z in ev if abs(z.imag) > 1e-9), -max(ev.real)


def pair_design(P2) -> tuple:
    """(pair_kp [1/s^2], pair_delay [s], the required decay [1/s]): the rule above, and half the
    open pair's swing period (the law waits out the first swing, which a negative gain would widen)."""
    rate = math.log(LOSS_PEAK / LOSS_BOUND) / LOSS_AFTER
    grid = -PAIR_STEP * np.arange(1, math.floor(P2['K'] / P2['ml'] / PAIR_STEP) + 1)   # down to the static limit
    kp = float(min((k for k in grid if pair_decays(P2, k)[1] >= rate), default=0.0))
    w, _, period = swing(*closed_loop(P2, channel='none', model='full', lag=True))
    return kp, round(period / 2.0, 1), rate


def release_swing(P2, offset: float, move_time: float, accel: float | None = None, dt: float = 1e-3) -> float:
    """[m] the largest distance of the load from its path point after a loss, in the pendulum of the
    pair (its open swing frequency w, P2): at the loss the pair's vertical plane is ``offset`` [m]
    from the load (the lost wire pulled it back there), and the pair moves it onto the load's path
    point over ``move_time`` [s], by the re-plan's quintic smoothstep, or with ``accel`` [m/s^2] by
    the fastest move at that acceleration (bang-bang; move_time is then that move's). The load:
    x'' = -w^2 (x - x_s(t)), from rest at 0 with x_s(0) = -offset, over 20 s."""
    w = swing(*closed_loop(P2, channel='none', model='full', lag=True))[0]
    if accel is not None:
        move_time = 2.0 * math.sqrt(offset / accel)
    x = v = peak = 0.0
    for k in range(int(20.0 / dt)):
        u = min(1.0, k * dt / move_time) if move_time > 0 else 1.0
        if accel is None:
            s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        else:
            s = 2.0 * u * u if u < 0.5 else 1.0 - 2.0 * (1.0 - u) ** 2
        v += -w * w * (x + offset * (1.0 - s)) * dt
        x += v * dt
        peak = max(peak, abs(x))
    return peak


def results(P, scenario=None) -> dict:
    """Every number of the table: today's law (gains 0) and the design, per model."""
    from cpf_core.scenario import load_scenario
    g, t = design(P), np.linspace(0.0, 30.0, 3001)
    p = load_scenario(os.path.join(ROOT, 'config', 'gust.yaml')).disturbance.pushes[0]
    fg = np.array([p.magnitude(v - 0.5 + p.start) for v in t])     # gust.yaml's push, from t = 0.5 s
    out = {'gains': g, 'gust': (p.amplitude, p.duration), 'P': P}
    for name, gains, ch in (('today', (0.0, 0.0, 0.0), 'none'), ('design', g, 'mixed')):
        r = {}
        for key, model, lag in (('rigid', 'reduced', False), ('lag', 'full', True)):
            A, bF, cx = closed_loop(P, gains, ch, model, lag)
            ev, Xg = modes(A, bF, cx), response(A, bF, t, fg)
            r[key] = dict(swing=swing(A, bF, cx), zmin=min(-ev.real / np.abs(ev)), decay=-ev[0].real,
                          step=settle(t, response(A, bF, t, np.full(len(t), STEADY_PUSH)) @ cx),
                          gust=np.max(np.abs(Xg @ cx)))
            if key == 'rigid':                                # the gust's tension spread, reduced model
                x, xd, xdd = Xg[:, 0], Xg[:, 1], (Xg @ A.T + np.outer(fg, bF))[:, 1]
                dT = tensions(P, x, xd, xdd, -(gains[0] * x + gains[1] * xd))
                r['gust_spread'] = np.max(dT.max(1) - dT.min(1)) / P['T0']
        A, bF, cx = closed_loop(P, gains, ch)                 # the steady push, reduced model
        X = -np.linalg.solve(A, bF) * STEADY_PUSH           # the steady state
        ds, dt = -gains[0] * X[0], -gains[2] * X[-1]     # the shift and the tilt's UAV move [m]
        dT = tensions(P, X[0], 0.0, 0.0, ds)
        r.update(lean=X[0], spread=(dT.max() - dT.min()) / P['T0'], move=dt, tilt=math.degrees(-dt / P['h']))
        if ch == 'mixed':                                   # margins; Routh-Hurwitz bound on kI at kP, kD
            r['margins'] = margins(loop_tf(P, gains, ch, 'full', True))
            r['kI_max'] = [bound(lambda v: stable(closed_loop(P, (gains[0], gains[1], v), ch, *mo)[0]), 1e-9, 1e3)
                           for mo, stable in ((('reduced', False), routh), (('full', True), eig_stable))]
        out[name] = r
    out['plimit'] = {ch: (p_limit(P, ch), p_limit(P, ch, 'full', True),
                          p_limit_freq(P, ch, 'full', True, tau=1.5 * P['dt'])) for ch in ('shift', 'tilt')}
    P2 = model_params(scenario, axis=P['axis'], uav_count=2)
    out['pair'] = (swing(*closed_loop(P2, channel='none', model='full', lag=True)),
                   math.sqrt(P['g'] / P2['h']))
    kp2, delay2, rate = pair_design(P2)
    lc = load_scenario(scenario).load_control                # the team's gains, on the pair
    team = (lc.kp, lc.kd, lc.ki)
    r = P2['h'] / P2['g']
    out['pair_law'] = dict(kp=kp2, delay=delay2, rate=rate, decays=pair_decays(P2, kp2), team=team,
                           team_gains=max(np.linalg.eigvals(closed_loop(P2, tuple(r * np.asarray(team)),
                                                                        'tilt', 'full', True)[0]).real),
                           static_limit=-P2['K'] / P2['ml'])
    return out


def table(R) -> str:
    """The results table (markdown) of docs/load_control.md."""
    P, g, T, D, cm = R['P'], R['gains'], R['today'], R['design'], lambda v: f'{100 * abs(v):.2f} cm'
    pm, wc, dm, gm = D['margins']
    f = lambda r, k: '{:.2f} rad/s, ζ {:.2f}, period {:.2f} s'.format(*r[k]['swing'])
    st = lambda r: f"{cm(r['step'][0])} at {r['step'][1]:.2f} s, within 5 % from {r['step'][2]:.1f} s"
    gu = lambda r: f"{cm(r['lag']['gust'])}; {100 * r['gust_spread']:.0f} %"
    rows = [('outer gains kP, kD, kI', '–', f'{g[0]:.2f}, {g[1]:.3f} s, {g[2]:.2f} /s (P, D shift; I tilts)'),
            ('slowest oscillatory mode, rigid attitude loop', f(T, 'rigid'), f(D, 'rigid')),
            ('slowest oscillatory mode, attitude lag', f(T, 'lag'), f(D, 'lag')),
            ('least damping ratio of the axis (attitude lag)', *(f"{r['lag']['zmin']:.2f}" for r in (T, D))),
            ('slowest decay rate (attitude lag)', *(f"{r['lag']['decay']:.2f} /s" for r in (T, D))),
            (f'steady lean under {STEADY_PUSH:g} N', f"{cm(T['lean'])} (L_eff {P['L_eff']:.3f} m)", cm(D['lean'])),
            (f'tension spread under {STEADY_PUSH:g} N east', *(f"{100 * r['spread']:.1f} %" for r in (T, D))),
            (f'UAVs\' steady move (tilt) under {STEADY_PUSH:g} N', '0', f"{cm(D['move'])} ({D['tilt']:.2f}°)"),
            (f'step of {STEADY_PUSH:g} N: peak (attitude lag)', st(T['lag']), st(D['lag'])),
            ('gust.yaml ({:g} N, {:g} s): peak error (lag); peak spread (rigid)'.format(*R['gust']), gu(T), gu(D)),
            ('margins (attitude lag)', '–', f'phase {pm:.0f}° at {wc:.2f} rad/s, delay {1000 * dm:.0f} ms, '
                                            f'gain ×{gm:.1f}'),
            ('stable for kI below (kP, kD held)', '–',
             '{:.1f} /s (rigid, Routh-Hurwitz), {:.1f} /s (lag, eigenvalues)'.format(*D['kI_max']))]
    lines = ['| quantity | today\'s law | outer loop (design) |', '|---|---|---|']
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows] + [
        '', '| P-only outer loop (delta = -kP e), unstable from kP [m/m] = | rigid attitude | attitude lag | '
        f'attitude lag + {1500 * P["dt"]:.0f} ms |', '|---|---|---|---|']
    lines += [f'| {ch} | {a:.2f} | {b:.2f} | {c:.2f} |' for ch, (a, b, c) in R['plimit'].items()]
    (w, z, per), w0 = R['pair']
    q = R['pair_law']
    return '\n'.join(lines + ['', f'Two UAVs (N = 2, the survivors of one loss): the swing across the pair is '
                              f'{w:.2f} rad/s (sqrt(g / (L sin mu)) = {w0:.2f}), ζ {z:.3f}, period {per:.2f} s. '
                              f'The team\'s gains (kp, kd, ki = {", ".join(f"{v:g}" for v in q["team"])}) on the pair: '
                              f'unstable (a mode at {q["team_gains"]:+.2f} /s). The pair\'s law b = pair_kp e: '
                              f'pair_kp {q["kp"]:g} 1/s² (decay {q["decays"][1]:.2f} /s, the swing\'s {q["decays"][0]:.2f} /s, '
                              f'needed {q["rate"]:.2f} /s; statically unstable below {q["static_limit"]:.2f}), '
                              f'pair_delay {q["delay"]:g} s.'])


def figure(P, R, path) -> None:
    """(a) the root locus of the design's gains scaled by 0 ... 1.3 x its gain margin; (b) the least
    damping ratio over (kP, kD) with kI = kP wc / INTEGRAL_FACTOR, and the stability boundary."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    g, gm = np.array(R['gains']), R['design']['margins'][3]
    ax = lambda gains: modes(*closed_loop(P, tuple(gains), 'mixed', 'full', True))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5.5))
    for s in np.linspace(0.0, 1.3 * gm, 120):
        ev = ax(s * g)
        a1.plot(ev.real, ev.imag, '.', ms=2, color=plt.cm.viridis(s / (1.3 * gm)))
    for s, mk, col, lab in ((0.0, 'x', 'k', "today's law"), (1.0, 'o', 'k', 'design'), (gm, 's', 'r', 'gain margin')):
        ev = ax(s * g)
        a1.plot(ev.real, ev.imag, mk, mfc='none', color=col, label=lab)
    a1.plot([0, -14], [0, 14.28], 'k:', lw=0.8, label='ζ = 0.7')
    a1.axvline(0.0, color='r', lw=0.8)
    a1.set(xlim=(-14, 2), ylim=(0, 20), xlabel='Re [1/s]', ylabel='Im [rad/s]',
           title='(a) modes of the axis, gains s × design, s = 0 … 1.3 × gain margin')
    kp, kd, r_i = np.linspace(0, 20, 41), np.linspace(0, 2.5, 41), CROSSOVER_FRACTION * P['wn'] / INTEGRAL_FACTOR
    zeta = lambda ev: min(-ev.real / np.abs(ev))
    Z = np.array([[zeta(ax((a, b, a * r_i))) for a in kp] for b in kd])
    c = a2.contourf(kp, kd, np.clip(Z, -0.3, 1.0), levels=np.linspace(-0.3, 1.0, 27), cmap='RdYlGn')
    a2.contour(kp, kd, Z, levels=[0.0], colors='k', linewidths=2)
    a2.contour(kp, kd, Z, levels=[0.5, 0.7], colors='k', linewidths=0.8, linestyles=':')
    a2.plot(g[0], g[1], 'ko', mfc='w', label='design')
    fig.colorbar(c, ax=a2, label='least damping ratio of the axis (< 0: unstable)')
    a2.set(xlabel='kP [m/m] (shift)', ylabel='kD [s] (shift)',
           title=f'(b) kI = kP × {r_i:g} /s (tilt); bold: stability boundary; dotted: ζ 0.5, 0.7')
    for a in (a1, a2):
        a.legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='load_swing_theory', description=' '.join(__doc__.splitlines()[:2]))
    ap.add_argument('--scenario', default=None, help='scenario YAML over paper.yaml (default: paper.yaml)')
    ap.add_argument('--figure', action='store_true', help='write the figure (to --out)')
    ap.add_argument('--out', default=FIGURE, help='the figure\'s path (default: %(default)s)')
    a = ap.parse_args(argv)
    P = model_params(a.scenario)
    R = results(P, a.scenario)
    print(table(R))
    if a.figure:
        figure(P, R, a.out)
        print(f'\nwrote {a.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

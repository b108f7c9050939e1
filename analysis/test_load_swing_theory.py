"""analysis/load_swing_theory.py against analytic answers (docs/load_control.md): the reduced model
is the 3-D model's axis, a rigid pair swings at sqrt(g / L_eff), a steady push leans the load by the
force balance, Routh-Hurwitz bounds equal the eigenvalues' crossing, the delay margin is PM / wc and a
delay of it destabilises, the design meets its rule. Pure and fast, in the style of python-control's
margin_test.py. The numbers are the scenario's (cpf_core.scenario.load_scenario)."""
import math
import os

import numpy as np
import pytest
from scipy.signal import tf2ss

from cpf_core.scenario import load_scenario
from cpf_tools import doc_blocks

lst = doc_blocks.load_script('analysis/load_swing_theory.py')
GAINS = [(0.0, 0.0, 0.0), (2.0, 0.3, 0.0), (1.0, 0.2, 0.8), (5.0, 0.75, 5.0)]


@pytest.fixture(scope='module')
def P():
    return lst.model_params(load_scenario())


@pytest.fixture(scope='module')
def design(P):
    return lst.design(P)


def sorted_modes(ev):
    return np.array(sorted(ev, key=lambda z: (round(z.real, 6), round(z.imag, 6))))


@pytest.mark.parametrize('channel', ['shift', 'tilt', 'mixed'])
@pytest.mark.parametrize('gains', GAINS)
def test_the_reduced_model_is_the_axis_of_the_3d_model(P, channel, gains):
    """Two derivations of the same closed loop (rigid attitude loop): the reduced model's modes are
    the modes of the 3-D model that a push along the axis excites and the load's position shows."""
    red = lst.modes(*lst.closed_loop(P, gains, channel, 'reduced'))
    A, bF, cx = lst.closed_loop(P, gains, channel, 'full', lag=False)
    axis = np.unique(np.round(lst.modes(A, bF, cx), 8))          # a mode of both axes shows twice
    assert sorted_modes(red) == pytest.approx(sorted_modes(axis), abs=1e-6)
    if not gains[2]:                                              # and the same steady lean
        lean = lambda A, b, c: -c @ np.linalg.solve(A, b)
        assert lean(A, bF, cx) == pytest.approx(lean(*lst.closed_loop(P, gains, channel)), rel=1e-9)


def test_uavs_held_rigid_the_pair_swings_as_a_pendulum_of_the_height(P):
    """N = 2 (l = 0, 180 deg), the axis across the pair: with the UAVs held (stiff, heavily damped
    references) the load is a pendulum of length L sin mu, omega = sqrt(g / (L sin mu))."""
    P2 = lst.model_params(load_scenario(None, uav_count=2), axis=P['axis'])
    rigid = lst.derived({**P2, 'kp': 1e6})
    w, zeta, _ = lst.swing(*lst.closed_loop(rigid, channel='none'))
    assert w == pytest.approx(math.sqrt(P2['g'] / (P2['L'] * math.sin(P2['mu']))), rel=1e-4)
    assert zeta < 1e-3
    w, zeta, _ = lst.swing(*lst.closed_loop(P2, channel='none', model='full', lag=True))    # today's law
    assert w == pytest.approx(math.sqrt(P2['g'] / P2['h']), rel=0.01) and zeta < 0.05


def test_a_steady_push_leans_the_load_by_the_force_balance(P):
    """F = K x with K = Ks + Kg k / (k + kw); the load's forces balance (tensions along the wires,
    gravity through their angles), and the same lean comes out of the 3-D model with the attitude lag."""
    F = lst.STEADY_PUSH
    A, bF, cx = lst.closed_loop(P, channel='none')
    x, _, y, _ = -np.linalg.solve(A, bF) * F
    assert x == pytest.approx(F / P['K'], rel=1e-12)
    assert P['L_eff'] == pytest.approx(x * P['ml'] * P['g'] / F, rel=1e-12)
    dT = lst.tensions(P, x, 0.0, 0.0)
    assert F + dT @ P['a'] + P['Kg'] * (y - x) == pytest.approx(0.0, abs=1e-12)
    assert P['K'] == pytest.approx(P['Ks'] + (P['N'] - P['S']) * P['kw'] * P['k'] / (P['k'] + P['kw']))
    Af, bFf, cxf = lst.closed_loop(P, channel='none', model='full', lag=True)
    assert -cxf @ np.linalg.solve(Af, bFf) * F == pytest.approx(x, rel=1e-9)
    # issue 30 measured 4.9 cm RMSE (paper mission, 0.5 N east); the model is within 3 %
    assert x == pytest.approx(0.049, rel=0.03)


@pytest.mark.parametrize('kappa', [0.5, 0.0, -0.5, -0.8])
def test_a_stiffer_uav_leans_the_load_less_by_its_spring_along_the_wire(P, kappa):
    """load_control.tension_yield (analysis/tension_yield.py's model): with the yield kappa the UAVs'
    springs along the wires are S k / (1 + kappa), so K = S k / (1 + kappa) + Kg k / (k + kw); the 3-D
    model with the attitude lag (its own derivation) leans the load by F / K."""
    Q = lst.derived(dict(P, kappa=kappa))
    K = Q['S'] * Q['k'] / (1.0 + kappa) + Q['Kg'] * Q['k'] / (Q['k'] + Q['kw'])
    F = lst.STEADY_PUSH
    Af, bFf, cxf = lst.closed_loop(Q, channel='none', model='full', lag=True)
    assert -cxf @ np.linalg.solve(Af, bFf) * F == pytest.approx(F / K, rel=1e-9)


def test_the_swing_of_todays_law_against_the_one_mass_answer(P):
    """Without the UAVs' motion across the wires the swing is Mx s^2 + Cx s + Ks + Kg: the coupled
    model's swing has that damping ratio within 1 % and that frequency within 3 %."""
    w, zeta, _ = lst.swing(*lst.closed_loop(P, channel='none'))
    K = P['Ks'] + P['Kg']
    assert zeta == pytest.approx(P['Cx'] / (2 * math.sqrt(P['Mx'] * K)), rel=0.01)
    assert w == pytest.approx(math.sqrt(K / P['Mx']), rel=0.03)


def test_routh_hurwitz_equals_the_eigenvalue_crossing(P):
    """The tilt's P-only limit three ways: the closed-form quartic condition, Routh-Hurwitz on the
    closed loop's polynomial, the eigenvalues; and at that gain a pair sits on the imaginary axis."""
    k_formula = lst.p_limit_tilt_formula(P)
    assert lst.p_limit(P, 'tilt', how='routh') == pytest.approx(k_formula, rel=1e-6)
    assert lst.p_limit(P, 'tilt', how='eig') == pytest.approx(k_formula, rel=1e-6)
    ev = lst.modes(lst.closed_loop(P, (k_formula, 0.0, 0.0), 'tilt')[0])
    assert abs(ev[0].real) < 1e-6 and abs(ev[0].imag) > 0.1
    assert lst.p_limit(P, 'shift') == math.inf                 # the shift: no limit without the lag


@pytest.mark.parametrize('kP, kD', [(0.0, 0.0), (1.0, 0.2), (5.0, 0.75)])
def test_the_integral_bound_two_ways(P, kP, kD):
    stable = lambda how: (lambda v: how(lst.closed_loop(P, (kP, kD, v), 'mixed')[0]))
    r, e = (lst.bound(stable(how), 1e-9, 1e3) for how in (lst.routh, lst.eig_stable))
    assert math.isfinite(r) and r == pytest.approx(e, rel=1e-6)


@pytest.mark.parametrize('channel', ['shift', 'tilt'])
def test_the_p_limit_from_the_frequency_response(P, channel):
    """With the attitude lag: the gain where the eigenvalues cross equals 1 / |P(j w180)|."""
    assert lst.p_limit(P, channel, 'full', True) == pytest.approx(lst.p_limit_freq(P, channel, 'full', True),
                                                                  rel=2e-3)


@pytest.mark.parametrize('channel', ['shift', 'tilt'])
def test_small_gain_a_p_loop_below_one_over_the_dc_gain_holds_any_delay(P, channel):
    w = np.logspace(-3, 3, 2000)
    p = lst.plant_tf(P, channel, 'full', True)
    mag = np.abs([p(1j * v) for v in w])
    assert mag.max() <= abs(p(1e-9)) * (1 + 1e-9)
    assert lst.p_limit_freq(P, channel, 'full', True, tau=5.0) >= 1.0 / abs(p(1e-9))


def pade(tau, n=8):
    """The (n, n) Pade approximant of exp(-s tau) as (A, B, C, D)."""
    c = [math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k)
                                                          * math.factorial(n - k)) for k in range(n + 1)]
    num = [(-1) ** k * c[k] * tau ** k for k in range(n, -1, -1)]
    den = [c[k] * tau ** k for k in range(n, -1, -1)]
    return tf2ss(num, den)


def delayed_loop(P, gains, tau):
    """The mixed loop of the 3-D model with the attitude lag, its measurement delayed by tau (Pade)."""
    A, _, _, cx, cv = lst.full(P, 'none', True)
    bs, bt = lst.full(P, 'shift', True)[1], lst.full(P, 'tilt', True)[1]
    Ap, Bp, Cp, Dp = pade(tau)
    Bp, Cp, Dp = Bp[:, 0], Cp[0], Dp[0, 0]
    n, m = len(A), len(Ap)
    kP, kD, kI = gains
    e = np.concatenate([Dp * cx, Cp, [0.0]])                     # the delayed error and its rate
    ed = np.concatenate([Cp @ Bp * cx + Dp * cv, Cp @ Ap, [0.0]])
    M = np.zeros((n + m + 1,) * 2)
    M[:n, :n] = A
    M[n:n + m, :n] = np.outer(Bp, cx)
    M[n:n + m, n:n + m] = Ap
    M[-1] = e
    M[:n] -= np.outer(bs, kP * e + kD * ed)
    M[:n, -1] -= kI * bt
    return M


def test_the_delay_margin_is_the_phase_margin_over_the_crossover_and_destabilises(P, design):
    pm, wc, dm, gm = lst.margins(lst.loop_tf(P, design, 'mixed', 'full', True))
    assert dm == pytest.approx(math.radians(pm) / wc, rel=1e-12)
    assert max(np.linalg.eigvals(delayed_loop(P, design, 0.95 * dm)).real) < 0
    assert max(np.linalg.eigvals(delayed_loop(P, design, 1.05 * dm)).real) > 0


def test_the_gain_margin_scales_the_design_to_the_boundary(P, design):
    gm = lst.margins(lst.loop_tf(P, design, 'mixed', 'full', True))[3]
    at = lambda s: max(np.linalg.eigvals(lst.closed_loop(P, tuple(s * np.array(design)), 'mixed', 'full',
                                                         True)[0]).real)
    assert at(0.98 * gm) < 0 < at(1.02 * gm)


def test_the_design_meets_its_rule_and_holds_a_steady_push_level(P, design):
    """|L| = 1 with the phase margin at the crossover, kI = kP wc / INTEGRAL_FACTOR; a steady push:
    no error, equal tensions, the formation tilted by F / (m_l g), its UAVs moved by h F / (m_l g)."""
    kP, kD, kI = design
    wc = lst.CROSSOVER_FRACTION * P['wn']
    L = lst.loop_tf(P, design, 'mixed', 'full', True)(1j * wc)
    assert abs(L) == pytest.approx(1.0, rel=1e-9)
    assert math.degrees(math.pi + np.angle(L)) == pytest.approx(lst.PHASE_MARGIN_DEG, rel=1e-9)
    assert kI == pytest.approx(kP * wc / lst.INTEGRAL_FACTOR) and kP > 0 and kD > 0
    F = lst.STEADY_PUSH
    for model, lag in (('reduced', False), ('full', True)):
        A, bF, cx = lst.closed_loop(P, design, 'mixed', model, lag)
        assert max(np.linalg.eigvals(A).real) < 0
        X = -np.linalg.solve(A, bF) * F
        assert cx @ X == pytest.approx(0.0, abs=1e-12)
        assert -kI * X[-1] == pytest.approx(-P['h'] * F / (P['ml'] * P['g']), rel=1e-9)
        if model == 'reduced':                                    # the wires' tensions: all the hover's
            assert lst.tensions(P, X[0], 0.0, 0.0, -kP * X[0]) == pytest.approx(np.zeros(P['N']), abs=1e-12)


def test_main_prints_the_table(capsys):
    assert lst.main([]) == 0
    out = capsys.readouterr().out
    assert '| quantity | today\'s law | outer loop (design) |' in out and 'delay' in out
    with pytest.raises(SystemExit) as e:
        lst.main(['--help'])
    assert e.value.code == 0


def test_the_pair_after_a_loss_needs_its_own_gain_and_paper_yaml_flies_the_designed_one():
    """The survivors of a loss to two: the team's tilt gains destabilise their swing (the earlier
    failure: the law handed over to the paper's); b = pair_kp e with a negative gain damps it, the
    UAVs' own position loop lagging the push by about a quarter of the swing's period. The rule's
    gain decays at the rate the issue's bound needs, and the next step of the grid does not; below
    -K / m_l the load has no static stiffness left. paper.yaml's pair_kp and pair_delay are the rule's."""
    P2 = lst.model_params(load_scenario(None, uav_count=2), axis=lst.EAST)
    r, lc = P2['h'] / P2['g'], load_scenario().load_control
    A = lst.closed_loop(P2, (lc.kp * r, lc.kd * r, lc.ki * r), 'tilt', 'full', True)[0]
    assert max(np.linalg.eigvals(A).real) > 0.5                           # the team's gains: unstable
    kp, delay, rate = lst.pair_design(P2)
    assert rate == pytest.approx(math.log(1.5 / 0.05) / 10.0)
    assert lst.pair_decays(P2, 0.0)[1] == pytest.approx(0.018 * 1.93, rel=0.05)   # the bare pair: zeta 0.018
    assert lst.pair_decays(P2, kp)[1] >= rate > lst.pair_decays(P2, kp - lst.PAIR_STEP)[1]
    assert lst.pair_decays(P2, kp)[0] > 10 * lst.pair_decays(P2, 0.0)[0]          # the swing damped 10x
    assert -P2['K'] / P2['ml'] < kp < 0.0
    stat = lambda k: max(np.linalg.eigvals(lst.closed_loop(P2, (k * r, 0, 0), 'tilt', 'full', True)[0]).real)
    assert stat(-P2['K'] / P2['ml'] + 0.05) < 0 < stat(-P2['K'] / P2['ml'] - 0.05)   # the static limit
    assert (lc.pair_kp, lc.pair_delay) == (kp, delay) == (-2.5, 1.6)
    w = lst.swing(*lst.closed_loop(P2, channel='none', model='full', lag=True))[0]
    assert delay == pytest.approx(math.pi / w, abs=0.05)                  # half the swing's period


def test_the_first_swing_after_a_loss_is_the_pairs_pendulum_and_no_flyable_move_keeps_it_under_half_a_metre():
    """The lost wire pulled the load back: at the loss the pair's plane is L cos(mu) cos(60 deg) =
    0.75 m from it. Moved onto it at once the load stays (peak 0); moved slowly, it swings out to
    twice the offset; over the re-plan's 6 s it reaches what the bag of config/fault_three.yaml
    shows (analysis/results/fault_runs.json, within 2 %). The fastest move a 30 deg tilt allows
    (g tan 30 deg, bang-bang) still leaves more than the issue's 0.5 m."""
    import json
    scn = load_scenario()
    P2 = lst.model_params(load_scenario(None, uav_count=2), axis=lst.EAST)
    off = scn.wire_lengths[0] * math.cos(scn.mu[0]) * math.cos(math.radians(60.0))
    assert off == pytest.approx(0.75)
    assert lst.release_swing(P2, off, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert lst.release_swing(P2, off, 1000.0) == pytest.approx(2.0 * off, rel=0.01)
    with open(os.path.join(doc_blocks.ROOT, 'analysis', 'results', 'fault_runs.json')) as f:
        bag = {r['case']: r for r in json.load(f)['results']}['three']['fault']['load_path_error_peak']
    assert lst.release_swing(P2, off, scn.transition_time) == pytest.approx(bag, rel=0.02)
    a = scn.gravity * math.tan(scn.uavs[0].max_tilt)                    # [rad]
    assert lst.release_swing(P2, off, 0.0, accel=a) > 0.5


def test_the_agents_tilt_law_with_its_shift_in_the_model(P):
    """The 'both' channel: with no shift it is the tilt channel with (h / g) x the agents' gains, mode for
    mode; the shift's gains go to the shift channel as they are. The shift of analysis/load_shift.py
    (3 m/m, 0.5 s) with ki 30 keeps the phase margin (59 against 58 degrees) where ki 30 alone leaves 8,
    and its gain margin, scaled onto all five gains, is where the closed loop's modes cross."""
    r = P['h'] / P['g']
    both = lst.agent_gains(P, 15.0, 3.0, 10.0)
    assert both == ((0.0, 0.0, 0.0), (r * 15.0, r * 3.0, r * 10.0))
    ev = lambda g, ch: sorted_modes(np.linalg.eigvals(lst.closed_loop(P, g, ch, 'full', True)[0]))
    np.testing.assert_allclose(ev(both, 'both'), ev(both[1], 'tilt'), atol=1e-9)
    shift = lst.agent_gains(P, 15.0, 3.0, 30.0, 3.0, 0.5)
    assert shift[0] == (3.0, 0.5, 0.0)
    pm, wc, dm, gm = lst.margins(lst.loop_tf(P, shift, 'both', 'full', True))
    alone = lst.margins(lst.loop_tf(P, lst.agent_gains(P, 15.0, 3.0, 30.0), 'both', 'full', True))
    assert pm > 55.0 > 10.0 > alone[0] and 3.5 < wc < 4.5 and dm == pytest.approx(math.radians(pm) / wc)
    for T in (0.0, 2.0):                      # 2: the shift's kP on e less its low-pass (the agents' share)
        gm = lst.margins(lst.loop_tf(P, shift, 'both', 'full', True, high_pass=T))[3]
        at = lambda s: max(np.linalg.eigvals(lst.closed_loop(P, tuple(tuple(s * np.array(g)) for g in shift), 'both',
                                                             'full', True, high_pass=T)[0]).real)
        assert at(0.98 * gm) < 0 < at(1.02 * gm)
    L, H = (lst.loop_tf(P, shift, 'both', 'full', True, high_pass=T) for T in (0.0, 2.0))
    hp = lambda s: 2.0 * s / (1.0 + 2.0 * s)
    ps = lst.plant_tf(P, 'shift', 'full', True)
    assert H(0.7j) - L(0.7j) == pytest.approx(3.0 * (hp(0.7j) - 1.0) * ps(0.7j), rel=1e-9)
    L = lst.loop_tf(P, shift, 'both', 'full', True)
    assert lst.sensitivity(L, 1e4) == pytest.approx(1.0, abs=1e-3)      # far above the loop: nothing rejected
    assert lst.sensitivity(L, 0.3) < 0.5 * lst.sensitivity(lst.loop_tf(P, both, 'both', 'full', True), 0.3)

"""The fast evaluation paths of the formation reference against the straightforward formulas.

FormationPath.eval works on Python floats, one rotation at a time; eval_dp (p_d' alone, used at
gamma +- w by the p_d'' averaging of the agent) and LoadFrame.first_order_state skip everything p_d' does
not need. Here, at many gammas on every path kind, with and without the tilt:
  * the first-order frame and eval_dp give exactly the numbers of the full evaluation;
  * eval gives p_L + R rho, p_L' + R' rho, p_L'' + R'' rho with R = Rz(psi) Rx(phi) Ry(theta) (52)
    as numpy matrices, differentiated by the product rule, and the angles of their definitions
    (53)-(55) computed directly from p_L and v_L. Pure, no rclpy.
"""
import math

import numpy as np
import pytest

from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario, scenario_from_dict

PATH_SPECS = {
    'paper_circle': None,
    'circle_ccw': {'kind': 'circle', 'center': [5.0, 0.0, -8.0], 'radius': 8.0, 'direction': -1},
    'line': {'kind': 'line', 'start': [0.0, 0.0, -10.0], 'heading_deg': -45.0, 'length': 50.0},
    'lemniscate': {'kind': 'lemniscate', 'center': [0.0, 0.0, -10.0], 'a': 12.0, 'heading_deg': 20.0},
    'spline': {'kind': 'spline', 'waypoints': [[0, 0, -10], [15, 5, -12], [30, -5, -10], [45, 0, -11],
                                               [55, 15, -10]]},
}
PROFILE = [{'gamma_start': 0.0, 'gamma_end': 12.0, 'v_start': 0.5, 'v_end': 2.5},
           {'gamma_start': 12.0, 'gamma_end': 30.0, 'v_start': 2.5, 'v_end': 2.5},
           {'gamma_start': 30.0, 'gamma_end': 45.0, 'v_start': 2.5, 'v_end': 0.0}]


def _scenario(kind):
    if PATH_SPECS[kind] is None:
        return load_scenario(None)
    return scenario_from_dict({'path': PATH_SPECS[kind], 'profile': PROFILE}, uav_count=3)


def _gammas(scn, n=400, seed=0):
    """Before, along and after the mission and the path (straight extensions, laps), random
    points, and every phase boundary."""
    rng = np.random.default_rng(seed)
    bounds = [b for ph in scn.profile for b in ph[:2]]
    g = np.concatenate([np.linspace(-3.0, scn.gamma_end + 70.0, n), rng.uniform(-3.0, 120.0, n // 4),
                        bounds])
    return [float(x) for x in g]


def _cases():
    return [(kind, tilt) for kind in PATH_SPECS for tilt in (True, False)]


@pytest.fixture(scope='module', params=_cases(), ids=lambda c: f'{c[0]}-{"tilt" if c[1] else "level"}')
def case(request):
    kind, tilt = request.param
    scn = _scenario(kind)
    return scn, formation_paths(scn, tilt=tilt)


def test_first_order_frame_is_the_first_order_part_of_the_full_frame(case):
    scn, fps = case
    frame = fps[0].frame
    for g in _gammas(scn):
        P, v, psi, phi, th = frame._state(g, True)          # uncached
        P1, v1, psi1, phi1, th1 = frame.first_order_state(g)
        assert P1[:4] == P[:4], g
        assert frame.path.jet_list_third_order(g)[:4] == frame.path.jet_list(g)[:4], g
        assert v1 == v[:3] and psi1 == psi[:2] and phi1 == phi[:2] and th1 == th[:2], g


def test_eval_dp_is_exactly_the_dp_of_eval(case):
    scn, fps = case
    for fp in fps:
        for g in _gammas(scn, 200):
            dp = fp.eval_dp(g)
            assert type(dp) is tuple and all(type(x) is float for x in dp)
            assert np.array_equal(np.array(dp), fp.eval(g).dp), g


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


KX = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])   # d/da Rx(a) = Rx(a) KX
KY = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
KZ = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _straightforward(fp, g):
    """p_d, p_d', p_d'' from R = Rz Rx Ry as matrices (product rule) with the frame's angle jets,
    and the angles psi, phi, theta from their definitions."""
    fr = fp.frame
    P, (v, v1, _, _), (psi, s1, s2), (phi, f1, f2), (th, t1, t2) = fr.state(g)
    P = np.array(P)
    # the angles from (53) and the tilt's definition: w = g e3 - a_load in the tangent frame
    psi_def = math.atan2(P[1, 1], P[1, 0])
    if fr.tilt:
        w = _rz(psi_def).T @ (np.array([0.0, 0.0, fr.gravity]) - (P[2] * v * v + P[1] * v * v1))
        phi_def = math.atan2(-w[1], w[2])
        th_def = math.atan2(w[0], math.hypot(w[1], w[2]))
    else:
        phi_def = th_def = 0.0
    # R(a)' = R(a) a' K, R(a)'' = R(a) (a'' K + a'^2 K K)
    Z, X, Y = _rz(psi), _rx(phi), _ry(th)
    Z1, X1, Y1 = Z @ KZ * s1, X @ KX * f1, Y @ KY * t1
    Z2 = Z @ (KZ * s2 + KZ @ KZ * s1 * s1)
    X2 = X @ (KX * f2 + KX @ KX * f1 * f1)
    Y2 = Y @ (KY * t2 + KY @ KY * t1 * t1)
    R = Z @ X @ Y
    R1 = Z1 @ X @ Y + Z @ X1 @ Y + Z @ X @ Y1
    R2 = (Z2 @ X @ Y + Z @ X2 @ Y + Z @ X @ Y2
          + 2.0 * (Z1 @ X1 @ Y + Z1 @ X @ Y1 + Z @ X1 @ Y1))
    rho = fp.rho
    return (P[0] + R @ rho, P[1] + R1 @ rho, P[2] + R2 @ rho), (psi_def, phi_def, th_def), (psi, phi, th)


def test_eval_matches_the_rotation_matrix_formula(case):
    scn, fps = case
    for fp in fps:
        scale = fp.wire_length
        for g in _gammas(scn, 150):
            r = fp.eval(g)
            (p, dp, ddp), angles_def, angles = _straightforward(fp, g)
            assert np.allclose(r.p, p, rtol=0.0, atol=1e-12 * (scale + np.abs(p).max())), g
            assert np.allclose(r.dp, dp, rtol=0.0, atol=1e-12 * (1.0 + scale)), g
            assert np.allclose(r.ddp, ddp, rtol=0.0, atol=1e-11 * (1.0 + scale)), g
            assert r.psi == angles[0]
            for a, b in zip(angles, angles_def):
                assert math.remainder(a - b, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-12), g


def test_angle_jets_match_finite_differences_of_their_definitions(case):
    """The angle derivatives used above (and by eval / eval_dp), against 4th-order central
    differences of psi, phi, theta computed from their definitions; away from the phase
    boundaries (v_L''' jumps) and the ends of a bounded path."""
    scn, fps = case
    fp = fps[0]
    h = 1e-3
    kinks = [b for ph in scn.profile for b in ph[:2]]
    pth = fp.frame.path
    if not pth.periodic and math.isfinite(pth.length):
        kinks += [0.0, pth.length]
    for g in _gammas(scn, 120):
        if min(abs(g - k) for k in kinks) < 3 * h:
            continue
        _, _, (psi, phi, th) = _straightforward(fp, g)
        st = fp.frame.state(g)
        defs = [_straightforward(fp, g + k * h)[1] for k in (-2, -1, 1, 2)]
        for i, (a, a1, a2) in enumerate(st[2:]):
            x = [math.remainder(d[i] - a, 2.0 * math.pi) for d in defs]     # unwrap around a
            d1 = (x[0] - 8.0 * x[1] + 8.0 * x[2] - x[3]) / (12.0 * h)
            d2 = (-x[0] + 16.0 * x[1] + 16.0 * x[2] - x[3]) / (12.0 * h * h)
            assert d1 == pytest.approx(a1, abs=1e-7), (g, i)
            assert d2 == pytest.approx(a2, abs=1e-5), (g, i)

"""The per-step fast paths of the agent against the straightforward formulas (pure, no rclpy).

* smoothed_reference on a FormationPath uses eval_dp (p_d' only) at gamma +- w: the result must be
  exactly (p_d'(g + w) - p_d'(g - w)) / 2w of two full evaluations, on every path kind;
* propagate_gamma's exponential (_expm_step_matrix, floats) against expm_small (numpy 4x4);
* PathFollower.compute (floats) against the control law written with numpy 3-vectors.
"""
import math

import numpy as np
import pytest

from cpf_agent.agent_core import AgentCore, NeighborGamma
from cpf_agent.controller import E3, Gains, PathFollower, wrap_angle
from cpf_agent.coordination import _expm_step_matrix, expm_small, propagate_gamma
from cpf_agent.agent_mission import DDP_WINDOW, smoothed_reference
from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario, scenario_from_dict

from agent_refs import paper_gains

PATH_SPECS = {
    'paper_circle': None,
    'line': {'kind': 'line', 'start': [0.0, 0.0, -10.0], 'heading_deg': 30.0},
    'lemniscate': {'kind': 'lemniscate', 'center': [0.0, 0.0, -10.0], 'a': 15.0, 'heading_deg': 20.0},
    'spline': {'kind': 'spline', 'waypoints': [[0, 0, -10], [10, 3, -10], [20, -2, -11], [30, 5, -10],
                                               [45, 0, -9], [60, 10, -10], [70, 0, -10]]},
}


def _paths(kind, tilt=True):
    if PATH_SPECS[kind] is None:
        scn = load_scenario(None)
    else:
        scn = scenario_from_dict({'path': PATH_SPECS[kind]}, uav_count=3)
    return scn, formation_paths(scn, tilt=tilt)


def _gammas(scn, n=300):
    bounds = [b for ph in scn.profile for b in ph[:2]]
    g = np.concatenate([np.linspace(-2.0, scn.gamma_end + 40.0, n), bounds,
                        np.array(bounds) + DDP_WINDOW, np.array(bounds) - DDP_WINDOW])
    return [float(x) for x in g]


@pytest.mark.parametrize('tilt', [True, False])
@pytest.mark.parametrize('kind', sorted(PATH_SPECS))
def test_smoothed_reference_fast_path_equals_the_formula(kind, tilt):
    scn, fps = _paths(kind, tilt)
    w = DDP_WINDOW
    for fp in fps:
        fast = smoothed_reference(fp.eval, w)
        generic = smoothed_reference(lambda g, fp=fp: fp.eval(g), w)     # not a bound eval
        assert fast.__name__ == 'ref_dp' and generic.__name__ == 'ref'
        for g in _gammas(scn):
            r = fast(g)
            e = fp.eval(g)
            ddp = (fp.eval(g + w).dp - fp.eval(g - w).dp) / (2.0 * w)
            assert type(r) is type(e) and type(r.ddp) is np.ndarray and r.ddp.shape == (3,)
            assert np.array_equal(r.ddp, ddp), g
            assert np.array_equal(generic(g).ddp, ddp), g
            for name in e._fields:
                if name != 'ddp':
                    assert np.array_equal(getattr(r, name), getattr(e, name)), (g, name)


def test_smoothed_reference_fast_path_only_for_a_bound_eval():
    _, fps = _paths('paper_circle')

    class Other:
        def eval(self, g):
            return fps[0].eval(g)

        def eval_dp(self, g):                 # present, but eval is not a FormationPath's
            raise AssertionError('must not be used')

    fp = fps[0]
    # a bound method other than eval of an object with eval_dp: the generic path
    assert smoothed_reference(fp.__call__, 1.0).__name__ == 'ref'
    ref = smoothed_reference(Other().eval, 1.0)
    assert ref.__name__ == 'ref_dp'           # Other.eval is Other's own eval, eval_dp is used ...
    with pytest.raises(AssertionError, match='must not be used'):
        ref(3.0)                              # ... which is the documented duck-typed contract


def _step_matrix(z10, z11, z12, z13, dt):
    z = np.zeros((4, 4))
    z[0, 1] = z[2, 3] = dt
    z[1] = [z10, z11, z12, z13]
    return z


@pytest.mark.parametrize('scale', [1e-3, 0.1, 1.0, 10.0, 'stiff'])
def test_expm_step_matrix_matches_expm_small(scale):
    rng = np.random.default_rng(len(str(scale)))
    for _ in range(200):
        if scale == 'stiff':        # the agent's case: -c deg dt up to ~ -200 (24 UAVs, complete graph)
            z10, z11 = -float(rng.uniform(0.0, 300.0)), -float(rng.uniform(0.0, 10.0))
            z12, z13 = (rng.standard_normal(2) * 10.0).tolist()
        else:
            z10, z11, z12, z13 = (rng.standard_normal(4) * scale).tolist()
        dt = float(rng.uniform(0.001, 0.05))
        e = expm_small(_step_matrix(z10, z11, z12, z13, dt))
        got = _expm_step_matrix(z10, z11, z12, z13, dt)
        want = (e[0, 1], e[0, 3], e[1, 1], e[1, 3])
        # both compute the same series; they differ only in the rounding order of the 4x4 products
        norm = np.abs(e).max()
        assert np.allclose(got, want, rtol=1e-12, atol=1e-13 * norm), (z10, z11, z12, z13, dt)


def _propagate_numpy(gamma, gamma_dot, dt, v_L, dv_L, h3, ng, ngd, gains):
    """propagate_gamma written with the 4x4 matrix and expm_small."""
    ng, ngd = np.asarray(ng, float), np.asarray(ngd, float)
    c = gains.k1 * (1.0 + gains.k2)
    d = gains.k_eta + gains.k2
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1, 0] = d * dv_L - c * ng.size
    a[1, 1] = -d + dv_L
    a[1, 2] = c * np.sum(ngd)
    a[1, 3] = d * v_L - h3 - c * np.sum(gamma - ng)
    a[2, 3] = 1.0
    w = expm_small(a * dt) @ np.array([0.0, gamma_dot, 0.0, 1.0])
    return gamma + w[0], w[1]


def test_propagate_gamma_matches_the_matrix_form():
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(0, 12))
        g0 = float(rng.normal() * 10)
        args = (g0, float(rng.normal() * 3), 0.01, float(rng.uniform(0, 3)), float(rng.normal() * 0.3),
                float(rng.normal() * 5), (g0 + rng.normal(size=n) * 0.5).tolist(),
                (rng.normal(size=n) + 2).tolist(), paper_gains())
        g1, gd1 = propagate_gamma(*args)
        g2, gd2 = _propagate_numpy(*args)
        assert g1 - g0 == pytest.approx(g2 - g0, rel=1e-11, abs=1e-14)
        assert gd1 == pytest.approx(gd2, rel=1e-11, abs=1e-13)
        # numpy arrays and tuples for the neighbours give the same as lists
        a2 = args[:6] + (np.array(args[6]), tuple(args[7]), args[8])
        assert propagate_gamma(*a2) == (g1, gd1)


def _compute_numpy(follower, p, v, psi, tau_L, gamma, gamma_dot, ref, v_tilde):
    """The control law of controller.py's docstring with numpy 3-vectors."""
    g, m, kp = follower.gains, follower.mass, follower.gains.kp
    z1 = np.asarray(p, float) - ref.p
    z_psi = wrap_angle(psi - ref.psi)
    eta = gamma_dot - ref.v
    alpha = -kp * z1 + ref.dp * ref.v
    z2 = np.asarray(v, float) - alpha
    curv = ref.ddp * ref.v + ref.dp * ref.dv
    alpha_hat_dot = -kp * z2 + kp * kp * z1 + curv * ref.v
    h2 = kp * ref.dp + curv
    h3 = -z1 @ ref.dp - z_psi * ref.dpsi - m * (z2 @ h2)
    force = (-np.asarray(tau_L, float) - z1 + follower.drag * alpha - m * follower.gravity * E3
             + m * alpha_hat_dot - g.kd * z2)
    return {'force': force, 'yaw_rate': -g.k_psi * z_psi + ref.dpsi * ref.v,
            'gamma_ddot': -g.k_eta * eta - h3 + ref.dv * gamma_dot + v_tilde,
            'z1': z1, 'z_psi': z_psi, 'z2': z2, 'eta': eta, 'h3': h3,
            'V3': 0.5 * z1 @ z1 + 0.5 * z_psi ** 2 + 0.5 * m * z2 @ z2 + 0.5 * eta ** 2,
            'alpha': alpha, 'alpha_hat_dot': alpha_hat_dot, 'h2': h2, 'v_tilde': v_tilde}


@pytest.mark.parametrize('kind', sorted(PATH_SPECS))
def test_controller_matches_the_numpy_formula(kind):
    scn, fps = _paths(kind)
    ref_fn = smoothed_reference(fps[1].eval, DDP_WINDOW)
    follower = PathFollower(4.0, [0.3, 0.2, 0.4], Gains(**dict(vars(paper_gains()), kp=4.0, kd=6.0, k_psi=1.5)), 9.81)
    rng = np.random.default_rng(11)
    for g in _gammas(scn, 100):
        ref = ref_fn(g)
        p = ref.p + 0.2 * rng.standard_normal(3)
        v = ref.dp * ref.v + 0.3 * rng.standard_normal(3)
        tau = rng.standard_normal(3) + [0.0, 0.0, -4.0]
        psi, gd, vt = float(rng.uniform(-4, 4)), float(ref.v + rng.normal()), float(rng.normal())
        want = _compute_numpy(follower, p, v, psi, tau, g, gd, ref, vt)
        for inputs in ((p, v, tau), (p.tolist(), tuple(v), list(tau))):      # arrays, lists, tuples
            out = follower.compute(inputs[0], inputs[1], psi, inputs[2], g, gd, ref, vt)
            for name, x in want.items():
                got = getattr(out, name)
                assert type(got) is (np.ndarray if np.ndim(x) else float), name
                assert np.allclose(got, x, rtol=1e-12, atol=1e-12), (g, name)


def test_step_takes_arrays_lists_and_tuples_alike():
    _, fps = _paths('paper_circle')
    ref_fn = smoothed_reference(fps[0].eval, DDP_WINDOW)
    r = ref_fn(3.0)
    nbs = {2: NeighborGamma(3.1, 1.0, 0.0, 0), 3: NeighborGamma(2.9, 1.2, 0.0, 0)}
    outs = []
    for conv in (np.asarray, list, tuple):
        core = AgentCore(ref_fn, 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, 3.0)
        res = core.step(0.01, 0.01, conv(r.p + 0.1), conv(r.dp), 0.2, conv([0.1, 0.0, -3.8]), nbs,
                        step=1, latency=0)
        outs.append((res.output.force.tolist(), res.output.yaw_rate, res.gamma_next, res.gamma_dot_next))
    assert outs[0] == outs[1] == outs[2]
    core = AgentCore(ref_fn, 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, 3.0)
    with pytest.raises(ValueError, match='not finite'):
        core.step(0.01, 0.01, [0.0, math.inf, 0.0], r.dp, 0.2, [0.0, 0.0, -3.8], nbs, step=1, latency=0)
    with pytest.raises(ValueError):
        core.step(0.01, 0.01, [0.0, 0.0], r.dp, 0.2, [0.0, 0.0, -3.8], nbs, step=1, latency=0)  # not a 3-vector
    assert core.gamma == 3.0

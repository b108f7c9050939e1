"""Unit tests of the coordination law (50, gamma form) and the agent's gamma integration (no rclpy)."""

import numpy as np
import pytest

from cpf_agent.coordination import (consensus_rhs, constant_profile, expm_small, laplacian_row_sum,
                                    propagate_gamma, simulate_consensus, simulate_distributed, v_tilde_row)
from cpf_core.graph import CommGraph, preset

from agent_refs import PAPER_PROFILE, paper_gains

GRAPHS = {
    'complete3': (3, preset('complete', [1, 2, 3]).edges),
    'line123': (3, preset('line', [1, 2, 3]).edges),
}
PROFILES = {
    'constant': constant_profile(2.0),
    'paper': PAPER_PROFILE.vectorised,
}


def test_v_tilde_row_analytic():
    # (L gamma)_1 = (1 - 0) + (1 - 0.5) = 1.5; eta = 0.2; v = -2*1.5 - 3*(0.2 + 2*1.5) = -12.6
    assert laplacian_row_sum(1.0, [0.0, 0.5]) == pytest.approx(1.5)
    assert v_tilde_row(1.0, 1.2, 1.0, [0.0, 0.5], k1=2.0, k2=3.0) == pytest.approx(-12.6)
    # no neighbours: only the speed term
    assert v_tilde_row(1.0, 1.2, 1.0, [], k1=2.0, k2=3.0) == pytest.approx(-0.6)


def test_rows_agree_with_the_laplacian():
    rng = np.random.default_rng(7)
    graph = CommGraph([1, 2, 3, 4], [(1, 2), (2, 3), (3, 4), (4, 1), (1, 3)])
    lap = graph.laplacian
    np.testing.assert_allclose(lap.sum(axis=1), 0.0)
    gam = rng.normal(size=4)
    gd = rng.normal(size=4)
    vl = rng.normal(size=4)
    gains = paper_gains()
    _, acc = consensus_rhs(gam, gd, lap, lambda g: (vl, np.zeros(4)), gains)
    for i in range(4):
        nb = graph.neighbors(i + 1)
        row = v_tilde_row(gam[i], gd[i], vl[i], [gam[j - 1] for j in nb], gains.k1, gains.k2)
        assert laplacian_row_sum(gam[i], [gam[j - 1] for j in nb]) == pytest.approx((lap @ gam)[i])
        assert acc[i] == pytest.approx(-gains.k_eta * (gd[i] - vl[i]) + row)


@pytest.mark.parametrize('graph', sorted(GRAPHS))
@pytest.mark.parametrize('profile', sorted(PROFILES))
def test_consensus_model_removes_the_spread(graph, profile):
    """ERRATA (50): the gamma form drives an initial spread of 1 m below 1e-6 (ideal, continuous)."""
    n, edges = GRAPHS[graph]
    lap = CommGraph(range(1, n + 1), edges).laplacian
    t, gam, gd = simulate_consensus([0.0, 0.5, 1.0], lap, PROFILES[profile], paper_gains(), t_end=5.0, dt=2e-3)
    spread = gam.max(axis=1) - gam.min(axis=1)
    assert spread[0] == pytest.approx(1.0)
    assert spread[-1] < 1e-6
    assert gam[-1].mean() > 2.0                  # while moving along the path


def test_printed_gamma_dot_form_does_not_synchronise():
    """With L gamma_dot as printed in (50), only the speeds agree: the spread stays."""
    lap = preset('complete', [1, 2, 3]).laplacian
    g, gd = np.array([0.0, 0.5, 1.0]), np.full(3, 2.0)
    gains = paper_gains()
    dt = 1e-3
    for _ in range(3000):
        lgd = lap @ gd
        acc = -gains.k_eta * (gd - 2.0) - gains.k1 * lgd - gains.k2 * (gd - 2.0 + gains.k1 * lgd)
        g, gd = g + dt * gd, gd + dt * acc
    assert g.max() - g.min() == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize('kind, n', [('complete', 3), ('complete', 12), ('line', 3), ('line', 6)])
def test_distributed_scheme_is_stable_and_converges(kind, n):
    """The node's per-agent exact propagation with neighbours held over the 10 ms step: stable
    even for the complete graph of 12 (lambda_max = 12), where explicit Euler diverges."""
    lap = preset(kind, range(1, n + 1)).laplacian
    rng = np.random.default_rng(n)
    g0 = rng.uniform(0.0, 1.0, size=n)
    t, gam, gd = simulate_distributed(g0, lap, constant_profile(2.0), paper_gains(), t_end=5.0, dt=0.01)
    spread = gam.max(axis=1) - gam.min(axis=1)
    assert spread[-1] < 1e-6 * max(spread[0], 1.0)
    assert np.all(np.isfinite(gam))
    np.testing.assert_allclose(gd[-1], 2.0, atol=1e-6)


def test_explicit_euler_at_the_node_rate_diverges_on_complete_12():
    """Why propagate_gamma is exact: explicit Euler at dt = 10 ms is unstable for this stiffness."""
    n = 12
    lap = preset('complete', range(1, n + 1)).laplacian
    rng = np.random.default_rng(3)
    g = rng.uniform(0.0, 1.0, size=n)
    gd = np.full(n, 2.0)
    prof = constant_profile(2.0)
    for _ in range(200):
        a, b = consensus_rhs(g, gd, lap, prof, paper_gains())
        g, gd = g + 0.01 * a, gd + 0.01 * b
    assert g.max() - g.min() > 1e3


def test_distributed_scheme_tracks_the_continuous_model():
    """On the paper's profile (accelerating), the node scheme stays within 1e-4 m of the
    continuous consensus model, and synchronised agents keep eta = 0 (no hold bias)."""
    lap = preset('line', [1, 2, 3]).laplacian
    g0 = [0.0, 0.5, 1.0]
    _, gc, _ = simulate_consensus(g0, lap, PAPER_PROFILE.vectorised, paper_gains(), t_end=6.0, dt=1e-3)
    _, gdist, _ = simulate_distributed(g0, lap, PAPER_PROFILE.vectorised, paper_gains(), t_end=6.0, dt=0.01)
    np.testing.assert_allclose(gdist, gc[::10], atol=1e-4)


@pytest.mark.parametrize('foh, max_eta', [(True, 1e-9), (False, None)])
def test_neighbour_hold_bias(foh, max_eta):
    """Synchronised agents at 3 m/s: the first-order hold keeps eta = 0; a zero-order hold of
    the neighbours would slow every agent (eta about -k1 (1+k2) deg v dt / 2 / (k_eta + k2))."""
    lap = preset('complete', [1, 2, 3]).laplacian
    _, gam, gd = simulate_distributed([1.0, 1.0, 1.0], lap, constant_profile(3.0), paper_gains(),
                                      t_end=1.0, dt=0.01, first_order_hold=foh)
    eta = gd[-1] - 3.0
    if foh:
        assert np.abs(eta).max() < max_eta
    else:
        assert np.all(eta < -0.3)


def test_propagate_gamma_matches_fine_integration():
    """Exact step == a fine RK4 of the same held-neighbour ODE; initial slope == (44)+(50)."""
    gains = paper_gains()
    g0, gd0, vl, dvl, h3 = 2.0, 1.1, 1.5, 0.12, 0.3
    ng, ngd = np.array([1.7, 2.4, 2.05]), np.array([1.4, 1.6, 1.2])
    dt = 0.01
    g1, gd1 = propagate_gamma(g0, gd0, dt, vl, dvl, h3, ng, ngd, gains)

    def acc(s, g, gd):
        v = vl + dvl * (g - g0)
        vt = v_tilde_row(g, gd, v, ng + ngd * s, gains.k1, gains.k2)
        return -gains.k_eta * (gd - v) - h3 + dvl * gd + vt

    g, gd, n = g0, gd0, 2000
    h = dt / n
    for k in range(n):
        s = k * h
        a1 = (gd, acc(s, g, gd))
        a2 = (gd + h / 2 * a1[1], acc(s + h / 2, g + h / 2 * a1[0], gd + h / 2 * a1[1]))
        a3 = (gd + h / 2 * a2[1], acc(s + h / 2, g + h / 2 * a2[0], gd + h / 2 * a2[1]))
        a4 = (gd + h * a3[1], acc(s + h, g + h * a3[0], gd + h * a3[1]))
        g += h / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
        gd += h / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
    assert g1 == pytest.approx(g, abs=1e-12)
    assert gd1 == pytest.approx(gd, abs=1e-10)
    eps = 1e-7
    _, gde = propagate_gamma(g0, gd0, eps, vl, dvl, h3, ng, ngd, gains)
    assert (gde - gd0) / eps == pytest.approx(acc(0.0, g0, gd0), rel=1e-5)


@pytest.mark.parametrize('scale', [0.0, 1e-3, 0.3, 5.0, 150.0])
def test_expm_small_matches_scipy(scale):
    import scipy.linalg as linalg
    rng = np.random.default_rng(11)
    z = rng.normal(size=(4, 4)) * scale
    np.testing.assert_allclose(expm_small(z), linalg.expm(z), rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize('dt', [0.0, -0.01, float('nan')])
def test_propagate_gamma_rejects_bad_dt(dt):
    with pytest.raises(ValueError, match='dt must be finite and > 0'):
        propagate_gamma(0.0, 1.0, dt, 1.0, 0.0, 0.0, [], [], paper_gains())

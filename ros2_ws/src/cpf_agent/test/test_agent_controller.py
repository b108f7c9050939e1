"""Unit tests of the backstepping path follower (pure numpy, no rclpy)."""
import dataclasses
import math

import numpy as np
import pytest

from cpf_agent.controller import E3, Gains, PathFollower, wrap_angle

from agent_refs import circle_ref, helix_ref, line_ref, paper_formation_ref, paper_gains

MASS = 4.0
DRAG = np.array([0.3, 0.3, 0.3])
G = 9.81

REFS = {
    'circle': circle_ref(),
    'line_bernstein': line_ref(),
    'helix': helix_ref(),
    'paper_uav2': paper_formation_ref(1),
}


def cable_force(t):
    """A known, time-varying cable force on the UAV [N, world] (measured exactly)."""
    return np.array([0.8 * math.sin(1.3 * t), -0.5 * math.cos(0.7 * t), 3.8 + 0.4 * math.sin(2.1 * t)])


def simulate(ref, ctrl, x0, t_end, dt, v_tilde_fn=lambda t: 0.0):
    """Ideal plant (16)-(18) in the world frame + controller (39), (31), (44), RK4.

    State x = [p(3), v(3), psi, gamma, gamma_dot]. Returns times and the ControlOutput at each time.
    """
    def f(t, x):
        out = ctrl.compute(x[0:3], x[3:6], x[6], cable_force(t), x[7], x[8], ref(x[7]), v_tilde_fn(t))
        vdot = (out.force + cable_force(t) - ctrl.drag * x[3:6] + ctrl.mass * ctrl.gravity * E3) / ctrl.mass
        return np.concatenate([x[3:6], vdot, [out.yaw_rate, x[8], out.gamma_ddot]]), out

    x = np.asarray(x0, float)
    n = int(round(t_end / dt))
    ts, outs, xs = [], [], []
    for k in range(n + 1):
        t = k * dt
        k1, out = f(t, x)
        ts.append(t)
        outs.append(out)
        xs.append(x)
        if k == n:
            break
        k2, _ = f(t + dt / 2, x + dt / 2 * k1)
        k3, _ = f(t + dt / 2, x + dt / 2 * k2)
        k4, _ = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(ts), outs, np.array(xs)


def ddt(x, dt):
    """Fourth-order central difference of samples x[k] (rows), valid for x[2:-2]."""
    x = np.asarray(x)
    return (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)


def perturbed_start(ref, gamma0=0.3):
    r = ref(gamma0)
    p = r.p + np.array([1.2, -0.8, 0.6])
    v = np.array([0.4, 0.9, -0.3])
    return np.concatenate([p, v, [r.psi + 0.9, gamma0, r.v + 0.7]])


@pytest.mark.parametrize('name', sorted(REFS))
def test_references_are_consistent(name):
    """The analytic test references: dp, ddp, dpsi, dv agree with finite differences."""
    ref = REFS[name]
    h = 1e-5
    for g in (0.4, 3.3, 9.1, 17.5):
        a, b, c = ref(g - h), ref(g), ref(g + h)
        np.testing.assert_allclose((c.p - a.p) / (2 * h), b.dp, atol=1e-7)
        np.testing.assert_allclose((c.dp - a.dp) / (2 * h), b.ddp, atol=1e-7)
        assert (c.psi - a.psi) / (2 * h) == pytest.approx(b.dpsi, abs=1e-7)
        assert (c.v - a.v) / (2 * h) == pytest.approx(b.dv, abs=1e-6)


@pytest.mark.parametrize('name', sorted(REFS))
def test_v3_nonincreasing_and_matches_formula(name):
    """v_tilde = 0: V3 of (42) never increases and dV3/dt equals (45) (ERRATA)."""
    ref = REFS[name]
    gains = paper_gains()
    ctrl = PathFollower(MASS, DRAG, gains, G)
    dt = 2e-3
    ts, outs, xs = simulate(ref, ctrl, perturbed_start(ref), t_end=3.0, dt=dt)
    v3 = np.array([o.V3 for o in outs])
    formula = np.array([o.v3_dot(gains, DRAG) for o in outs])
    assert v3[0] > 1.0                            # the test starts far from the path
    assert np.all(np.diff(v3) <= 1e-12 * v3[0])   # non-increasing
    assert np.all(formula <= 0.0)
    fd = ddt(v3, dt)
    scale = np.abs(formula[2:-2]).max()
    np.testing.assert_allclose(fd, formula[2:-2], atol=1e-5 * scale)
    assert v3[-1] < 1e-3 * v3[0]                  # and it converges


@pytest.mark.parametrize('name', ['circle', 'helix'])
def test_v3_dot_with_coordination_input(name):
    """With v_tilde != 0, dV3/dt = (45) including the eta * v_tilde term."""
    ref = REFS[name]
    gains = paper_gains()
    ctrl = PathFollower(MASS, DRAG, gains, G)
    dt = 2e-3
    vt = lambda t: 2.0 * math.sin(3.0 * t)      # noqa: E731
    ts, outs, xs = simulate(ref, ctrl, perturbed_start(ref), t_end=2.0, dt=dt, v_tilde_fn=vt)
    v3 = np.array([o.V3 for o in outs])
    formula = np.array([o.v3_dot(gains, DRAG) for o in outs])
    assert any(abs(o.eta * o.v_tilde) > 0.1 for o in outs)
    fd = ddt(v3, dt)
    np.testing.assert_allclose(fd, formula[2:-2], atol=1e-5 * np.abs(formula).max())


class PrintedPlusH3:
    """The controller with (44) as printed in the paper: gamma_ddot = -k_eta eta + h3 + v_L' gamma_dot
    + v_tilde (ERRATA: the cancelling choice has -h3). Everything else is PathFollower's."""

    def __init__(self, ctrl, gains):
        self.ctrl, self.gains = ctrl, gains
        self.mass, self.drag, self.gravity = ctrl.mass, ctrl.drag, ctrl.gravity

    def compute(self, p, v, psi, tau_l, gamma, gamma_dot, ref, v_tilde=0.0):
        out = self.ctrl.compute(p, v, psi, tau_l, gamma, gamma_dot, ref, v_tilde)
        printed = -self.gains.k_eta * out.eta + out.h3 + ref.dv * gamma_dot + v_tilde
        return dataclasses.replace(out, gamma_ddot=printed)


def v3_dot_eq43(out, gains, gamma_dot, ref):
    """dV3/dt of (43) for whatever gamma_ddot the output holds:
    -z1'Kp z1 - k_psi z_psi^2 - z2'(Kd + D) z2 + eta (gamma_ddot - v_L' gamma_dot + h3)."""
    return (-gains.kp * out.z1 @ out.z1 - gains.k_psi * out.z_psi ** 2 - out.z2 @ ((gains.kd + DRAG) * out.z2)
            + out.eta * (out.gamma_ddot - ref.dv * gamma_dot + out.h3))


def test_controller_implements_the_errata_law_minus_h3():
    """PathFollower's gamma_ddot is -k_eta eta - h3 + v_L' gamma_dot + v_tilde (ERRATA (44)), not the
    printed +h3, at states where h3, v_L' and v_tilde are all far from zero."""
    ref = REFS['line_bernstein']
    gains = paper_gains()
    ctrl = PathFollower(MASS, DRAG, gains, G)
    x = perturbed_start(ref, gamma0=1.5)                  # v_L' != 0 inside the acceleration phase
    for t, v_tilde in ((0.0, 0.0), (0.4, 0.7), (1.1, -1.3)):
        r = ref(x[7])
        out = ctrl.compute(x[0:3], x[3:6], x[6], cable_force(t), x[7], x[8], r, v_tilde)
        assert abs(out.h3) > 1.0 and abs(r.dv) > 0.01
        errata = -gains.k_eta * out.eta - out.h3 + r.dv * x[8] + v_tilde
        assert out.gamma_ddot == pytest.approx(errata, rel=1e-12, abs=1e-12)
        # with it, (43) collapses to (45): the h3 terms cancel
        assert v3_dot_eq43(out, gains, x[8], r) == pytest.approx(out.v3_dot(gains, DRAG), rel=1e-12, abs=1e-9)
        x = x + np.array([0.1, -0.2, 0.05, 0.3, 0.1, -0.2, 0.2, 0.4, -0.3])


@pytest.mark.parametrize('name', ['helix', 'paper_uav2'])
def test_printed_plus_h3_diverges_where_the_errata_law_converges(name):
    """The same start, v_tilde = 0, the two forms of (44). With -h3 (ERRATA) V3 never increases and
    eta and the path error converge. With +h3 as printed, dV3/dt (measured along the trajectory)
    equals (45) + 2 eta h3, which is positive over much of the run: V3 grows, eta does not
    converge and the UAV leaves its path."""
    ref = REFS[name]
    gains = paper_gains()
    ctrl = PathFollower(MASS, DRAG, gains, G)
    dt = 2e-3
    x0 = perturbed_start(ref)

    _, outs, _ = simulate(ref, ctrl, x0, t_end=3.0, dt=dt)
    v3 = np.array([o.V3 for o in outs])
    assert np.all(np.diff(v3) <= 1e-12 * v3[0])
    assert v3[-1] < 1e-3 * v3[0]
    assert abs(outs[-1].eta) < 0.01 and np.linalg.norm(outs[-1].z1) < 0.05

    _, outs, xs = simulate(ref, PrintedPlusH3(ctrl, gains), x0, t_end=3.0, dt=dt)
    v3 = np.array([o.V3 for o in outs])
    eq45 = np.array([o.v3_dot(gains, DRAG) for o in outs])
    extra = np.array([2.0 * o.eta * o.h3 for o in outs])
    eq43 = np.array([v3_dot_eq43(o, gains, x[8], ref(x[7])) for o, x in zip(outs, xs)])
    np.testing.assert_allclose(eq43, eq45 + extra, rtol=1e-9, atol=1e-9 * np.abs(eq43).max())
    fd = ddt(v3, dt)
    np.testing.assert_allclose(fd, eq43[2:-2], atol=1e-4 * np.abs(eq43).max())
    assert np.mean(fd > 0) > 0.2                          # V3 rises over much of the run
    assert v3[-1] > 3 * v3[0]
    assert abs(outs[-1].eta) > 1.0                        # gamma_dot never settles on v_L
    assert np.linalg.norm(outs[-1].z1) > 1.0              # metres off the path


@pytest.mark.parametrize('name', sorted(REFS))
def test_alpha_dot_formula_matches_finite_difference(name):
    """alpha_dot = alpha_hat_dot + h2 eta (ERRATA 37-38) equals d/dt of alpha along a trajectory."""
    ref = REFS[name]
    ctrl = PathFollower(MASS, DRAG, paper_gains(), G)
    dt = 2e-3
    ts, outs, xs = simulate(ref, ctrl, perturbed_start(ref), t_end=1.5, dt=dt,
                        v_tilde_fn=lambda t: 1.5 * math.cos(2.0 * t))
    alpha = np.array([o.alpha for o in outs])
    formula = np.array([o.alpha_hat_dot + o.h2 * o.eta for o in outs])
    fd = ddt(alpha, dt)
    scale = np.abs(formula).max()
    assert scale > 1.0
    np.testing.assert_allclose(fd, formula[2:-2], atol=1e-5 * scale)
    # and the printed (38), without v_L on p_d'', does not (where p_d'' != 0 and v_L != 1)
    if name in ('circle', 'helix', 'paper_uav2'):
        # printed (38) with R = I: h2 = p_d'' + p_d' v_L' + Kp p_d' (no v_L on p_d'')
        refs = [ref(x[7]) for x in xs]
        printed = np.array([o.alpha_hat_dot + (o.h2 - r.ddp * r.v + r.ddp) * o.eta
                            for o, r in zip(outs, refs)])
        assert np.abs(printed[2:-2] - fd).max() > 100 * np.abs(formula[2:-2] - fd).max()


def test_on_path_equilibrium_analytic():
    """On the path at the reference velocity: zero errors, feed-forward force, V3 = 0."""
    ref = line_ref(profile=None)
    gamma = 12.0           # in the deceleration phase: v_L' != 0
    r = ref(gamma)
    ctrl = PathFollower(MASS, DRAG, paper_gains(), G)
    tau_L = np.array([0.5, -0.2, 3.7])
    v = r.dp * r.v
    out = ctrl.compute(r.p, v, r.psi, tau_L, gamma, r.v, r, 0.0)
    np.testing.assert_allclose(out.z1, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.z2, 0.0, atol=1e-12)
    assert out.eta == pytest.approx(0.0, abs=1e-12)
    assert out.V3 == pytest.approx(0.0, abs=1e-20)
    assert out.yaw_rate == pytest.approx(0.0, abs=1e-12)
    # tau = -tau_L + D alpha - m g e3 + M (p_d' v_L') v_L on a straight line
    expected = -tau_L + DRAG * v - MASS * G * E3 + MASS * r.dp * r.dv * r.v
    np.testing.assert_allclose(out.force, expected, atol=1e-12)
    assert out.gamma_ddot == pytest.approx(r.dv * r.v, abs=1e-12)   # d/dt v_L(gamma) = v_L' v_L


def test_yaw_error_is_wrapped():
    ref = circle_ref()
    r = ref(0.0)
    ctrl = PathFollower(MASS, DRAG, paper_gains(), G)
    out = ctrl.compute(r.p, r.dp * r.v, r.psi + 2 * math.pi + 0.1, np.zeros(3), 0.0, r.v, r)
    assert out.z_psi == pytest.approx(0.1, abs=1e-12)
    assert out.yaw_rate == pytest.approx(-0.1 + r.dpsi * r.v, abs=1e-12)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def test_the_gains_and_the_model_have_no_defaults():
    g = paper_gains()
    assert (g.kp, g.kd, g.k_psi, g.k_eta, g.k1, g.k2) == (5.0, 5.0, 1.0, 20.0, 30.0, 30.0)
    assert Gains.from_mapping({'kp': 1, 'kd': 2, 'k_psi': 3, 'k_eta': 4, 'k1': 5, 'k2': 6}).k2 == 6.0
    with pytest.raises(TypeError):
        Gains()                                         # noqa: the paper's are paper.yaml's
    with pytest.raises(TypeError):
        PathFollower(MASS, DRAG)                        # noqa: gains and gravity are the mission's


@pytest.mark.parametrize('kwargs, match', [
    ({'kp': -1.0}, 'gain kp must be finite and > 0'),
    ({'k_eta': float('nan')}, 'gain k_eta must be finite and > 0'),
    ({'k1': 'big'}, 'gain k1 must be a number'),
])
def test_bad_gains_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Gains(**dict(vars(paper_gains()), **kwargs))


@pytest.mark.parametrize('mass, drag, match', [
    (0.0, DRAG, 'mass must be finite and > 0'),
    (float('inf'), DRAG, 'mass must be finite and > 0'),
    (4.0, [0.3, 0.3], 'drag must have 3 components'),
    (4.0, [0.3, -0.1, 0.3], 'drag must be finite and >= 0'),
])
def test_bad_model_rejected(mass, drag, match):
    with pytest.raises(ValueError, match=match):
        PathFollower(mass, drag, paper_gains(), G)

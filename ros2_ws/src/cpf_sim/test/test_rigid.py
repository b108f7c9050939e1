"""The rigid-body load's physics (cpf_sim.rigid; issue 32, docs/rigid_load.md) against analytic
answers: a compound pendulum's period, the static tensions of a box from the equilibrium
equations, torque-free rotation (energy, angular momentum, an axisymmetric body's precession),
the point-mass limit against cpf_sim.wires, the residual under seeded random commands, and bad
settings refused with their key named.

The bodies are integrated here by a plain RK4 of the UAVs as point masses (``_rk4``, a test
harness: the 6-DoF UAVs of Dynamics only enter through their accelerations without the wires,
``solve``'s a_uav). A UAV of inverse mass 0 is an anchor: a wire's fixed top end."""
import math

import numpy as np
import pytest

from cpf_core.payload import RigidLoad, RigidLoadError, box_inertia
from cpf_sim.rigid import quat_rate, quat_to_matrix, solve

G = 9.81                    # [m/s^2]
E3 = np.array([0.0, 0.0, 1.0])
OMEGA_B, ZETA_B = 20.0, 1.0  # Baumgarte's constants of config/paper.yaml
C1, C0 = 2.0 * ZETA_B * OMEGA_B, 0.5 * OMEGA_B ** 2


def _quat_axis(axis, angle):
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([a * math.sin(0.5 * angle), [math.cos(0.5 * angle)]])


def _deriv(load, x, inv_m, lengths, force, t, taut):
    pu, vu, pl, vl, q, W = x
    au = np.where(inv_m[:, None] > 0.0, G * E3 + inv_m[:, None] * force(t), 0.0)   # an anchor stays
    acc = solve(load, pu, vu, au, inv_m, pl, vl, G * E3, q, W, taut, lengths, C1, C0)
    return (vu, acc.a_uav, vl, acc.a_load, quat_rate(q, W), acc.omega_dot), acc


def _rk4(load, x, inv_m, lengths, force, t, h, taut):
    """One RK4 step of (p_uav, v_uav, p_load, v_load, q, omega); q normalised after it."""
    def add(x, k, f):
        return tuple(a + f * b for a, b in zip(x, k))
    k1, acc = _deriv(load, x, inv_m, lengths, force, t, taut)
    k2, _ = _deriv(load, add(x, k1, 0.5 * h), inv_m, lengths, force, t + 0.5 * h, taut)
    k3, _ = _deriv(load, add(x, k2, 0.5 * h), inv_m, lengths, force, t + 0.5 * h, taut)
    k4, _ = _deriv(load, add(x, k3, h), inv_m, lengths, force, t + h, taut)
    xn = tuple(a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4))
    q = xn[4] / np.linalg.norm(xn[4])
    return xn[:4] + (q, xn[5]), acc


def _residual(load, x, lengths):
    pu, _, pl, _, q, _ = x
    s = load.attach @ quat_to_matrix(q).T
    return np.linalg.norm(pu - pl - s, axis=1) - lengths


def _no_force(n):
    z = np.zeros((n, 3))
    return lambda t: z


# ------------------------------------------------------------------ a compound pendulum

def test_a_box_on_two_wires_from_one_point_swings_with_the_compound_pendulums_period():
    """Two wires from one anchor to the box's two front top corners... of a box seen side-on: the
    anchor and the corners (+-a/2, 0, -c/2) make a rigid triangle, so the box swings about the
    anchor in the x-z plane as a compound pendulum: T = 2 pi sqrt(I_P / (m g h)), with h the
    anchor's distance to the centre of mass and I_P = I_yy + m h^2 (parallel axes). Started
    0.02 rad off, the finite-amplitude correction (1 + theta0^2 / 16) is 2.5e-5."""
    m, sides, d = 2.0, (0.8, 0.6, 0.3), 1.5
    a, _, c = sides
    load = RigidLoad.box(m, sides, [[a / 2, 0.0, -c / 2], [-a / 2, 0.0, -c / 2]])
    depth = c / 2 + math.sqrt(d * d - a * a / 4)         # anchor above the centre of mass
    h_cm = depth
    I_P = box_inertia(m, sides)[1, 1] + m * h_cm ** 2
    period = 2.0 * math.pi * math.sqrt(I_P / (m * G * h_cm))
    theta0 = 0.02
    anchor = np.zeros(3)
    # the whole body turned by theta0 about y through the anchor
    q = _quat_axis((0.0, 1.0, 0.0), theta0)
    R = quat_to_matrix(q)
    pl = anchor + R @ np.array([0.0, 0.0, depth])
    x = (np.array([anchor, anchor]), np.zeros((2, 3)), pl, np.zeros(3), q, np.zeros(3))
    lengths = np.full(2, d)
    inv_m = np.zeros(2)
    taut = np.ones(2, dtype=bool)
    h = 2e-3
    angle = []
    steps = int(round(3.2 * period / h))
    worst = 0.0
    for k in range(steps):
        x, acc = _rk4(load, x, inv_m, lengths, _no_force(2), k * h, h, taut)
        R = quat_to_matrix(x[4])
        angle.append(math.atan2(R[0, 2], R[0, 0]))        # rotation about y
        worst = max(worst, float(np.max(np.abs(_residual(load, x, lengths)))))
        assert np.all(acc.tension > 0.0)
    angle = np.array(angle)
    t = (np.arange(steps) + 1) * h
    # downward zero crossings, located by linear interpolation
    idx = np.nonzero((angle[:-1] > 0.0) & (angle[1:] <= 0.0))[0]
    tz = t[idx] + h * angle[idx] / (angle[idx] - angle[idx + 1])
    assert len(tz) >= 3
    measured = float(np.mean(np.diff(tz)))
    print(f'compound pendulum: period {measured:.6f} s against {period:.6f} s analytic; residual <= {worst:.2e} m')
    assert measured == pytest.approx(period * (1.0 + theta0 ** 2 / 16.0), rel=2e-5)
    assert worst < 1e-9
    # it stays in the x-z plane: no roll, no yaw
    R = quat_to_matrix(x[4])
    assert abs(R[1, 0]) < 1e-9 and abs(R[1, 2]) < 1e-9


# ------------------------------------------------------------------ static tensions

def _at_rest(load, anchors, q=(0.0, 0.0, 0.0, 1.0)):
    """The accelerations of the load at rest with its centre at the origin, each wire from
    anchors[i] (held) to its attachment point."""
    R = quat_to_matrix(q)
    s = load.attach @ R.T
    lengths = np.linalg.norm(anchors - s, axis=1)
    n = load.n
    return solve(load, anchors, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(3), np.zeros(3),
                 G * E3, q, np.zeros(3), np.ones(n, dtype=bool), lengths, C1, C0), s


def test_three_vertical_wires_at_arbitrary_points_carry_the_box_as_the_equilibrium_equations_say():
    """Vertical wires at three points of the top face: sum T_i = m g, sum T_i x_i = 0, sum T_i y_i = 0
    (moments about the centre of mass) fix the three tensions; the box does not move."""
    m, sides = 2.0, (0.8, 0.6, 0.3)
    att = np.array([[0.35, -0.2, -0.15], [0.1, 0.28, -0.15], [-0.38, -0.05, -0.15]])
    load = RigidLoad.box(m, sides, att)
    anchors = att + np.array([0.0, 0.0, -2.0])
    acc, _ = _at_rest(load, anchors)
    A = np.vstack([np.ones(3), att[:, 0], att[:, 1]])
    T = np.linalg.solve(A, [m * G, 0.0, 0.0])
    assert np.all(T > 0)
    np.testing.assert_allclose(acc.tension, T, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(acc.a_load, 0.0, atol=1e-12)
    np.testing.assert_allclose(acc.omega_dot, 0.0, atol=1e-11)


def _four_inclined(m=2.0, sides=(0.8, 0.6, 0.3)):
    """A box and four points above and outside its top corners, symmetric about its centre:
    (load, the points, the unit vectors along the wires, cos of their angle from the vertical)."""
    load = RigidLoad.box(m, sides, RigidLoad.box(m, sides, np.zeros((1, 3))).top_corners())
    top = load.top_corners()
    anchors = top * np.array([2.5, 2.5, 1.0]) + np.array([0.0, 0.0, -2.4])
    u = (anchors - top) / np.linalg.norm(anchors - top, axis=1)[:, None]
    return load, anchors, u, -u[0, 2]


def _balanced(acc, s, u, m):
    """The wires' force and moment on the box balance its weight."""
    F = (acc.tension[:, None] * u).sum(axis=0)
    M = np.cross(s, acc.tension[:, None] * u).sum(axis=0)
    np.testing.assert_allclose(F, [0.0, 0.0, -m * G], atol=1e-11)
    np.testing.assert_allclose(M, 0.0, atol=1e-11)
    np.testing.assert_allclose(acc.a_load, 0.0, atol=1e-12)
    np.testing.assert_allclose(acc.omega_dot, 0.0, atol=1e-11)


def test_four_inclined_wires_from_anchors_share_the_box_evenly_and_hold_it_still():
    """Four wires symmetric about the centre are redundant: equilibrium leaves one self-stress
    free (+d, -d, +d, -d on the corners in turn: no force, no moment), and the solve's matrix is
    singular with anchored ends. The minimum-norm multipliers are the even share,
    T = m g / (4 cos theta); no force, no moment is left."""
    m = 2.0
    load, anchors, u, cos_theta = _four_inclined(m)
    acc, s = _at_rest(load, anchors)
    np.testing.assert_allclose(acc.tension, m * G / (4.0 * cos_theta), rtol=1e-12)
    _balanced(acc, s, u, m)
    self_stress = np.array([1.0, -1.0, 1.0, -1.0])
    np.testing.assert_allclose((self_stress[:, None] * u).sum(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.cross(s, self_stress[:, None] * u).sum(axis=0), 0.0, atol=1e-15)


def test_four_hovering_uavs_whose_thrust_holds_an_even_share_hold_the_box_still():
    """The same geometry with 4 kg UAVs at the top ends, each with the thrust that holds its own
    weight and an even share along its wire: nothing moves (the UAVs' masses make the solve
    regular, its answer unique), and each wire carries T = m g / (4 cos theta)."""
    m, m_u = 2.0, 4.0
    load, pu, u, cos_theta = _four_inclined(m)
    T = m * G / (4.0 * cos_theta)
    thrust = -m_u * G * E3 + T * u                       # against its weight, and pulling its share
    s = load.top_corners()
    acc = solve(load, pu, np.zeros((4, 3)), G * E3 + thrust / m_u, np.full(4, 1.0 / m_u), np.zeros(3),
                np.zeros(3), G * E3, (0.0, 0.0, 0.0, 1.0), np.zeros(3), np.ones(4, dtype=bool),
                np.linalg.norm(pu - s, axis=1), C1, C0)
    np.testing.assert_allclose(acc.tension, T, rtol=1e-12)
    np.testing.assert_allclose(acc.a_uav, 0.0, atol=1e-12)
    _balanced(acc, s, u, m)


# ------------------------------------------------------------------ torque-free rotation

def _free_spin(load, W0, t_end, h):
    x = (np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]),
         np.asarray(W0, dtype=float))
    slack = np.zeros(1, dtype=bool)
    out = []
    for k in range(int(round(t_end / h))):
        x, _ = _rk4(load, x, np.zeros(1), np.ones(1), _no_force(1), k * h, h, slack)
        out.append(x)
    return out


def test_torque_free_rotation_keeps_its_energy_and_angular_momentum():
    """No wire taut and no gravity's moment: 1/2 W.J W and the world's R J W stay what they were
    (an asymmetric body tumbling about no principal axis, integrated 5 s at 2 ms)."""
    rng = np.random.default_rng(32)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    J = Q @ np.diag([0.05, 0.11, 0.14]) @ Q.T
    load = RigidLoad(2.0, J, (0.8, 0.6, 0.3), np.zeros((1, 3)))
    W0 = rng.normal(size=3) * 2.0
    E0, H0 = 0.5 * W0 @ J @ W0, J @ W0
    traj = _free_spin(load, W0, 5.0, 2e-3)
    E = np.array([0.5 * x[5] @ J @ x[5] for x in traj])
    H = np.array([quat_to_matrix(x[4]) @ J @ x[5] for x in traj])
    print(f'torque-free: energy drift {np.max(np.abs(E / E0 - 1)):.2e}, angular momentum '
          f'{np.max(np.linalg.norm(H - H0, axis=1)) / np.linalg.norm(H0):.2e} (relative)')
    assert np.max(np.abs(E / E0 - 1.0)) < 1e-10
    assert np.max(np.linalg.norm(H - H0, axis=1)) < 1e-9 * np.linalg.norm(H0)
    assert abs(np.linalg.norm(traj[-1][4]) - 1.0) < 1e-14


def test_an_axisymmetric_body_precesses_at_the_rate_eulers_equations_give():
    """I1 = I2: W3 stays constant and (W1, W2) turns in the body at lambda = (I3 - I1) / I1 W3."""
    I1, I3 = 0.06, 0.1
    load = RigidLoad(2.0, [I1, I1, I3], (0.8, 0.6, 0.3), np.zeros((1, 3)))
    W0 = np.array([0.7, 0.0, 3.0])
    lam = (I3 - I1) / I1 * W0[2]
    h = 2e-3
    traj = _free_spin(load, W0, 3.0, h)
    t = (np.arange(len(traj)) + 1) * h
    W = np.array([x[5] for x in traj])
    want = np.stack([W0[0] * np.cos(lam * t), W0[0] * np.sin(lam * t), np.full_like(t, W0[2])], axis=1)
    np.testing.assert_allclose(W, want, atol=1e-10)


# ------------------------------------------------------------------ the point-mass limit

def test_with_every_attachment_at_the_centre_it_is_the_point_mass_systems_solve():
    """r_i = 0: the body's rotation drops out and the multipliers are cpf_sim.wires.Wires.woodbury's
    on the same state, and the translational accelerations the same (seeded random states)."""
    from sim_testutil import flown_state, paper_params
    from cpf_sim.state import StateViews
    rng = np.random.default_rng(7)
    for n in (3, 6):
        P = paper_params(n)
        dyn, st, forces = flown_state(P, rng, 50, 5.0)
        X = StateViews(n)
        np.copyto(X.a, st.x)
        flm = forces / P.mass[:, None]
        a_c, Lv, L2, rhs, _ = dyn.wires.targets(X, flm, None, None)
        mu_ref = dyn.wires.woodbury(Lv, L2, rhs, P.mass[:, None] * np.ones((n, 1)))[:, 0]
        load = RigidLoad(P.load_mass, [0.02, 0.03, 0.04], (0.3, 0.3, 0.3), np.zeros((n, 3)))
        W = rng.normal(size=3)                            # any spin: it must not matter
        q = _quat_axis(rng.normal(size=3), rng.uniform(0, math.pi))
        acc = solve(load, X.p, X.v, a_c + G * E3, 1.0 / P.mass, X.pl, X.vl, G * E3, q, W,
                    np.ones(n, dtype=bool), P.wire_length, 2.0 * P.baumgarte_zeta * P.baumgarte_omega,
                    0.5 * P.baumgarte_omega ** 2)
        np.testing.assert_allclose(acc.mu, mu_ref, rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------ random commands

def test_four_uavs_flying_a_box_under_seeded_random_commands_keep_every_wire_within_1e_6_m():
    """Four 4 kg point UAVs above a 2 kg box at its top corners, each pulling its share along its
    wire plus seeded random forces (sums of sines up to 2 Hz, 15 % of the share), 10 s at the
    sim's 10 ms: the taut wires' residual stays < 1e-6 m and their tensions > 0."""
    rng = np.random.default_rng(2032)
    m_u, m, sides, d = 4.0, 2.0, (0.8, 0.6, 0.3), 3.0
    load = RigidLoad.box(m, sides, RigidLoad.box(m, sides, np.zeros((1, 3))).top_corners())
    top = load.top_corners()
    out = np.array([[1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]]) / math.sqrt(2.0)
    u = out * math.sin(math.radians(30.0)) - E3 * math.cos(math.radians(30.0))   # 30 deg from vertical
    pu = top + d * u
    n = 4
    share = (m / n) * G / math.cos(math.radians(30.0))
    hover = (m_u * G) * (-E3) + share * u                # against its own weight and along its wire
    freq = rng.uniform(0.2, 2.0, (n, 3, 3))
    phase = rng.uniform(0, 2 * math.pi, (n, 3, 3))
    amp = 0.15 * share / 3.0

    def force(t):
        return hover + amp * np.sin(2 * math.pi * freq * t + phase).sum(axis=2)
    x = (pu, np.zeros((n, 3)), np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))
    lengths = np.full(n, d)
    inv_m = np.full(n, 1.0 / m_u)
    taut = np.ones(n, dtype=bool)
    h = 0.01
    worst, low = 0.0, np.inf
    for k in range(1000):
        x, acc = _rk4(load, x, inv_m, lengths, force, k * h, h, taut)
        worst = max(worst, float(np.max(np.abs(_residual(load, x, lengths)))))
        low = min(low, float(acc.tension.min()))
    tilt = math.degrees(math.acos(min(1.0, quat_to_matrix(x[4])[2, 2])))
    print(f'random commands: residual <= {worst:.2e} m, lowest tension {low:.2f} N, final tilt {tilt:.2f} deg')
    assert worst < 1e-6
    assert low > 0.0
    assert tilt > 0.01                                    # the box did turn: the rotation was exercised


# ------------------------------------------------------------------ bad settings

@pytest.mark.parametrize('kwargs, key', [
    (dict(mass=0.0), 'load.mass'),
    (dict(sides=(0.8, -0.6, 0.3)), 'load.sides'),
    (dict(inertia=[0.1, 0.1, -0.01]), 'load.inertia'),
    (dict(inertia=[[0.1, 0.02, 0], [0.0, 0.1, 0], [0, 0, 0.1]]), 'load.inertia'),     # not symmetric
    (dict(inertia=[0.01, 0.01, 0.5]), 'load.inertia'),                                # no such body
    (dict(attach=[[0.4, 0.3, -0.15], [0.41, 0.0, -0.15]]), 'load.attach[1]'),          # outside the box
    (dict(attach=[[0.4, 0.3]]), 'load.attach'),
])
def test_bad_settings_are_refused_with_their_key_named(kwargs, key):
    good = dict(mass=2.0, inertia=box_inertia(2.0, (0.8, 0.6, 0.3)), sides=(0.8, 0.6, 0.3),
                attach=[[0.4, 0.3, -0.15], [-0.4, -0.3, -0.15]])
    RigidLoad(**good)
    with pytest.raises(RigidLoadError, match=r'^' + key.replace('[', r'\[').replace(']', r'\]') + ':'):
        RigidLoad(**dict(good, **kwargs))


# ------------------------------------------------------------------ the quaternion

def test_the_quaternion_is_the_projects_convention_and_its_rate_is_r_times_the_body_rate():
    """quat_to_matrix inverts cpf_sim.state.rotation_to_quaternion (x, y, z, w; the messages'), and
    quat_rate gives dR/dt = R [W]x (central differences, seeded random attitudes and rates)."""
    from cpf_sim.state import rotation_to_quaternion
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q *= np.sign(q[3])
        R = quat_to_matrix(q)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(rotation_to_quaternion(R), q, atol=1e-15)
        W = rng.normal(size=3)
        eps = 1e-6
        qd = quat_rate(q, W)
        dR = (quat_to_matrix(q + eps * qd) - quat_to_matrix(q - eps * qd)) / (2 * eps)
        Wx = np.array([[0.0, -W[2], W[1]], [W[2], 0.0, -W[0]], [-W[1], W[0], 0.0]])
        np.testing.assert_allclose(dR, R @ Wx, atol=1e-9)


# ------------------------------------------------------------------ re-tightening

def _momenta(load, b, m_u):
    """(linear momentum, angular momentum about the origin, kinetic energy) of the UAVs and the load."""
    R = quat_to_matrix(b.q)
    w = R @ b.omega
    Jw = R @ load.inertia @ R.T
    P = m_u * b.v_uav.sum(axis=0) + load.mass * b.v_load
    H = (m_u * np.cross(b.p_uav, b.v_uav)).sum(axis=0) + load.mass * np.cross(b.p_load, b.v_load) + Jw @ w
    E = 0.5 * m_u * np.sum(b.v_uav ** 2) + 0.5 * load.mass * b.v_load @ b.v_load + 0.5 * w @ Jw @ w
    return P, H, E


def _box_on_four(rng, stretch=0.0):
    """Four 4 kg UAVs on a 2 kg box at its top corners, 30 deg off the vertical, every wire at
    its length (plus ``stretch`` [m] on wire 0: its UAV moved out along it), with seeded random
    velocities of the UAVs and the load and a random spin: (load, Bodies, lengths, m_u)."""
    from cpf_sim.rigid import Bodies
    m_u, d = 4.0, 3.0
    load = RigidLoad.box(2.0, (0.8, 0.6, 0.3), RigidLoad.box(2.0, (0.8, 0.6, 0.3), np.zeros((1, 3))).top_corners())
    out = np.array([[1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]]) / math.sqrt(2.0)
    u = out * 0.5 - E3 * math.cos(math.radians(30.0))
    q = _quat_axis(rng.normal(size=3), 0.2)
    s = load.attach @ quat_to_matrix(q).T
    pl = np.array([0.5, -0.3, -10.0])
    pu = pl + s + d * u
    pu[0] += stretch * u[0]
    b = Bodies(pu, rng.normal(0, 0.5, (4, 3)), pl, rng.normal(0, 0.5, 3) + [0.0, 0.0, 1.0], q,
               rng.normal(0, 1.0, 3))
    return load, b, np.full(4, d), m_u


def test_an_impact_keeps_both_momenta_takes_energy_and_stops_every_taut_wire_stretching():
    """Every wire at its length and the bodies moving apart (the box falling 1 m/s into the wires,
    seeded random velocities and spin): after the impact no taut wire stretches or shortens,
    the linear and angular momentum are what they were (the impulses are internal), and the
    kinetic energy did not grow; a wire whose ends approach is released, not pushed on (the
    wires are released one at a time, most-pushing first, not by a complementarity solve: a
    released wire approaches, but may do so slower than REST_SPEED; 3000 seeds checked once)."""
    from cpf_sim.rigid import retighten
    rng = np.random.default_rng(321)
    released = 0
    for trial in range(10):
        load, b, d, m_u = _box_on_four(rng)
        P0, H0, E0 = _momenta(load, b, m_u)
        after, act = retighten(load, b, np.full(4, 1.0 / m_u), np.ones(4, dtype=bool), d)
        P1, H1, E1 = _momenta(load, after, m_u)
        np.testing.assert_allclose(P1, P0, atol=1e-12)
        np.testing.assert_allclose(H1, H0, atol=1e-11)
        assert E1 <= E0 + 1e-12
        R = quat_to_matrix(after.q)
        s = load.attach @ R.T
        L = after.p_uav - after.p_load - s
        Ld = after.v_uav - after.v_load - np.cross(R @ after.omega, s)
        rate = np.einsum('ij,ij->i', L, Ld) / np.linalg.norm(L, axis=1)
        np.testing.assert_allclose(rate[act], 0.0, atol=1e-12)
        assert np.all(rate[~act] < 0.0)                          # released: its ends approach (not stretching)
        assert act.any()
        released += int(np.count_nonzero(~act))
    print(f'impacts: {released} of 40 wires released')
    assert 0 < released < 40                                    # both branches taken


def test_a_stretched_wire_is_projected_back_to_its_length_without_moving_the_centre_of_mass():
    """Wire 0 1 mm too long: the projection brings every wire of the set to its length (1e-12 m)
    and the mass-weighted centre of the UAVs and the load stays where it was."""
    from cpf_sim.rigid import retighten
    rng = np.random.default_rng(5)
    load, b, d, m_u = _box_on_four(rng, stretch=1e-3)
    b = b._replace(v_uav=np.zeros((4, 3)), v_load=np.zeros(3), omega=np.zeros(3))
    centre0 = (m_u * b.p_uav.sum(axis=0) + load.mass * b.p_load) / (4 * m_u + load.mass)
    after, act = retighten(load, b, np.full(4, 1.0 / m_u), np.zeros(4, dtype=bool), d)   # all slack before
    assert act[0]
    centre1 = (m_u * after.p_uav.sum(axis=0) + load.mass * after.p_load) / (4 * m_u + load.mass)
    np.testing.assert_allclose(centre1, centre0, atol=1e-12)
    res = np.linalg.norm(after.p_uav - after.p_load - load.attach @ quat_to_matrix(after.q).T, axis=1) - d
    assert np.max(np.abs(res[act])) < 1e-12                     # every wire of the set
    assert abs(np.linalg.norm(after.q) - 1.0) < 1e-15

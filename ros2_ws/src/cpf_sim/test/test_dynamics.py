"""Unit tests of the pure physics module cpf_sim.dynamics (no rclpy)."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets, yaw_from_rotation
from cpf_sim.attitude import desired_attitude, limit_forces
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state, make_state, tensions_at_rest
from cpf_sim.state import rotation_to_quaternion
from sim_testutil import paper_params

G = paper_params().gravity          # [m/s^2] of the paper scenario
E3 = np.array([0.0, 0.0, 1.0])
LOAD0 = np.array([0.0, 0.0, -10.0])


def paper_formation(n=3, drag=0.3, **kw):
    """Paper's formation: mu = 60 deg, l = 0/120/-120 deg (or symmetric for n != 3), L = 3 m."""
    P = paper_params(n, drag=drag, **kw)
    ls = np.radians([0.0, 120.0, -120.0]) if n == 3 else 2 * np.pi * np.arange(n) / n
    mu = np.full(n, math.radians(60.0)) if n > 1 else np.array([math.pi / 2])
    rho = formation_offsets(mu, ls, P.wire_length)
    return P, rho


def hover(n=3, drag=0.3, yaw=0.0, **kw):
    P, rho = paper_formation(n, drag, **kw)
    state, f = hover_state(P, LOAD0 + rho, LOAD0, yaw=yaw)
    return P, rho, state, f


def ref_traj(t, R=2.0, w=0.8, Z=0.3, wz=1.5, T0=1.0):
    """A smooth formation translation starting at rest: circle of radius R with a ramped rate,
    plus a vertical oscillation. Returns offset, velocity, acceleration (3,)."""
    e = math.exp(-t / T0)
    th, thd, thdd = w * (t - T0 * (1 - e)), w * (1 - e), w / T0 * e
    c, s = math.cos(th), math.sin(th)
    p = np.array([R * (c - 1), R * s, Z * (1 - math.cos(wz * t))])
    v = np.array([-R * thd * s, R * thd * c, Z * wz * math.sin(wz * t)])
    a = np.array([-R * thdd * s - R * thd ** 2 * c, R * thdd * c - R * thd ** 2 * s,
                  Z * wz * wz * math.cos(wz * t)])
    return p, v, a


def fly(P, rho, state, f0, T, yaw_rate=0.0, kp=6.0, kd=5.0, traj=ref_traj, callback=None):
    """Closed-loop flight with a scripted formation controller that cancels the measured cable
    force (as the paper's agents do) and tracks p_ref = load0 + rho + offset(t)."""
    dyn = Dynamics(P)
    info = dyn.evaluate(state, (f0, np.zeros(P.n_uav)))
    m = P.mass[:, None]
    r = np.full(P.n_uav, float(yaw_rate))
    if callback:
        callback(state, info)
    for _ in range(int(round(T / P.dt))):
        off, v, a = traj(state.t)
        f = (m * (a - G * E3) - info.cable_force + m * (kp * (LOAD0 + rho + off - state.p)
                                                        + kd * (v - state.v)) + P.drag * state.v)
        state, info = dyn.step(state, (f, r))
        if callback:
            callback(state, info)
    return state, info


# --------------------------------------------------------------------------- 1. hover
@pytest.mark.parametrize('drag', [0.0, 0.3])
@pytest.mark.parametrize('yaw', [0.0, 1.2])
def test_hover_tension_paper_formation(drag, yaw):
    P, rho, state, f = hover(3, drag, yaw)
    expected = 1.0 * G / (3 * math.sin(math.radians(60.0)))
    assert expected == pytest.approx(3.776, abs=5e-4)
    dyn = Dynamics(P)
    info = dyn.evaluate(state, (f, np.zeros(3)))
    np.testing.assert_allclose(info.tension, expected, rtol=1e-3)
    s = state
    for _ in range(200):                 # 2 s at rest under the static thrust
        s, info = dyn.step(s, (f, np.zeros(3)))
    np.testing.assert_allclose(info.tension, expected, rtol=1e-3)
    assert info.taut.all() and s.slack_transitions == 0
    np.testing.assert_allclose(s.p, state.p, atol=1e-6)
    np.testing.assert_allclose(s.pl, state.pl, atol=1e-6)
    # the static thrust balances gravity and the wire: thrust force = hover command
    thrust_vec = -info.thrust[:, None] * s.R[:, :, 2]
    np.testing.assert_allclose(thrust_vec, f, atol=1e-6)
    np.testing.assert_allclose(yaw_from_rotation(s.R), yaw, atol=1e-9)


@pytest.mark.parametrize('n', [1, 4, 6, 12])
def test_hover_tension_symmetric(n):
    P, rho, state, f = hover(n)
    expected = G / n if n == 1 else G / (n * math.sin(math.radians(60.0)))
    info = Dynamics(P).evaluate(state, (f, np.zeros(n)))
    np.testing.assert_allclose(info.tension, expected, rtol=1e-9)
    np.testing.assert_allclose(info.load_acceleration, 0.0, atol=1e-9)


def test_static_tensions_reject_pushing_formation():
    P = paper_params(2)
    # two UAVs on the same side of the load, one below it: cannot hold the load
    p = np.array([[3.0, 0.0, 0.0], [0.0, 0.0, 3.0]]) + LOAD0
    with pytest.raises(ValueError, match='push|cannot hold'):
        tensions_at_rest(P, p, LOAD0)


# --------------------------------------------------------------------------- 2. residual
def test_constraint_residual_60s_closed_loop():
    P, rho, state, f = hover(3)
    worst = [0.0]

    def cb(s, info):
        worst[0] = max(worst[0], info.max_residual)
    s, info = fly(P, rho, state, f, 60.0, yaw_rate=0.2, callback=cb)
    assert s.slack_transitions == 0 and info.taut.all()
    assert worst[0] < 1e-6
    assert info.tension.min() > 0.5          # the manoeuvre kept every wire well taut


# --------------------------------------------------------------------------- 3. no work
@pytest.mark.parametrize('traj_kw', [dict(R=2.0, w=0.8), dict(R=1.0, w=1.4, Z=0.4, wz=2.0)])
def test_ideal_constraints_do_no_work(traj_kw):
    """With drag off, sum_i tau_L,i . v_i + tau_l . v_l integrates to ~0 (rel. to KE scale)."""
    P, rho, state, f = hover(3, drag=0.0)
    acc = {'work': 0.0, 'ke': 0.0, 'prev': None, 'tmax': 0.0}

    def cb(s, info):
        power = float(np.sum(info.cable_force * s.v) + info.load_force @ s.vl)
        if acc['prev'] is not None:
            acc['work'] += 0.5 * (power + acc['prev']) * P.dt
        acc['prev'] = power
        ke = 0.5 * float(P.mass @ np.sum(s.v ** 2, axis=1)) + 0.5 * P.load_mass * float(s.vl @ s.vl)
        acc['ke'] = max(acc['ke'], ke)
        acc['tmax'] = max(acc['tmax'], float(info.tension.max()))
    s, _ = fly(P, rho, state, f, 10.0, yaw_rate=0.5,
               traj=lambda t: ref_traj(t, **traj_kw), callback=cb)
    assert s.slack_transitions == 0
    assert acc['ke'] > 5.0 and acc['tmax'] > 4.5           # it did manoeuvre
    assert abs(acc['work']) < 1e-6 * acc['ke']


# --------------------------------------------------------------------------- 4. slack
def test_downward_command_slackens_wire():
    """UAV 1 asked to accelerate down faster than g: zero thrust, it falls towards the load
    (held by the others), its wire goes slack and exerts no force."""
    P, rho, state, f = hover(3)
    dyn = Dynamics(P)
    cmd = f.copy()
    cmd[0] = P.mass[0] * np.array([0.0, 0.0, 2.0 * G])     # 2 g downward
    s = state
    infos = []
    for _ in range(10):
        s, info = dyn.step(s, (cmd, np.zeros(3)))
        infos.append(info)
    assert infos[0].thrust[0] == 0.0 and infos[0].tilt_limited[0]
    assert not infos[0].taut[0] and infos[0].tension[0] == 0.0
    np.testing.assert_array_equal(infos[-1].cable_force[0], 0.0)
    assert infos[0].taut[1:].all()
    assert any(i == 0 and not taut for (_, i, taut) in infos[0].transitions)
    assert s.slack_transitions >= 1
    assert s.distances()[0] < P.wire_length[0] - 1e-3     # UAV 1 came closer than L
    # it fell freely but for its drag (0.3 N s/m at < 1 m/s: < 1 % of g)
    vz = s.v[0, 2]
    assert vz == pytest.approx(G * 0.1, rel=0.01)


@pytest.mark.parametrize('v0', [[0.0, 0.0, 0.0], [0.3, -0.2, -1.0]])
def test_load_with_all_wires_slack_falls_ballistically(v0):
    P, rho = paper_formation(3)
    pl0 = LOAD0 + np.array([0.0, 0.0, -0.8])                # 0.8 m above its hanging point
    base, f = hover_state(P, LOAD0 + rho, LOAD0)
    state = make_state(P, base.p, pl0, load_velocity=v0, rotations=base.R, allow_slack=True)
    assert not state.taut.any()
    dyn = Dynamics(P)
    m = P.mass[:, None]
    hold = -m * G * E3 + 0.0 * f                            # the UAVs hover without the load
    s = state
    v0 = np.asarray(v0)
    for k in range(1, 31):
        s, info = dyn.step(s, (hold, np.zeros(3)))
        if s.taut.any():
            break
        t = k * P.dt
        np.testing.assert_allclose(s.pl, pl0 + v0 * t + 0.5 * G * E3 * t * t, atol=1e-12)
        np.testing.assert_allclose(s.vl, v0 + G * E3 * t, atol=1e-12)
        np.testing.assert_allclose(info.load_acceleration, G * E3, atol=1e-12)
        assert np.all(info.tension == 0.0)
    assert k > 20


@pytest.mark.parametrize('m_uav,m_load,vl0', [(4.0, 1.0, [0.0, 0.0, 1.0]),
                                              (2.0, 3.0, [-0.1, 0.3, 0.5])])
def test_retightening_conserves_momentum(m_uav, m_load, vl0):
    """One UAV, no thrust, no drag: only gravity acts, so the total momentum is P0 + M g t
    through the jerk. Before it the two bodies fly apart uniformly (relative motion), the jerk
    kills the relative velocity along the wire and keeps the rest, and after it the dumbbell
    spins at constant rate about its free-falling centre of mass: all analytic."""
    L = 3.0
    P = paper_params(1, mass=m_uav, load_mass=m_load, drag=0.0, wire_length=L)
    pu0 = np.array([0.0, 0.0, -13.0])
    pl0 = pu0 + np.array([0.0, 0.0, L - 0.5])
    vu0, vl0 = np.array([0.2, 0.0, 0.0]), np.asarray(vl0)
    s = make_state(P, pu0[None], pl0, uav_velocities=vu0[None], load_velocity=vl0, allow_slack=True)
    assert not s.taut[0]
    M = m_uav + m_load
    P0 = m_uav * vu0 + m_load * vl0
    r0, vr = pl0 - pu0, vl0 - vu0                     # relative position/velocity, uniform
    a, b, c = vr @ vr, 2 * r0 @ vr, r0 @ r0 - L * L
    t_hit = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    u = (r0 + vr * t_hit) / L
    vr_perp = vr - (vr @ u) * u
    dyn = Dynamics(P)
    zero = (np.zeros((1, 3)), np.zeros(1))
    jerks = []
    for _ in range(int(round((t_hit + 0.5) / P.dt))):
        s, info = dyn.step(s, zero)
        jerks += [e for e in info.transitions if e[2]]
        np.testing.assert_allclose(m_uav * s.v[0] + m_load * s.vl, P0 + M * G * E3 * s.t, atol=1e-9)
    assert len(jerks) == 1 and jerks[0][0] == pytest.approx(t_hit, abs=1e-7)
    assert s.taut[0] and s.slack_transitions == 1
    # after the jerk: r(t) = L (u cos(w tau) + e sin(w tau)), w = |vr_perp| / L
    tau = s.t - t_hit
    w = np.linalg.norm(vr_perp) / L
    e = vr_perp / np.linalg.norm(vr_perp) if w > 0 else np.zeros(3)
    r = L * (u * math.cos(w * tau) + e * math.sin(w * tau))
    com = (m_uav * pu0 + m_load * pl0) / M + P0 / M * s.t + 0.5 * G * E3 * s.t ** 2
    np.testing.assert_allclose(s.pl, com + m_uav / M * r, atol=1e-6)
    np.testing.assert_allclose(s.p[0], com - m_load / M * r, atol=1e-6)
    rel_v = s.vl - s.v[0]
    assert abs(rel_v @ r) / L < 1e-6                            # nothing along the wire
    assert np.linalg.norm(rel_v) == pytest.approx(np.linalg.norm(vr_perp), abs=1e-6)
    assert s.distances()[0] == pytest.approx(L, abs=1e-8)     # Baumgarte-stabilised drift


def test_retightening_loses_energy_and_rejoins_constraint_set():
    """Drop the load into a 3-wire formation: each re-tightening is inelastic."""
    P, rho = paper_formation(3, drag=0.0)
    base, f = hover_state(P, LOAD0 + rho, LOAD0)
    state = make_state(P, base.p, LOAD0 + np.array([0.0, 0.0, -0.3]), rotations=base.R,
                       allow_slack=True)
    dyn = Dynamics(P)
    s = state
    for _ in range(100):
        s, info = dyn.step(s, (f, np.zeros(3)))
    assert s.slack_transitions >= 3
    assert info.max_residual < 1e-3
    assert info.taut.sum() >= 1


# --------------------------------------------------------------------------- 5. bad input
@pytest.mark.parametrize('bad', ['nan', 'inf', 'shape', 'yaw'])
def test_step_rejects_bad_commands_and_leaves_state(bad):
    P, rho, state, f = hover(3)
    dyn = Dynamics(P)
    x0 = state.x.copy()
    cmd = f.copy()
    r = np.zeros(3)
    if bad == 'nan':
        cmd[1, 0] = np.nan
    elif bad == 'inf':
        cmd[2, 2] = -np.inf
    elif bad == 'shape':
        cmd = cmd[:2]
    else:
        r[0] = np.nan
    with pytest.raises(ValueError, match='non-finite|expected force'):
        dyn.step(state, (cmd, r))
    np.testing.assert_array_equal(state.x, x0)
    assert state.step == 0 and state.t == 0.0


# --------------------------------------------------------------------------- controller
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_limit_forces_tilt_and_magnitude(seed):
    rng = np.random.default_rng(seed)
    P = paper_params(50, max_thrust=100.0)
    f = rng.normal(0.0, 60.0, (50, 3))
    fl, b3d, mag, tilt = limit_forces(P, f)
    norm = np.linalg.norm(f, axis=1)
    assert np.all(np.linalg.norm(fl, axis=1) <= 100.0 + 1e-9)
    np.testing.assert_array_equal(mag, norm > 100.0)
    tilt_d = np.arccos(np.clip(b3d[:, 2], -1, 1))           # angle of b3_d from down
    assert np.all(tilt_d <= math.radians(30.0) + 1e-9)
    np.testing.assert_allclose(np.linalg.norm(b3d, axis=1), 1.0)
    fs = f * np.minimum(1.0, 100.0 / norm)[:, None]
    up = -fs[:, 2]
    ok = (up > 0) & ~tilt
    np.testing.assert_allclose(fl[ok], fs[ok])               # feasible: unchanged
    cap = (up > 0) & tilt
    np.testing.assert_allclose(fl[cap, 2], fs[cap, 2])       # vertical kept
    np.testing.assert_allclose(np.linalg.norm(fl[cap, :2], axis=1), up[cap] * math.tan(math.radians(30)))
    np.testing.assert_allclose(fl[up <= 0], 0.0)             # no upward part: no thrust
    # -b3_d along the limited force where it is non-zero
    nz = np.linalg.norm(fl, axis=1) > 0
    np.testing.assert_allclose(-b3d[nz], fl[nz] / np.linalg.norm(fl[nz], axis=1)[:, None], atol=1e-12)


def test_absurd_finite_force_saturates_without_overflow():
    P, rho, state, f = hover(3)
    cmd = f.copy()
    cmd[0] = [0.0, 6e307, -8e307]
    s, info = Dynamics(P).step(state, (cmd, np.zeros(3)))
    assert info.magnitude_saturated[0] and info.tilt_limited[0]
    np.testing.assert_allclose(np.linalg.norm(info.commanded_force[0]), 96.0 / math.cos(math.radians(30)))
    assert np.all(np.isfinite(s.x))


def test_attitude_step_response():
    """A 20 deg tilt command: the attitude settles like a 2nd-order loop (25 rad/s, 0.9)."""
    P, rho, state, f = hover(1)
    dyn = Dynamics(P)
    tilt = math.radians(20.0)
    T = float(np.linalg.norm(f[0]))
    cmd = np.array([[T * math.sin(tilt), 0.0, -T * math.cos(tilt)]])
    s = state
    hist = []
    for _ in range(60):
        s, info = dyn.step(s, (cmd, np.zeros(1)))
        hist.append(math.acos(min(1.0, s.R[0, 2, 2])))
    hist = np.array(hist)
    # ~90 % after 0.15 s, settled at 0.6 s, overshoot < 1 % (zeta = 0.9: 0.15 %)
    assert hist[14] > 0.8 * tilt
    assert abs(hist[-1] - tilt) < 1e-4
    assert hist.max() < tilt * 1.01
    assert abs(info.thrust[0] - T) < 1e-3 * T


def test_yaw_rate_tracking():
    P, rho, state, f = hover(3, yaw=0.5)
    dyn = Dynamics(P)
    r = np.array([0.4, -0.3, 1.0])
    s = state
    for _ in range(300):
        s, info = dyn.step(s, (f, r))
    expected = (0.5 + r * 3.0 + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(s.yaw_sp, expected, atol=1e-12)
    err = (yaw_from_rotation(s.R) - expected + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(err) < 2e-3)


def test_yaw_rate_saturated():
    P, rho, state, f = hover(3, max_yaw_rate=1.0)
    s, info = Dynamics(P).step(state, (f, np.array([5.0, 0.0, -9.0])))
    np.testing.assert_array_equal(info.saturated, [True, False, True])
    np.testing.assert_allclose(s.yaw_sp, [0.01, 0.0, -0.01])


def test_determinism():
    runs = []
    for _ in range(2):
        P, rho, state, f = hover(3)
        s, info = fly(P, rho, state, f, 1.0, yaw_rate=0.3)
        runs.append((s.x.copy(), info.tension.copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


# --------------------------------------------------------------------------- helpers
def quaternion_to_rotation(q):
    """(N,4) unit quaternions (x, y, z, w) -> (N,3,3) rotation matrices (the reference)."""
    x, y, z, w = np.asarray(q, dtype=float).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


@pytest.mark.parametrize('seed', [0, 1])
def test_quaternion_roundtrip(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, 3:] < 0, -1, 1)
    R = quaternion_to_rotation(q)
    np.testing.assert_allclose(rotation_to_quaternion(R), q, atol=1e-12)
    np.testing.assert_allclose(np.einsum('nji,njk->nik', R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


def test_desired_attitude_is_rotation_with_yaw():
    b3 = np.array([[0.0, 0.0, 1.0], [math.sin(0.3), 0.0, math.cos(0.3)]])
    R = desired_attitude(b3, np.array([0.7, -2.0]))
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:, :, 2], b3)
    assert yaw_from_rotation(R[0]) == pytest.approx(0.7)
    # level: exactly Rz(psi)
    assert R[0, 0, 0] == pytest.approx(math.cos(0.7)) and R[0, 1, 0] == pytest.approx(math.sin(0.7))


@pytest.mark.parametrize('kw,match', [
    (dict(mass=[4.0, -1.0, 4.0]), 'mass: must be positive'),
    (dict(wire_length=0.0), 'wire_length: must be positive'),
    (dict(mass=[1.0, 2.0]), r'mass: expected a scalar'),
    (dict(inertia=[0.1, 0.1]), r'inertia: expected'),
    (dict(max_tilt=math.radians(95.0)), 'max_tilt'),
    (dict(load_mass=0.0), 'load_mass: must be positive'),
    (dict(drag=[0.1, np.nan, 0.1]), 'drag: must be finite'),
])
def test_params_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        paper_params(3, **kw)


def test_make_state_rejects_stretched_wire():
    P, rho = paper_formation(3)
    p = LOAD0 + rho
    p[1] += (rho[1] / 3.0) * 0.002                         # 2 mm too far
    with pytest.raises(ValueError, match='UAV 2 is stretched by 0.002'):
        make_state(P, p, LOAD0)
    p = LOAD0 + rho * (1 - 0.0015 / 3.0)                    # 1.5 mm too close
    with pytest.raises(ValueError, match='violates its constraint by 0.0015'):
        make_state(P, p, LOAD0)
    s = make_state(P, p, LOAD0, allow_slack=True)
    assert not s.taut.any()


def test_hover_imbalance_tolerated_only_when_asked():
    """Two wires out of a vertical plane cannot hold the load at rest exactly."""
    P = paper_params(2)
    rho = formation_offsets(np.radians([60.0, 60.0]), np.radians([0.0, 179.0]), P.wire_length)
    with pytest.raises(ValueError, match='cannot hold the load at rest'):
        hover_state(P, LOAD0 + rho, LOAD0)
    state, f = hover_state(P, LOAD0 + rho, LOAD0, max_imbalance=0.02)
    T, res = tensions_at_rest(P, LOAD0 + rho, LOAD0, max_imbalance=0.02, return_residual=True)
    assert 0 < res < 0.02 * G
    info = Dynamics(P).evaluate(state, (f, np.zeros(2)))
    assert np.linalg.norm(info.load_acceleration) == pytest.approx(res / P.load_mass, rel=1e-6)

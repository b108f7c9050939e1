"""Ground contact (``SimParams.ground_z``, docs/physics.md "Ground"): a horizontal plane with
Coulomb friction under the UAVs and the load. Pure physics, no rclpy; each test against an
analytic answer, every random generator seeded."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets
from cpf_sim.attitude import desired_attitude, limit_forces
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import SetupError, ground_state, hover_state, tensions_at_rest
from cpf_sim.params import SimParams
from cpf_sim.state import E3, SimState, layout
from sim_testutil import paper_params

GZ = 0.0           # [m, NED] the ground plane of these tests (z = 0, the origin's height)


def one_uav(**kw):
    """One UAV, one wire, no drag (so that a free UAV's motion is exact), a ground at GZ."""
    kw.setdefault('ground_z', GZ)
    return paper_params(1, drag=0.0, **kw)


def hold(P, state, force, steps, external=None):
    """Step ``steps`` times with the UAV forces (N,3) held; returns (states, infos)."""
    dyn = Dynamics(P)
    states, infos = [state], []
    for _ in range(steps):
        state, info = dyn.step(state, (force, np.zeros(P.n_uav)), external=external)
        states.append(state)
        infos.append(info)
    return states, infos


def kinetic(P, s):
    return 0.5 * (float(P.mass @ np.einsum('ij,ij->i', s.v, s.v)) + P.load_mass * float(s.vl @ s.vl))


def load_energy(P, s):
    """Kinetic plus potential energy of the load [J] (NED: potential -m g z)."""
    return 0.5 * P.load_mass * float(s.vl @ s.vl) - P.load_mass * P.gravity * float(s.pl[2])


def hover_force(P):
    return -(P.mass[:, None] * P.gravity) * E3


# --------------------------------------------------------------------------- 1. at rest
def test_load_resting_under_a_slack_wire_has_normal_force_mg_and_stays_put():
    P = one_uav()
    mlg = P.load_mass * P.gravity
    st = ground_state(P, [[0.3, -0.2, -2.0]], [0.0, 0.0, GZ])       # 2.03 m < 3 m: slack
    assert not st.taut[0] and st.contact.tolist() == [False, True]
    dyn = Dynamics(P)
    info0 = dyn.evaluate(st, (hover_force(P), np.zeros(1)))
    assert info0.normal_force[1] == pytest.approx(mlg, rel=1e-9)
    states, infos = hold(P, st, hover_force(P), 200)                 # 2 s
    for s, info in zip(states[1:], infos):
        assert info.normal_force[1] == pytest.approx(mlg, rel=1e-9)
        assert info.normal_force[0] == 0.0 and info.contact.tolist() == [False, True]
        assert not info.sliding.any() and np.all(np.abs(info.friction_force) < 1e-9)
        assert abs(s.pl[2] - GZ) < 1e-12                            # no penetration
        assert np.max(np.abs(s.pl - [0.0, 0.0, GZ])) < 1e-12        # no drift
        assert np.linalg.norm(info.load_acceleration) < 1e-9
    assert states[-1].contact_events.tolist() == [0, 0] and states[-1].slack_transitions == 0


# --------------------------------------------------------------------------- 2. lift-off
def test_a_ramped_tension_lifts_the_load_when_it_reaches_mlg():
    """UAV straight above the load on a taut vertical wire, thrust m g + T0 + k t (held per step):
    the wire tension is the thrust's excess T = F - m g while the load rests (N = m_l g - T) and
    the load leaves the ground at the first step whose tension exceeds m_l g."""
    P = one_uav()
    m, ml, g, L, dt = P.mass[0], P.load_mass, P.gravity, P.wire_length[0], P.dt
    st = ground_state(P, [[0.0, 0.0, GZ - L]], [0.0, 0.0, GZ])
    assert st.taut[0] and st.contact.tolist() == [False, True]
    T0, k = 0.1 * ml * g, 2.0                                        # [N], [N/s]
    dyn = Dynamics(P)
    lift_t, lift_row = None, None
    for _ in range(600):
        F = m * g + T0 + k * st.t
        st, info = dyn.step(st, (np.array([[0.0, 0.0, -F]]), np.zeros(1)))
        if st.contact[1]:
            assert info.tension[0] == pytest.approx(F - m * g, rel=1e-9)
            assert info.normal_force[1] == pytest.approx(ml * g - info.tension[0], abs=1e-9 * ml * g)
            assert abs(st.pl[2] - GZ) < 1e-12
        elif lift_t is None:
            (lift_t, lift_row, after), = info.contact_transitions
            assert lift_row == 1 and after is False and info.normal_force[1] == 0.0
    # analytic: the first step start t_k with T0 + k t_k > m_l g
    t_star = (ml * g - T0) / k
    t_k = math.ceil(t_star / dt - 1e-9) * dt
    assert lift_t == pytest.approx(t_k, abs=1e-9)                   # at that very step
    assert st.contact_events.tolist() == [0, 1] and st.slack_transitions == 0
    assert st.pl[2] < GZ - 0.01 and st.taut[0]                      # climbing on the taut wire
    assert info.max_residual < 1e-6


# --------------------------------------------------------------------------- 3. touchdown
def test_a_dropped_load_lands_inelastically_and_stays():
    P = one_uav(wire_length=20.0)                                    # the wire stays slack
    st = ground_state(P, [[0.0, 0.0, -12.0]], [0.0, 0.0, GZ - 2.0])
    dyn = Dynamics(P)
    f = hover_force(P)
    t_hit = math.sqrt(2.0 * 2.0 / P.gravity)
    landed = None
    for _ in range(150):
        e0 = load_energy(P, st)
        st, info = dyn.step(st, (f, np.zeros(1)))
        assert load_energy(P, st) <= e0 + 1e-9                       # no energy created
        assert st.pl[2] <= GZ + 1e-9                                 # no penetration
        if info.contact_transitions:
            assert landed is None
            (landed, row, after), = info.contact_transitions
            assert row == 1 and after is True
        if landed is not None:
            assert st.contact[1] and abs(st.vl[2]) < 1e-9 and abs(st.pl[2] - GZ) < 1e-9
            assert info.normal_force[1] == pytest.approx(P.load_mass * P.gravity, rel=1e-9)
    assert landed == pytest.approx(t_hit, abs=1e-6)                  # located inside its step
    assert st.contact_events.tolist() == [0, 1]
    np.testing.assert_allclose(st.pl, [0.0, 0.0, GZ], atol=1e-9)


def test_a_load_dropped_with_horizontal_speed_keeps_it_and_slides_to_a_stop():
    """The impact is frictionless along the plane: the tangential speed is kept; then kinetic
    friction decelerates the load at mu g: v(t) = v0 - mu g (t - t_hit), distance v0^2/(2 mu g)."""
    mu, v0 = 0.5, 1.2
    P = one_uav(wire_length=20.0, friction=mu)
    g = P.gravity
    st = ground_state(P, [[0.0, 0.0, -12.0]], [0.0, 0.0, GZ - 1.5])
    st.x[layout(1).vl] = [v0, 0.0, 0.0]
    dyn = Dynamics(P)
    f = hover_force(P)
    t_hit, x_hit, n_slide = None, None, 0
    for _ in range(200):
        e0 = load_energy(P, st)
        st, info = dyn.step(st, (f, np.zeros(1)))
        assert load_energy(P, st) <= e0 + 1e-9
        if info.contact_transitions:
            ((t_hit, _, _),) = info.contact_transitions
            x_hit = v0 * t_hit
            # the tangential speed at the impact is v0; the rest of the step slides at mu g
            assert st.vl[0] == pytest.approx(v0 - mu * g * (st.t - t_hit), abs=1e-9)
        elif t_hit is not None and info.sliding[1]:
            n_slide += 1
            assert st.vl[0] == pytest.approx(v0 - mu * g * (st.t - t_hit), abs=1e-9)
            assert info.friction_force[1] == pytest.approx([-mu * P.load_mass * g, 0.0, 0.0], abs=1e-9)
    assert n_slide > 10
    assert not info.sliding[1] and st.contact[1]                     # stopped: sticks
    np.testing.assert_array_equal(st.vl, 0.0)
    assert st.pl[0] - x_hit == pytest.approx(v0 ** 2 / (2.0 * mu * g), rel=1e-2)
    assert st.pl[0] - x_hit == pytest.approx(v0 ** 2 / (2.0 * mu * g), rel=1e-9)   # in fact exact
    assert st.pl[1] == 0.0 and abs(st.pl[2] - GZ) < 1e-9


def test_a_load_landing_with_its_uav_on_a_taut_wire_loses_energy_and_the_wire_goes_slack():
    """UAV and load descend together at 0.5 m/s on a taut vertical wire: the load stops on the
    ground; the wire cannot push, so the UAV keeps its velocity (the combined impulse)."""
    P = one_uav()
    L, vd = P.wire_length[0], 0.5
    st = ground_state(P, [[0.0, 0.0, GZ - 0.1 - L]], [0.0, 0.0, GZ - 0.1])
    assert st.taut[0] and not st.contact.any()
    st.x[layout(1).vel] = np.tile([0.0, 0.0, vd], 2)
    f = -(P.mass[0] + P.load_mass) * P.gravity * E3[None, :]          # the pair is in equilibrium
    dyn = Dynamics(P)
    for _ in range(40):
        ke0 = kinetic(P, st)
        st, info = dyn.step(st, (f, np.zeros(1)))
        assert kinetic(P, st) <= ke0 + 1e-12
        if info.contact_transitions:
            break
    assert info.contact_transitions[0][1:] == (1, True) and info.transitions[0][1:] == (0, False)
    assert info.contact_transitions[0][0] == pytest.approx(0.1 / vd, abs=1e-6)
    assert st.contact[1] and abs(st.vl[2]) < 1e-9 and not st.taut[0]
    # the UAV kept its speed at the impact; since, its thrust's excess m_l g slows it down
    t_hit = info.contact_transitions[0][0]
    assert st.v[0, 2] == pytest.approx(vd - P.load_mass * P.gravity / P.mass[0] * (st.t - t_hit), abs=1e-9)


@pytest.mark.parametrize('seed', range(6))
def test_every_impact_with_the_ground_removes_energy_and_the_approach_speeds(seed):
    """``Ground.impact`` (wires and ground together) on random states: kinetic energy never
    grows, the normal speed of each body left in contact and the relative speed along each taut
    wire left become zero (the frictionless, inelastic impulse), and nothing is left below the
    plane or beyond a wire's length."""
    rng = np.random.default_rng(seed)
    n = 3
    P = paper_params(n, ground_z=GZ)
    dyn = Dynamics(P)
    p = np.column_stack([rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-2.0, 0.0, n)])
    pl = np.array([0.0, 0.0, GZ])
    d = np.linalg.norm(p - pl, axis=1)
    taut = rng.random(n) < 0.6
    p[taut] = pl + (p[taut] - pl) * (P.wire_length[taut] / d[taut])[:, None]
    p[:, 2] = np.minimum(p[:, 2], GZ)
    st = SimState(layout(n).pack(p=p, pl=pl, v=rng.normal(size=(n, 3)), vl=rng.normal(size=3),
                                 R=np.tile(np.eye(3), (n, 1, 1)), w=np.zeros((n, 3))),
                  np.zeros(n), taut)
    con = np.append(p[:, 2] >= GZ - 1e-9, True) | (rng.random(n + 1) < 0.3)
    ke0 = kinetic(P, st)
    act, con = dyn.ground.impact(st.x, st.taut & (st.distances() >= P.wire_length - 1e-6), con)
    assert kinetic(P, st) <= ke0 + 1e-12
    assert np.all(np.append(st.p[:, 2], st.pl[2]) <= GZ + 1e-9)
    assert np.all(st.distances() <= P.wire_length + 1e-9)
    vz = np.append(st.v[:, 2], st.vl[2])
    # left in contact: at rest along the normal (or pushed down by less than wires.REST_SPEED)
    assert np.all(np.abs(vz[con]) < 1.001e-3)
    L = st.p - st.pl
    rel = np.einsum('ij,ij->i', L, st.v - st.vl) / np.linalg.norm(L, axis=1)
    assert np.all(np.abs(rel[act]) < 1.001e-3)


# --------------------------------------------------------------------------- 4. friction
@pytest.mark.parametrize('mu', [0.3, 0.8])
def test_friction_holds_below_mu_n_and_slides_above_it(mu):
    P = one_uav(wire_length=20.0, friction=mu)
    m, g = P.load_mass, P.gravity
    rng = np.random.default_rng(7)
    direction = np.append(rng.normal(size=2), 0.0)
    direction /= np.linalg.norm(direction)
    st0 = ground_state(P, [[0.0, 0.0, -12.0]], [0.0, 0.0, GZ])
    f = hover_force(P)
    # below mu N: stuck
    F = 0.9 * mu * m * g
    states, infos = hold(P, st0, f, 200, external=(np.zeros((1, 3)), F * direction))
    assert np.max(np.abs(states[-1].pl - st0.pl)) < 1e-9
    assert not any(i.sliding[1] for i in infos)
    np.testing.assert_allclose(infos[-1].friction_force[1], -F * direction, atol=1e-9)
    # above mu N: slides at (F - mu N)/m
    F = 1.5 * mu * m * g
    states, infos = hold(P, st0, f, 100, external=(np.zeros((1, 3)), F * direction))
    a = (F - mu * m * g) / m
    s = states[-1]
    assert all(i.sliding[1] for i in infos)
    assert float(s.vl @ direction) == pytest.approx(a * s.t, rel=1e-2)
    assert float((s.pl - st0.pl) @ direction) == pytest.approx(0.5 * a * s.t ** 2, rel=1e-2)
    assert np.linalg.norm(np.cross(s.vl, direction)) < 1e-9           # along the force
    assert infos[-1].normal_force[1] == pytest.approx(m * g, rel=1e-9)
    np.testing.assert_allclose(infos[-1].load_acceleration, a * direction, atol=1e-9)


def test_a_slanted_taut_wire_drags_the_load_only_above_mu_times_the_reduced_normal_force():
    """Wire at 45 deg pulling with tension T: horizontal pull T/sqrt2, normal force m_l g - T/sqrt2;
    the load sticks while T/sqrt2 <= mu (m_l g - T/sqrt2)."""
    mu = 0.5
    P = one_uav(friction=mu)
    m, ml, g, L = P.mass[0], P.load_mass, P.gravity, P.wire_length[0]
    c = 1.0 / math.sqrt(2.0)
    st0 = ground_state(P, [[L * c, 0.0, GZ - L * c]], [0.0, 0.0, GZ])
    assert st0.taut[0]
    T_limit = mu * ml * g / (c * (1.0 + mu))                           # the largest T that holds
    u = np.array([c, 0.0, -c])                                       # load -> UAV
    for T, stuck in ((0.8 * T_limit, True), (1.3 * T_limit, False)):
        # the UAV balances the tension, held at rest while the load sticks (its thrust axis
        # along the force from the start)
        f = (-m * g * E3 + T * u)[None, :]
        st = st0.copy()
        st.R[:] = desired_attitude(limit_forces(P, f)[1], np.zeros(1))
        states, infos = hold(P, st, f, 100)
        info = infos[0]
        if stuck:
            assert info.tension[0] == pytest.approx(T, rel=1e-6)
            assert info.normal_force[1] == pytest.approx(ml * g - T * c, rel=1e-6)
            assert np.max(np.abs(states[-1].pl - st0.pl)) < 1e-9
            assert not any(i.sliding[1] for i in infos)
            assert max(i.max_residual for i in infos) < 1e-6
        else:
            assert info.sliding[1] and states[-1].pl[0] > st0.pl[0] + 1e-3


# --------------------------------------------------------------------------- 5. UAV on its pad
def test_a_uav_on_its_pad_stays_without_thrust_and_lifts_off_with_thrust():
    P = one_uav()
    m, g = P.mass[0], P.gravity
    st0 = ground_state(P, [[2.0, 0.0, GZ]], [0.0, 0.0, GZ])           # both on the ground, slack
    assert st0.contact.tolist() == [True, True] and not st0.taut[0]
    states, infos = hold(P, st0, np.zeros((1, 3)), 100)
    for s, info in zip(states[1:], infos):
        assert info.thrust[0] == 0.0
        assert info.normal_force[0] == pytest.approx(m * g, rel=1e-9)
        assert info.normal_force[1] == pytest.approx(P.load_mass * g, rel=1e-9)
        assert np.max(np.abs(s.p - st0.p)) < 1e-12 and s.contact.all()
    F = 1.5 * m * g
    states, infos = hold(P, st0, np.array([[0.0, 0.0, -F]]), 50)
    s = states[-1]
    assert infos[0].contact_transitions == [(0.0, 0, False)]
    assert s.contact.tolist() == [False, True] and s.contact_events.tolist() == [1, 0]
    # a level UAV without drag under a constant net force climbs at (F - m g)/m
    assert s.p[0, 2] == pytest.approx(GZ - 0.5 * (F / m - g) * s.t ** 2, rel=1e-9)
    assert all(i.normal_force[0] == 0.0 for i in infos)


def test_a_uav_landing_on_its_pad_touches_down_at_the_analytic_time_and_is_held():
    """Thrust 0.8 m g, 0.5 m/s down from 1 m above the ground (level, no drag, slack wire): it
    lands at the root of 1 = v0 t + 0.1 g t^2, stops there (inelastic) and then rests with normal
    force 0.2 m g."""
    P = one_uav()
    m, g, v0, h = P.mass[0], P.gravity, 0.5, 1.0
    st = ground_state(P, [[2.0, 0.0, GZ - h]], [0.0, 0.0, GZ])
    st.x[layout(1).v] = [0.0, 0.0, v0]
    a = 0.2 * g
    t_hit = (-v0 + math.sqrt(v0 * v0 + 2.0 * a * h)) / a
    states, infos = hold(P, st, np.array([[0.0, 0.0, -0.8 * m * g]]), 100)
    hits = [c for i in infos for c in i.contact_transitions]
    assert len(hits) == 1 and hits[0][1:] == (0, True)
    assert hits[0][0] == pytest.approx(t_hit, abs=1e-6)
    s, info = states[-1], infos[-1]
    assert s.contact.tolist() == [True, True] and s.contact_events.tolist() == [1, 0]
    assert abs(s.p[0, 2] - GZ) < 1e-9 and np.max(np.abs(s.v)) < 1e-9
    assert info.normal_force[0] == pytest.approx(0.2 * m * g, rel=1e-9)
    assert s.p[0, 0] == 2.0                                          # no tangential motion


# --------------------------------------------------------------------------- 6. taut wires
def formation_on_ground(n, ground_z, share=0.5, seed=None):
    """n UAVs at the paper formation's offsets (60 deg elevation) above a load resting at the
    origin, wires taut; commands: hover plus ``share`` of the static tensions (plus seeded noise)."""
    P = paper_params(n, ground_z=ground_z)
    ls = np.radians([0.0, 120.0, -120.0]) if n == 3 else 2 * np.pi * np.arange(n) / n
    rho = formation_offsets(np.full(n, math.radians(60.0)), ls, P.wire_length)
    pl = np.zeros(3)
    if ground_z is not None and ground_z == 0.0:
        st = ground_state(P, rho + pl, pl)
    else:
        st, _ = hover_state(P, rho + pl, pl)
    T = tensions_at_rest(P, rho + pl, pl)
    u = rho / np.linalg.norm(rho, axis=1, keepdims=True)
    f = -(P.mass[:, None] * P.gravity) * E3 + share * T[:, None] * u
    return P, st, f


@pytest.mark.parametrize('n', [3, 5])
def test_taut_wires_with_the_load_on_the_ground_keep_their_length(n):
    P, st, f = formation_on_ground(n, 0.0)
    assert st.taut.all() and st.contact.tolist() == [False] * n + [True]
    dyn = Dynamics(P)
    rng = np.random.default_rng(11 + n)
    res = 0.0
    for k in range(300):                                             # 3 s, noisy commands
        noise = 0.02 * P.load_mass * P.gravity * rng.normal(size=(n, 3))
        st, info = dyn.step(st, (f + noise, np.zeros(n)))
        res = max(res, info.max_residual)
        assert st.contact[n] and info.taut.all() and info.model_break == ''
        assert abs(st.pl[2]) < 1e-9
    assert res < 1e-6
    # the load carries half its weight on the ground (the wires carry the other half)
    assert info.normal_force[n] == pytest.approx(0.5 * P.load_mass * P.gravity, rel=0.1)


def test_a_ground_far_away_changes_nothing():
    """The same run (slack and re-tightening included) without a ground and with one 1 km below:
    identical results, bit for bit."""
    out = []
    for gz in (None, 1000.0):
        P = paper_params(3, ground_z=gz)
        ls = np.radians([0.0, 120.0, -120.0])
        rho = formation_offsets(np.full(3, math.radians(60.0)), ls, P.wire_length)
        st, f = hover_state(P, rho + [0.0, 0.0, -10.0], [0.0, 0.0, -10.0])
        rng = np.random.default_rng(5)
        dyn = Dynamics(P)
        xs, infos = [], []
        for k in range(150):
            kick = 40.0 * rng.normal(size=(3, 3)) if k % 30 < 5 else 0.0   # slack and re-taut
            st, info = dyn.step(st, (f + kick, np.zeros(3)))
            xs.append(st.x)
            infos.append(info)
        out.append((xs, infos, st))
    (xa, ia, sa), (xb, ib, sb) = out
    assert sa.slack_transitions > 0 and sa.slack_transitions == sb.slack_transitions
    for a, b in zip(xa, xb):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(ia, ib):
        np.testing.assert_array_equal(a.tension, b.tension)
        assert a.transitions == b.transitions
        np.testing.assert_array_equal(a.normal_force, 0.0)
        np.testing.assert_array_equal(b.normal_force, 0.0)
        assert not b.contact.any() and b.contact_transitions == []
    assert sb.contact_events.tolist() == [0, 0, 0, 0]


# --------------------------------------------------------------------------- 7. interface
@pytest.mark.parametrize('field, value', [('friction', -0.1), ('friction', float('nan')),
                                          ('friction', float('inf')), ('ground_z', float('nan')),
                                          ('ground_z', float('inf')), ('ground_z', 'low')])
def test_bad_ground_parameters_are_rejected_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        paper_params(1, **{field: value})


def test_from_scenario_reads_the_ground_section():
    class Ground:
        height = 2.5
        friction = 0.7

    class Scn:
        pass

    from cpf_core.scenario import paper_scenario
    base = paper_scenario(uav_count=2)
    assert SimParams.from_scenario(base).ground_z is None
    scn = Scn()
    scn.__dict__.update({k: getattr(base, k) for k in ('uavs', 'load_mass', 'wire_lengths', 'rate', 'gravity',
                                                      'baumgarte_omega', 'baumgarte_zeta')})
    scn.ground = Ground()
    P = SimParams.from_scenario(scn)
    assert P.ground_z == -2.5 and P.friction == 0.7
    assert paper_params(1).friction is None and paper_params(1).ground_z is None      # no default of its own
    with pytest.raises(ValueError, match='friction: is required with a ground'):
        SimParams.from_scenario(base, ground_z=0.0)


def test_ground_state_rejects_what_cannot_exist():
    P = one_uav()
    with pytest.raises(SetupError, match='below the ground'):
        ground_state(P, [[0.0, 0.0, -1.0]], [0.0, 0.0, GZ + 0.01])
    with pytest.raises(SetupError, match='UAV 1 is .* below the ground'):
        ground_state(P, [[0.0, 0.0, GZ + 0.2]], [0.0, 0.0, GZ])
    with pytest.raises(SetupError, match='stretched'):
        ground_state(P, [[3.5, 0.0, GZ]], [0.0, 0.0, GZ])
    with pytest.raises(SetupError, match='no ground'):
        ground_state(paper_params(1), [[0.0, 0.0, -1.0]], [0.0, 0.0, 0.0])
    st = ground_state(P, [[0.0, 0.0, -1.0]], [0.0, 0.0, GZ], yaw=0.3)
    assert st.contact.tolist() == [False, True] and not st.taut[0]
    np.testing.assert_array_equal(st.v, 0.0)
    np.testing.assert_array_equal(st.w, 0.0)
    np.testing.assert_allclose(st.R[0, :, 2], [0.0, 0.0, 1.0], atol=1e-15)   # level


def test_state_contact_fields_default_copy_and_validate():
    P = one_uav()
    st = ground_state(P, [[0.0, 0.0, -1.0]], [0.0, 0.0, GZ])
    plain = SimState(st.x.copy(), st.yaw_sp.copy(), st.taut.copy())
    assert plain.contact.dtype == bool and plain.contact.shape == (2,) and not plain.contact.any()
    assert plain.contact_events.tolist() == [0, 0]
    c = st.copy()
    assert c.contact.tolist() == st.contact.tolist() and not np.shares_memory(c.contact, st.contact)
    assert not np.shares_memory(c.contact_events, st.contact_events)
    with pytest.raises(ValueError, match='contact'):
        SimState(st.x.copy(), st.yaw_sp.copy(), st.taut.copy(), contact=[True])


@pytest.mark.parametrize('n', [1, 3])
def test_taut_wires_between_bodies_on_the_ground_are_a_redundant_set_that_still_solves(n):
    """UAVs on their pads exactly a wire's length from the load, all on the ground: the wires are
    taut and horizontal, so their rows repeat the ground's (a redundant set, least squares). Without
    thrust nothing moves, each body's normal force is its weight and the wires carry nothing; with
    a seeded random push on the load (below friction) still nothing moves."""
    P = paper_params(n, ground_z=GZ)
    ls = 2 * np.pi * np.arange(n) / n
    pads = P.wire_length[:, None] * np.column_stack([np.cos(ls), np.sin(ls), np.zeros(n)])
    st0 = ground_state(P, pads + [0.0, 0.0, GZ], [0.0, 0.0, GZ])
    assert st0.taut.all() and st0.contact.all()
    rng = np.random.default_rng(3)
    push = np.append(rng.normal(size=2), 0.0)
    push *= 0.5 * P.friction * P.load_mass * P.gravity / np.linalg.norm(push)
    for ext in (None, (np.zeros((n, 3)), push)):
        states, infos = hold(P, st0, np.zeros((n, 3)), 50, external=ext)
        s, info = states[-1], infos[-1]
        assert np.all(np.isfinite(s.x)) and info.model_break == ''
        assert np.max(np.abs(s.x[layout(n).trans] - st0.x[layout(n).trans])) < 1e-9
        np.testing.assert_allclose(info.normal_force, np.append(P.mass, P.load_mass) * P.gravity, rtol=1e-9)
        assert not info.sliding.any() and s.contact.all() and s.contact_events.sum() == 0
        assert info.max_residual < 1e-9
        # the ground and the wires hold the push together: the horizontal forces on the load
        # balance it (how they share it is not determined; the smallest solution is taken)
        if ext is not None:
            np.testing.assert_allclose(info.friction_force[n] + info.load_force, -push, atol=1e-9)


@pytest.mark.parametrize('n, seed', [(3, 0), (3, 3), (4, 1)])
def test_random_commands_near_the_ground_keep_every_constraint(n, seed):
    """The formation hovering with the load 0.3 m above the ground under seeded random commands
    (held 0.25 s each; thrust and tilt limited by the simulated controller): touchdowns of the load
    and of UAVs, lift-offs, slides, slack wires and re-tightenings. Throughout: no body below the
    ground (1e-9 m), no negative normal force, the taut wires' residual below 1e-6 m, no model
    break, and every contact transition counted."""
    rng = np.random.default_rng(seed)
    P = paper_params(n, ground_z=GZ)
    ls = np.radians([0.0, 120.0, -120.0]) if n == 3 else 2 * np.pi * np.arange(n) / n
    rho = formation_offsets(np.full(n, math.radians(60.0)), ls, P.wire_length)
    pl0 = np.array([0.0, 0.0, GZ - 0.3])
    st, f0 = hover_state(P, rho + pl0, pl0)
    dyn = Dynamics(P)
    counted = np.zeros(n + 1, dtype=int)
    for k in range(400):
        if k % 25 == 0:
            f = f0 * rng.uniform(0.3, 1.4) + rng.normal(size=(n, 3)) * rng.uniform(0.0, 30.0)
        st, info = dyn.step(st, (f, np.zeros(n)))
        assert np.all(np.isfinite(st.x)) and info.model_break == ''
        assert np.max(np.append(st.p[:, 2], st.pl[2])) <= GZ + 1e-9
        assert np.all(info.normal_force >= 0.0) and np.all(info.normal_force[~st.contact] == 0.0)
        assert info.max_residual < 1e-6
        for t, row, after in info.contact_transitions:
            counted[row] += 1
            assert st.t - P.dt - 1e-12 <= t <= st.t + 1e-12
    np.testing.assert_array_equal(st.contact_events, counted)
    assert counted[n] > 0                                            # the load did touch down


def test_a_curved_slide_follows_its_velocity_within_the_step():
    """A load sliding north at 1 m/s under a constant eastward push of 0.3 m_l g (below friction:
    it stops and sticks): friction follows the turning velocity at every RK4 stage, so the steps
    of 10 ms and 1 ms stop it at the same point (a direction held over each step would be off by
    millimetres); and the work-energy balance closes: 1/2 m v0^2 + F . (p_stop - p0) equals the
    friction's work mu m g * (length of the path, from the 1 ms run)."""
    mu, v0 = 0.5, 1.0
    out = []
    for dt in (0.01, 0.001):
        P = one_uav(wire_length=20.0, friction=mu, dt=dt)
        m, g = P.load_mass, P.gravity
        st = ground_state(P, [[0.0, 0.0, -12.0]], [0.0, 0.0, GZ])
        st.x[layout(1).vl] = [v0, 0.0, 0.0]
        push = np.array([0.0, 0.3 * m * g, 0.0])
        states, infos = hold(P, st, hover_force(P), int(round(0.6 / dt)), external=(np.zeros((1, 3)), push))
        path = sum(np.linalg.norm(b.pl - a.pl) for a, b in zip(states, states[1:]))
        out.append((states[-1], path))
    (s10, _), (s1, path) = out
    assert not s10.contact_events.any() and s10.contact[1]
    np.testing.assert_array_equal(s10.vl, 0.0)                       # stopped, sticks
    assert np.linalg.norm(s10.pl - s1.pl) < 1e-5
    work_in = 0.5 * m * v0 ** 2 + float(push @ s1.pl)
    assert work_in == pytest.approx(mu * m * g * path, rel=1e-4)

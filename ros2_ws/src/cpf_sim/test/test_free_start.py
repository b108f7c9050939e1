"""Any initial state (cpf_sim.initial.free_state) and external forces in the physics."""
import math

import numpy as np
import pytest

from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario, scenario_from_dict
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import SetupError, free_state, initial_state, tensions_at_rest
from cpf_sim.params import SimParams
from sim_testutil import paper_params

G = paper_params().gravity          # [m/s^2] of the paper scenario


def _single(m_uav=4.0, max_thrust=120.0):
    return paper_params(1, mass=m_uav, max_thrust=max_thrust, load_mass=1.0, wire_length=3.0, drag=0.0)


def _pendulum_run(theta0, seconds, dt=0.01):
    """A UAV held still (mass 1e6 kg, thrust its weight) with the load released at theta0 [rad]."""
    P = paper_params(1, mass=1e6, max_thrust=3e7, load_mass=1.0, wire_length=3.0, drag=0.0, dt=dt)
    p = np.array([[0.0, 0.0, -10.0]])
    pl = p[0] + 3.0 * np.array([math.sin(theta0), 0.0, math.cos(theta0)])
    st, hover, _ = free_state(P, p, pl)
    dyn = Dynamics(P)
    cmd = (np.array([[0.0, 0.0, -1e6 * G]]), np.zeros(1))
    xs, es = [], []
    for _ in range(int(round(seconds / dt))):
        st, info = dyn.step(st, cmd)
        rel = st.pl - st.p[0]
        xs.append(rel[0])
        vr = st.vl - st.v[0]
        es.append(0.5 * float(vr @ vr) - G * float(rel[2]))            # energy per kg, in the UAV's frame
        assert info.max_residual < 1e-6
    return np.array(xs), np.array(es), st


def test_pendulum_period_is_two_pi_sqrt_l_over_g():
    theta0 = math.radians(5.0)
    x, e, st = _pendulum_run(theta0, 12.0)
    # upward zero crossings of x, located linearly between samples
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = (i + 1 + (-x[i]) / (x[i + 1] - x[i])) * 0.01
    period = float(np.mean(np.diff(tc)))
    expected = 2 * math.pi * math.sqrt(3.0 / G) * (1 + theta0 ** 2 / 16)     # finite-amplitude correction
    assert len(tc) >= 3
    assert period == pytest.approx(expected, rel=1e-5)
    assert np.max(np.abs(e - e[0])) < 1e-6 * G * 3.0                          # energy is kept
    assert st.slack_transitions == 0


def test_ten_degrees_off_the_vertical_is_accepted_by_the_scenario():
    th = math.radians(10.0)
    scn = scenario_from_dict({'uavs': {'count': 1}, 'formation': {'mu_deg': 90.0, 'l_deg': 0.0},
                              'initial': {'gamma': 0.0, 'uav_positions': [[10.0, 0.0, -12.6]],
                                          'load_position': [10.0 + 3.0 * math.sin(th), 0.0, -12.6 + 3.0 * math.cos(th)],
                                          'uav_velocities': [[0.0, 0.5, 0.0]], 'load_velocity': [0.0, 0.5, 0.0]}})
    params, st, hover, imb = initial_state(scn)
    assert st.taut.all() and np.allclose(st.v, [[0, 0.5, 0]]) and np.allclose(st.vl, [0, 0.5, 0])
    assert imb > 0.1        # the load is not at rest: it swings
    dyn = Dynamics(params)
    for _ in range(100):
        st, info = dyn.step(st, (hover, np.zeros(1)))
        assert info.max_residual < 1e-6


def test_slack_start_falls_freely_until_the_wire_is_taut():
    P = _single()
    p = np.array([[0.0, 0.0, -10.0]])
    st, hover, _ = free_state(P, p, p[0] + [0.0, 0.0, 2.0])          # 1 m of slack
    assert not st.taut[0]
    dyn = Dynamics(P)
    t_taut = None
    for k in range(60):
        st, info = dyn.step(st, (np.array([[0.0, 0.0, -4.0 * G]]), np.zeros(1)))
        if st.taut[0] and t_taut is None:
            t_taut = info.transitions[0][0]
    # the load falls 1 m in sqrt(2 / g) while the UAV hovers (no wire force before)
    assert t_taut == pytest.approx(math.sqrt(2.0 / G), abs=1e-3)


def test_separating_ends_of_a_taut_wire_get_the_inelastic_impulse():
    P = _single()
    p = np.array([[0.0, 0.0, -10.0]])
    st, _, _ = free_state(P, p, p[0] + [0.0, 0.0, 3.0], uav_velocities=[[0.0, 0.0, -1.0]])
    # momentum (4 kg * -1 m/s) shared by 5 kg along the wire
    assert st.v[0] == pytest.approx([0, 0, -0.8]) and st.vl == pytest.approx([0, 0, -0.8])


@pytest.mark.parametrize('pl, what', [([0.0, 0.0, -6.99], 'stretched'), ([0.0, math.nan, -7.5], 'not finite')])
def test_only_impossible_states_are_rejected(pl, what):
    with pytest.raises(ValueError, match=what):
        free_state(_single(), [[0.0, 0.0, -10.0]], pl)


def test_the_stretched_scenario_start_is_a_setup_error():
    scn = scenario_from_dict({'uavs': {'count': 1}, 'formation': {'mu_deg': 90.0, 'l_deg': 0.0},
                              'initial': {'gamma': 0.0, 'uav_positions': [[0.0, 0.0, -10.0]],
                                          'load_position': [0.0, 0.0, -6.9]}})
    with pytest.raises(SetupError, match='stretched'):
        initial_state(scn)


def test_external_force_accelerates_the_load_and_the_uavs():
    P = _single()
    p = np.array([[0.0, 0.0, -10.0]])
    st, _, _ = free_state(P, p, p[0] + [0.0, 0.0, 2.0])          # slack: both bodies free
    dyn = Dynamics(P)
    cmd = (np.array([[0.0, 0.0, -4.0 * G]]), np.zeros(1))
    st1, info = dyn.step(st, cmd, external=(np.array([[2.0, 0.0, 0.0]]), np.array([0.0, -1.0, 0.0])))
    assert st1.vl == pytest.approx([0.0, -0.01, G * 0.01], abs=1e-9)       # (g e3 + F / m_l) dt
    assert st1.v[0] == pytest.approx([0.005, 0.0, 0.0], abs=1e-9)          # F / m dt
    assert info.load_acceleration == pytest.approx([0.0, -1.0, G])


def test_external_force_on_the_load_goes_into_the_wire_tensions():
    scn = load_scenario(None)
    params, st, hover, _ = initial_state(scn)
    dyn = Dynamics(params)
    F = np.array([0.0, 0.0, 1.0])                           # 1 N down on the load
    info = dyn.evaluate(st, (hover, np.zeros(3)), external=(np.zeros((3, 3)), F))
    T0 = dyn.evaluate(st, (hover, np.zeros(3))).tension
    assert info.tension.sum() > T0.sum()


def test_rest_tension_per_kg_is_the_sims_tensions_at_rest():
    scn = load_scenario(None, uav_count=6)
    fps = formation_paths(scn)
    p = np.array([f.eval(0.0).p for f in fps])
    T = tensions_at_rest(SimParams.from_scenario(scn), p, fps[0].load_position(0.0), max_imbalance=0.02)
    assert T == pytest.approx([scn.load_mass * f.rest_tension_per_kg(0.0) for f in fps], rel=1e-9)

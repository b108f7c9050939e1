"""The air in the sim (cpf_sim.outside, docs/wind.md): each body's drag in the wind at it, held
over a step, against analytic answers. Pure physics and the pure engine, no rclpy."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from cpf_core import cdr
from cpf_core.disturbance import no_disturbance
from cpf_core.scenario import scenario_from_dict
from cpf_core.wind import drag, wind_from_dict
from cpf_sim.dynamics import Dynamics
from cpf_sim.engine import SimEngine
from cpf_sim.initial import ground_state
from cpf_sim.outside import OutsideForces
from cpf_sim.params import SimParams
from cpf_sim.state import E3
from sim_testutil import paper_params

RHO = 1.225                      # [kg/m^3] paper.yaml's sim.air_density
EAST = [0.0, 1.0, 0.0]


def steady(speed: float, duration: float = 60.0):
    """A steady, uniform wind of ``speed`` [m/s] blowing east."""
    return wind_from_dict({'mean': {'speed': speed, 'direction': EAST, 'height': 10.0}}, duration, density=RHO)


def test_a_uav_let_go_in_a_steady_wind_reaches_its_speed_with_the_drag_laws_time_constant():
    """A hovering UAV (thrust = its weight, so only the drag acts across) starts at rest in a wind U:
    m dv/dt = 1/2 rho C_dA (U - v)^2 gives v(t) = U t / (tau + t), tau = m / (1/2 rho C_dA U). Its
    wire is slack (the load rests on the ground below it); the drag is held over each 10 ms step."""
    U, cda, m = 5.0, 0.163, 4.0
    P = paper_params(1, drag=0.0, ground_z=0.0, friction=0.8)
    scn = SimpleNamespace(disturbance=no_disturbance(1), wind=steady(U), uavs=[SimpleNamespace(drag_area=[cda] * 3)],
                          load_drag_area=np.array([0.0945] * 3))
    air, dyn = OutsideForces(scn, P), Dynamics(P)
    state = ground_state(P, [[0.0, 0.0, -1.0]], [0.0, 0.0, 0.0])      # 1 m above the load: slack
    hover = (-(P.mass[:, None] * P.gravity) * E3, np.zeros(1))
    tau = m / (0.5 * RHO * cda * U)                                   # 8.02 s
    worst = 0.0
    for _ in range(250):                                              # 2.5 s: 1.6 m of drift, the wire still slack
        state, info = dyn.step(state, hover, external=air.at(state).forces)
        t = state.t
        want = U * t / (tau + t)
        worst = max(worst, abs(state.v[0, 1] - want) / want)
        assert not info.taut[0]
    assert state.v[0, 1] == pytest.approx(U * 2.5 / (tau + 2.5), rel=2e-3)      # 1.19 m/s
    assert worst < 5e-3                          # the hold's error: of order dt / tau = 0.12 %
    assert abs(state.v[0, 0]) < 1e-9 and abs(state.pl[1]) < 1e-9     # nothing across; the load stays put


def test_a_load_under_a_held_uav_leans_by_atan_of_its_drag_over_its_weight():
    """One UAV held in place (a mass of 1e5 kg, its thrust the team's weight), its load in a steady
    wind of 5 m/s: the wire settles at atan(F / (m g)) from the vertical, F = 1/2 rho C_dA U^2."""
    scn = scenario_from_dict({'uavs': {'count': 1, 'mass': 1.0e5, 'max_thrust': 1.0e8, 'drag_area': 0.0},
                              'wind': {'mean': {'speed': 5.0, 'direction': EAST, 'height': 10.0}}, 'duration': 60.0})
    eng = SimEngine(scn)
    f = (0.0, 0.0, -(1.0e5 + scn.load_mass) * scn.gravity)
    for k in range(4000):                                             # 40 s: the swing decays (rate ~0.3 /s)
        assert eng.gate.offer(1, k, f, 0.0).accepted
        assert eng.advance().ok
    s = eng.state
    d = s.p[0] - s.pl                                                 # load -> UAV
    lean = math.atan2(math.hypot(d[0], d[1]), -d[2])
    F = float(np.linalg.norm(drag(RHO, scn.load_drag_area, [0.0, 5.0, 0.0], s.vl)))
    assert F == pytest.approx(0.5 * RHO * 0.0945 * 25.0, rel=1e-3)   # 1.447 N: the load is at rest
    assert lean == pytest.approx(math.atan(F / (scn.load_mass * scn.gravity)), abs=2e-4)     # 8.39 deg
    assert d[1] < -0.4 and abs(d[0]) < 1e-4                           # blown east, the UAV upwind of it


def test_the_state_carries_the_wind_and_drag_at_each_body_and_the_plant_drops_its_linear_drag():
    scn = scenario_from_dict({'wind': {'mean': {'speed': 5.0, 'direction': EAST, 'height': 10.0, 'shear': 'power',
                                                'exponent': 1 / 7},
                                       'turbulence': {'seed': 4, 'sigma': 1.5, 'height': 10.0}}})
    eng = SimEngine(scn)
    assert not eng.params.drag.any()                                  # in air: no D v in the plant
    assert SimParams.from_scenario(scenario_from_dict({})).drag.tolist() == [[0.3] * 3] * 3   # calm: the paper's
    codec = cdr.SystemStateCodec()
    for k in range(50):
        for i in range(1, 4):
            assert eng.gate.offer(i, k, eng.gate.commands()[0][i - 1], 0.0).accepted
        eng.advance()
    s = codec.decode(eng.state_bytes())
    P = np.vstack([s.p, s.load_p])
    w = scn.wind.at(P, s.stamp)
    np.testing.assert_array_equal(s.wind, w[:3])
    np.testing.assert_array_equal(s.load_wind, w[3])
    np.testing.assert_allclose(s.drag_force, drag(RHO, [u.drag_area for u in scn.uavs], w[:3], s.v), rtol=1e-12)
    np.testing.assert_allclose(s.load_drag_force, drag(RHO, scn.load_drag_area, w[3], s.load_v), rtol=1e-12)
    assert not s.external_force.any() and not s.load_external_force.any()      # no push
    assert 3.0 < np.linalg.norm(s.load_wind) < 9.0                   # a 5 m/s breeze with turbulence


def test_calm_air_reports_the_plants_linear_drag_and_no_wind():
    eng = SimEngine(scenario_from_dict({}))
    s = cdr.SystemStateCodec().decode(eng.state_bytes())
    np.testing.assert_array_equal(s.drag_force, -eng.params.drag * s.v)
    assert not s.wind.any() and not s.load_wind.any() and not s.load_drag_force.any()


def _run(seed: int, steps: int = 150) -> list:
    scn = scenario_from_dict({'wind': {'mean': {'speed': 5.0, 'direction': EAST, 'height': 10.0},
                                       'turbulence': {'seed': seed, 'sigma': 1.5}}})
    eng, out = SimEngine(scn), []
    rng = np.random.Generator(np.random.PCG64(9))
    for k in range(steps):
        for i in range(1, 4):
            assert eng.gate.offer(i, k, rng.normal(size=3) + (0.0, 0.0, -44.0), 0.0).accepted
        eng.advance()
        out.append(eng.state_bytes())
    return out


def test_one_seed_gives_the_same_states_byte_for_byte_and_another_seed_other_air():
    a, b, c = _run(3), _run(3), _run(4)
    assert a == b
    codec = cdr.SystemStateCodec()
    assert not np.array_equal(codec.decode(a[-1]).load_wind, codec.decode(c[-1]).load_wind)

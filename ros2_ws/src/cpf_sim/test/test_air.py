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


# ------------------------------------------------------------------ a rigid load: its box's faces
BOX = {'kind': 'rigid', 'mass': 2.0, 'sides': [0.8, 0.6, 0.3], 'attach': 'top_corners'}   # config/box.yaml's
CD = 1.05                        # paper.yaml's load.drag_coefficient


def _box_scenario(direction, speed=5.0, heavy=False):
    uavs = {'count': 4}
    if heavy:                    # held in place: the box hangs from four fixed points
        uavs.update(mass=1.0e5, max_thrust=1.0e8, drag_area=0.0)
    return scenario_from_dict({'uavs': uavs, 'load': dict(BOX), 'duration': 60.0,
                               'wind': {'mean': {'speed': speed, 'direction': direction, 'height': 10.0}}})


def test_a_rigid_loads_drag_area_is_its_boxs_faces_per_body_axis():
    scn = _box_scenario(EAST)
    np.testing.assert_allclose(scn.load_drag_area, CD * np.array([0.6 * 0.3, 0.8 * 0.3, 0.8 * 0.6]), rtol=1e-15)
    assert scenario_from_dict({}).load_drag_area.tolist() == [0.0945] * 3       # the point mass's, per world axis


def test_a_box_meets_the_drag_of_the_faces_the_air_blows_on_turned_with_it():
    """cpf_core.wind.body_drag against the faces written out: each face k (normal e_k = R[:, k])
    meets 1/2 rho C_d A_k |u| (u . e_k) e_k, u the relative air; level and north-facing, air from the
    side blows on the 0.8 x 0.3 m face; turned 90 deg, on the 0.6 x 0.3 m one; at seeded attitudes
    the force is the faces' sum, leans off the air unless the faces are equal, and never adds energy."""
    from cpf_core.wind import body_drag
    from cpf_sim.rigid import quat_to_matrix
    A = CD * np.array([0.18, 0.24, 0.48])
    U = np.array([0.0, 5.0, 0.0])
    q = 0.5 * RHO * 25.0
    np.testing.assert_allclose(body_drag(RHO, A, np.eye(3), U, np.zeros(3)), [0.0, q * A[1], 0.0], rtol=1e-15)
    yaw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])          # body x east
    np.testing.assert_allclose(body_drag(RHO, A, yaw, U, np.zeros(3)), [0.0, q * A[0], 0.0], atol=1e-15)
    np.testing.assert_allclose(body_drag(RHO, [0.0945] * 3, np.eye(3), U, [1.0, 0.0, 0.5]),
                               drag(RHO, [0.0945] * 3, U, [1.0, 0.0, 0.5]), rtol=1e-15)   # R = I: the point mass's
    rng = np.random.Generator(np.random.PCG64(32))
    leans = 0
    for _ in range(50):
        qv = rng.normal(size=4)
        R = quat_to_matrix(qv / np.linalg.norm(qv))
        w, v = rng.normal(scale=4.0, size=3), rng.normal(scale=2.0, size=3)
        u = w - v
        faces = sum(0.5 * RHO * A[k] * np.linalg.norm(u) * (u @ R[:, k]) * R[:, k] for k in range(3))
        F = body_drag(RHO, A, R, w, v)
        np.testing.assert_allclose(F, faces, rtol=1e-12, atol=1e-12)
        assert u @ F >= 0.0                                                      # dissipative
        cube = np.linalg.norm(u) ** 3                                            # between the smallest face and the largest
        assert 0.5 * RHO * A[0] * cube * (1 - 1e-12) <= u @ F <= 0.5 * RHO * A[2] * cube * (1 + 1e-12)
        leans += np.linalg.norm(np.cross(F, u)) > 1e-6 * np.linalg.norm(F) * np.linalg.norm(u)
    assert leans == 50


def test_the_state_reports_a_boxs_drag_at_its_attitude():
    from cpf_core.wind import body_drag
    from cpf_sim.rigid import quat_to_matrix
    scn = _box_scenario(EAST)
    eng, codec = SimEngine(scn), cdr.SystemStateCodec()
    hover = eng.gate.commands()[0]
    for k in range(100):
        for i in range(1, 5):
            assert eng.gate.offer(i, k, hover[i - 1], 0.0).accepted
        assert eng.advance().ok
    s = codec.decode(eng.state_bytes())
    R = quat_to_matrix(s.load_q)
    np.testing.assert_allclose(s.load_drag_force, body_drag(RHO, scn.load_drag_area, R, s.load_wind, s.load_v),
                               rtol=1e-12)
    assert np.linalg.norm(s.load_v) > 0.05                            # blown along: the drag is not the still box's


@pytest.mark.parametrize('direction, face', [(EAST, 0.6 * 0.3), ([1.0, 0.0, 0.0], 0.8 * 0.3)])
def test_a_box_hung_from_fixed_points_in_a_steady_wind_settles_tilted_meeting_its_faces_drag(direction, face):
    """Four UAVs of 1e5 kg held at hover thrust, the box (heading east, the path's tangent) on their
    wires in 5 m/s of air blowing east, from behind it (on its 0.6 x 0.3 m end), or north, from its
    right (its 0.8 x 0.3 m side). It settles: the wires, its weight and the drag balance. The air
    pushes at its centre of mass, below the wires' attachment points, and the wires lean outward, so
    it turns about a point below it, about the axis across the wind: its top downwind, its bottom
    upwind, by about atan(F / (m g - lift)) (an observation, within 10 %). Tilted by theta it meets
    the face and, projected, its 0.8 x 0.6 m bottom, which lifts it: the drag downwind is
    1/2 rho U^2 (C_d A_face cos^2 theta + C_d A_bottom sin^2 theta)."""
    from cpf_sim.rigid import quat_to_matrix
    scn = _box_scenario(direction, heavy=True)
    eng = SimEngine(scn)
    hover = eng.gate.commands()[0]
    for k in range(4000):                                             # 40 s: the swing decays in the air
        for i in range(1, 5):
            assert eng.gate.offer(i, k, hover[i - 1], 0.0).accepted
        assert eng.advance().ok
    s, info, body = eng.state, eng.info, scn.load_body
    R = quat_to_matrix(s.ql)
    L = s.p - s.pl - (R @ body.attach.T).T                            # attachment point -> UAV
    pull = (info.tension[:, None] * L / np.linalg.norm(L, axis=1)[:, None]).sum(axis=0)
    d = eng.air.at(s).load_drag
    weight = np.array([0.0, 0.0, scn.load_mass * scn.gravity])
    assert np.linalg.norm(s.vl) < 1e-2 and np.linalg.norm(s.wl) < 2e-2          # still, to what is left of the swing
    assert np.linalg.norm(pull + d + weight) < 1e-2                   # of 19.6 N of weight and ~3-4 N of drag
    theta = math.acos(R[2, 2])                                        # the tilt
    down = R[:, 2]                                                    # the body's z (its bottom's normal), world
    across = np.cross([0.0, 0.0, 1.0], direction)
    assert down @ np.asarray(direction) < -0.1 and abs(down @ across) < 1e-2    # bottom upwind; about the cross axis to 0.22 deg
    along = float(d @ direction)
    lift = -d[2]
    assert abs(theta - math.atan(along / (weight[2] - lift))) < 0.1 * theta     # 8.7 deg against 9.0; 13.0 against 12.2
    want = 0.5 * RHO * 25.0 * CD * (face * math.cos(theta) ** 2 + 0.8 * 0.6 * math.sin(theta) ** 2)
    assert along == pytest.approx(want, rel=2e-3)                     # 3.00 N and 4.05 N
    assert lift > 0.0                                                 # the tilted bottom lifts it

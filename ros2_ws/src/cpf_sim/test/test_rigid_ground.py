"""A rigid-body load on the ground (issue 32, item 2; cpf_sim.rigid_ground; docs/rigid_load.md,
"On the ground"), against analytic answers: the issue's box dropped flat and on one corner with
an energy that never grows, resting on its four bottom corners with its weight, sliding to the
stop that Coulomb friction gives, and bearing what its wires do not carry."""
import math

import numpy as np
import pytest

from sim_testutil import paper_params
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import rigid_hover_state
from cpf_core.payload import RigidLoad
from cpf_sim.rigid import quat_to_matrix, quat_turn
from cpf_sim.state import RIGID_GROUND_ITEMS, layout

E3 = np.array([0.0, 0.0, 1.0])
BOX = (0.8, 0.6, 0.3)        # [m] the box, 2 kg
MASS = 2.0
N = 4
BOTTOM = [N + k for k, c in enumerate(RigidLoad.box(MASS, BOX, np.zeros((1, 3))).corners()) if c[2] > 0]


def _setup(friction=0.5, height=0.6):
    """The box on four UAVs' wires at its top corners, its centre ``height`` above a ground at
    z = 0, and the Dynamics; the wires 60 deg up along the diagonals."""
    corners = RigidLoad.box(MASS, BOX, np.zeros((1, 3))).top_corners()
    body = RigidLoad.box(MASS, BOX, corners)
    P = paper_params(N, load_mass=MASS, rigid_load=body, ground_z=0.0, friction=friction)
    out = corners * np.array([1.0, 1.0, 0.0])
    out /= np.linalg.norm(out, axis=1)[:, None]
    el = math.radians(60.0)
    s, f, _ = rigid_hover_state(P, out * math.cos(el) - E3 * math.sin(el), [0.0, 0.0, -height])
    return P, Dynamics(P), s, f


def _energy(P, s):
    """The load's kinetic and potential energy [J] (NED: z down)."""
    J = P.rigid_load.inertia
    return 0.5 * MASS * s.vl @ s.vl + 0.5 * s.wl @ J @ s.wl - MASS * P.gravity * s.pl[2]


def _free_drop(q, steps, height=0.6, v0=(0.0, 0.0, 0.0)):
    """The box released from every wire at attitude q and velocity v0, dropped from ``height``:
    (P, the states, the infos)."""
    P, dyn, s, f = _setup(height=height)
    s = dyn.release(s, np.ones(N, dtype=bool))
    lay = layout(N, True)
    s.x[lay.ql] = q
    s.x[lay.vl] = v0
    states, infos = [s], []
    for _ in range(steps):
        s, info = dyn.step(s, (f, np.zeros(N)))
        assert info.model_break == ''
        states.append(s)
        infos.append(info)
    return P, states, infos


def test_a_box_dropped_flat_lands_on_its_four_bottom_corners_and_rests_with_its_weight():
    """From 0.45 m of fall (centre 0.6 m up, half-height 0.15 m): the four bottom corners touch
    at once, the impact is inelastic (the energy left is the potential m g c/2 of the centre at
    rest), the ground then bears m g, and nothing moves by more than 1e-9 m over 2 s."""
    P, states, infos = _free_drop([0.0, 0.0, 0.0, 1.0], 300)
    g = P.gravity
    touch = [k for k, i in enumerate(infos) if i.contact_transitions]
    assert len(touch) == 1                               # one impact, all four at once
    tr = infos[touch[0]].contact_transitions
    assert sorted(r for _, r, after in tr if after) == BOTTOM
    t_hit = math.sqrt(2.0 * 0.45 / g)
    assert all(abs(t - t_hit) < 1e-6 for t, _, _ in tr)      # located within the events' tolerance
    end = states[-1]
    assert np.flatnonzero(end.contact).tolist() == BOTTOM
    assert end.pl[2] == pytest.approx(-0.15, abs=1e-9)
    assert _energy(P, end) == pytest.approx(MASS * g * 0.15, rel=1e-9)
    assert np.sum(infos[-1].normal_force) == pytest.approx(MASS * g, rel=1e-9)
    assert np.all(infos[-1].normal_force[BOTTOM] > 0.0)
    after = states[touch[0] + 1]
    assert np.max(np.abs(end.x[layout(N).pos][-3:] - after.x[layout(N).pos][-3:])) < 1e-9
    assert np.max(np.abs(end.wl)) < 1e-9 and np.max(np.abs(end.vl)) < 1e-9


def test_a_box_dropped_on_one_corner_never_gains_energy_and_comes_to_rest_flat():
    """Tilted about two axes, the box lands on one corner, turns and lands on others, and comes to
    rest flat on its four bottom corners. Its energy never grows (by 1e-9 J) from one step to the
    next, impacts included, and it loses energy at each impact."""
    q = quat_turn([0.0, 0.0, 0.0, 1.0], [0.4, 0.28, 0.2])
    P, states, infos = _free_drop(q, 300)
    E = np.array([_energy(P, s) for s in states])
    assert np.max(np.diff(E)) < 1e-9
    first = next(i for i in infos if i.contact_transitions)
    assert len(first.contact_transitions) == 1 and first.contact_transitions[0][2]    # one corner
    hits = [k for k, i in enumerate(infos) if any(a for _, _, a in i.contact_transitions)]
    assert len(hits) >= 2
    for k in hits:
        assert E[k + 1] < E[k] - 1e-3                    # an inelastic impact loses energy
    end = states[-1]
    assert np.flatnonzero(end.contact).tolist() == BOTTOM
    R = quat_to_matrix(end.ql)
    assert math.degrees(math.acos(min(1.0, R[2, 2]))) < 1e-6          # flat
    assert np.max(np.abs(end.vl)) < 1e-6 and np.max(np.abs(end.wl)) < 1e-6
    assert np.sum(infos[-1].normal_force) == pytest.approx(MASS * P.gravity, rel=1e-6)


def test_a_sliding_box_stops_where_coulomb_friction_says():
    """Set down flat at 1 m/s along x with friction 0.5: it decelerates at mu g while it slides,
    the friction force -mu m g, and stops after v^2 / (2 mu g), at 1 / (mu g) s."""
    mu, v0 = 0.5, 1.0
    P, states, infos = _free_drop([0.0, 0.0, 0.0, 1.0], 40, height=0.15, v0=(v0, 0.0, 0.0))
    g = P.gravity
    x0 = states[0].pl[0]
    t_stop = v0 / (mu * g)
    for s, i in zip(states[1:], infos):
        if s.t < t_stop - 0.01:
            assert s.vl[0] == pytest.approx(v0 - mu * g * s.t, abs=1e-9)
            assert np.all(i.sliding[BOTTOM])
            np.testing.assert_allclose(i.friction_force.sum(axis=0), [-mu * MASS * g, 0.0, 0.0], atol=1e-9)
    end = states[-1]
    assert end.pl[0] - x0 == pytest.approx(v0 * v0 / (2.0 * mu * g), abs=1e-8)
    assert abs(end.vl[0]) < 1e-9 and not infos[-1].sliding.any()
    assert end.pl[2] == pytest.approx(-0.15, abs=1e-12)


def test_a_box_on_the_ground_bears_what_its_wires_do_not_carry():
    """The box resting on the ground under taut wires whose UAVs command their weight and half
    their share of it: the UAVs swing on their wires and the tensions change, and at every step
    the box stays where it is (1e-9 m) and the ground's force balances the box's weight and the
    wires' pull, the normal m g + sum T_i u_iz (u_i the wire's direction up to its UAV, z down)
    and the friction against their horizontal pull (1e-9 N)."""
    P, dyn, s, f = _setup(height=0.15)
    m = P.mass[:, None]
    weight = -m * P.gravity * E3
    cmd = weight + 0.5 * (f - weight)
    pl0 = None
    for k in range(150):
        s, info = dyn.step(s, (cmd, np.zeros(N)))
        assert info.model_break == '' and info.max_residual < 1e-9
        assert s.taut.all() and np.flatnonzero(s.contact).tolist() == BOTTOM
        R = quat_to_matrix(s.ql)
        L = s.p - s.pl - P.rigid_load.attach @ R.T
        pull = (info.tension[:, None] * L / np.linalg.norm(L, axis=1)[:, None]).sum(axis=0)
        assert np.sum(info.normal_force) == pytest.approx(MASS * P.gravity + pull[2], abs=1e-9)
        np.testing.assert_allclose(info.friction_force.sum(axis=0)[:2], -pull[:2], atol=1e-9)
        pl0 = s.pl.copy() if pl0 is None else pl0
        assert np.max(np.abs(s.pl - pl0)) < 1e-9
    assert 0.4 < np.sum(info.normal_force) / (MASS * P.gravity) < 0.6


def test_the_pickup_starts_with_the_box_flat_on_the_ground_and_the_uavs_on_their_pads():
    """config/pickup_box.yaml's start (cpf_sim.initial.initial_state): the UAVs on their pads, the
    box's four bottom corners on the ground with its centre 0.15 m up, level with the first pose's
    heading, every wire slack, nothing moving, and no hover force."""
    import os
    from cpf_core.scenario import load_scenario
    from cpf_sim.initial import initial_state
    root = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..')
    scn = load_scenario(os.path.join(root, 'config', 'pickup_box.yaml'))
    P, s, hover, imbalance = initial_state(scn)
    assert P.rigid_load is not None and P.ground_z == 0.0
    assert s.contact[:N].all() and np.flatnonzero(s.contact[N:]).tolist() == [b - N for b in BOTTOM]
    assert np.allclose(s.pl, [10.0, 0.0, -0.15], atol=1e-12) and np.all(s.p[:, 2] == 0.0)
    assert quat_to_matrix(s.ql)[2, 2] == pytest.approx(1.0, abs=1e-15)
    assert not s.taut.any() and not hover.any() and imbalance == 0.0
    assert not s.v.any() and not s.vl.any() and not s.wl.any()


def test_a_start_with_the_box_through_the_ground_is_refused_naming_its_corner():
    from cpf_sim.initial import SetupError, rigid_ground_state
    P, dyn, s, f = _setup(height=0.15)
    pads = s.p.copy()
    pads[:, 2] = 0.0
    with pytest.raises(SetupError, match=r"^rigid_ground_state: corner \d of the load's box is 0\.05 m below the ground"):
        rigid_ground_state(P, pads, [0.0, 0.0, -0.1])
    with pytest.raises(SetupError, match=r'^rigid_ground_state: UAV 2 is 0\.5 m below the ground'):
        bad = pads.copy()
        bad[1, 2] = 0.5
        rigid_ground_state(P, bad, [0.0, 0.0, -0.15])
    st = rigid_ground_state(P, pads, [0.0, 0.0, -0.15])
    assert st.contact[:N].all() and np.flatnonzero(st.contact).tolist()[N:] == BOTTOM


def test_the_state_message_carries_the_box_as_one_load_the_sum_of_its_corners():
    """/cpf/state at config/pickup_box.yaml's start (cpf_sim.engine.SimEngine.state_bytes): the
    load on the ground with the four bottom corners' normal forces summed, m g (the wires slack),
    no contact event yet; each UAV on its pad."""
    import os
    from cpf_core import cdr
    from cpf_core.scenario import load_scenario
    from cpf_sim.engine import SimEngine
    root = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..')
    eng = SimEngine(load_scenario(os.path.join(root, 'config', 'pickup_box.yaml')))
    info = eng.info
    assert info.normal_force.shape == (N + RIGID_GROUND_ITEMS,)
    assert np.count_nonzero(info.normal_force[N:] > 0.0) == 4
    s = cdr.SystemStateCodec().decode(eng.state_bytes())
    assert s.load_on_ground and not s.load_sliding and s.load_contact_events == 0
    assert s.load_normal_force == pytest.approx(MASS * 9.81, rel=1e-12)
    assert s.load_normal_force == float(info.normal_force[N:].sum())
    assert s.on_ground.all() and np.allclose(s.load_friction_force, 0.0)


def test_a_rigid_load_in_the_air_has_a_row_per_corner_too():
    """Without a ground the ground's rows of a rigid load's state and step info are its corners'
    as well (all zero): one shape for a layout."""
    corners = RigidLoad.box(MASS, BOX, np.zeros((1, 3))).top_corners()
    P = paper_params(N, load_mass=MASS, rigid_load=RigidLoad.box(MASS, BOX, corners))
    dyn = Dynamics(P)
    out = corners * np.array([1.0, 1.0, 0.0])
    out /= np.linalg.norm(out, axis=1)[:, None]
    s, f, _ = rigid_hover_state(P, out * math.cos(1.0) - E3 * math.sin(1.0), [0.0, 0.0, -10.0])
    s, info = dyn.step(s, (f, np.zeros(N)))
    for a in (s.contact, s.contact_events, info.normal_force, info.contact, info.sliding):
        assert a.shape == (N + RIGID_GROUND_ITEMS,) and not a.any()
    assert info.friction_force.shape == (N + RIGID_GROUND_ITEMS, 3) and not info.friction_force.any()

"""Resting contact with the ground at an impact (docs/physics.md, "Ground"): wires that go taut
on a load resting on the ground (the pickup's PRETENSION), and a body that leaves the plane. Pure
physics, no rclpy; analytic or counted expectations, every random generator seeded."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import ground_state
from cpf_sim.state import E3
from sim_testutil import paper_params


def slack_ring_on_ground(n, speed, seed):
    """n UAVs at the paper formation's offsets (60 deg elevation) above a load resting at the
    origin, each wire 10-80 um short of its length (seeded, so the wires reach it within ~9 ms of
    each other, most within 1-2 ms), each UAV moving out along its wire at ``speed``; commands:
    hover plus a designed tension along the wire whose vertical parts sum to 0.4 m_l g."""
    P = paper_params(n, ground_z=0.0, drag=0.0)
    rng = np.random.default_rng(seed)
    ls = np.radians([0.0, 120.0, -120.0]) if n == 3 else 2 * np.pi * np.arange(n) / n
    u = formation_offsets(np.full(n, math.radians(60.0)), ls, P.wire_length)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    short = rng.uniform(10e-6, 80e-6, n)
    st = ground_state(P, u * (P.wire_length - short)[:, None], np.zeros(3))
    assert not st.taut.any() and st.contact.tolist() == [False] * n + [True]
    st.v[:] = speed * u
    T = 0.4 * P.load_mass * P.gravity / n / math.sin(math.radians(60.0))
    f = -(P.mass[:, None] * P.gravity) * E3 + T * u
    return P, st, f, u


@pytest.mark.parametrize('n, seed', [(3, 1), (3, 2), (6, 3), (6, 4)])
def test_wires_reaching_their_length_on_a_resting_load_go_taut_once_and_the_load_stays(n, seed):
    """The pickup's PRETENSION (8 mm/s, 4 kg UAVs, 1 kg load on the ground, friction 0.5): each
    wire's jerk is far below what the load's weight and friction absorb within the 10 ms step, so
    the load is resting contact (it neither hops nor slides) and each wire's impact stops its own
    UAV along the wire: exactly n slack transitions (one taut per wire), no load contact event,
    the load does not move. (Before the ground's resting-contact rule: a cascade of 47 taut <->
    slack transitions and 32 load touchdowns and lift-offs within 40 ms for N = 3.)"""
    P, st, f, u = slack_ring_on_ground(n, 8e-3, seed)
    dyn = Dynamics(P)
    for _ in range(30):                                              # 0.3 s
        before = st
        st, info = dyn.step(st, (f, np.zeros(n)))
        assert st.contact[n] and info.model_break == ''
        assert np.max(np.abs(st.pl)) < 1e-6 and np.linalg.norm(st.vl) < 1e-6   # load unmoved
        for _, i, taut in info.transitions:                         # each wire: taut, once
            assert taut and not before.taut[i]
    assert st.taut.all() and st.slack_transitions == n
    assert st.contact_events.tolist() == [0] * (n + 1)
    assert info.max_residual < 1e-7
    # the designed tensions are carried, the rest of the weight by the ground
    T = 0.4 * P.load_mass * P.gravity / n / math.sin(math.radians(60.0))
    assert info.tension == pytest.approx(np.full(n, T), rel=1e-3)
    assert info.normal_force[n] == pytest.approx(0.6 * P.load_mass * P.gravity, rel=1e-3)


def test_a_load_leaving_the_plane_flies_ballistically_and_lands_once():
    """A load at the plane moving up at 20 mm/s under a slack wire is in flight (it is not held by
    the ground's Baumgarte row, as it was before: a body at the plane joined the contact set
    whatever its speed away from it): z(t) = -v t + g t^2 / 2 [NED], back on the plane at
    t = 2 v / g (4.08 ms) with one touchdown, then at rest."""
    P = paper_params(1, ground_z=0.0, drag=0.0)
    st = ground_state(P, [[0.3, -0.2, -2.0]], [0.0, 0.0, 0.0])       # 2.03 m < 3 m: slack
    st.contact[1] = False
    g, v, h = P.gravity, 20e-3, 1e-3
    st.vl[:] = [0.0, 0.0, -v]
    dyn = Dynamics(P)
    f = -(P.mass[:, None] * g) * E3
    for k in range(1, 5):                                            # 4 ms in the air
        st, info = dyn.step(st, (f, np.zeros(1)), dt=h)
        t = k * h
        assert not st.contact[1]
        assert st.pl[2] == pytest.approx(-v * t + 0.5 * g * t * t, abs=1e-12)
        assert st.vl[2] == pytest.approx(-v + g * t, abs=1e-12)
    st, info = dyn.step(st, (f, np.zeros(1)), dt=h)                  # lands at 4.08 ms
    assert st.contact[1] and abs(st.pl[2]) < 1e-12 and abs(st.vl[2]) < 1e-9
    assert info.contact_transitions[0][0] == pytest.approx(2 * v / g, abs=1e-5)  # LOCATE_TOL / v
    assert st.contact_events.tolist() == [0, 1]
    for _ in range(20):
        st, info = dyn.step(st, (f, np.zeros(1)))
    assert st.contact[1] and abs(st.pl[2]) < 1e-12 and st.contact_events.tolist() == [0, 1]
    assert info.normal_force[1] == pytest.approx(P.load_mass * g, rel=1e-9)

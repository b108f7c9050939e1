"""Hook release (a vehicle failure, ``Dynamics.release`` and ``SimState.released``): a released wire
is detached from the load for good. Pure physics, no rclpy; seeded, analytic answers where there
are any."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets
from cpf_sim.dynamics import CONTACT_FRACTION, Dynamics
from cpf_sim.initial import hover_state, make_state
from cpf_sim.state import SimState
from sim_testutil import paper_params

E3 = np.array([0.0, 0.0, 1.0])
LOAD0 = np.array([0.0, 0.0, -10.0])


def formation(n, **kw):
    """Paper formation of n UAVs (elevation 60 deg, azimuths 0/120/-120 deg for 3, a symmetric
    ring otherwise, 3 m wires) hovering with the load at rest: (params, state, hover forces)."""
    P = paper_params(n, **kw)
    ls = np.radians([0.0, 120.0, -120.0]) if n == 3 else 2 * np.pi * np.arange(n) / n
    rho = formation_offsets(np.full(n, math.radians(60.0)), ls, P.wire_length)
    state, f = hover_state(P, LOAD0 + rho, LOAD0)
    return P, state, f


def assert_no_wire(info, i):
    """Row i of ``info`` is that of a released hook: no wire at all, exactly."""
    assert info.tension[i] == 0.0 and not info.taut[i]
    assert info.residual[i] == 0.0 and info.slack[i] == 0.0
    np.testing.assert_array_equal(info.cable_force[i], 0.0)
    assert all(j != i for (_, j, _) in info.transitions)


# --------------------------------------------------------------------------- release() itself
def test_release_is_pure_and_the_flag_survives_copy_and_step():
    P, state, f = formation(3)
    dyn = Dynamics(P)
    assert state.released.dtype == bool and not state.released.any()      # the default
    x0, taut0 = state.x.copy(), state.taut.copy()
    rel = dyn.release(state, [2])
    # the input is untouched
    np.testing.assert_array_equal(state.x, x0)
    np.testing.assert_array_equal(state.taut, taut0)
    assert not state.released.any()
    # the new state: only the flags of row 2 (0-based) changed
    np.testing.assert_array_equal(rel.released, [False, False, True])
    np.testing.assert_array_equal(rel.taut, [True, True, False])
    np.testing.assert_array_equal(rel.x, x0)
    assert not np.shares_memory(rel.x, state.x) and not np.shares_memory(rel.released, state.released)
    assert (rel.t, rel.step, rel.slack_transitions, rel.model_breaks) == (
        state.t, state.step, state.slack_transitions, state.model_breaks)   # not a slack transition
    # copy() copies the flag (a new array)
    c = rel.copy()
    np.testing.assert_array_equal(c.released, rel.released)
    c.released[0] = True
    assert not rel.released[0]
    # step() carries it (a new array) and keeps the wire out of the constraint set
    s, info = dyn.step(rel, (f, np.zeros(3)))
    np.testing.assert_array_equal(s.released, [False, False, True])
    assert not np.shares_memory(s.released, rel.released)
    assert not s.taut[2] and s.slack_transitions == 0
    assert_no_wire(info, 2)
    # evaluate() at a released state
    assert_no_wire(dyn.evaluate(rel, (f, np.zeros(3))), 2)
    # releasing again, by an int or a bool mask, changes nothing more
    again = dyn.release(s, 2)
    np.testing.assert_array_equal(again.released, s.released)
    np.testing.assert_array_equal(again.x, s.x)
    np.testing.assert_array_equal(dyn.release(state, np.array([False, False, True])).released, rel.released)
    np.testing.assert_array_equal(dyn.release(state, []).released, state.released)


@pytest.mark.parametrize('ids', [[3], [-1], [0.5], np.array([True, False])])
def test_release_rejects_rows_that_are_not_uavs(ids):
    P, state, _ = formation(3)
    with pytest.raises(ValueError, match='release'):
        Dynamics(P).release(state, ids)


def test_released_flag_is_checked_and_taut_flag_of_a_released_wire_is_ignored():
    P, state, f = formation(3)
    with pytest.raises(ValueError, match='released'):
        SimState(state.x, state.yaw_sp, state.taut, released=np.zeros(2, bool))
    # a state whose released wire is still flagged taut (set by hand): the wire is still no wire
    dyn = Dynamics(P)
    by_hand = SimState(state.x.copy(), state.yaw_sp.copy(), state.taut.copy(), released=[True, False, False])
    assert by_hand.taut[0]
    assert_no_wire(dyn.evaluate(by_hand, (f, np.zeros(3))), 0)
    s1, i1 = dyn.step(by_hand, (f, np.zeros(3)))
    s2, i2 = dyn.step(dyn.release(state, [0]), (f, np.zeros(3)))
    assert_no_wire(i1, 0)
    np.testing.assert_array_equal(s1.x, s2.x)
    assert s1.slack_transitions == s2.slack_transitions == 0


# --------------------------------------------------------------------------- all released
@pytest.mark.parametrize('n,seed', [(3, 0), (6, 1)])
def test_load_falls_freely_when_every_hook_releases(n, seed):
    """With every wire detached only gravity acts on the load (it has no drag): p_l(t) =
    p0 + v0 t + g e3 t^2 / 2, which RK4 integrates exactly (to rounding). The UAVs keep flying
    their hover commands, so they climb away from the falling load: every wire ends up far
    longer than its length and none may jerk taut."""
    P, base, f = formation(n)
    G = P.gravity
    rng = np.random.default_rng(seed)
    v0 = rng.normal(scale=1.0, size=3)
    # the whole formation translating rigidly at v0 (consistent with the taut wires)
    state = make_state(P, base.p, base.pl, uav_velocities=np.tile(v0, (n, 1)), load_velocity=v0,
                       rotations=base.R)
    assert state.taut.all()
    dyn = Dynamics(P)
    s = dyn.release(state, np.arange(n))
    assert not s.taut.any() and s.slack_transitions == 0
    pl0 = s.pl.copy()
    for k in range(1, 301):
        s, info = dyn.step(s, (f, np.zeros(n)))
        t = k * P.dt
        np.testing.assert_allclose(s.pl, pl0 + v0 * t + 0.5 * G * E3 * t * t, rtol=0, atol=1e-9)
        np.testing.assert_allclose(s.vl, v0 + G * E3 * t, rtol=0, atol=1e-9)
        np.testing.assert_allclose(info.load_acceleration, G * E3, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(info.load_force, 0.0)
        np.testing.assert_array_equal(info.tension, 0.0)
        np.testing.assert_array_equal(info.cable_force, 0.0)
        np.testing.assert_array_equal(info.residual, 0.0)
        np.testing.assert_array_equal(info.slack, 0.0)
        assert not info.taut.any() and not s.taut.any() and info.transitions == []
        assert info.model_break == ''
    assert s.slack_transitions == 0 and s.model_breaks == 0 and s.released.all()
    assert np.all(s.distances() > P.wire_length + 10.0)       # far beyond any wire's length


# --------------------------------------------------------------------------- one released
HOLD_STEPS = 100        # the released UAV flies its hover command (away from the load) this long
KP, KD = 16.0, 8.0      # [1/s^2, 1/s] then a PD on the load's position flies it into the load


def fly_into_the_load(dyn, s, f, k, steps=300, callback=None):
    """Hover commands for every UAV; after HOLD_STEPS, UAV k is steered into the load."""
    P = dyn.params
    n = P.n_uav
    m = P.mass[k]
    for step in range(steps):
        cmd = f.copy()
        if step >= HOLD_STEPS:
            cmd[k] = m * (KP * (s.pl - s.p[k]) + KD * (s.vl - s.v[k]) - P.gravity * E3) + P.drag[k] * s.v[k]
        s, info = dyn.step(s, (cmd, np.zeros(n)))
        if callback:
            callback(s, info)
    return s, info


@pytest.mark.parametrize('n,seed', [(3, 0), (6, 1)])
def test_a_released_wire_stays_detached(n, seed):
    """N UAVs hovering on hover commands; one hook releases. Its UAV first drifts away (its
    hover command pulled against the wire: the distance exceeds the wire's length, where a
    wire would jerk taut), then is flown back through its length and into the load (where an
    attached UAV would be a contact break). The released wire stays no wire, the others stay
    on their constraints, and the model never breaks."""
    P, state, f = formation(n)
    k = int(np.random.default_rng(seed).integers(n))
    dyn = Dynamics(P)
    s = dyn.release(state, [k])
    others = np.arange(n) != k
    L = P.wire_length[k]
    seen = {'d': [], 'res': 0.0}

    def check(s, info):
        assert_no_wire(info, k)
        assert not s.taut[k] and s.released[k] and np.count_nonzero(s.released) == 1
        assert info.model_break == ''
        seen['d'].append(s.distances()[k])
        seen['res'] = max(seen['res'], float(info.residual[others].max()))

    s, info = fly_into_the_load(dyn, s, f, k, callback=check)
    d = np.array(seen['d'])
    assert d[:HOLD_STEPS].max() > L + 0.25                   # well beyond its length ...
    assert np.any(d[HOLD_STEPS:] < L - 1.0)                  # ... back within it ...
    assert d.min() < CONTACT_FRACTION * L                    # ... and into the load
    assert seen['res'] < 1e-6
    assert s.model_breaks == 0 and s.step == 300
    assert s.taut[others].all()                              # the others hold the load throughout
    assert s.slack_transitions == 0


def test_a_stretched_released_wire_stays_out_when_other_wires_retighten():
    """UAV 1's hook releases and it drifts away beyond its wire's length; then UAV 2 is dropped
    (2 g down for 0.1 s) so that its wire goes slack and jerks taut again, again and again with
    UAV 3's. Each re-tightening projects the positions onto the constraints and moves the load:
    a stretched slack wire would join there, the released one must not."""
    P, state, f = formation(3)
    G = P.gravity
    dyn = Dynamics(P)
    s = dyn.release(state, [0])
    for step in range(200):
        cmd = f.copy()
        if 100 <= step < 110:
            cmd[1] = P.mass[1] * np.array([0.0, 0.0, 2.0 * G])
        s, info = dyn.step(s, (cmd, np.zeros(3)))
        assert_no_wire(info, 0)
        assert info.model_break == ''
        assert info.residual[1:].max() < 1e-6
    assert s.slack_transitions >= 10                          # the others' events, only
    assert s.distances()[0] > P.wire_length[0] + 2.0


def test_retighten_never_joins_a_released_wire():
    """``retighten``'s projection joins a slack wire it leaves stretched, unless it is released."""
    P, state, _ = formation(3)
    dyn = Dynamics(P)
    x = state.x.copy()
    lay_p = x[:9].reshape(3, 3)
    lay_p[0] += 0.5 * (lay_p[0] - state.pl) / 3.0              # UAV 1 0.5 m beyond its length
    act = np.array([False, True, True])
    assert dyn.retighten(x.copy(), act)[0]                     # attached: it joins
    released = np.array([True, False, False])
    y = x.copy()
    got = dyn.retighten(y, act, released)
    np.testing.assert_array_equal(got, act)
    np.testing.assert_array_equal(y[:3], x[:3])                # nothing moved UAV 1
    assert not dyn.retighten(x.copy(), np.ones(3, bool), released)[0]


def test_the_same_flight_without_the_release_is_a_contact_break():
    """Control of the test above: with the hook attached, flying UAV k into the load is a model
    break (``contact:``), so the test above does exercise the released UAV's exemption."""
    P, state, f = formation(3)
    dyn = Dynamics(P)
    breaks = []
    s, _ = fly_into_the_load(dyn, state, f, 0, callback=lambda s, info: breaks.append(info.model_break))
    assert any(b.startswith('contact: UAV 1 ') for b in breaks)
    assert s.model_breaks > 0


def test_a_released_uav_flies_as_a_free_rigid_body():
    """After the release, UAV k's motion depends on its own state and command only: the same as
    that of a lone UAV whose hook released at the same state (same vehicle parameters), under
    the same commands, while the remaining wires of the formation swing the load around."""
    n, k = 3, 1
    P, state, f = formation(n)
    P1 = paper_params(1)
    for name in ('mass', 'drag', 'inertia', 'max_thrust', 'max_tilt'):
        np.testing.assert_array_equal(getattr(P1, name)[0], getattr(P, name)[k])
    dyn, dyn1 = Dynamics(P), Dynamics(P1)
    s = dyn.release(state, [k])
    lone = make_state(P1, state.p[k:k + 1], state.p[k] + np.array([0.0, 0.0, P1.wire_length[0]]),
                      rotations=state.R[k:k + 1], yaw_sp=state.yaw_sp[k:k + 1])
    lone = dyn1.release(lone, [0])
    rng = np.random.default_rng(3)
    for _ in range(200):
        cmd = f.copy()
        cmd[k] = -P.mass[k] * P.gravity * E3 + rng.normal(scale=5.0, size=3)
        r = np.zeros(n)
        r[k] = rng.normal(scale=0.2)
        s, info = dyn.step(s, (cmd, r))
        lone, info1 = dyn1.step(lone, (cmd[k:k + 1], r[k:k + 1]))
        np.testing.assert_allclose(s.p[k], lone.p[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(s.v[k], lone.v[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(s.R[k], lone.R[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(s.w[k], lone.w[0], rtol=0, atol=1e-9)
        assert info.thrust[k] == pytest.approx(info1.thrust[0], abs=1e-9)
    assert np.linalg.norm(s.p[k] - state.p[k]) > 0.1        # it did fly somewhere


# --------------------------------------------------------------------------- nothing released
@pytest.mark.parametrize('n,seed', [(3, 0), (6, 1)])
def test_nothing_released_is_the_model_without_the_field(n, seed):
    """A state built without ``released`` (the constructors of before the field) and one with
    an explicit all-False ``released`` step identically, bit for bit, through slack and
    re-tightening events (jumping random commands) and external forces."""
    P, state, f = formation(n)
    a = SimState(state.x.copy(), state.yaw_sp.copy(), state.taut.copy())
    b = SimState(state.x.copy(), state.yaw_sp.copy(), state.taut.copy(), released=np.zeros(n, bool))
    da, db = Dynamics(P), Dynamics(P)
    rng = np.random.default_rng(seed)
    ia, ib = da.evaluate(a, (f, np.zeros(n))), db.evaluate(b, (f, np.zeros(n)))
    for step in range(200):
        cmd = f + rng.normal(scale=8.0, size=f.shape) * (step % 40 < 15)
        r = rng.normal(scale=0.3, size=n)
        ext = (rng.normal(size=(n, 3)), rng.normal(size=3)) if step % 3 == 0 else None
        a, ia = da.step(a, (cmd, r), external=ext)
        b, ib = db.step(b, (cmd, r), external=ext)
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.taut, b.taut)
        for name in ('tension', 'cable_force', 'residual', 'slack', 'thrust', 'load_force', 'load_acceleration'):
            np.testing.assert_array_equal(getattr(ia, name), getattr(ib, name))
        assert ia.transitions == ib.transitions and ia.model_break == ib.model_break
        assert not a.released.any() and not b.released.any()
    assert a.slack_transitions == b.slack_transitions > 0     # the events were exercised
    assert (a.t, a.step, a.model_breaks) == (b.t, b.step, b.model_breaks)

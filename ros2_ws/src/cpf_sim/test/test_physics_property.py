"""Property test of the physics (issue 20, item 4): whatever admissible commands the UAVs get, the
state stays one of the modelled system.

Admissible: every force within max_thrust and the tilt limit (what the CommandGate and the
low-level controller let through), yaw rates within max_yaw_rate. The sequences are seeded
(numpy default_rng) and run for N = 3, 6 and 12:

* held: a random command per UAV, each held for 20 to 200 steps;
* jump: every 1 to 10 steps each UAV jumps between full thrust at the tilt limit in a random
  direction and near-zero thrust (free fall, wires going slack and snapping taut);
* late hover: the hover command of the initial state kept while the system moves (a start with
  random velocities, so the load swings and the wires jerk);
* replayed: a formation-holding feedback (the agents' kind: it cancels the measured wire force)
  towards a reference that jumps by up to 4 m every 1 to 2 s, computed for a state 3 to 40 steps
  old, different per UAV, and its output limited as the low-level controller limits it; the
  long delays destabilise it into saturated oscillation.

At every step: the state is finite, the rotations orthonormal, the reported residual is the
constraint violation recomputed from the positions (|d - L| taut, max(0, d - L) slack), tensions
and slack are consistent with the wire set, the counters add up, and the residual is below
1e-6 m unless the step reports that the model's assumptions broke (``StepInfo.model_break``).
The only break these sequences may show is a contact (a UAV flying through the load); an
integration break or a non-finite state fails the test.
"""
import math

import numpy as np
import pytest

from cpf_core.scenario import load_scenario
from cpf_sim import dynamics as dynamics_mod
from cpf_sim.attitude import limit_forces
from cpf_sim.dynamics import CONTACT_FRACTION, RESIDUAL_TOL, Dynamics
from cpf_sim.initial import free_state, initial_state, make_state
from sim_testutil import paper_params

RESIDUAL_BOUND = 1e-6          # [m] the property
E3 = np.array([0.0, 0.0, 1.0])


def _setup(n):
    P, st, hover, _ = initial_state(load_scenario(None, uav_count=n))
    return P, st, hover


def admissible(rng, max_thrust, max_tilt, thrust=None):
    """(m,3) forces [N, NED] for m UAVs with limits max_thrust, max_tilt (m,): |f| = thrust
    (default uniform in [0, max_thrust]) at a tilt from the upward vertical uniform in
    [0, max_tilt] (or exactly max_tilt if thrust is 'full'), in random directions."""
    m = len(max_thrust)
    if isinstance(thrust, str):
        T, th = np.asarray(max_thrust, dtype=float), np.asarray(max_tilt, dtype=float)
    else:
        T = rng.uniform(0.0, 1.0, m) * max_thrust if thrust is None else np.broadcast_to(thrust, (m,))
        th = rng.uniform(0.0, 1.0, m) * max_tilt
    az = rng.uniform(0.0, 2.0 * math.pi, m)
    return np.stack([T * np.sin(th) * np.cos(az), T * np.sin(th) * np.sin(az), -T * np.cos(th)], axis=1)


def _assert_admissible(P, f, r):
    up = -f[:, 2]
    assert np.all(np.linalg.norm(f, axis=1) <= P.max_thrust * (1 + 1e-12))
    assert np.all(np.hypot(f[:, 0], f[:, 1]) <= np.maximum(up, 0.0) * np.tan(P.max_tilt) * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(r) <= P.max_yaw_rate)


class _Switching:
    """Each UAV holds a command drawn by ``draw`` for a random number of steps in ``HOLD``."""
    HOLD = (1, 2)

    def __init__(self, rng, P, hover):
        self.rng, self.P, self.n = rng, P, P.n_uav
        self.f, self.r = hover.copy(), np.zeros(self.n)
        self.until = np.zeros(self.n, dtype=int)

    def __call__(self, k, hist):
        new = self.until <= k
        if new.any():
            m = int(np.count_nonzero(new))
            self.draw(new, m)
            self.until[new] = k + self.rng.integers(*self.HOLD, m)
        return self.f, self.r


class Held(_Switching):
    HOLD = (20, 201)

    def draw(self, new, m):
        self.f[new] = admissible(self.rng, self.P.max_thrust[new], self.P.max_tilt[new])
        self.r[new] = self.rng.uniform(-1.0, 1.0, m) * self.P.max_yaw_rate[new]


class Jump(_Switching):
    HOLD = (1, 11)

    def draw(self, new, m):
        lim = self.P.max_thrust[new], self.P.max_tilt[new]
        full = admissible(self.rng, *lim, thrust='full')
        low = admissible(self.rng, *lim, thrust=self.rng.uniform(0.0, 1.0, m))
        self.f[new] = np.where((self.rng.random(m) < 0.5)[:, None], full, low)
        self.r[new] = self.rng.choice([-1.0, 0.0, 1.0], m) * self.P.max_yaw_rate[new]


class Replayed:
    """PD to a formation whose reference jumps by up to 4 m every 100 to 200 steps, the wire force
    cancelled, computed per UAV for the state ``delay_i`` steps old (3 to 40) and limited by the
    low-level controller's limits: commands that arrive late, by up to 0.4 s."""

    def __init__(self, rng, P, hover, p0):
        self.rng, self.P, self.n, self.p0 = rng, P, P.n_uav, p0
        self.delay = rng.integers(3, 41, self.n)
        self.r = np.zeros(self.n)
        self.offset, self.until = np.zeros(3), 0

    def __call__(self, k, hist):
        if k >= self.until:
            self.offset = self.rng.uniform(-4.0, 4.0, 3)
            self.until = k + int(self.rng.integers(100, 201))
        P, m = self.P, self.P.mass[:, None]
        ref = self.p0 + self.offset
        f = np.empty((self.n, 3))
        for i in range(self.n):
            st, info = hist[max(0, len(hist) - 1 - int(self.delay[i]))]
            f[i] = (m[i] * (-P.gravity * E3) - info.cable_force[i]
                    + m[i] * (6.0 * (ref[i] - st.p[i]) - 5.0 * st.v[i]) + P.drag[i] * st.v[i])
        return limit_forces(P, f)[0], self.r


def _moving_start(rng, P, st):
    """The initial formation with random velocities: the UAVs drift, the load swings."""
    v = rng.uniform(-2.0, 2.0, (P.n_uav, 3))
    vl = rng.uniform(-3.0, 3.0, 3)
    state, hover, _ = free_state(P, st.p, st.pl, v, vl, yaw=st.yaw_sp)
    return state, hover


def check_step(P, prev, st, info, f):
    assert np.all(np.isfinite(st.x)), f'step {st.step}: non-finite state'
    R = st.R
    assert np.max(np.abs(np.einsum('nji,njk->nik', R, R) - np.eye(3))) < 1e-6
    d = st.distances()
    off = d - P.wire_length
    violation = np.where(st.taut, np.abs(off), np.maximum(off, 0.0))
    assert np.allclose(info.residual, violation, rtol=0.0, atol=1e-15)
    assert np.allclose(info.slack, np.where(st.taut, 0.0, np.maximum(-off, 0.0)), rtol=0.0, atol=1e-15)
    assert np.all(info.tension >= 0.0) and np.all(info.tension[~st.taut] == 0.0)
    assert np.array_equal(info.taut, st.taut)
    assert st.slack_transitions == prev.slack_transitions + len(info.transitions)
    assert st.model_breaks == prev.model_breaks + bool(info.model_break)
    assert all(prev.t - 1e-12 <= t <= st.t + 1e-12 for t, _, _ in info.transitions)
    assert np.allclose(info.commanded_force, limit_forces(P, f)[0])
    if info.model_break:
        assert info.model_break.startswith('contact:'), f'step {st.step}: {info.model_break}'
        assert np.any(d < CONTACT_FRACTION * P.wire_length)
    else:
        assert info.max_residual < RESIDUAL_BOUND, (
            f'step {st.step}: wire residual {info.max_residual:.3g} m (taut {st.taut.astype(int)}, '
            f'transitions {info.transitions})')


def run_sequence(n, kind, seed, steps):
    rng = np.random.default_rng(seed)
    P, st, hover = _setup(n)
    if kind == 'late_hover':
        st, hover = _moving_start(rng, P, st)
        gen = lambda k, hist: (hover, np.zeros(n))          # noqa: E731 - the start's command, kept
    elif kind == 'held':
        gen = Held(rng, P, hover)
    elif kind == 'jump':
        gen = Jump(rng, P, hover)
    elif kind == 'replayed':
        gen = Replayed(rng, P, hover, st.p.copy())
    else:
        raise ValueError(kind)
    dyn = Dynamics(P)
    hist = [(st, dyn.evaluate(st, (hover, np.zeros(n))))]
    stats = {'transitions': 0, 'contacts': 0, 'worst': 0.0, 'saturated': 0}
    for k in range(steps):
        f, r = gen(k, hist)
        f = np.array(f, dtype=float)
        _assert_admissible(P, f, r)
        prev = st
        st, info = dyn.step(st, (f, r))
        check_step(P, prev, st, info, f)
        hist.append((st, info))
        del hist[:-64]
        stats['contacts'] += bool(info.model_break)
        stats['saturated'] += int(np.count_nonzero(info.saturated))
        if not info.model_break:
            stats['worst'] = max(stats['worst'], info.max_residual)
    stats['transitions'] = st.slack_transitions
    return stats


# (kind, N, seed, steps): long enough to reach the violent states (slack chatter, wires snapping
# taut at metres per second, hundreds of newtons), short enough for the whole file to run in
# well under a minute
CASES = [
    ('held', 3, 11, 700), ('held', 6, 12, 450), ('held', 12, 13, 300),
    ('jump', 3, 21, 700), ('jump', 6, 22, 450), ('jump', 12, 23, 300),
    ('late_hover', 3, 31, 400), ('late_hover', 6, 32, 300), ('late_hover', 12, 33, 250),
    ('replayed', 3, 41, 600), ('replayed', 6, 42, 400), ('replayed', 12, 43, 300),
]


@pytest.mark.parametrize('kind, n, seed, steps', CASES, ids=[f'{c[0]}-n{c[1]}' for c in CASES])
def test_random_admissible_commands_keep_the_wires(kind, n, seed, steps):
    stats = run_sequence(n, kind, seed, steps)
    assert stats['worst'] < RESIDUAL_BOUND
    assert stats['transitions'] > 0     # the regime under test: wires going slack and taut again


def test_slack_is_not_a_residual():
    """A slack wire shorter than its length is a state of the model: residual 0, slack L - d."""
    P, st, hover = _setup(3)
    pl = st.pl + np.array([0.0, 0.0, -1.2])                   # load lifted 1.2 m: all wires slack
    s = make_state(P, st.p, pl, rotations=st.R, yaw_sp=st.yaw_sp, allow_slack=True)
    assert not s.taut.any()
    info = Dynamics(P).evaluate(s, (hover, np.zeros(3)))
    assert np.all(info.residual == 0.0) and info.max_residual == 0.0
    assert np.allclose(info.slack, P.wire_length - s.distances())
    assert info.model_break == ''


def test_separating_slack_wire_at_its_length_gets_the_impulse():
    """A slack wire at its length whose ends move apart must be re-tightened with the inelastic
    impulse. (It used to join the constraint set with its relative velocity left in it, and
    Baumgarte alone pulled the wire back: a residual of centimetres.)"""
    P = paper_params(1, mass=4.0, load_mass=1.0, wire_length=3.0, drag=0.0)
    p = np.array([[0.0, 0.0, -10.0]])
    s, hover, _ = free_state(P, p, p[0] + [0.0, 0.0, 3.0])   # the load hanging under the UAV
    s.vl[:] = [0.0, 0.0, 2.0]                                 # moving away at 2 m/s
    s.taut[:] = False                                         # ... on a wire marked slack
    s1, info = Dynamics(P).step(s, (hover, np.zeros(1)))
    assert s1.taut[0] and info.transitions and info.transitions[0][2]
    assert info.max_residual < 1e-9
    L = s1.pl - s1.p[0]
    assert abs(float(L @ (s1.vl - s1.v[0]))) < 1e-6 * float(np.linalg.norm(L))


def test_contact_is_reported():
    """A UAV flying through the load is outside the model: the step says so, and counts it."""
    P, st, hover = _setup(3)
    pl = st.p[0] + np.array([0.0, 0.0, 0.05])                 # the load 5 cm under UAV 1
    s = make_state(P, st.p, pl, rotations=st.R, yaw_sp=st.yaw_sp, allow_slack=True)
    s1, info = Dynamics(P).step(s, (hover, np.zeros(3)))
    assert info.model_break.startswith('contact: UAV 1 ')
    assert s1.model_breaks == 1
    s2, info2 = Dynamics(P).step(st, (hover, np.zeros(3)))
    assert info2.model_break == '' and s2.model_breaks == 0


def test_integration_limit_is_reported(monkeypatch):
    """Without the error control, the stiff held sequences leave residuals of micrometres per
    step; with it disabled (MAX_REFINE = 0) the step reports the integration break instead of
    passing them off as a state of the model."""
    monkeypatch.setattr(dynamics_mod, 'MAX_REFINE', 0)
    rng = np.random.default_rng(11)
    P, st, hover = _setup(3)
    gen = Held(rng, P, hover)
    dyn = Dynamics(P)
    reported = 0
    for k in range(700):
        f, r = gen(k, None)
        st, info = dyn.step(st, (f, r))
        if info.model_break.startswith('integration:'):
            reported += 1
            assert info.max_residual > RESIDUAL_TOL
    assert reported > 0 and st.model_breaks >= reported

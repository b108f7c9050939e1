"""Unit tests of cpf_sim.commands.CommandGate (pure, no rclpy): bad commands are rejected,
counted and never integrated."""
import math

import numpy as np
import pytest

from cpf_sim.commands import CommandGate
from cpf_core.geometry import formation_offsets
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state
from sim_testutil import paper_params

LOAD0 = np.array([0.0, 0.0, -10.0])


def setup(realtime=False):
    P = paper_params(3)
    rho = formation_offsets(np.radians([60.0] * 3), np.radians([0.0, 120.0, -120.0]), P.wire_length)
    state, f = hover_state(P, LOAD0 + rho, LOAD0)
    gate = CommandGate(3, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=f, realtime=realtime)
    return P, state, f, gate


GOOD = np.array([0.5, -0.3, -42.0])


@pytest.mark.parametrize('uav_id,step,force,yaw_rate,reason', [
    (1, 0, [np.nan, 0.0, -40.0], 0.0, 'non-finite'),
    (2, 0, [0.0, np.inf, -40.0], 0.0, 'non-finite'),
    (3, 0, [0.0, 0.0, -40.0], np.nan, 'non-finite'),
    (3, 0, [0.0, 0.0, -np.inf], 0.1, 'non-finite'),
    (0, 0, GOOD, 0.0, 'unknown uav_id'),
    (4, 0, GOOD, 0.0, 'unknown uav_id'),
    (99, 0, GOOD, 0.0, 'unknown uav_id'),
    (1, 1, GOOD, 0.0, 'future step'),
    (1, 'x', GOOD, 0.0, 'malformed'),
    (1, 0, [1.0, 2.0], 0.0, 'malformed'),
])
def test_bad_command_rejected_counted_and_not_integrated(uav_id, step, force, yaw_rate, reason):
    P, state, f, gate = setup()
    before = gate.commands()
    v = gate.offer(uav_id, step, force, yaw_rate)
    assert not v.accepted and v.reason == reason
    assert gate.rejected == 1 and gate.by_reason[reason] == 1
    np.testing.assert_array_equal(gate.force, before[0])
    np.testing.assert_array_equal(gate.yaw_rate, before[1])
    assert not gate.answered.any() and gate.saturated == 0
    # the state integrates exactly as if the command had never come
    dyn = Dynamics(P)
    s1, _ = dyn.step(state, gate.commands())
    s2, _ = dyn.step(state, (f, np.zeros(3)))
    np.testing.assert_array_equal(s1.x, s2.x)


def test_late_and_duplicate_commands_rejected():
    P, state, f, gate = setup()
    assert gate.offer(1, 0, GOOD, 0.1).accepted
    v = gate.offer(1, 0, GOOD * 2, 0.5)                         # second answer to the same step
    assert not v.accepted and v.reason == 'duplicate'
    gate.in_force(0)
    np.testing.assert_array_equal(gate.force[0], GOOD)
    assert gate.yaw_rate[0] == 0.1
    gate.advance(1)
    v = gate.offer(2, 0, GOOD, 0.0)                             # answers an older step
    assert not v.accepted and v.reason == 'late'
    assert gate.rejected == 2 and gate.by_reason == {'duplicate': 1, 'late': 1}
    gate.in_force(1)
    np.testing.assert_array_equal(gate.force[1], f[1])         # still the held hover force
    assert gate.missing() == [1, 2, 3]


def test_lockstep_bookkeeping():
    P, state, f, gate = setup()
    for uid in (3, 1):
        assert gate.offer(uid, 0, GOOD, 0.0).accepted
    assert not gate.all_answered() and gate.missing() == [2]
    assert gate.offer(2, 0, GOOD, 0.0).accepted
    assert gate.all_answered() and gate.all_ever()
    gate.advance(1)
    assert not gate.all_answered() and gate.all_ever()
    gate.in_force(1)
    np.testing.assert_array_equal(gate.force, np.tile(GOOD, (3, 1)))   # held until replaced


def test_realtime_accepts_newest_only():
    P, state, f, gate = setup(realtime=True)
    gate.advance(5)
    assert gate.offer(1, 3, GOOD, 0.0).accepted                 # any step up to the current
    assert not gate.offer(1, 3, GOOD, 0.0).accepted             # not newer than the last one
    assert gate.offer(1, 5, GOOD, 0.2).accepted
    v = gate.offer(1, 6, GOOD, 0.0)
    assert not v.accepted and v.reason == 'future step'
    assert gate.by_reason == {'late': 1, 'future step': 1}


@pytest.mark.parametrize('force,yaw_rate,expect_force', [
    ([0.0, 0.0, -500.0], 0.0, [0.0, 0.0, -120.0]),              # above max_thrust: scaled
    ([300.0, 400.0, 0.0], 0.0, [72.0, 96.0, 0.0]),
    ([30.0, 0.0, -40.0], 0.0, [30.0, 0.0, -40.0]),              # tilt 36.9 deg > 30: flagged
    ([0.0, 0.0, -40.0], 10.0, [0.0, 0.0, -40.0]),               # yaw rate clipped
    ([0.0, 6e307, -8e307], 0.0, [0.0, 72.0, -96.0]),            # absurd but finite: no overflow
])
def test_saturation_reported(force, yaw_rate, expect_force):
    P, state, f, gate = setup()
    v = gate.offer(2, 0, force, yaw_rate)
    assert v.accepted and v.saturated
    gate.in_force(0)
    assert gate.saturated == 1 and gate.rejected == 0 and gate.saturated_now[1]
    np.testing.assert_allclose(gate.force[1], expect_force)
    assert abs(gate.yaw_rate[1]) <= math.pi
    assert np.linalg.norm(gate.force[1]) <= 120.0 + 1e-9


def test_feasible_command_not_saturated():
    P, state, f, gate = setup()
    v = gate.offer(1, 0, GOOD, 0.3)
    assert v.accepted and not v.saturated and gate.saturated == 0


def test_gamma_step_is_held_and_checked():
    """ForceCommand.gamma_step: the newest gamma the agent has broadcast. It can be at most the
    step after the one answered, never older than the one in force; it is copied to the state."""
    gate = CommandGate(2, 100.0, math.radians(30), 2.0)
    assert gate.offer(1, 0, (0, 0, -40), 0.0, gamma_step=1).accepted
    assert gate.offer(2, 0, (0, 0, -40), 0.0).accepted            # default: step + 1
    assert gate.gamma_step.tolist() == [1, 1]
    gate.advance(1)
    v = gate.offer(1, 1, (0, 0, -40), 0.0, gamma_step=5)
    assert (v.accepted, v.reason) == (False, 'bad gamma_step')
    assert gate.offer(1, 1, (0, 0, -40), 0.0, gamma_step=1).accepted   # event-triggered: unchanged tag
    gate.advance(2)
    v = gate.offer(1, 2, (0, 0, -40), 0.0, gamma_step=0)
    assert (v.accepted, v.reason) == (False, 'bad gamma_step')
    assert gate.by_reason['bad gamma_step'] == 2 and gate.rejected == 2


def test_latency_applies_the_command_of_state_k_from_step_k_plus_d():
    """uavs.latency_steps: with d = 2 the step from k integrates the command that answered k - 2;
    before there is one, the initial (hover) command; age is d on time, more while held."""
    hover = np.tile([0.0, 0.0, -40.0], (2, 1))
    gate = CommandGate(2, 100.0, math.radians(30), 2.0, initial_force=hover, latency=[2, 0])
    cmd = {k: np.array([0.1 * (k + 1), 0.0, -41.0]) for k in range(6)}
    applied, ages = [], []
    for k in range(6):
        if k != 3:                                  # UAV 1 does not answer state 3
            assert gate.offer(1, k, cmd[k], 0.0).accepted
        assert gate.offer(2, k, cmd[k], 0.0).accepted
        force, _ = gate.in_force(k)
        applied.append(force[0, 0])
        ages.append(gate.age.tolist())
        np.testing.assert_array_equal(force[1], cmd[k])          # latency 0: its own step
        gate.advance(k + 1)
    # UAV 1: hover for steps 0 and 1, then the commands of states 0, 1, 2, and at step 5, where
    # state 3's is missing, state 4's (one step early rather than state 2's late)
    np.testing.assert_allclose(applied, [0.0, 0.0, 0.1, 0.2, 0.3, 0.5])
    assert [a[0] for a in ages] == [2, 2, 2, 2, 2, 1] and all(a[1] == 0 for a in ages)
    assert gate.late == 0
    assert gate.due(6).tolist() == [True, False]                  # UAV 2 owes state 6; UAV 1 state 4
    gate.in_force(6)
    gate.advance(7)
    gate.in_force(7)                                              # UAV 2 (latency 0) silent from state 6
    assert gate.age.tolist() == [2, 2] and gate.late == 2         # held: late at steps 6 and 7


def test_latency_must_be_whole_nonnegative_steps():
    with pytest.raises(ValueError, match='latency'):
        CommandGate(2, 100.0, math.radians(30), 2.0, latency=-1)


def test_a_skipped_state_acts_early_not_late():
    """Realtime: an agent behind skips states. With d = 2 and answers to states 0 and 4 only, the
    command for state 4 acts from step 4 (two steps early) rather than state 0's late: once a UAV
    has answered a state >= k - d (due), no command of it acts later than d."""
    gate = CommandGate(1, 100.0, math.radians(30), 2.0, initial_force=[[0.0, 0.0, -40.0]], realtime=True,
                       latency=2)
    ages = []
    for k in range(7):
        if k in (0, 4):
            assert gate.offer(1, k, [0.1 * (k + 1), 0.0, -41.0], 0.0).accepted
        due = bool(gate.due(k)[0])
        gate.in_force(k)
        ages.append((due, int(gate.age[0])))
        gate.advance(k + 1)
    # steps 3 and 4: state 1 and 2 never answered, not due: state 0's command held (late)
    assert ages == [(True, 2), (True, 2), (True, 2), (False, 3), (True, 0), (True, 1), (True, 2)]
    assert all(age <= 2 for due, age in ages if due)

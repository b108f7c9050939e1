"""The sim's side of vehicle faults (cpf_sim.faults.FaultKeeper) with the real physics, gate and
protocol: when a hook releases, the agent_dies flag, the failsafe, the refused requests, the
released vehicle's hold, and that a released UAV is never waited for."""
import numpy as np
import pytest

from cpf_core.faults import Fault
from cpf_core.scenario import paper_scenario
from cpf_sim.commands import CommandGate
from cpf_sim.dynamics import Dynamics
from cpf_sim.faults import (FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_NONE, FAULT_RELEASE, HOLD_KD, HOLD_KP,
                            FaultKeeper)
from cpf_sim.initial import initial_state
from cpf_sim.protocol import ADVANCE, NOTHING, SimProtocol

DT = 0.01


def rig(n=3, faults=(), timeout=0.5, climb=2.0):
    scn = paper_scenario(uav_count=n)
    params, state, hover, _ = initial_state(scn)
    dyn = Dynamics(params)
    keeper = FaultKeeper(n, DT, timeout, climb, params.mass, params.gravity, faults)
    gate = CommandGate(n, params.max_thrust, params.max_tilt, params.max_yaw_rate, initial_force=hover)
    gate.released = keeper.released
    return dyn, keeper, gate, state, hover


def fly(dyn, keeper, gate, state, hover, steps, silent=(), dead_agents=False):
    """Lockstep with hover commands from every UAV but the ``silent`` ones (as sim_node._advance);
    dead_agents: a UAV flagged with a fault stops answering too (its agent reads the flag)."""
    proto = SimProtocol(keeper.n, False, DT)
    info = dyn.evaluate(state, gate.commands())
    log = []
    for _ in range(steps):
        k = state.step
        for i in range(1, keeper.n + 1):
            quiet = i in silent or keeper.released[i - 1] or (dead_agents and keeper.fault[i - 1] != FAULT_NONE)
            if not quiet:
                assert gate.offer(i, k, hover[i - 1], 0.0).accepted
        stale = proto.stale_for_step(gate, k)
        proto.mark_stale(stale)
        keeper.note_stale(stale)
        commands = keeper.override(state, gate.in_force(k))
        state, info = dyn.step(state, commands)
        state, info = keeper.apply(dyn, state, info, commands, None)
        log.append((state.step, keeper.fault.copy(), keeper.released.copy(), info.tension.copy(), stale.copy()))
        gate.advance(state.step)
    return state, info, log, proto


def test_a_release_is_due_on_the_state_stamped_at_its_time():
    dyn, keeper, gate, state, hover = rig(faults=(Fault(2, 0.25, 'release'),))
    state, info, log, _ = fly(dyn, keeper, gate, state, hover, 40)
    released = [step for step, _, rel, _, _ in log if rel[1]]
    assert released[0] == 25                                    # t = 0.25 s
    assert keeper.released_at.tolist() == [-1.0, 0.25, -1.0]
    assert keeper.fault.tolist() == [FAULT_NONE, FAULT_RELEASE, FAULT_NONE]
    assert all(T[1] == 0.0 for step, _, _, T, _ in log if step >= 25)       # the wire holds nothing from then on
    assert bool(state.released[1]) and not state.taut[1] and state.slack_transitions == 0
    assert gate.late == 0 and not any(st[1] for *_, st in log)             # never waited for, never stale
    assert any('UAV 2: hook released at t = 0.25 s' in line for line in keeper.take_log())


def test_agent_dies_is_flagged_at_once_and_the_failsafe_releases_after_its_timeout():
    dyn, keeper, gate, state, hover = rig(faults=(Fault(3, 0.1, 'agent_dies'),), timeout=0.2)
    # the agent answers until it reads the flag (state 10), then is silent for good
    state, info, log, proto = fly(dyn, keeper, gate, state, hover, 60, dead_agents=True)
    seen = {step: (int(fault[2]), bool(rel[2])) for step, fault, rel, _, _ in log}
    assert seen[9] == (FAULT_NONE, False) and seen[10] == (FAULT_AGENT_DIES, False)
    # silent from state 10: held (stale) over steps 10..29 = 20 steps = 0.2 s; released on state 30
    assert seen[29] == (FAULT_AGENT_DIES, False) and seen[30] == (FAULT_FAILSAFE, True)
    assert keeper.released_at[2] == pytest.approx(0.30)
    assert proto.stale_commands == 20                          # held 20 steps, then no longer stale
    assert not proto.stale[2] and state.slack_transitions == 0


def test_no_failsafe_with_a_timeout_of_zero():
    dyn, keeper, gate, state, hover = rig(timeout=0.0)
    *_, proto = fly(dyn, keeper, gate, state, hover, 80, silent={2})
    assert not keeper.released.any() and proto.stale_commands == 80


@pytest.mark.parametrize('uav, kind, at, reason', [
    (5, 'release', 5.0, 'unknown UAV 5: the team has UAVs 1..4'),
    (1, 'explode', 5.0, "unknown kind 'explode'"),
    (1, 'release', 0.5, '0.5 s is in the past (the sim is at t = 1 s; a fault comes after it)'),
    (2, 'release', 5.0, 'UAV 2 already has a fault: one per UAV'),
])
def test_bad_requests_are_refused_with_the_reason_and_counted(uav, kind, at, reason):
    dyn, keeper, gate, state, hover = rig(n=4, faults=(Fault(2, 3.0, 'release'),))
    assert keeper.request(uav, kind, at, now=1.0).startswith(reason)
    assert keeper.rejected == 1 and len(keeper.scheduled) == 1
    assert keeper.request(3, 'release', 4.0, now=1.0) == ''           # a good one is still taken
    assert keeper.request(1, 'agent_dies', 4.0, now=1.0).startswith(
        'a fault on UAV 1 would leave one UAV to carry the load (at least two must stay')
    assert keeper.request(4, 'release', 1.0, now=1.0).startswith('1 s is in the past')   # the state in force
    assert keeper.rejected == 3 and [f.uav for f in keeper.scheduled] == [2, 3]


def test_a_fault_scheduled_for_a_vehicle_its_failsafe_released_is_dropped():
    dyn, keeper, gate, state, hover = rig(faults=(Fault(2, 0.5, 'release'),), timeout=0.2)
    state, info, log, _ = fly(dyn, keeper, gate, state, hover, 60, silent={2})
    assert keeper.fault[1] == FAULT_FAILSAFE and keeper.released_at[1] == pytest.approx(0.20)
    assert keeper.scheduled == [] and sum('hook released' in line for line in keeper.take_log()) == 1


def test_a_released_uavs_command_is_refused():
    dyn, keeper, gate, state, hover = rig()
    keeper.released[0] = True
    assert gate.offer(1, 0, hover[0], 0.0).reason == 'released' and gate.by_reason['released'] == 1
    assert gate.all_ever() is False
    for i in (2, 3):
        assert gate.offer(i, 0, hover[i - 1], 0.0).accepted
    assert gate.all_ever() and gate.all_answered()                    # the sim starts without it


def test_a_request_without_a_time_is_due_at_the_next_step():
    dyn, keeper, gate, state, hover = rig()
    assert keeper.request(1, 'release', -1.0, now=0.5) == ''
    assert keeper.scheduled == [Fault(1, 0.5 + DT, 'release')]


def test_a_released_vehicle_holds_the_point_above_where_it_released():
    dyn, keeper, gate, state, hover = rig(faults=(Fault(1, 0.0, 'release'),), climb=2.0)
    state, info = keeper.apply(dyn, state, dyn.evaluate(state, gate.commands()), gate.commands(), None)
    assert keeper.released[0]
    np.testing.assert_array_equal(keeper.hold[0], state.p[0] - [0.0, 0.0, 2.0])
    m, g = dyn.params.mass[0], dyn.params.gravity
    force, yaw = keeper.override(state, gate.commands())
    expect = m * (HOLD_KP * np.array([0.0, 0.0, -2.0]) - HOLD_KD * state.v[0]) - [0.0, 0.0, m * g]
    np.testing.assert_allclose(force[0], expect, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(force[1:], gate.commands()[0][1:])   # the others' commands untouched
    assert yaw[0] == 0.0
    state, *_ = fly(dyn, keeper, gate, state, hover, 1500)              # 15 s: it has climbed there and stays
    assert np.linalg.norm(state.p[0] - keeper.hold[0]) < 0.05 and np.linalg.norm(state.v[0]) < 0.05


def test_a_released_uav_is_not_waited_for_in_lockstep_nor_in_realtime():
    gate = CommandGate(3, 100.0, np.radians(30), 2.0)
    proto = SimProtocol(3, False, DT, lockstep_timeout=2.0)
    gate.released[2] = True
    for i in (1, 2):
        assert gate.offer(i, 0, (0.0, 0.0, -40.0), 0.0).accepted
    proto.started = True
    assert proto.on_command(gate, 0) == ADVANCE and gate.all_answered() and gate.missing() == []
    assert not proto.stale_for_step(gate, 0).any()
    rt = CommandGate(3, 100.0, np.radians(30), 2.0, realtime=True)
    prt = SimProtocol(3, True, DT, lockstep_timeout=2.0)
    rt.released[1] = True
    for i in (1, 3):
        assert rt.offer(i, 0, (0.0, 0.0, -40.0), 0.0).accepted
    assert prt.on_realtime_tick(rt, 0.0) == ADVANCE
    rt.in_force(5)
    assert rt.late == 2                                          # UAVs 1 and 3 act late; the released one never
    rt.advance(6)
    assert prt.late_uavs(rt) == [1, 3] and prt.on_realtime_tick(rt, 1.0) == NOTHING   # pace waits for them only

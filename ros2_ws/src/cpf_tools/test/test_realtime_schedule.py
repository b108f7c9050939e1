"""Paced realtime is lockstep with a clock (issue 28, item 10), in one process, for any timing.

The realtime system is run here as a discrete-event loop of the same pure modules the nodes run
(the sim's CommandGate and SimProtocol with ``realtime_policy`` pace, each agent's AgentProtocol
and ``answer``), with every message on its own FIFO channel per writer and reader, as DDS delivers
it (in order per writer, in any order across writers). At every event a seeded random choice
picks what happens next: a tick of the sim (it advances if every command due for the step is
in), one delivery of a state, a command or a gamma. So the sim runs ahead of the agents by up to
the latency, and the neighbours' gammas arrive early, late, before or after the states, as they
may on a loaded machine. Every such run must give the states of the lockstep loop
(cpf_tools.single_process.ClosedLoop) with the same latency, field by field on every step, apart
from what says how the run was clocked: the mode, ``paced_steps``, and what counts the commands
the sim had accepted when it made the state (``gamma_step``, the newest tag of each UAV, and
``rejected`` and ``saturated``): in realtime that depends on when the commands came, within the
latency, and is checked to lie within it. No timeout may be needed: the loop fails if it ever has
nothing to do before the end.
"""
import dataclasses
import random

import numpy as np
import pytest

from cpf_agent.protocol import ANSWER, WAIT, answer
from cpf_sim.protocol import ADVANCE, SimProtocol, state_message
from cpf_tools.single_process import ClosedLoop

CLOCK_FIELDS = ('mode', 'gamma_step', 'frame_id')


def _lockstep_states(n, latency, duration, comm):
    loop = ClosedLoop(n, comm=comm, duration=duration)
    loop.gate.latency[:] = latency
    states = []
    while True:
        states.append(loop.codec.decode(loop.state_bytes()))
        if loop.state.step >= loop.end_step:
            loop.finish()
            return states
        loop.step()


class RealtimeLoop:
    """The realtime system as events on FIFO channels (module doc)."""

    def __init__(self, n, latency, duration, comm, seed, sim_weight, drain=False):
        self.drain = drain                             # after an answer, AgentProtocol.poll (an early caller)
        self.lk = lk = ClosedLoop(n, comm=comm, duration=duration)
        lk.gate.latency[:] = latency
        lk.gate.realtime = True
        lk.proto = SimProtocol(lk.n, True, lk.dt)      # pace; lockstep_timeout inf: never held
        lk.answer_all = lambda: 0.0                    # the agents answer through the channels here
        self.rng = random.Random(seed)
        self.sim_weight = sim_weight
        self.channels = {}                             # (writer, reader) -> [message, ...] in order
        self.states = []                               # as published
        self.now = 0.0                                 # [s wall], a fake clock for the sim's pace
        self.started = False
        self.done = False
        self.last_state = {a.uid: None for a in lk.agents}
        self._publish()

    # ------------------------------------------------------------------ sim
    def _publish(self):
        lk = self.lk
        s = lk.state
        raw = state_message(lk.codec, stamp_ns=s.step * lk.dt_ns, state=s, info=lk.info,
                            gamma_step=lk.gate.gamma_step.copy(), dt=lk.dt, realtime=True, ids=lk.ids,
                            stale=lk.proto.stale, saturated=lk.saturated, counted=lk.counted,
                            stale_commands=lk.proto.stale_commands, finished=s.step >= lk.end_step,
                            external=lk.external, latency=lk.gate.latency, age=lk.age,
                            paced_steps=lk.proto.paced_steps, faults=lk.faults.fields(),
                            rejected_faults=lk.faults.rejected)
        self.states.append(lk.codec.decode(raw))
        self.done = s.step >= lk.end_step
        for a in lk.agents:
            self.channels.setdefault(('sim', a.uid), []).append(('state', raw))

    def _advance(self):
        self.lk.step()                                 # ClosedLoop.step: the sim's step, as sim_node._advance
        self._publish()

    def _tick(self):
        if self.started and not self.done and self.lk.proto.on_realtime_tick(self.lk.gate, self.now) == ADVANCE:
            self._advance()

    def _command(self, uid, cmd):
        lk = self.lk
        v = lk.gate.offer(uid, *cmd)
        assert v.accepted, (uid, cmd[0], v.reason)
        if not self.started:
            if lk.gate.all_ever():
                self.started = True
                lk.proto.start(lk.gate, False)
        elif not self.done and lk.proto.on_command(lk.gate, 0) == ADVANCE:
            self._advance()

    # ------------------------------------------------------------------ agents (as agent_node)
    def _broadcast(self, a, stamp_ns):
        g, gd, tag = float(a.core.gamma), float(a.core.gamma_dot), a.proto.own_step
        a.proto.broadcast(stamp_ns * 1e-9, g, gd, tag)
        for j in a.proto.neighbors:
            self.channels.setdefault((a.uid, j), []).append(('gamma', (a.uid, tag, g, gd, stamp_ns)))

    def _act(self, a, d):
        if d.retagged_from >= 0 and a.proto.last_answered >= 0 and d.state.step > d.retagged_from:
            a.core.coast((d.state.step - d.retagged_from) * d.state.dt)
        if d.republish:
            self._broadcast(a, self.last_state[a.uid].stamp_ns)
        if d.action == ANSWER:
            msg = d.state
            ans = answer(a.proto, a.core, a.model, msg, d.stale)
            self.channels.setdefault((a.uid, 'sim'), []).append(
                ('cmd', (msg.step, ans.force, ans.yaw_rate, ans.reply.gamma_tag)))
            if ans.reply.broadcast:
                self._broadcast(a, ans.reply.next_ns)
            if self.drain:
                self._act(a, a.proto.poll())
        else:
            assert d.action in (WAIT, 'ignore'), d.action

    def _deliver(self, writer, reader):
        kind, body = self.channels[(writer, reader)].pop(0)
        if kind == 'cmd':
            self._command(writer, body)
            return
        a = self.lk.by_id[reader]
        if kind == 'state':
            msg = self.lk.codec.decode(body)
            assert a.proto.check_state(msg) == ''
            self.last_state[reader] = msg
            self._act(a, a.proto.offer_state(msg))
        else:
            uid, tag, g, gd, stamp_ns = body
            reason, d = a.proto.offer_gamma(uid, uid, tag, g, gd, stamp_ns * 1e-9)
            assert reason == '', reason
            self._act(a, d)

    def run(self):
        end = self.lk.end_step
        while not all(a.proto.last_answered >= end for a in self.lk.agents):
            ready = [c for c, q in self.channels.items() if q]
            can_tick = self.started and not self.done          # a tick may find a command missing: it waits
            assert ready or (can_tick and self.lk.proto._all_due(self.lk.gate)), (
                f'nothing to do at step {self.lk.state.step}: an agent waits for a timeout; '
                f'answered {[a.proto.last_answered for a in self.lk.agents]}')
            self.now += 1e-4
            if can_tick and (not ready or self.rng.random() < self.sim_weight):
                self._tick()
            else:
                self._deliver(*self.rng.choice(ready))
        return self.states


def _differences(a, b):
    out = []
    for f in dataclasses.fields(a):
        if f.name in CLOCK_FIELDS:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == 'counters':                       # rejected and saturated at 1, 2; paced_steps at 5
            x, y = x[:1] + x[3:5] + x[6:], y[:1] + y[3:5] + y[6:]
        if not np.array_equal(np.asarray(x), np.asarray(y)):
            out.append(f.name)
    return out


CASES = {
    'paper radio': {},
    'every step': {'threshold': 0.0},
    'delay, jitter and loss': {'delay': 0.02, 'jitter': 0.015, 'loss': 0.2},
}


@pytest.mark.parametrize('seed,sim_weight,drain', [(1, 0.9, False), (2, 0.5, True), (3, 0.1, False)])
@pytest.mark.parametrize('name', list(CASES))
def test_paced_realtime_gives_the_lockstep_states_whatever_the_timing(name, seed, sim_weight, drain):
    n, latency, duration = 4, 3, 1.0
    want = _lockstep_states(n, latency, duration, CASES[name])
    got = RealtimeLoop(n, latency, duration, CASES[name], seed, sim_weight, drain).run()
    assert [s.step for s in got] == [s.step for s in want] == list(range(len(want)))
    for a, b in zip(got, want):
        diff = _differences(a, b)
        assert not diff, f'step {a.step}: {diff} differ from lockstep'
        assert a.counters[3] == 0 and a.counters[4] == 0       # no stale, no late command
        # rejected and saturated count the commands the sim had when it made the state: in
        # realtime every one for the states up to k - 1 - d, and none after k - 1
        before = want[max(0, a.step - latency)].counters
        assert all(before[c] <= a.counters[c] <= b.counters[c] for c in (1, 2)), a.step
    assert got[-1].counters[5] > 0                             # the sim did wait for commands (pace)
    assert all(s.mode == 1 for s in got) and all(s.mode == 0 for s in want)


def test_paced_realtime_without_latency_gives_the_lockstep_states():
    want = _lockstep_states(3, 0, 0.5, {})
    got = RealtimeLoop(3, 0, 0.5, {}, 4, 0.7).run()
    assert len(got) == len(want)
    for a, b in zip(got, want):
        assert not _differences(a, b), a.step

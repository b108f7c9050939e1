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
import math
import random

import numpy as np
import pytest

from cpf_agent.agent_mission import agent_mission_from_spec
from cpf_agent.params import defaults
from cpf_agent.runtime import AgentRuntime
from cpf_core import cdr
from cpf_core.graph import graph_from_spec
from cpf_core.mission import broadcast_mission
from cpf_core.scenario import load_scenario
from cpf_sim.engine import SimEngine
from cpf_sim.protocol import ADVANCE, RunSettings
from cpf_tools.single_process import ClosedLoop

CLOCK_FIELDS = ('mode', 'gamma_step', 'frame_id')
CODEC = cdr.SystemStateCodec()


def _lockstep_states(n, latency, duration, comm):
    loop = ClosedLoop(n, comm=comm, duration=duration)
    loop.gate.latency[:] = latency
    states = []
    while True:
        states.append(CODEC.decode(loop.state_bytes()))
        if loop.state.step >= loop.end_step:
            loop.finish()
            return states
        loop.step()


class RealtimeLoop:
    """The realtime system as events on FIFO channels (module doc): the sim engine in realtime
    (pace, never holding a command) and N agent runtimes, as the nodes run them."""

    def __init__(self, n, latency, duration, comm, seed, sim_weight):
        scn = load_scenario(None, uav_count=n)
        self.sim = sim = SimEngine(scn, realtime=True, latency=(latency,) * n)
        sim.configure(RunSettings(duration, math.inf, math.inf, 0.0))
        spec, graph = broadcast_mission(scn, comm), graph_from_spec(scn.graph, scn.ids)
        self.agents = {int(i): AgentRuntime(int(i), **defaults()) for i in spec.ids}
        self.rng = random.Random(seed)
        self.sim_weight = sim_weight
        self.channels = {}                             # (writer, reader) -> [bytes, ...] in order
        self.states = []                               # as published
        self.now = 0.0                                 # [s wall], a fake clock for the sim's pace
        self.started = self.done = False
        for uid, a in self.agents.items():
            self._sent(uid, a.on_mission(scn.name, 0, lambda w, i=uid: agent_mission_from_spec(spec, i, w)))
            self._sent(uid, a.on_graph(scn.name, 0, lambda: graph))
        self._publish()

    def _publish(self):
        raw = self.sim.state_bytes()
        self.states.append(CODEC.decode(raw))
        self.done = self.sim.finished
        for uid in self.agents:
            self.channels.setdefault(('sim', uid), []).append(raw)

    def _advance(self):
        assert self.sim.advance().ok
        self._publish()

    def _tick(self):
        if self.sim.proto.on_realtime_tick(self.sim.gate, self.now) == ADVANCE:
            self._advance()

    def _command(self, uid, raw):
        sim = self.sim
        assert sim.offer_command(raw, uid).accepted
        if not self.started:
            if sim.gate.all_ever():
                self.started = True
                sim.proto.start(sim.gate, False)
        elif not self.done and sim.proto.on_command(sim.gate, 0) == ADVANCE:
            self._advance()

    def _sent(self, uid, out):
        """What agent uid sent: commands to the sim, gamma to whoever listens to it (a listener
        that joins later gets what was sent: the channel keeps it, as transient_local). A wait it
        arms (out.timer) never fires: run() fails if it is ever all that is left."""
        for raw in out.cmd:
            self.channels.setdefault((uid, 'sim'), []).append(raw)
        for raw in out.gamma:
            for j in self.agents:
                if j != uid:
                    self.channels.setdefault((uid, j), []).append(raw)

    def _deliver(self, writer, reader):
        raw = self.channels[(writer, reader)].pop(0)
        if reader == 'sim':
            self._command(writer, raw)
        elif writer == 'sim':
            self._sent(reader, self.agents[reader].on_state(raw))
        elif writer in self.agents[reader].proto.neighbors:
            self._sent(reader, self.agents[reader].on_gamma(writer, raw))

    def run(self):
        end = self.sim.proto.end_step
        while not all(a.proto.last_answered >= end for a in self.agents.values()):
            ready = [c for c, q in self.channels.items() if q]
            can_tick = self.started and not self.done          # a tick may find a command missing: it waits
            assert ready or (can_tick and self.sim.proto._all_due(self.sim.gate)), (
                f'nothing to do at step {self.sim.state.step}: an agent waits for a timeout; '
                f'answered {[a.proto.last_answered for a in self.agents.values()]}')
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


@pytest.mark.parametrize('seed,sim_weight', [(1, 0.9), (2, 0.5), (3, 0.1)])
@pytest.mark.parametrize('name', list(CASES))
def test_paced_realtime_gives_the_lockstep_states_whatever_the_timing(name, seed, sim_weight):
    n, latency, duration = 4, 3, 1.0
    want = _lockstep_states(n, latency, duration, CASES[name])
    got = RealtimeLoop(n, latency, duration, CASES[name], seed, sim_weight).run()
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

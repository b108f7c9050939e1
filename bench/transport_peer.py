#!/usr/bin/env python3
"""One process of bench/transport.py's ping-pong: a lockstep step of the real system with no compute.

    python bench/transport_peer.py sim      --uavs N --observers K --steps S --warmup W --out FILE.json
    python bench/transport_peer.py agents   --uavs N --ids 1,2,3 --graph complete|ring --gamma-every E
    python bench/transport_peer.py observer --uavs N [--status]

Started by bench/transport.py (one sim, the agents, K observers); not meant to be run by hand.
What each role mirrors, with the real topics, types, QoS (cpf_core.ros.qos) and executor
(cpf_core.ros.spin.run_node: an EventsExecutor looped on spin_once, several nodes on one executor
for --ids with more than one id, as agents_host does):
  * sim (cpf_sim.sim_node): publishes /cpf/state as bytes (the real SimEngine's SystemState for N
    UAVs, the step and stamp patched in) and /clock every step (STREAM_PUB_QOS); takes /uav<i>/cmd
    raw (CMD_SUB_QOS) and, in the callback of the last command of a step, publishes the next state,
    as _on_cmd -> _advance -> _publish does. It checks pub_state.get_subscription_count() per
    command as _on_cmd does, and republishes step 0 every 0.5 s [wall] until every UAV answered.
  * agents (cpf_agent.agent_node): take /cpf/state raw (STATE_QOS), answer each step once with a
    ForceCommand's bytes on /uav<i>/cmd (CMD_PUB_QOS), after the neighbours' gamma that exists for
    the step; broadcast PathParameter bytes on /uav<i>/gamma (GAMMA_PUB_QOS, subscriptions
    GAMMA_SUB_QOS) every E steps (event-triggered in the real system: bench/results/messages.json)
    and an AgentStatus (a typed message, as status_msg builds it) every 10 steps (status_period
    0.1 s); the one-shot gamma timers are cancelled on each answer, as _emit does.
  * observer: the monitor / the benchmark probe: /cpf/state raw, best effort (and, with --status,
    /uav<i>/status, as the monitor).
Left out (no per-step traffic): /cpf/mission, /cpf/comm_graph, /cpf/markers (about 1 in 35 steps,
no subscriber), the fault service, the liveliness event callbacks.
"""
from __future__ import annotations

import argparse
import json
import struct
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from cpf_core import cdr
from cpf_core.ros.qos import CMD_PUB_QOS, CMD_SUB_QOS, GAMMA_PUB_QOS, GAMMA_SUB_QOS, STATE_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_msgs.msg import AgentStatus, ForceCommand, PathParameter, SystemState

DT_NS = 10_000_000            # [ns sim] one physics step
STATUS_EVERY = 10             # [steps] status_period 0.1 s / dt
REPUBLISH = 0.5               # [s wall] step 0 again until every UAV answered (STARTUP_REPUBLISH)
OBSERVER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)


def neighbours(i: int, n: int, graph: str) -> list[int]:
    if graph == 'ring' and n > 2:
        return sorted({(i - 2) % n + 1, i % n + 1})
    return [j for j in range(1, n + 1) if j != i]


def broadcasts(j: int, k: int, every: int) -> bool:
    """Whether agent j broadcasts gamma (tagged k + 1) after answering step k (staggered over j)."""
    return every > 0 and (k + j) % every == 0


class StateBytes:
    """The real SimEngine's SystemState bytes for N UAVs, with the step, stamp and finished patched in."""

    def __init__(self, n: int):
        from cpf_core.scenario import load_scenario
        from cpf_sim.engine import SimEngine
        raw = SimEngine(load_scenario(None, uav_count=n)).state_bytes()
        codec = cdr.SystemStateCodec()
        flen = len('ned')
        self.buf = bytearray(raw)
        self.step_at = 4 + 8 * codec._layout(flen, 0).step       # as SystemStateCodec.peek reads it
        self.finished_at = int(codec._layout(flen, n).finished)
        if codec.peek(self.make(7))[1] != 7:
            raise RuntimeError('SystemState layout: the step is not where SystemStateCodec.peek reads it')

    def make(self, k: int, finished: bool = False) -> bytes:
        ns = k * DT_NS
        struct.pack_into('<iI', self.buf, 4, ns // 1_000_000_000, ns % 1_000_000_000)
        struct.pack_into('<Q', self.buf, self.step_at, k)
        self.buf[self.finished_at] = 1 if finished else 0
        return bytes(self.buf)


class Sim(Node):
    def __init__(self, a):
        super().__init__('sim', namespace='/cpf')
        self.n, self.a, self.done = a.uavs, a, False
        self.state = StateBytes(self.n)
        self.size = len(self.state.make(0))
        self.last = a.warmup + a.steps
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', STREAM_PUB_QOS)
        self.pub_state = self.create_publisher(SystemState, '/cpf/state', STREAM_PUB_QOS)
        self.subs = [self.create_subscription(ForceCommand, f'/uav{i}/cmd', lambda raw, i=i: self._on_cmd(raw, i),
                                              CMD_SUB_QOS, raw=True) for i in range(1, self.n + 1)]
        self.k, self.got, self.started = 0, set(), False
        self.t_pub: list[int] = []                # [ns, monotonic] publish time of each state k >= 1
        self.t_ready = self.t_first = None
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_published = -1e9
        self.create_timer(0.02, self._on_housekeeping, clock=self.wall)

    def _on_housekeeping(self):
        """Start-up: step 0 once every reader matched, then again every REPUBLISH s until all answered."""
        if self.started or self.done:
            return
        ready = (self.pub_state.get_subscription_count() >= self.n + self.a.observers
                 and all(s.get_publisher_count() >= 1 for s in self.subs))
        now = time.monotonic()
        if ready and self.t_ready is None:
            self.t_ready = now
        if ready and now - self.t_published >= REPUBLISH:
            self._publish()

    def _on_cmd(self, raw, i: int):
        if self.done:
            return
        _, v = cdr.FORCE_COMMAND_CODEC.decode(raw)        # (sec, nsec, uav_id, step, ...)
        if v[2] != i or v[3] != self.k or i in self.got:
            return
        self.got.add(i)
        self.pub_state.get_subscription_count()        # as SimNode._on_cmd, per accepted command
        if len(self.got) == self.n:
            if not self.started:
                self.started, self.t_first = True, time.monotonic()
            self.k += 1
            self.got.clear()
            self._publish()

    def _publish(self):
        finished = self.k >= self.last
        self.pub_state.publish(self.state.make(self.k, finished))
        self.pub_clock.publish(cdr.encode_clock(self.k * DT_NS))
        self.t_published = time.monotonic()
        if self.k >= 1:
            self.t_pub.append(time.monotonic_ns())
        if self.k == self.a.warmup:
            self.cpu0 = time.process_time()
        if finished:
            self._write()
            self.done = True

    def _write(self):
        a, t = self.a, self.t_pub
        steps_ms = [(b - c) / 1e6 for c, b in zip(t[a.warmup - 1:], t[a.warmup:])]
        with open(a.out, 'w') as f:
            json.dump({'n': self.n, 'state_bytes': self.size, 'steps': len(steps_ms),
                       'sim_cpu_ms_per_step': 1e3 * (time.process_time() - self.cpu0) / max(1, len(steps_ms)),
                       'warmup': a.warmup, 'startup_s': round(self.t_first - self.t_ready, 3) if self.t_ready else None,
                       'step_ms': [round(x, 4) for x in steps_ms]}, f)


class Agent(Node):
    def __init__(self, i: int, a):
        super().__init__('agent', namespace=f'/uav{i}')
        self.i, self.every, self.done, self.a = i, a.gamma_every, False, a
        self.nbrs = neighbours(i, a.uavs, a.graph)
        self.pub_cmd = self.create_publisher(ForceCommand, f'/uav{i}/cmd', CMD_PUB_QOS)
        self.pub_gamma = self.create_publisher(PathParameter, f'/uav{i}/gamma', GAMMA_PUB_QOS)
        self.pub_status = self.create_publisher(AgentStatus, f'/uav{i}/status', STREAM_PUB_QOS)
        self.create_subscription(SystemState, '/cpf/state', self._on_state, STATE_QOS, raw=True)
        for j in self.nbrs:
            self.create_subscription(PathParameter, f'/uav{j}/gamma', lambda raw, j=j: self._on_gamma(raw, j),
                                     GAMMA_SUB_QOS, raw=True)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.timers_ = [self.create_timer(t, lambda: None, clock=self.wall, autostart=False) for t in (2.0, 10.0)]
        self.answered, self.pending, self.heard = -1, None, set()     # heard: (j, tag)
        self.gamma_step = 0
        self.codec = cdr.SystemStateCodec()
        self.finished_at = int(self.codec._layout(len('ned'), a.uavs).finished)   # SystemState.finished

    def _on_state(self, raw):
        if self.pub_cmd.get_subscription_count() == 0:          # as AgentNode._on_state
            return
        _, k = self.codec.peek(raw)
        if k <= self.answered:
            return
        self.pending = (k, raw[self.finished_at] != 0)
        self._try()

    def _on_gamma(self, raw, j: int):
        _, v = cdr.PATH_PARAMETER_CODEC.decode(raw)             # (sec, nsec, uav_id, step, ...)
        self.heard.add((j, v[3]))
        if self.pending is not None:
            self._try()

    def _try(self):
        k, finished = self.pending
        need = [j for j in self.nbrs if k >= 1 and broadcasts(j, k - 1, self.every) and (j, k) not in self.heard]
        if need:
            self.timers_[0].reset()                              # the one-shot wait (AgentNode._arm_timeout)
            return
        for t in self.timers_:                                   # out.timer = '' on an answer
            t.cancel()
        self.pending, self.answered = None, k
        self.heard = {(j, tag) for j, tag in self.heard if tag > k}
        ns = k * DT_NS
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        gamma = broadcasts(self.i, k, self.every)
        if gamma:
            self.gamma_step = k + 1
        self.pub_cmd.publish(cdr.FORCE_COMMAND_CODEC.encode((sec, nsec, self.i, k, 0.0, 0.0, -20.0, 0.0,
                                                             self.gamma_step)))
        if gamma:
            self.pub_gamma.publish(cdr.PATH_PARAMETER_CODEC.encode((sec, nsec, self.i, k + 1, 0.0, 1.0, 0.0, 0.0, 0.0)))
        if k % STATUS_EVERY == 0:
            self.pub_status.publish(status_msg(self.i, k, sec, nsec, self.nbrs))
        if k == self.a.warmup:
            CPU['start'] = CPU.get('start', time.process_time())
        if finished:
            self.done = True
            if self.a.out and 'start' in CPU:          # this process's CPU over the measured steps [s]
                with open(self.a.out, 'w') as f:
                    json.dump({'ids': self.a.ids, 'cpu_s': time.process_time() - CPU['start']}, f)


CPU = {}                      # this process's CPU time [s] when it answered the first measured step


def status_msg(i, k, sec, nsec, nbrs) -> AgentStatus:
    """An AgentStatus with the fields the runtime fills (cpf_agent.agent_node.status_msg builds it)."""
    s = AgentStatus()
    s.header.stamp.sec, s.header.stamp.nanosec, s.header.frame_id = sec, nsec, 'ned'
    s.uav_id, s.step, s.state, s.path_error, s.gamma, s.gamma_dot = i, k, 2, 0.01, k * 0.01, 1.0
    s.neighbors, s.neighbor_gamma_age, s.neighbor_stale = list(nbrs), [0.0] * len(nbrs), [False] * len(nbrs)
    s.phase_reason = ''
    return s


class Observer(Node):
    def __init__(self, index: int, a):
        super().__init__(f'transport_observer{index}')
        self.create_subscription(SystemState, '/cpf/state', lambda raw: None, OBSERVER_QOS, raw=True)
        if a.status:
            for i in range(1, a.uavs + 1):
                self.create_subscription(AgentStatus, f'/uav{i}/status', lambda m: None, OBSERVER_QOS)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('role', choices=('sim', 'agents', 'observer'))
    ap.add_argument('--uavs', type=int, required=True)
    ap.add_argument('--ids', default='', help="agents: comma-separated UAV ids hosted in this process")
    ap.add_argument('--graph', default='complete', choices=('complete', 'ring'))
    ap.add_argument('--gamma-every', type=int, default=20, help='[steps] between an agent\'s gamma broadcasts; 0: none')
    ap.add_argument('--observers', type=int, default=0, help='sim: best-effort /cpf/state readers to wait for')
    ap.add_argument('--index', type=int, default=1)
    ap.add_argument('--status', action='store_true', help='observer: also /uav<i>/status (the monitor)')
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--warmup', type=int, default=200)
    ap.add_argument('--out', default='')
    a = ap.parse_args(argv)
    if a.role == 'sim':
        return run_node(lambda: Sim(a), 'transport sim', linger=0.5)
    if a.role == 'agents':
        ids = [int(x) for x in a.ids.split(',') if x]
        return run_node(lambda: [Agent(i, a) for i in ids], 'transport agents', linger=0.5)
    return run_node(lambda: Observer(a.index, a), 'transport observer')


if __name__ == '__main__':
    sys.exit(main())

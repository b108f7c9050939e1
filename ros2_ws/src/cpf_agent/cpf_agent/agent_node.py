"""ROS 2 node `/uav<i>/agent`: path following and coordination of UAV i.

An I/O wrapper: the control law is cpf_agent.agent_core (AgentCore.step), the lockstep protocol
(which state to answer, which neighbours' gamma to wait for, timeouts, restarts) is the pure
state machine cpf_agent.protocol, and the per-step messages are read and written as CDR bytes
by cpf_core.cdr. The protocol and the QoS are explained in docs/architecture.md; the
parameters and topics are listed in cpf_agent/README.md.

Every input it cannot use (an undecodable or foreign state, a bad gamma, a Mission or CommGraph
that does not validate) is logged with the reason (throttled), counted in /uav<i>/status, and
changes nothing: the mission and the graph in force stay.
"""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from cpf_core import cdr
from cpf_core.params import Param, ParamTable
from cpf_core.ros.params import NodeParameters
from cpf_core.ros.qos import GAMMA_PUB_QOS, GAMMA_SUB_QOS, LATCHED_QOS, STATE_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_msgs.msg import AgentStatus, CommGraph, ForceCommand, Mission, PathParameter, SystemState

from cpf_core.comm import PARAMETERS as COMM_PARAMETERS, CommError, CommSettings, apply_overrides
from cpf_core.graph import GraphError
from cpf_core.ros.convert import graph_from_msg

from .agent_core import AgentCore
from .protocol import (ANSWER, WAIT, WAIT_MISSION, AgentProtocol, Decision, answer, graph_neighbors, paper_comm,
                       phase_fields)
from .agent_mission import DDP_WINDOW, AgentMissionError, build_agent_mission, replacement_problem
from .team import DIES, LEFT, REPLAN, TeamWatch


LOG_THROTTLE = 5.0          # [s wall]

LINGER = 0.5                # [s wall] after the last answer, so that it is delivered
STATUS_PERIOD = 0.1         # [s sim] default period of /uav<i>/status
TIMEOUTS = ('gamma_timeout', 'startup_gamma_timeout')   # the one-shot waits for the neighbours' gamma


def gamma_topic(uav_id: int) -> str:
    return f'/uav{uav_id}/gamma'


def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def _uav_id_given(v) -> str:
    return '' if v >= 1 else 'parameter uav_id is required and must be an integer >= 1 (e.g. --ros-args -p uav_id:=2)'


COMM_NOTES = {'threshold': ' than this; 0: every step', 'delay': ' (a gamma is used once it has elapsed)',
              'loss': ' (deterministic in seed, sender, receiver and tag)'}

# The node's parameters, once: descriptors, validation and cpf_agent/README.md's table come from here
PARAMETERS = ParamTable(
    Param('uav_id', int, 0, 'the UAV this agent controls (1..N); the node is `/uav<uav_id>/agent`',
          range=(0, 1000), read_only=True, check=_uav_id_given, doc_default='required (declared 0, which is refused)'),
    Param('gamma_timeout', float, 1.0, "lockstep: how long to wait for the neighbours' gamma of a step before "
          "using the newest held (flagged stale; those neighbours are then not waited for until heard)",
          range=(0.001, 600.0), unit='s wall'),
    Param('startup_gamma_timeout', float, 10.0, 'the same, for the first step the agent answers (discovery '
          'between processes can take seconds)', range=(0.001, 600.0), unit='s wall'),
    Param('reference_window', float, DDP_WINDOW, "half-width of the window over which p_d'' is averaged, so that "
          "the commanded force stays continuous where the C² speed profile changes phase; 0: the exact p_d''; "
          "read when a mission arrives", range=(0.0, 10.0), unit='m of gamma',
          see='../../../docs/architecture.md#the-references-second-derivative'),
    Param('status_period', float, STATUS_PERIOD, 'period of `/uav<i>/status` (also published on every step '
          'with a stale neighbour); 0: every answered step', range=(0.0, 3600.0), unit='s sim'),
    Param('extra_compute', float, 0.0, 'added to the computation of every answer (a sleep): stands in for a '
          'slower onboard computer, to try and test how realtime behaves when an agent cannot keep up',
          range=(0.0, 10.0), unit='s wall'),
    Param('scenario', str, '', 'accepted for uniformity with the other nodes and ignored: everything comes '
          'from `/cpf/mission`', read_only=True),
    *(Param(f'comm_{key}', float, -1.0, f"{what}{COMM_NOTES.get(key, '')}; -1: as in the mission (the "
            f"scenario's `comm:`)", range=(-1.0, hi), unit=unit) for key, unit, hi, what in COMM_PARAMETERS),
)


def comm_overrides(values: dict) -> dict:
    """The comm_* parameters as cpf_core.comm.apply_overrides takes them."""
    return {key: values[f'comm_{key}'] for key, *_ in COMM_PARAMETERS}


class AgentNode(Node):
    """Node `agent`; give namespace=f'/uav{i}' (main() does) so that it is /uav<i>/agent."""

    def __init__(self, namespace: str | None = None, **kwargs):
        super().__init__('agent', namespace=namespace, **kwargs)
        self.model = None            # AgentMission in force (the base re-planned for the losses so far)
        self.base_model = None       # AgentMission of /cpf/mission as received
        self.base_graph = None       # CommGraph of /cpf/comm_graph as received
        self.par = NodeParameters(self, PARAMETERS, on_change=self._on_change, check=self._check_comm)
        self.uav_id = self.par['uav_id']
        self._waiting_status_wall = -math.inf
        self._join_republish = False   # a mid-run start's re-tagged gamma is published when it answers
        self.compute_time = 0.0        # [s wall] of the last answer (AgentStatus.compute_time)

        i = self.uav_id
        self.pub_cmd = self.create_publisher(ForceCommand, f'/uav{i}/cmd', STREAM_PUB_QOS)
        self.pub_gamma = self.create_publisher(PathParameter, gamma_topic(i), GAMMA_PUB_QOS)
        self.pub_status = self.create_publisher(AgentStatus, f'/uav{i}/status', STREAM_PUB_QOS)
        self.state_codec = cdr.SystemStateCodec()
        self.create_subscription(SystemState, '/cpf/state', self._on_state_raw, STATE_QOS, raw=True)
        self.create_subscription(Mission, '/cpf/mission', self._on_mission, LATCHED_QOS)
        self.create_subscription(CommGraph, '/cpf/comm_graph', self._on_graph, LATCHED_QOS)

        self.core: AgentCore | None = None
        self.proto = AgentProtocol(i, status_period=self.par['status_period'])
        self.team = TeamWatch(i, float(self.par['reference_window']))
        self.graph_ok = False
        self.nb_subs = {}            # j -> Subscription of /uav<j>/gamma
        self.last_state: cdr.StateArrays | None = None
        self.rejected_missions = 0
        self.rejected_graphs = 0
        self.done = False            # the run has ended (SystemState.finished): run_node stops
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.armed = None
        self.timers_ = {}
        for name in TIMEOUTS:
            self._make_timer(name)
        self.get_logger().info(f'agent of UAV {i} up; waiting for /cpf/mission and /cpf/comm_graph')

    # ------------------------------------------------------------------ parameters
    def _make_timer(self, name: str) -> None:
        """One-shot wall-clock (steady) timers: created stopped, armed with reset(), cancelled when fired."""
        old = self.timers_.pop(name, None)
        if old is not None:
            old.cancel()
            self.destroy_timer(old)
        self.timers_[name] = self.create_timer(self.par[name], self._on_timeout, clock=self.wall,
                                               autostart=False)

    def _arm_timeout(self, name: str) -> None:
        self._disarm_timeout()
        self.armed = name
        self.timers_[name].reset()

    def _disarm_timeout(self) -> None:
        for t in self.timers_.values():
            t.cancel()
        self.armed = None

    def _on_change(self, changed: dict) -> None:
        """Parameters changed at runtime (validated against PARAMETERS and the comm settings)."""
        if 'status_period' in changed:
            self.proto.status_period = changed['status_period']
        for name in TIMEOUTS:
            if name in changed:
                self._make_timer(name)
        if self.armed is not None:
            self._arm_timeout(self.armed)            # restart the wait with the new timeout
        if any(name.startswith('comm_') for name in changed):
            self._apply_comm()

    def _check_comm(self, values: dict) -> None:
        """The comm_* values must make valid settings (CommError, a ValueError, otherwise)."""
        overrides = comm_overrides(values)
        if any(v >= 0 for v in overrides.values()):
            apply_overrides(self._comm_base(), overrides)

    def _comm_base(self) -> CommSettings:
        """The mission's communication settings (the paper's before a mission arrives)."""
        return self.model.spec.comm if self.model is not None and self.model.spec is not None else paper_comm()

    def _apply_comm(self) -> None:
        """The communication settings in force: the mission's, with this agent's comm_* overrides."""
        try:
            comm = apply_overrides(self._comm_base(), comm_overrides(self.par.values))
        except CommError as e:                     # cannot happen: checked when set
            self.get_logger().error(f'communication settings not applied: {e}')
            return
        if comm != self.proto.comm:
            self.proto.set_comm(comm)
            self.get_logger().info(
                f'gamma broadcast: threshold {comm.threshold:g} m, heartbeat {comm.heartbeat:g} s; links in: '
                + ', '.join(f'{j}->{self.uav_id} delay {comm.link(j, self.uav_id).delay:g} s loss '
                            f'{comm.link(j, self.uav_id).loss:g}' for j in self.proto.neighbors)
                + f', seed {comm.seed}')

    # ------------------------------------------------------------------ mission and graph
    def _on_mission(self, msg: Mission) -> None:
        try:
            model = build_agent_mission(msg, self.uav_id,
                                        float(self.get_parameter('reference_window').value))
            problem = replacement_problem(self.base_model, model)
            if problem:
                raise AgentMissionError(problem)
        except AgentMissionError as e:
            self.rejected_missions += 1
            self.get_logger().error(
                f'mission "{msg.name}" rev {msg.revision} rejected, keeping '
                f'{"the one in force" if self.model else "none"}: {e} ({self.rejected_missions} rejected so far)',
                throttle_duration_sec=LOG_THROTTLE)
            return
        if model.same_content(self.base_model):
            return                                   # e.g. a restarted mission node republished it
        self.base_model = model
        model = self.team.model(model)               # re-planned for the losses so far (cpf_agent.team)
        self.model = model
        self._apply_comm()
        self.proto.set_model(model.speed, dict(zip(model.ids, (float(g) for g in model.spec.gamma0))),
                             model.gains.k_eta, model.gains.k2, from_start=model.spec.ground is None)
        if self.core is None or self.proto.last_answered < 0:
            self.core = AgentCore(model.ref_fn, model.mass, model.drag, model.gains, model.gravity,
                                  model.gamma0)
            self.proto.own_step = 0
            self.get_logger().info(f'mission "{msg.name}" rev {msg.revision}: gamma0 = {model.gamma0:.3f} m, '
                                   f'{model.n} UAVs')
            self._publish_gamma()
        else:
            # mission content changed while running: new reference and model, continuous gamma
            g, gd = self.core.gamma, self.core.gamma_dot
            self.core = AgentCore(model.ref_fn, model.mass, model.drag, model.gains, model.gravity, g, gd)
            self.get_logger().warning(f'mission changed while running (now "{msg.name}" rev {msg.revision}); '
                                      f'keeping gamma = {g:.3f} m')
        held = self.proto.pending            # a state that waited for the mission: what it says of the team first
        if held is not None:
            ev = self.team.check(held, self.core.gamma, self.base_model, self.base_graph)
            if ev is not None:
                self._on_team(ev, held)
        self._act(self.proto.set_ready(self.graph_ok))

    def _on_graph(self, msg: CommGraph) -> None:
        try:
            base = graph_from_msg(msg)
            nbrs = graph_neighbors(self.uav_id, base, self.base_model.ids if self.base_model is not None else None)
            self.base_graph = base
            nbrs = sorted(int(j) for j in self.team.graph(base).neighbors(self.uav_id))   # without the lost
        except GraphError as e:
            self.rejected_graphs += 1
            self.get_logger().error(
                f'comm graph "{msg.name}" rev {msg.revision} rejected, keeping '
                f'{"neighbours " + str(self.proto.neighbors) if self.graph_ok else "none"}: {e} '
                f'({self.rejected_graphs} rejected so far)', throttle_duration_sec=LOG_THROTTLE)
            return
        self.graph_ok = True
        if nbrs != self.proto.neighbors:
            self._set_neighbors(nbrs)
            self.get_logger().info(f'comm graph "{msg.name}" rev {msg.revision}: neighbours {nbrs}')
        self._act(self.proto.set_ready(self.model is not None))

    def _set_neighbors(self, nbrs) -> None:
        removed, added = self.proto.set_neighbors(nbrs)
        for j in removed:
            self.destroy_subscription(self.nb_subs.pop(j))
        for j in added:
            self.nb_subs[j] = self.create_subscription(
                PathParameter, gamma_topic(j), lambda m, j=j: self._on_gamma(j, m), GAMMA_SUB_QOS, raw=True)

    def _on_team(self, ev, msg) -> None:
        """What the state said of the team (cpf_agent.team): a loss to re-plan for, or this agent's end."""
        if ev.kind == DIES:
            self._disarm_timeout()
            self.get_logger().error(
                f'fault agent_dies at t = {msg.stamp:.2f} s (step {msg.step}): this agent stops answering and '
                f'broadcasting for good, as a crashed computer; the vehicle\'s failsafe releases its hook')
        elif ev.kind == LEFT:
            self._disarm_timeout()
            self.get_logger().error(f'the hook of UAV {self.uav_id} has released at t = {msg.stamp:.2f} s (step '
                                    f'{msg.step}): it has left the team; no more answers')
            s = self._status(msg, AgentStatus.STATE_LEFT_TEAM, stale=())
            nan = float('nan')
            s.path_error = s.yaw_error = s.eta = s.v_tilde = nan
            s.gamma, s.gamma_dot = float(self.core.gamma), float(self.core.gamma_dot)
            self.pub_status.publish(s)
        elif ev.kind == REPLAN:
            self.model = ev.model
            self.core.ref_fn = ev.model.ref_fn
            if ev.graph is not None and list(ev.neighbors) != self.proto.neighbors:
                self._set_neighbors(list(ev.neighbors))
            self.get_logger().error(
                f'UAV(s) {list(ev.lost)} lost at t = {msg.stamp:.2f} s (step {msg.step}, hook released): re-planned '
                f'for {ev.model.n} UAVs {list(ev.model.ids)}: moving to the new slot over '
                f'{ev.model.spec.transition_time:g} s, neighbours now {list(ev.neighbors)}')

    # ------------------------------------------------------------------ inputs of the protocol
    def _on_gamma(self, j: int, raw: bytes) -> None:
        """A serialised PathParameter from neighbour j (raw subscription)."""
        if self.team.gone:
            return                                # dead, or left the team: listens no more
        try:
            _, (sec, nsec, uid, step, gamma, gamma_dot) = cdr.PATH_PARAMETER_CODEC.decode(raw)
        except cdr.CdrError as e:
            if j in self.nb_subs:
                self.proto.ignored_gammas += 1
                self.get_logger().warning(f'ignored gamma on {gamma_topic(j)}: {e}; '
                                          f'{self.proto.ignored_gammas} ignored so far',
                                          throttle_duration_sec=LOG_THROTTLE)
            return
        reason, decision = self.proto.offer_gamma(j, uid, step, gamma, gamma_dot, sec + 1e-9 * nsec)
        if reason:
            self.get_logger().warning(f'ignored gamma on {gamma_topic(j)} (step {step}): {reason}; '
                                      f'{self.proto.ignored_gammas} ignored so far',
                                      throttle_duration_sec=LOG_THROTTLE)
        self._act(decision)

    def _on_state_raw(self, raw: bytes) -> None:
        """A serialised SystemState (raw subscription): decoded by cpf_core.cdr."""
        try:
            msg = self.state_codec.decode(raw)
        except cdr.CdrError as e:
            self.proto.rejected_states += 1
            self.get_logger().error(f'undecodable /cpf/state ignored: {e}', throttle_duration_sec=LOG_THROTTLE)
            return
        problem = self.proto.check_state(msg)
        if problem:
            self.get_logger().error(f'step {msg.step} not answered: {problem}', throttle_duration_sec=LOG_THROTTLE)
            return
        self.last_state = msg
        if self.core is not None:
            ev = self.team.check(msg, self.core.gamma, self.base_model, self.base_graph)
            if ev is not None:
                self._on_team(ev, msg)
        if self.team.gone:                    # silent for good; ends with the run
            self.done = bool(msg.finished)
            return
        self._act(self.proto.offer_state(msg))

    def _on_timeout(self) -> None:
        name = self.armed
        self._disarm_timeout()
        if name is None:
            return
        pending = self.proto.pending
        decision = self.proto.timeout()
        if decision.action == ANSWER:
            self.get_logger().warning(
                f'step {pending.step}: no gamma that exists for it from {list(decision.stale)} within '
                f'{self.par[name]:.3f} s ({name}); using the newest held (stale), and not waiting '
                f'for them again until they are heard', throttle_duration_sec=LOG_THROTTLE)
        self._act(decision)

    # ------------------------------------------------------------------ what the protocol decided
    def _act(self, d: Decision) -> None:
        if self.team.gone:                    # left the team or dead: nothing more to do
            return
        if d.joining:
            self.get_logger().info(f'step {d.state.step}: a run in progress; waiting for a neighbour\'s '
                                   f'gamma to join it', throttle_duration_sec=LOG_THROTTLE)
        if d.superseded >= 0:
            self.get_logger().warning(f'step {d.superseded} superseded by step {d.state.step} before it was answered')
        if d.action == WAIT_MISSION:
            self._disarm_timeout()
            what = ' and '.join(w for w, ok in (('/cpf/mission', self.model is not None),
                                                ('/cpf/comm_graph', self.graph_ok)) if not ok)
            self.get_logger().info(f'step {d.state.step} not answered yet: waiting for {what}',
                                   throttle_duration_sec=LOG_THROTTLE)
            self._publish_waiting_status(d.state)
        if d.retagged_from >= 0:
            gap = d.state.step - d.retagged_from
            if self.proto.last_answered >= 0 and gap > 0:
                self.core.coast(gap * d.state.dt)   # steps were skipped: dead-reckon gamma
            self.get_logger().warning(f'own gamma was at step {d.retagged_from}, state is step '
                                      f'{d.state.step}: re-tagged')
        if d.republish or (self._join_republish and d.action == ANSWER):
            self._republish(d)
        if d.action == WAIT:
            self._arm_timeout(d.timeout)
        elif d.action == ANSWER:
            self._disarm_timeout()
            self._answer(d.state, d.stale)

    def _republish(self, d: Decision) -> None:
        """Publish the own gamma again (re-tagged to the state's step). A mid-run start publishes
        the gamma it joins the team at (AgentProtocol.rejoin_gamma), when it answers, not the
        mission's gamma0 it holds until then: in realtime the neighbours use the newest gamma
        that has arrived, and gamma0 tagged with the join step would jerk them back by the whole
        distance the team has flown (for about a filter time constant)."""
        joining = self.proto.last_answered < 0 and d.state is not None and d.state.step > 0
        if joining and d.action != ANSWER:
            self._join_republish = True           # WAIT (lockstep) or superseded: when it answers
            return
        self._join_republish = False
        if joining:
            rejoin = self.proto.rejoin_gamma(d.state)    # the same that the answer then joins at
            if rejoin is not None:
                self.core.gamma, self.core.gamma_dot = rejoin
        self._publish_gamma()

    def _answer(self, msg: cdr.StateArrays, stale) -> None:
        k = msg.step
        t0 = time.perf_counter()
        extra = self.par['extra_compute']
        if extra > 0.0:
            time.sleep(extra)                     # a slower computer, on purpose (the parameter)
        try:
            a = answer(self.proto, self.core, self.model, msg, stale)
        except ValueError as e:
            self.proto.rejected_states += 1
            self.get_logger().error(f'step {k} not answered: {e}', throttle_duration_sec=LOG_THROTTLE)
            return
        if a.rejoined is not None:
            self.get_logger().info(f'joining a run in progress at step {k}: gamma = {a.rejoined[0]:.3f} m, '
                                   f'gamma_dot = {a.rejoined[1]:.3f} m/s (the neighbours\' estimate)')
        r = a.reply
        self.pub_cmd.publish(cdr.FORCE_COMMAND_CODEC.encode(
            (*_split_ns(msg.stamp_ns), self.uav_id, k, *a.force, a.yaw_rate, r.gamma_tag)))
        self.compute_time = time.perf_counter() - t0
        if r.broadcast:                           # after the command: the sim waits for it
            self._publish_gamma(stamp_ns=r.next_ns)
        if r.status:
            self._publish_status(msg, a.result, stale)
        if r.done:
            self.get_logger().info(f'the run ended at step {k} (t = {msg.stamp:.3f} s): holding hover, exiting')
            self.done = True

    # ------------------------------------------------------------------ publishing
    def _publish_gamma(self, stamp_ns: int | None = None) -> None:
        if self.core is None:
            return
        if stamp_ns is None:
            stamp_ns = self.last_state.stamp_ns if self.last_state is not None else 0
        g, gd, tag = float(self.core.gamma), float(self.core.gamma_dot), self.proto.own_step
        self.pub_gamma.publish(cdr.PATH_PARAMETER_CODEC.encode((*_split_ns(stamp_ns), self.uav_id, tag, g, gd)))
        self.proto.broadcast(stamp_ns * 1e-9, g, gd, tag)

    def _status(self, msg: cdr.StateArrays, state: int, stale) -> AgentStatus:
        """The fields every /uav<i>/status carries: header, ids, state, neighbours (with the age
        of their newest gamma at the state's time, and their stale flags) and the counters."""
        s = AgentStatus()
        s.header.stamp.sec, s.header.stamp.nanosec = _split_ns(msg.stamp_ns)
        s.header.frame_id = 'ned'
        s.uav_id = self.uav_id
        s.step = msg.step
        s.state = state
        nbrs = self.proto.neighbors
        s.neighbors = [int(j) for j in nbrs]
        newest = [self.proto.buffers[j].newest for j in nbrs]
        s.neighbor_gamma_age = [-1.0 if nb is None else max(0.0, msg.stamp - nb.t) for nb in newest]
        s.neighbor_stale = [j in stale for j in nbrs]
        s.stale_steps = _u32(self.proto.stale_steps)
        s.ignored_gammas = _u32(self.proto.ignored_gammas)
        s.rejected_missions = _u32(self.rejected_missions)
        s.rejected_graphs = _u32(self.rejected_graphs)
        s.rejected_states = _u32(self.proto.rejected_states)
        s.gammas_sent = _u32(self.proto.gammas_sent)
        s.gammas_received = _u32(self.proto.gammas_received)
        s.gammas_dropped = _u32(self.proto.gammas_dropped)
        s.states_skipped = _u32(self.proto.states_skipped)
        me = msg.index_of(self.uav_id)
        if me >= 0 and msg.latency is not None:
            s.command_latency, s.command_age = int(msg.latency[me]), int(msg.age[me])
        s.compute_time = float(self.compute_time)
        s.lost = [int(j) for j in self.team.lost]
        s.transition = self.team.progress(self.model, self.core.gamma) if self.core is not None else 1.0
        s.phase, s.phase_time, s.phase_reason = phase_fields(self.proto.phases, msg.stamp)
        return s

    def _publish_waiting_status(self, msg: cdr.StateArrays) -> None:
        """STATE_WAITING_FOR_MISSION while a state waits for /cpf/mission or /cpf/comm_graph: at
        most once per second of wall time (the sim republishes step 0 every 0.5 s at start-up).
        Errors and rates are NaN; gamma is the agent's own once it has the mission."""
        now = time.monotonic()
        if now - self._waiting_status_wall < 1.0:
            return
        self._waiting_status_wall = now
        s = self._status(msg, AgentStatus.STATE_WAITING_FOR_MISSION, stale=())
        nan = float('nan')
        s.path_error = s.yaw_error = s.eta = s.v_tilde = nan
        s.gamma = float(self.core.gamma) if self.core is not None else nan
        s.gamma_dot = float(self.core.gamma_dot) if self.core is not None else nan
        self.pub_status.publish(s)

    def _publish_status(self, msg: cdr.StateArrays, res, stale) -> None:
        finished = msg.finished or (self.model is not None and res.gamma >= self.model.gamma_end)
        s = self._status(msg, AgentStatus.STATE_FINISHED if finished else AgentStatus.STATE_RUNNING, stale)
        out = res.output
        s.path_error = float(np.linalg.norm(out.z1))
        s.yaw_error = float(out.z_psi)
        s.gamma = float(res.gamma)
        s.gamma_dot = float(res.gamma_dot)
        s.eta = float(out.eta)
        s.v_tilde = float(res.v_tilde)
        self.pub_status.publish(s)


def _u32(n: int) -> int:
    return min(int(n), 2 ** 32 - 1)


def uav_id_from_argv(argv) -> int | None:
    """uav_id from `--ros-args ... -p uav_id:=N` on the command line, if given there."""
    in_ros = False
    for a, b in zip(argv, list(argv[1:]) + ['']):
        if a == '--ros-args':
            in_ros = True
        elif a == '--':
            in_ros = False
        elif in_ros and a in ('-p', '--param') and b.startswith('uav_id:='):
            try:
                return int(b.split(':=', 1)[1])
            except ValueError:
                return None
    return None


def _make_agent(argv):
    uid = uav_id_from_argv(argv)
    if uid is None:
        # uav_id from a params file: read it at the root namespace, then move to /uav<i>
        probe = AgentNode()
        uid = probe.uav_id
        probe.destroy_node()
    return AgentNode(namespace=f'/uav{uid}' if uid and uid >= 1 else None)


def main(args=None):
    argv = sys.argv if args is None else args
    return run_node(lambda: _make_agent(argv), 'agent', {ValueError: 'invalid settings'}, args=args,
                    executor=os.environ.get('CPF_AGENT_EXECUTOR', 'events'), linger=LINGER)

if __name__ == '__main__':
    main()

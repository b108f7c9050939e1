"""ROS 2 node ``/cpf/sim``: the physics of the UAV-wire-load system and the owner of sim time.

An I/O wrapper: the physics is ``cpf_sim.dynamics`` (pure numpy), the validation and holding of
the commands is ``cpf_sim.commands.CommandGate``, and when to start and to step (the lockstep
protocol: start-up, advance, stale commands) is the pure state machine ``cpf_sim.protocol``.
The per-step messages are written and read as CDR bytes by ``cpf_core.cdr``. The protocol and
the QoS are explained in docs/architecture.md; parameters, topics and the rejection reasons of
commands are listed in cpf_sim/README.md.

Every command it cannot use is rejected with a reason, logged (throttled), counted in
SystemState.rejected_commands and never integrated. An invalid scenario ends the process at
start-up with exit code 2 and the reason on stderr; a diverged state with exit code 3; a late
command under ``realtime_policy: stop`` with exit code 4.
"""
from __future__ import annotations

import collections
import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from cpf_msgs.msg import ForceCommand, SystemState
from cpf_msgs.srv import InjectFault

from cpf_core import cdr
from cpf_core.params import Param, ParameterError, ParamTable
from cpf_core.ros.params import NodeParameters
from cpf_core.ros.qos import CMD_SUB_QOS, MARKER_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_core.throttle import Throttle
from cpf_core.disturbance import no_disturbance
from cpf_core.faults import FaultError, faults_from_text
from cpf_core.scenario import MAX_UAVS, ScenarioError, load_scenario

from .commands import CommandGate
from .protocol import (ADVANCE, REALTIME_POLICIES, REPUBLISH, START, START_TIMED_OUT, START_UNSUBSCRIBED, STOP_LATE,
                       SimProtocol, state_message, command_topic_problem, run_settings)
from .dynamics import Dynamics
from .faults import FaultKeeper
from .initial import SetupError, initial_state  # noqa: F401 (re-exported)
from .viz import ned_to_enu, tension_colors

LOG_THROTTLE = 2.0            # [s wall] per rejection reason / per kind of event
HOUSEKEEPING_PERIOD = 0.02    # [s wall]
TRAIL_PERIOD = 0.1            # [s sim]
TRAIL_LENGTH = 600
LINGER = 0.5                  # [s wall] after the last state, so that it is delivered


def _time_msg(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _faults_problem(text: str) -> str:
    try:
        faults_from_text(text, 10 ** 6)      # the syntax; the ids are checked against the team at start
    except FaultError as e:
        return str(e)
    return ''


def _not_zero(name):
    return lambda v: f'{name} must be > 0 s (or < 0: from the scenario), got 0' if v == 0 else ''


# The node's parameters, once: descriptors, validation and cpf_sim/README.md's table come from here
PARAMETERS = ParamTable(
    Param('scenario', str, '', 'scenario YAML file; empty: the built-in paper scenario (`config/paper.yaml`)',
          read_only=True),
    Param('uav_count', int, 0, 'rescale the scenario to this many UAVs (symmetric formation); 0: as in the file',
          range=(0, MAX_UAVS), unit='UAVs', read_only=True),
    Param('realtime', bool, False, 'wall-clock pacing at the physics rate (what a late command does: '
          '`realtime_policy`); false: lockstep', read_only=True),
    Param('realtime_policy', str, 'pace', 'realtime: what a tick does when a command due for the step (the one '
          "for state k - latency) has not arrived. `pace`: wait for it (the sim's clock slows; RTF <= 1, no "
          'command acts late); `stop`: end the run with the reason, exit code 4; `hold`: integrate the newest '
          'command however old (comparison only). See cpf_sim/protocol.py', read_only=True,
          check=lambda v: '' if v in REALTIME_POLICIES else
          f'realtime_policy must be one of {", ".join(REALTIME_POLICIES)}, got {v!r}'),
    Param('latency_steps', str, '', "state-to-command latency [steps]: one number for every UAV or N "
          "comma-separated; empty: the scenario's `uavs.latency_steps`", read_only=True),
    Param('faults', str, '', "vehicle faults `UAV:KIND:TIME[,...]` (KIND `release` or `agent_dies`, TIME [s sim]), "
          "e.g. `3:release:20`; empty: the scenario's `faults:`. More at runtime: the service `/cpf/inject_fault`",
          read_only=True, check=lambda v: _faults_problem(v)),
    Param('failsafe_timeout', float, -1.0, "a vehicle whose command has been held (stale) this long releases its "
          "hook (its failsafe; the team re-plans without it); 0: never (a silent vehicle holds its last command, "
          "and a restarted agent can rejoin); < 0: the scenario's `uavs.failsafe_timeout`", range=(-1.0, 1e6),
          unit='s sim', read_only=True),
    Param('duration', float, -1.0, "simulated time to run; < 0: the scenario's `sim.duration`; 0: forever",
          range=(-1e7, 1e7), unit='s sim'),
    Param('lockstep_timeout', float, -1.0, "per step, before a silent UAV's last command is held (stale); "
          "< 0: the scenario's `sim.lockstep_timeout`; 0 is refused. Realtime: how long a paced step waits for a "
          "late command before holding the last one (stale); `hold`: a command older than this is stale", range=(-1.0, 3600.0), unit='s wall', check=_not_zero('lockstep_timeout')),
    Param('startup_timeout', float, -1.0, "to wait for every UAV's first command (and `min_subscribers`) "
          "before starting anyway; < 0: the scenario's `sim.startup_timeout`; 0 is refused",
          range=(-1.0, 86400.0), unit='s wall', check=_not_zero('startup_timeout')),
    Param('publish_markers', bool, True, 'publish `/cpf/markers`'),
    Param('marker_rate', float, 10.0, 'maximum rate of `/cpf/markers`', range=(0.1, 100.0), unit='Hz wall'),
    Param('clock_rate', float, 0.0, 'rate of `/clock`; 0: every physics step (step 0 and the last step '
          'always). No node of the system takes `/clock` (the agents and the mission run on the time in '
          '`/cpf/state`): it is for tools on sim time, the recorder (one message per step in the bag), '
          'rviz2 or rqt with `use_sim_time`, `set_graph --at-time`. A lower rate costs them less, and '
          'their ROS time then advances in ticks', range=(0.0, 1e6), unit='Hz of sim time'),
    Param('min_subscribers', int, 0, 'lockstep: do not leave step 0 before `/cpf/state` has this many '
          'matched subscriptions (launch.sh `--record` sets agents + monitor + recorder); bounded by '
          '`startup_timeout`', range=(0, 10000), unit='subscriptions', read_only=True),
)


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__('sim', namespace='/cpf', **kwargs)
        self.par = par = NodeParameters(self, PARAMETERS, on_change=self._on_change)
        self.min_subscribers = par['min_subscribers']
        self.realtime = par['realtime']
        # raise ScenarioError / SetupError: main() reports them and exits with 2
        self.scenario = scn = load_scenario(par['scenario'] or None, uav_count=par['uav_count'] or None)
        self.params, state, hover, imbalance = initial_state(scn)
        if imbalance > 1e-9:
            self.get_logger().warning(
                f'the first pose cannot hold the load exactly at rest: {imbalance:.3g} N unbalanced '
                f'(least-squares tensions); the load starts with {imbalance / scn.load_mass:.3g} m/s^2')
        P = self.params
        self.n = n = P.n_uav
        self.dyn = Dynamics(P)
        self.gate = CommandGate(n, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=hover,
                                realtime=self.realtime, latency=latency_from_text(par['latency_steps'], scn))
        self.proto = SimProtocol(n, self.realtime, P.dt, min_subscribers=self.min_subscribers,
                                 t_start=time.monotonic(), policy=par['realtime_policy'])
        failsafe = [u.failsafe_timeout for u in scn.uavs] if par['failsafe_timeout'] < 0 else par['failsafe_timeout']
        self.faults = FaultKeeper(n, P.dt, failsafe, [u.failsafe_climb for u in scn.uavs],
                                  P.mass, P.gravity, faults_from_text(par['faults'], n) if par['faults'] else scn.faults)
        self.gate.released = self.faults.released      # released hooks: not waited for (cpf_sim.faults)
        self.state = state
        # external forces (the scenario's disturbance: section), held over each step from its start
        self.disturbance = scn.disturbance if scn.disturbance is not None else no_disturbance(n)
        self.external = self.disturbance.forces(state.t)
        self.info = self.dyn.evaluate(state, self.gate.commands(), self.external)
        self.state, self.info = self.faults.apply(self.dyn, self.state, self.info, self.gate.commands(), self.external)
        # saturation flags of the command that produced the current state (none for step 0), so
        # that a republished state is the same message whatever commands came in meanwhile
        self.saturated = np.zeros(len(self.info.saturated), dtype=bool)
        self.counted = (0, 0, 0)     # (rejected, saturated, late) commands when the current state was made
        self.age = self.gate.age.copy()   # [steps] command_age of the commands that made the current state
        self.paced = 0                    # paced_steps when the current state was made
        self.gamma_step = self.gate.gamma_step.copy()   # each UAV's newest gamma tag when it was made
        self.nominal_tension = float(np.mean(self.info.tension)) if n else 1.0
        self.dt_ns = int(round(P.dt * 1e9))
        self._apply_settings()

        self.done = False
        self.finished = False        # the current state is the last of the run (SystemState.finished)
        self.exit_code = 0
        self.throttle = Throttle(LOG_THROTTLE)
        self.trail = collections.deque(maxlen=TRAIL_LENGTH)
        self._trail_every = max(1, int(round(TRAIL_PERIOD / P.dt)))
        self._marker_last = -math.inf

        self.pub_clock = self.create_publisher(ClockMsg, '/clock', STREAM_PUB_QOS)
        self.pub_state = self.create_publisher(SystemState, '/cpf/state', STREAM_PUB_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, '/cpf/markers', MARKER_QOS)
        self.state_codec = cdr.SystemStateCodec()
        self.ids = np.arange(1, n + 1)
        self.subs = [self.create_subscription(ForceCommand, f'/uav{i}/cmd',
                                              lambda raw, i=i: self._on_cmd(raw, i), CMD_SUB_QOS, raw=True)
                     for i in range(1, n + 1)]
        self.srv_fault = self.create_service(InjectFault, '/cpf/inject_fault', self._on_inject_fault)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_published = self.proto.t_start
        self.housekeeping = self.create_timer(HOUSEKEEPING_PERIOD, self._on_housekeeping, clock=self.wall)
        self.rt_timer = None
        self.get_logger().info(
            f'sim {scn.name!r}: {n} UAVs, dt {P.dt:g} s, {"realtime" if self.realtime else "lockstep"}, '
            f'duration {self._duration_text()}, lockstep_timeout {self.proto.lockstep_timeout:g} s; hover tensions '
            f'{np.round(self.info.tension, 4).tolist()} N (scenario {scn.source or "built-in"})')
        self._publish()

    # ------------------------------------------------------------------ parameters
    def _apply_settings(self):
        """The run's settings from the parameters in force (cpf_sim.protocol.run_settings)."""
        par, scn = self.par, self.scenario
        self.proto.configure(run_settings(par.values, scn.duration, scn.lockstep_timeout, scn.startup_timeout))
        self.publish_markers = par['publish_markers']
        self.marker_period = 1.0 / par['marker_rate']

    def _on_change(self, changed):
        self._apply_settings()
        self.get_logger().info(f'settings: duration {self._duration_text()}, lockstep_timeout '
                               f'{self.proto.lockstep_timeout:g} s, markers {"on" if self.publish_markers else "off"}')

    def _duration_text(self):
        p = self.proto
        return 'forever' if p.end_step == 0 else f'{p.duration:g} s ({p.end_step} steps)'

    # ------------------------------------------------------------------ logging
    # One severity per call site (rclpy's rule); cpf_core.throttle decides what to log.
    def _warn_throttled(self, key, text):
        line = self.throttle(key, text)
        if line:
            self.get_logger().warning(line)

    def _info_throttled(self, key, text):
        line = self.throttle(key, text)
        if line:
            self.get_logger().info(line)

    # ------------------------------------------------------------------ commands
    def _on_cmd(self, raw: bytes, topic_id: int):
        """A serialised ForceCommand from /uav<topic_id>/cmd (raw subscription)."""
        if self.done:
            return
        try:
            _, (_, _, uid, step, fx, fy, fz, yaw_rate, gamma_step) = cdr.FORCE_COMMAND_CODEC.decode(raw)
        except cdr.CdrError as e:
            self.gate.reject('malformed')
            self._warn_throttled(('reject', 'malformed'), f'rejected command on /uav{topic_id}/cmd: {e}')
            return
        reason = command_topic_problem(uid, topic_id, self.n)
        if reason:
            self.gate.reject(reason)
            self._warn_throttled(('reject', reason),
                                f'rejected command on /uav{topic_id}/cmd (uav_id {uid}, step {step}): {reason}')
            return
        v = self.gate.offer(uid, step, (fx, fy, fz), yaw_rate, gamma_step)
        if not v.accepted:
            self._warn_throttled(('reject', v.reason),
                                f'rejected command of UAV {uid} for step {step} (waiting for step '
                                f'{self.gate.expected_step}): {v.reason}')
            return
        if v.saturated:
            self._info_throttled(('saturated', uid), f'command of UAV {uid} saturated (thrust, yaw-rate or tilt '
                                                     f'limit): {fx:.3g}, {fy:.3g}, {fz:.3g} N, r {yaw_rate:.3g}')
        self._do(self.proto.on_command(self.gate, self.pub_state.get_subscription_count()))

    # ------------------------------------------------------------------ faults
    def _on_inject_fault(self, req, resp):
        """/cpf/inject_fault: schedule a fault (cpf_sim.faults), or refuse it with the reason (counted)."""
        why = self.faults.request(req.uav_id, req.kind, req.at, self.state.t)
        resp.accepted = not why
        resp.reason = why or 'accepted'
        resp.rejected_requests = min(self.faults.rejected, 2 ** 32 - 1)
        if why:
            self.get_logger().warning(f'fault request refused (UAV {req.uav_id}, {req.kind!r}, at {req.at:g} s): {why} '
                                      f'({self.faults.rejected} refused so far)')
        else:
            f = [f for f in self.faults.scheduled if f.uav == req.uav_id][0]
            self.get_logger().warning(f'fault scheduled: UAV {f.uav} {f.kind} at t = {f.at:g} s (now {self.state.t:.2f} s)')
        return resp

    def _log_faults(self):
        for line in self.faults.take_log():
            self.get_logger().error(line)

    # ------------------------------------------------------------------ stepping
    def _do(self, action: str) -> None:
        """Carry out what the protocol (cpf_sim.protocol) decided."""
        if action == ADVANCE:
            self._advance()
        elif action == REPUBLISH:
            self._publish(markers=False)
        elif action in (START, START_TIMED_OUT, START_UNSUBSCRIBED):
            self._start(action)
        elif action == STOP_LATE:
            self._stop_late()

    def _stop_late(self):
        """realtime_policy stop: a command is late; end the run with the reason (exit code 4)."""
        k, gate = self.state.step, self.gate
        late = self.proto.late_uavs(gate)
        owed = {i: k - int(gate.latency[i - 1]) for i in late}
        self.get_logger().fatal(
            f'realtime is late at step {k} (t = {self.state.t:.3f} s): no command yet from UAV(s) '
            + ', '.join(f'{i} for state {owed[i]} (newest: state {int(gate.last_step[i - 1])})' for i in late)
            + '; this machine cannot keep up with these latencies (realtime_policy stop). Ending the run: '
            'use realtime_policy pace (the default) to slow the clock instead, or more latency_steps')
        self.finished = True
        self._publish(markers=False)
        self.exit_code = 4
        self.done = True

    def _start(self, how: str):
        timed_out = how == START_TIMED_OUT
        if timed_out:
            missing = [int(i) + 1 for i in np.nonzero(~self.gate.ever)[0]]
            self.get_logger().warning(f'start-up: no command from UAV(s) {missing} within '
                                      f'{self.proto.startup_timeout:g} s; starting with their hover command held')
        elif how == START_UNSUBSCRIBED:
            self.get_logger().warning(
                f'start-up: /cpf/state has {self.pub_state.get_subscription_count()} subscriptions, '
                f'fewer than min_subscribers = {self.min_subscribers}; starting anyway')
        else:
            self.get_logger().info(f'every UAV has answered: running ({self._duration_text()})')
        advance_now = self.proto.start(self.gate, timed_out)
        if self.min_subscribers > 0:
            # once more, for subscribers matched since the last republish (the recorder): the bag
            # then holds step 0; agents ignore a step they have answered
            self._publish(markers=False)
        if self.realtime:
            self.rt_timer = self.create_timer(self.params.dt, self._on_realtime_tick, clock=self.wall)
        elif advance_now:
            self._advance()

    def _advance(self):
        """Integrate one step with the commands in force and publish the new state."""
        gate = self.gate
        waited = self.proto.waiting_since
        if waited is not None:
            self._info_throttled('paced', f'step {self.state.step} started {1e3 * (time.monotonic() - waited):.0f} ms '
                                          f'late, waiting for a command due for it: realtime is paced below 1x '
                                          f'(paced steps so far: {self.proto.paced_steps})')
        stale = self.proto.stale_for_step(gate, self.state.step)
        begins, ends = self.proto.mark_stale(stale)
        self.faults.note_stale(stale)
        for i in begins:
            self.get_logger().warning(
                f'UAV {i}: no command for step {self.state.step} within {self.proto.timeout_of(self.state.step):g} s; '
                f'holding its last command (marked stale until it answers again)')
        for i in ends:
            self.get_logger().info(f'UAV {i} answers again (step {self.state.step})')
        try:
            commands = self.faults.override(self.state, gate.in_force(self.state.step))
            self.state, self.info = self.dyn.step(self.state, commands, external=self.external)
            self.state, self.info = self.faults.apply(self.dyn, self.state, self.info, commands, self.external)
            self.saturated = self.info.saturated | gate.saturated_now
            self.counted = (gate.rejected, gate.saturated, gate.late)
            self.age = gate.age.copy()
            self.paced = self.proto.paced_steps
            self.external = self.disturbance.forces(self.state.t)
        except ValueError as e:                     # cannot happen: the gate checked every command
            self.get_logger().error(f'step {self.state.step} failed: {e}; holding the previous commands')
            return
        if not np.all(np.isfinite(self.state.x)):
            self.get_logger().fatal(f'the physics diverged at step {self.state.step} (non-finite state); stopping')
            self.exit_code = 3
            self.done = True
            return
        for (t, i, taut) in self.info.transitions:
            self._info_throttled(('wire', i), f'wire of UAV {i + 1} {"taut again" if taut else "slack"} at '
                                              f't = {t:.4f} s (transitions so far: {self.state.slack_transitions})')
        if self.info.model_break:
            self._warn_throttled('model_break', f'step {self.state.step} (t = {self.state.t:.3f} s) is outside the '
                                                f'model: {self.info.model_break} ({self.state.model_breaks} such '
                                                f'steps so far; SystemState.model_breaks)')
        self._log_faults()
        gate.advance(self.state.step)
        self.gamma_step = gate.gamma_step.copy()
        self.finished = self.proto.is_last(self.state.step)
        self._publish()
        if self.finished:
            self.get_logger().info(f'end of the run at t = {self.state.t:.3f} s (step {self.state.step}); '
                                   f'rejected {gate.rejected} {dict(gate.by_reason)}, saturated {gate.saturated}, '
                                   f'stale {self.proto.stale_commands}, late {gate.late}, paced steps '
                                   f'{self.proto.paced_steps}, slack transitions {self.state.slack_transitions}, '
                                   f'model breaks {self.state.model_breaks}, hooks released '
                                   f'{[int(i) + 1 for i in np.nonzero(self.faults.released)[0]]}, fault requests refused '
                                   f'{self.faults.rejected}')
            self.done = True

    def _on_housekeeping(self):
        if not self.done:
            self._do(self.proto.on_tick(self.gate, time.monotonic(), self.t_published,
                                        self.pub_state.get_subscription_count()))

    def _on_realtime_tick(self):
        if not self.done:
            self._do(self.proto.on_realtime_tick(self.gate, time.monotonic()))

    # ------------------------------------------------------------------ messages
    def _publish(self, markers=True):
        s = self.state
        ns = s.step * self.dt_ns
        self.pub_state.publish(self.state_bytes(ns))
        if self.proto.clock_due(s.step):
            self.pub_clock.publish(cdr.encode_clock(ns))
        self.t_published = time.monotonic()
        if s.step % self._trail_every == 0 and (not self.trail or self.trail[-1][0] != s.step):
            self.trail.append((s.step, s.pl.copy()))
        if markers and self.publish_markers and self.t_published - self._marker_last >= self.marker_period:
            self._marker_last = self.t_published
            self.pub_markers.publish(self.marker_msg(_time_msg(ns)))

    def state_bytes(self, stamp_ns: int) -> bytes:
        """The serialised SystemState of the current state (cpf_sim.protocol.state_message)."""
        return state_message(self.state_codec, stamp_ns=stamp_ns, state=self.state, info=self.info,
                             gamma_step=self.gamma_step, dt=self.params.dt, realtime=self.realtime, ids=self.ids,
                             stale=self.proto.stale, saturated=self.saturated, counted=self.counted,
                             stale_commands=self.proto.stale_commands, finished=self.finished,
                             external=self.external, latency=self.gate.latency, age=self.age,
                             paced_steps=self.paced, faults=self.faults.fields(), rejected_faults=self.faults.rejected)

    def marker_msg(self, stamp) -> MarkerArray:
        s, info = self.state, self.info
        header = Header(stamp=stamp, frame_id='enu')
        uav = ned_to_enu(s.p).tolist()
        load = ned_to_enu(s.pl).tolist()

        def marker(mid, kind, ns, scale, rgba, points=(), colors=()):
            m = Marker(header=header, ns=ns, id=mid, type=kind, action=Marker.ADD)
            m.pose.orientation.w = 1.0
            m.scale = Vector3(x=scale, y=scale, z=scale)
            m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
            m.points = [Point(x=a[0], y=a[1], z=a[2]) for a in points]
            m.colors = [ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3]) for c in colors]
            return m

        rgba = tension_colors(info.tension, info.taut, self.nominal_tension).tolist()
        wire_pts, wire_cols = [], []
        for i in range(self.n):
            if self.faults.released[i]:
                continue                       # a released hook: no wire
            wire_pts += [uav[i], load]
            wire_cols += [rgba[i], rgba[i]]
        trail = ned_to_enu(np.array([pt for _, pt in self.trail])).tolist() if len(self.trail) > 1 else []
        lost = [(0.9, 0.1, 0.1, 1.0) if self.faults.released[i] else (0.1, 0.3, 0.9, 1.0) for i in range(self.n)]
        ms = [marker(0, Marker.SPHERE_LIST, 'uavs', 0.5, (0.1, 0.3, 0.9, 1.0), uav, lost),
              marker(1, Marker.LINE_LIST, 'wires', 0.03, (1.0, 1.0, 1.0, 1.0), wire_pts, wire_cols),
              marker(2, Marker.SPHERE, 'load', 0.3, (0.9, 0.5, 0.1, 1.0))]
        ms[2].pose.position = Point(x=load[0], y=load[1], z=load[2])
        if trail:
            ms.append(marker(3, Marker.LINE_STRIP, 'trail', 0.02, (0.9, 0.5, 0.1, 0.6), trail))
        return MarkerArray(markers=ms)


def latency_from_text(text: str, scn) -> tuple:
    """The latency_steps parameter: '' the scenario's; one number for all; N comma-separated.
    ValueError with the reason otherwise."""
    from cpf_core.scenario import MAX_LATENCY_STEPS
    text = (text or '').strip()
    if not text:
        return scn.latency_steps
    try:
        values = [int(x) for x in text.split(',')]
    except ValueError:
        raise ValueError(f'latency_steps must be whole steps, one or {scn.n} comma-separated, got {text!r}') from None
    if len(values) == 1:
        values *= scn.n
    if len(values) != scn.n or not all(0 <= v <= MAX_LATENCY_STEPS for v in values):
        raise ValueError(f'latency_steps must be one or {scn.n} values in 0..{MAX_LATENCY_STEPS}, got {text!r}')
    return tuple(values)


def main(args=None):
    return run_node(SimNode, 'sim', {(ScenarioError, SetupError): 'invalid scenario', ParameterError: 'invalid parameter',
                                    ValueError: 'invalid settings'},
                    args=args, linger=LINGER)

if __name__ == '__main__':
    sys.exit(main())

"""ROS 2 node ``/cpf/sim``: the physics of the UAV-wire-load system and the owner of sim time.

An I/O wrapper: the physics is ``cpf_sim.dynamics`` (pure numpy), the validation and holding of
the commands is ``cpf_sim.commands.CommandGate``, and when to start and to step (the lockstep
protocol: start-up, advance, stale commands) is the pure state machine ``cpf_sim.protocol``.
The per-step messages are written and read as CDR bytes by ``cpf_core.cdr``. The protocol and
the QoS are explained in docs/architecture.md; parameters, topics and the rejection reasons of
commands are listed in cpf_sim/README.md.

Every command it cannot use is rejected with a reason, logged (throttled), counted in
SystemState.rejected_commands and never integrated. An invalid scenario ends the process at
start-up with exit code 2 and the reason on stderr; a diverged state with exit code 3.
"""
from __future__ import annotations

import collections
import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from cpf_msgs.msg import ForceCommand, LoadState, SystemState, UavState

from cpf_core import cdr
from cpf_core.ros.qos import MARKER_QOS, STATE_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_core.throttle import Throttle
from cpf_core.disturbance import no_disturbance
from cpf_core.scenario import MAX_UAVS, ScenarioError, load_scenario

from .commands import CommandGate
from .protocol import ADVANCE, REPUBLISH, START, START_TIMED_OUT, START_UNSUBSCRIBED, SimProtocol
from .dynamics import Dynamics
from .state import rotation_to_quaternion
from .initial import SetupError, initial_state  # noqa: F401 (re-exported)
from .viz import ned_to_enu, tension_colors

LOG_THROTTLE = 2.0            # [s wall] per rejection reason / per kind of event
HOUSEKEEPING_PERIOD = 0.02    # [s wall]
TRAIL_PERIOD = 0.1            # [s sim]
TRAIL_LENGTH = 600
LINGER = 0.5                  # [s wall] after the last state, so that it is delivered
_READ_ONLY = ('scenario', 'uav_count', 'realtime')


def _time_msg(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _v3(v) -> Vector3:
    return Vector3(x=v[0], y=v[1], z=v[2])


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__('sim', namespace='/cpf', **kwargs)
        fr = FloatingPointRange
        self.declare_parameter('scenario', '', ParameterDescriptor(
            description='scenario YAML file; empty: the built-in paper scenario (Sec. VIII)', read_only=True))
        self.declare_parameter('uav_count', 0, ParameterDescriptor(
            description='number of UAVs (rescales the scenario to a symmetric formation); 0: as in the file',
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=MAX_UAVS, step=1)]))
        self.declare_parameter('realtime', False, ParameterDescriptor(
            description='wall-clock pacing at the physics rate, latest command held (default: lockstep)',
            read_only=True))
        self.declare_parameter('duration', -1.0, ParameterDescriptor(
            description='simulated time to run [s]; < 0: the scenario\'s duration; 0: forever',
            dynamic_typing=True,
            floating_point_range=[fr(from_value=-1e7, to_value=1e7, step=0.0)]))
        self.declare_parameter('lockstep_timeout', -1.0, ParameterDescriptor(
            description='[s wall] per step before a silent UAV\'s last command is held (stale); '
                        '< 0: the scenario\'s sim.lockstep_timeout', dynamic_typing=True,
            floating_point_range=[fr(from_value=-1.0, to_value=3600.0, step=0.0)]))
        self.declare_parameter('startup_timeout', -1.0, ParameterDescriptor(
            description='[s wall] to wait for every UAV\'s first command before starting anyway; '
                        '< 0: the scenario\'s sim.startup_timeout', dynamic_typing=True,
            floating_point_range=[fr(from_value=-1.0, to_value=86400.0, step=0.0)]))
        self.declare_parameter('publish_markers', True, ParameterDescriptor(
            description='publish /cpf/markers (visualization_msgs/MarkerArray, frame enu)'))
        self.declare_parameter('marker_rate', 10.0, ParameterDescriptor(
            description='[Hz wall] maximum rate of /cpf/markers', dynamic_typing=True,
            floating_point_range=[fr(from_value=0.1, to_value=100.0, step=0.0)]))

        self.declare_parameter('clock_rate', 0.0, ParameterDescriptor(
            description='[Hz of sim time] rate of /clock; 0: every physics step. Lower rates cost '
                        'every use_sim_time node less, and make their ROS time advance in ticks',
            dynamic_typing=True, floating_point_range=[fr(from_value=0.0, to_value=1e6, step=0.0)]))
        self.declare_parameter('min_subscribers', 0, ParameterDescriptor(
            description='lockstep: do not leave step 0 before /cpf/state has this many matched '
                        'subscriptions (launch.sh --record sets agents + monitor + recorder, so that '
                        'the bag holds every step); bounded by startup_timeout',
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=10000, step=1)]))

        gp = self.get_parameter
        self.min_subscribers = int(gp('min_subscribers').value)
        path = gp('scenario').value
        count = int(gp('uav_count').value)
        self.realtime = bool(gp('realtime').value)
        # raise ScenarioError / SetupError: main() reports them and exits with 2
        self.scenario = scn = load_scenario(path or None, uav_count=count or None)
        self.params, state, hover, imbalance = initial_state(scn)
        if imbalance > 1e-9:
            self.get_logger().warning(
                f'the first pose cannot hold the load exactly at rest: {imbalance:.3g} N unbalanced '
                f'(least-squares tensions); the load starts with {imbalance / scn.load_mass:.3g} m/s^2')
        P = self.params
        self.n = n = P.n_uav
        self.dyn = Dynamics(P)
        self.gate = CommandGate(n, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=hover,
                                realtime=self.realtime)
        self.proto = SimProtocol(n, self.realtime, P.dt, startup_timeout=0.0, lockstep_timeout=0.0,
                                 min_subscribers=self.min_subscribers, t_start=time.monotonic())
        self.state = state
        # external forces (the scenario's disturbance: section), held over each step from its start
        self.disturbance = scn.disturbance if scn.disturbance is not None else no_disturbance(n)
        self.external = self.disturbance.forces(state.t)
        self.info = self.dyn.evaluate(state, self.gate.commands(), self.external)
        # saturation flags of the command that produced the current state (none for step 0), so
        # that a republished state is the same message whatever commands came in meanwhile
        self.saturated = np.zeros(len(self.info.saturated), dtype=bool)
        self.counted = (0, 0)        # (rejected, saturated) commands when the current state was made
        self.nominal_tension = float(np.mean(self.info.tension)) if n else 1.0
        self.dt_ns = int(round(P.dt * 1e9))
        self._apply_settings({p: gp(p).value for p in ('duration', 'lockstep_timeout', 'startup_timeout',
                                                       'publish_markers', 'marker_rate', 'clock_rate')})
        self.add_on_set_parameters_callback(self._on_set_parameters)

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
                                              lambda raw, i=i: self._on_cmd(raw, i), STATE_QOS, raw=True)
                     for i in range(1, n + 1)]
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_published = self.proto.t_start
        self.housekeeping = self.create_timer(HOUSEKEEPING_PERIOD, self._on_housekeeping, clock=self.wall)
        self.rt_timer = None
        self.get_logger().info(
            f'sim {scn.name!r}: {n} UAVs, dt {P.dt:g} s, {"realtime" if self.realtime else "lockstep"}, '
            f'duration {self._duration_text()}, lockstep_timeout {self.lockstep_timeout:g} s; hover tensions '
            f'{np.round(self.info.tension, 4).tolist()} N (scenario {scn.source or "built-in"})')
        self._publish()

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _number(name, v, lo, hi):
        """Integers are accepted for the double parameters (``-p duration:=10``)."""
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f'{name} must be a number, got {v!r}')
        v = float(v)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f'{name} must be in [{lo:g}, {hi:g}], got {v!r}')
        return v

    def _resolved(self, values):
        scn = self.scenario
        dur = self._number('duration', values['duration'], -1e7, 1e7)
        lto = self._number('lockstep_timeout', values['lockstep_timeout'], -1.0, 3600.0)
        sto = self._number('startup_timeout', values['startup_timeout'], -1.0, 86400.0)
        rate = self._number('marker_rate', values['marker_rate'], 0.1, 100.0)
        clock_rate = self._number('clock_rate', values['clock_rate'], 0.0, 1e6)
        if lto == 0 or sto == 0:
            raise ValueError('lockstep_timeout and startup_timeout must be > 0 s (or < 0: from the scenario)')
        if not isinstance(values['publish_markers'], bool):
            raise ValueError(f'publish_markers must be true or false, got {values["publish_markers"]!r}')
        return dict(duration=scn.duration if dur < 0 else dur,
                    lockstep_timeout=scn.lockstep_timeout if lto < 0 else lto,
                    startup_timeout=scn.startup_timeout if sto < 0 else sto,
                    publish_markers=values['publish_markers'], marker_rate=rate, clock_rate=clock_rate)

    def _apply_settings(self, values):
        r = self._resolved(values)
        self.duration = r['duration']
        self.end_step = 0 if self.duration == 0 else max(1, int(math.ceil(self.duration / self.params.dt - 1e-9)))
        self.lockstep_timeout = self.proto.lockstep_timeout = r['lockstep_timeout']
        self.startup_timeout = self.proto.startup_timeout = r['startup_timeout']
        self.publish_markers = r['publish_markers']
        self.marker_period = 1.0 / r['marker_rate']
        # /clock on every clock_every-th step (a rate above the physics rate: every step)
        cr = r['clock_rate']
        self.clock_every = 1 if cr <= 0.0 else max(1, int(round(1.0 / (cr * self.params.dt))))
        self._values = dict(values)

    def _duration_text(self):
        return 'forever' if self.end_step == 0 else f'{self.duration:g} s ({self.end_step} steps)'

    def _on_set_parameters(self, params):
        values = dict(self._values)
        for p in params:
            if p.name in _READ_ONLY:
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read-only: restart the sim to change it')
            if p.name in values:
                values[p.name] = p.value
        try:
            self._resolved(values)
        except (TypeError, ValueError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        self._apply_settings(values)
        self.get_logger().info(f'settings: duration {self._duration_text()}, lockstep_timeout '
                               f'{self.lockstep_timeout:g} s, markers {"on" if self.publish_markers else "off"}')
        return SetParametersResult(successful=True, reason='accepted')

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
        if uid != topic_id:
            reason = 'unknown uav_id' if not 1 <= uid <= self.n else 'uav_id mismatch'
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

    # ------------------------------------------------------------------ stepping
    def _do(self, action: str) -> None:
        """Carry out what the protocol (cpf_sim.protocol) decided."""
        if action == ADVANCE:
            self._advance()
        elif action == REPUBLISH:
            self._publish(markers=False)
        elif action in (START, START_TIMED_OUT, START_UNSUBSCRIBED):
            self._start(action)

    def _start(self, how: str):
        timed_out = how == START_TIMED_OUT
        if timed_out:
            missing = [int(i) + 1 for i in np.nonzero(~self.gate.ever)[0]]
            self.get_logger().warning(f'start-up: no command from UAV(s) {missing} within '
                                      f'{self.startup_timeout:g} s; starting with their hover command held')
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
        begins, ends = self.proto.mark_stale(self.proto.stale_for_step(gate, self.state.step))
        for i in begins:
            self.get_logger().warning(
                f'UAV {i}: no command for step {self.state.step} within {self.proto.timeout_of(self.state.step):g} s; '
                f'holding its last command (marked stale until it answers again)')
        for i in ends:
            self.get_logger().info(f'UAV {i} answers again (step {self.state.step})')
        try:
            self.state, self.info = self.dyn.step(self.state, gate.commands(), external=self.external)
            self.saturated = self.info.saturated | gate.saturated_now
            self.counted = (gate.rejected, gate.saturated)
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
        gate.advance(self.state.step)
        self.finished = bool(self.end_step and self.state.step >= self.end_step)
        self._publish()
        if self.finished:
            self.get_logger().info(f'end of the run at t = {self.state.t:.3f} s (step {self.state.step}); '
                                   f'rejected {gate.rejected} {dict(gate.by_reason)}, saturated {gate.saturated}, '
                                   f'stale {self.proto.stale_commands}, slack transitions {self.state.slack_transitions}')
            self.done = True

    def _on_housekeeping(self):
        if not self.done:
            self._do(self.proto.on_tick(self.gate, time.monotonic(), self.t_published,
                                        self.pub_state.get_subscription_count()))

    def _on_realtime_tick(self):
        if not self.done:
            self._advance()

    # ------------------------------------------------------------------ messages
    def _publish(self, markers=True):
        s = self.state
        ns = s.step * self.dt_ns
        self.pub_state.publish(self.state_bytes(ns))
        if s.step % self.clock_every == 0 or not self.proto.started or (self.end_step and s.step >= self.end_step):
            self.pub_clock.publish(cdr.encode_clock(ns))
        self.t_published = time.monotonic()
        if s.step % self._trail_every == 0 and (not self.trail or self.trail[-1][0] != s.step):
            self.trail.append((s.step, s.pl.copy()))
        if markers and self.publish_markers and self.t_published - self._marker_last >= self.marker_period:
            self._marker_last = self.t_published
            self.pub_markers.publish(self.marker_msg(_time_msg(ns)))

    def state_bytes(self, stamp_ns: int) -> bytes:
        """The serialised SystemState of the current state (cpf_core.cdr; see state_msg)."""
        s, info, gate = self.state, self.info, self.gate
        return self.state_codec.encode(
            stamp_ns=stamp_ns, step=s.step, dt=self.params.dt,
            mode=SystemState.MODE_REALTIME if self.realtime else SystemState.MODE_LOCKSTEP,
            ids=self.ids, p=s.p, q=rotation_to_quaternion(s.R), v=s.v, w=s.w, cable_force=info.cable_force,
            tension=info.tension, residual=info.residual, thrust=info.thrust,
            commanded_force=info.commanded_force, taut=info.taut, stale=self.proto.stale,
            saturated=self.saturated, load_p=s.pl, load_v=s.vl,
            load_a=info.load_acceleration,
            counters=(s.slack_transitions, *self.counted, self.proto.stale_commands),
            max_residual=info.max_residual, gamma_step=gate.gamma_step, finished=self.finished,
            external_force=self.external[0], load_external_force=self.external[1])

    def state_msg(self, stamp) -> SystemState:
        """The current state as an rclpy message object (the same content as state_bytes; kept for
        tools and tests that want the object: bench/ros_costs.py compares the two)."""
        s, info, gate = self.state, self.info, self.gate
        n = self.n
        p, v, w = s.p.tolist(), s.v.tolist(), s.w.tolist()
        q = rotation_to_quaternion(s.R).tolist()
        cf = info.cable_force.tolist()
        cmd = info.commanded_force.tolist()
        tension, taut, res, thrust = (info.tension.tolist(), info.taut.tolist(), info.residual.tolist(),
                                      info.thrust.tolist())
        sat = self.saturated.tolist()
        stale = self.proto.stale.tolist()
        ext = self.external[0].tolist()
        uavs = []
        for i in range(n):
            pi, qi = p[i], q[i]
            uavs.append(UavState(
                id=i + 1,
                pose=Pose(position=Point(x=pi[0], y=pi[1], z=pi[2]),
                          orientation=Quaternion(x=qi[0], y=qi[1], z=qi[2], w=qi[3])),
                velocity=_v3(v[i]), angular_velocity=_v3(w[i]), cable_force=_v3(cf[i]),
                tension=tension[i], taut=taut[i], constraint_residual=res[i], thrust=thrust[i],
                commanded_force=_v3(cmd[i]), command_stale=stale[i], command_saturated=sat[i],
                gamma_step=int(gate.gamma_step[i]), external_force=_v3(ext[i])))
        pl, vl, al = s.pl.tolist(), s.vl.tolist(), info.load_acceleration.tolist()
        return SystemState(
            header=Header(stamp=stamp, frame_id='ned'), step=s.step, dt=self.params.dt,
            mode=SystemState.MODE_REALTIME if self.realtime else SystemState.MODE_LOCKSTEP,
            uavs=uavs,
            load=LoadState(position=Point(x=pl[0], y=pl[1], z=pl[2]), velocity=_v3(vl), acceleration=_v3(al),
                           external_force=_v3(self.external[1].tolist())),
            slack_transitions=min(s.slack_transitions, 2 ** 32 - 1),
            rejected_commands=min(self.counted[0], 2 ** 32 - 1),
            saturated_commands=min(self.counted[1], 2 ** 32 - 1),
            stale_commands=min(self.proto.stale_commands, 2 ** 32 - 1),
            max_constraint_residual=info.max_residual, finished=self.finished)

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
            wire_pts += [uav[i], load]
            wire_cols += [rgba[i], rgba[i]]
        trail = ned_to_enu(np.array([pt for _, pt in self.trail])).tolist() if len(self.trail) > 1 else []
        ms = [marker(0, Marker.SPHERE_LIST, 'uavs', 0.5, (0.1, 0.3, 0.9, 1.0), uav),
              marker(1, Marker.LINE_LIST, 'wires', 0.03, (1.0, 1.0, 1.0, 1.0), wire_pts, wire_cols),
              marker(2, Marker.SPHERE, 'load', 0.3, (0.9, 0.5, 0.1, 1.0))]
        ms[2].pose.position = Point(x=load[0], y=load[1], z=load[2])
        if trail:
            ms.append(marker(3, Marker.LINE_STRIP, 'trail', 0.02, (0.9, 0.5, 0.1, 0.6), trail))
        return MarkerArray(markers=ms)


def main(args=None):
    return run_node(SimNode, 'sim', {(ScenarioError, SetupError): 'invalid scenario', ValueError: 'invalid settings'},
                    args=args, linger=LINGER)

if __name__ == '__main__':
    sys.exit(main())

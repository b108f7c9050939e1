"""ROS 2 node ``/cpf/sim``: the physics of the UAV-wire-load system and the owner of sim time.

The I/O shell of ``cpf_sim.engine.SimEngine`` (the step, the gate, the faults; pure), whose
protocol (``cpf_sim.protocol``) says when to start and to step; docs/architecture.md explains it,
cpf_sim/README.md lists the parameters, topics and reasons a command is rejected. Every command
it cannot use is rejected, logged (throttled), counted and never integrated. Exit codes: 2 an
invalid scenario, 3 a diverged state, 4 a late command under ``realtime_policy: stop``.
"""
from __future__ import annotations

import collections
import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from visualization_msgs.msg import MarkerArray

from cpf_msgs.msg import ForceCommand, SystemState
from cpf_msgs.srv import InjectFault

from cpf_core import cdr
from cpf_core.params import ParameterError
from cpf_core.ros.params import NodeParameters
from cpf_core.ros.qos import CMD_SUB_QOS, LIVELINESS_LEASE, MARKER_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_core.throttle import INFO, WARNING, Throttle, log_lines
from cpf_core.scenario import ScenarioError, load_scenario

from .engine import SimEngine
from .protocol import (ADVANCE, LATE, REPUBLISH, START, START_LATE, START_TIMED_OUT, START_UNSUBSCRIBED, STOP_LATE,
                       run_settings)
from .initial import SetupError
from .markers import marker_array
from .node_params import PARAMETERS, latency_from_text

LOG_THROTTLE = 2.0            # [s wall] per rejection reason / per kind of event
HOUSEKEEPING_PERIOD = 0.02    # [s wall]
TRAIL_PERIOD = 0.1            # [s sim]
TRAIL_LENGTH = 600
LINGER = 0.5                  # [s wall] after the last state, so that it is delivered


def _time_msg(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__('sim', namespace='/cpf', **kwargs)
        self.par = par = NodeParameters(self, PARAMETERS, on_change=self._on_change)
        self.min_subscribers = par['min_subscribers']
        self.realtime = par['realtime']
        # raise ScenarioError / SetupError: main() reports them and exits with 2
        self.scenario = scn = load_scenario(par['scenario'] or None, uav_count=par['uav_count'] or None)
        self.engine = eng = SimEngine(scn, realtime=self.realtime, latency=latency_from_text(par['latency_steps'], scn),
                                      faults=par['faults'] or None, policy=par['realtime_policy'],
                                      failsafe_timeout=None if par['failsafe_timeout'] < 0 else par['failsafe_timeout'],
                                      min_subscribers=self.min_subscribers, t_start=time.monotonic())
        self.params, self.n, self.gate, self.proto, self.faults = eng.params, eng.n, eng.gate, eng.proto, eng.faults
        self.nominal_tension = float(np.mean(eng.info.tension)) if eng.n else 1.0
        self._apply_settings()

        self.done = False
        self.exit_code = 0
        self.throttle = Throttle(LOG_THROTTLE)
        self.trail = collections.deque(maxlen=TRAIL_LENGTH)
        self._trail_every = max(1, int(round(TRAIL_PERIOD / self.params.dt)))
        self._marker_last = -math.inf

        self.pub_clock = self.create_publisher(ClockMsg, '/clock', STREAM_PUB_QOS)
        self.pub_state = self.create_publisher(SystemState, '/cpf/state', STREAM_PUB_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, '/cpf/markers', MARKER_QOS)
        self.alive = np.zeros(self.n, dtype=bool)       # an agent's command publisher is alive (DDS liveliness)
        self.heard = np.full(self.n, -math.inf)         # [s wall] its newest command (alive, whatever DDS says yet)
        self.subs = [self.create_subscription(
            ForceCommand, f'/uav{i}/cmd', lambda raw, i=i: self._on_cmd(raw, i), CMD_SUB_QOS, raw=True,
            event_callbacks=SubscriptionEventCallbacks(
                liveliness=lambda info, i=i: self.alive.__setitem__(i - 1, info.alive_count > 0),
                incompatible_qos=lambda info, i=i: self._log_all([(
                    WARNING, ('qos', i), f'a publisher on /uav{i}/cmd offers an incompatible QoS (policy {info.last_policy_kind}): '
                                f'its commands cannot reach the sim; publish with cpf_core.ros.qos.CMD_PUB_QOS')])))
            for i in range(1, self.n + 1)]
        self.srv_fault = self.create_service(InjectFault, '/cpf/inject_fault', self._on_inject_fault)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_published = self.proto.t_start
        self.housekeeping = self.create_timer(HOUSEKEEPING_PERIOD, self._on_housekeeping, clock=self.wall)
        self.rt_timer = None
        self._log_all(eng.start_log())
        self._publish()

    # ------------------------------------------------------------------ parameters
    def _apply_settings(self):
        """The run's settings from the parameters in force (cpf_sim.protocol.run_settings)."""
        par, scn = self.par, self.scenario
        self.engine.configure(run_settings(par.values, scn.duration, scn.lockstep_timeout, scn.startup_timeout))
        self.publish_markers = par['publish_markers']
        self.marker_period = 1.0 / par['marker_rate']

    def _on_change(self, changed):
        self._apply_settings()
        self.get_logger().info(f'settings: duration {self.engine.duration_text()}, lockstep_timeout '
                               f'{self.proto.lockstep_timeout:g} s, markers {"on" if self.publish_markers else "off"}')

    # ------------------------------------------------------------------ logging
    def _log_all(self, logs):
        log_lines(self.get_logger(), self.throttle, logs)

    # ------------------------------------------------------------------ commands
    def _on_cmd(self, raw: bytes, topic_id: int):
        """A serialised ForceCommand from /uav<topic_id>/cmd (raw subscription): the engine's to check."""
        if self.done:
            return
        self.heard[topic_id - 1] = time.monotonic()
        o = self.engine.offer_command(raw, topic_id)
        if o.log:
            self._log_all([o.log])
        if o.accepted:
            self._do(self.proto.on_command(self.gate, self.pub_state.get_subscription_count()))

    # ------------------------------------------------------------------ faults
    def _on_inject_fault(self, req, resp):
        """/cpf/inject_fault: schedule a fault (cpf_sim.faults), or refuse it with the reason (counted)."""
        why, text = self.engine.request_fault(req.uav_id, req.kind, req.at)
        resp.accepted, resp.reason = not why, why or 'accepted'
        resp.rejected_requests = min(self.faults.rejected, 2 ** 32 - 1)
        self.get_logger().warning(text)
        return resp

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
        elif action in (LATE, START_LATE):
            self._log_all([self.proto.late_line(action, self.gate, self._gone(), self.engine.state.step,
                                                time.monotonic(), self.t_published)])

    def _stop_late(self):
        """realtime_policy stop: a command is late; end the run with the reason (exit code 4)."""
        self.get_logger().fatal(self.engine.late_report())
        self.engine.finish_now()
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
            self.get_logger().info(f'every UAV has answered: running ({self.engine.duration_text()})')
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
        """Integrate one step with the commands in force (SimEngine.advance) and publish the new state."""
        eng, k = self.engine, self.engine.state.step
        waited = self.proto.waiting_since
        if waited is not None:
            self._log_all([(INFO, 'paced', f'step {k} started {1e3 * (time.monotonic() - waited):.0f} ms '
                                          f'late, waiting for a command due for it: realtime is paced below 1x '
                                          f'(paced steps so far: {self.proto.paced_steps})')])
        a = eng.advance()
        if not a.ok:
            self.get_logger().error(f'step {k} failed: {a.error}; holding the previous commands')
            return
        self._log_all(a.logs)
        if a.diverged:
            self.get_logger().fatal(f'the physics diverged at step {k} (non-finite state); stopping')
            self.exit_code = 3
            self.done = True
            return
        self._publish()
        if eng.finished:
            self.get_logger().info(eng.end_report())
            self.done = True

    def _on_housekeeping(self):
        if not self.done:
            self._do(self.proto.on_tick(self.gate, time.monotonic(), self.t_published,
                                        self.pub_state.get_subscription_count(), self._gone(), self.delivered()))

    def _on_realtime_tick(self):
        if not self.done:
            self._do(self.proto.on_realtime_tick(self.gate, time.monotonic()))

    # ------------------------------------------------------------------ messages
    def _publish(self, markers=True):
        eng = self.engine
        s, ns = eng.state, eng.stamp_ns
        self.pub_state.publish(eng.state_bytes())
        if self.proto.clock_due(s.step):
            self.pub_clock.publish(cdr.encode_clock(ns))
        self.t_published = time.monotonic()
        if s.step % self._trail_every == 0 and (not self.trail or self.trail[-1][0] != s.step):
            self.trail.append((s.step, s.pl.copy()))
        if markers and self.publish_markers and self.t_published - self._marker_last >= self.marker_period:
            self._marker_last = self.t_published
            self.pub_markers.publish(self.marker_msg(_time_msg(ns)))

    def _gone(self):
        """(N,) bool: whose agent is gone (SimEngine.gone): no live command publisher (DDS liveliness) and
        no command within LIVELINESS_LEASE."""
        return self.engine.gone(self.alive | (time.monotonic() - self.heard < LIVELINESS_LEASE))

    def delivered(self) -> bool:
        """Every reader has acknowledged the states (the last one: the run's end), over any link."""
        return self.pub_state.wait_for_all_acked(Duration(seconds=0))

    def marker_msg(self, stamp) -> MarkerArray:
        eng = self.engine
        return marker_array(eng.state, eng.info, self.faults.released, self.trail, self.nominal_tension, stamp,
                            body=eng.params.rigid_load)


def main(args=None):
    return run_node(SimNode, 'sim', {(ScenarioError, SetupError): 'invalid scenario', ParameterError: 'invalid parameter',
                                    ValueError: 'invalid settings'},
                    args=args, linger=LINGER)

if __name__ == '__main__':
    sys.exit(main())

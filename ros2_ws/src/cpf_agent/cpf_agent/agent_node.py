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

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from cpf_core.ros.params import NodeParameters
from cpf_core.ros.qos import CMD_PUB_QOS, GAMMA_PUB_QOS, GAMMA_SUB_QOS, LATCHED_QOS, STATE_QOS, STREAM_PUB_QOS
from cpf_core.ros.spin import run_node
from cpf_msgs.msg import AgentStatus, CommGraph, ForceCommand, Mission, PathParameter, SystemState

from cpf_core.ros.convert import graph_from_msg
from cpf_core.throttle import WARNING, Throttle, log_lines

from .agent_mission import build_agent_mission
from .params import PARAMETERS, comm_overrides
from .protocol import paper_comm
from .runtime import STATE_WAITING_FOR_MISSION, AgentRuntime, check_comm


LOG_THROTTLE = 5.0          # [s wall]

LINGER = 0.5                # [s wall] after the last answer, so that it is delivered
TIMEOUTS = ('gamma_timeout', 'startup_gamma_timeout')   # the one-shot waits for the neighbours' gamma


def gamma_topic(uav_id: int) -> str:
    return f'/uav{uav_id}/gamma'


def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


class AgentNode(Node):
    """Node `agent`; give namespace=f'/uav{i}' (main() does) so that it is /uav<i>/agent. The I/O
    shell of one cpf_agent.runtime.AgentRuntime: every input goes to it, and what it returns is
    published, logged and timed here."""

    def __init__(self, namespace: str | None = None, state_subscription: bool = True, **kwargs):
        """``state_subscription`` False: the node takes no /cpf/state of its own, and its host hands
        it every state (_on_state; cpf_agent.agents_host: one subscription for all its agents)."""
        super().__init__('agent', namespace=namespace, **kwargs)
        self.rt = None
        self.par = NodeParameters(self, PARAMETERS, on_change=self._on_change, check=self._check_comm)
        self.uav_id = i = self.par['uav_id']
        self.rt = AgentRuntime(i, status_period=self.par['status_period'],
                               reference_window=self.par['reference_window'],
                               comm_overrides=comm_overrides(self.par.values), before_answer=self._extra_compute)
        self.throttle = Throttle(LOG_THROTTLE)
        self._waiting_status_wall = -math.inf
        self.pub_cmd = self.create_publisher(ForceCommand, f'/uav{i}/cmd', CMD_PUB_QOS)
        self.pub_gamma = self.create_publisher(PathParameter, gamma_topic(i), GAMMA_PUB_QOS)
        self.pub_status = self.create_publisher(AgentStatus, f'/uav{i}/status', STREAM_PUB_QOS)
        if state_subscription:
            self.create_subscription(SystemState, '/cpf/state', self._on_state, STATE_QOS, raw=True)
        self.create_subscription(Mission, '/cpf/mission', self._on_mission, LATCHED_QOS)
        self.create_subscription(CommGraph, '/cpf/comm_graph', self._on_graph, LATCHED_QOS)
        self.nb_subs = {}            # j -> Subscription of /uav<j>/gamma
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.armed = None
        self.timers_ = {}
        for name in TIMEOUTS:
            self._make_timer(name)
        self.get_logger().info(f'agent of UAV {i} up; waiting for /cpf/mission and /cpf/comm_graph')

    @property
    def done(self) -> bool:
        """The run has ended (SystemState.finished): run_node stops."""
        return self.rt.done

    def delivered(self) -> bool:
        """Every reader has acknowledged what it sent (the last command, gamma and status), over any link."""
        return all(p.wait_for_all_acked(Duration(seconds=0)) for p in (self.pub_cmd, self.pub_gamma, self.pub_status))

    def _on_state(self, raw) -> None:
        """A state goes to the runtime once /uav<i>/cmd has a reader (discovery over a slow link may be
        half done; the sim republishes step 0 until every UAV has answered). That reader may be another
        than the sim's (the recorder's): /uav<i>/cmd is transient_local (cpf_core.ros.qos), so an answer
        published before the writer matched the sim's reader still reaches the sim, and the step,
        answered once, is not lost."""
        if self.pub_cmd.get_subscription_count() == 0:
            log_lines(self.get_logger(), self.throttle, [(WARNING, 'no_cmd_reader', f'a state came, but /uav{self.uav_id}'
                                                          f'/cmd has no reader yet (the sim): not answered')])
            return
        self._emit(self.rt.on_state(raw))

    def _extra_compute(self) -> None:
        extra = self.par['extra_compute']
        if extra > 0.0:
            time.sleep(extra)                     # a slower computer, on purpose (the parameter)

    # ------------------------------------------------------------------ parameters and timers
    def _make_timer(self, name: str) -> None:
        """One-shot wall-clock (steady) timers: created stopped, armed with reset(), cancelled when fired."""
        old = self.timers_.pop(name, None)
        if old is not None:
            old.cancel()
            self.destroy_timer(old)
        self.timers_[name] = self.create_timer(self.par[name], lambda name=name: self._on_timeout(name),
                                               clock=self.wall, autostart=False)

    def _arm_timeout(self, name: str) -> None:
        self._disarm_timeout()
        self.armed = name
        self.timers_[name].reset()

    def _disarm_timeout(self) -> None:
        for t in self.timers_.values():
            t.cancel()
        self.armed = None

    def _on_timeout(self, name: str) -> None:
        if self.armed != name:
            return
        self._disarm_timeout()
        self._emit(self.rt.on_timeout(name, self.par[name]))

    def _on_change(self, changed: dict) -> None:
        """Parameters changed at runtime (validated against PARAMETERS and the comm settings)."""
        if 'status_period' in changed:
            self.rt.proto.status_period = changed['status_period']
        if 'reference_window' in changed:
            self.rt.reference_window = float(changed['reference_window'])
        for name in TIMEOUTS:
            if name in changed:
                self._make_timer(name)
        if self.armed is not None:
            self._arm_timeout(self.armed)            # restart the wait with the new timeout
        if any(name.startswith('comm_') for name in changed):
            self._emit(self.rt.set_comm_overrides(comm_overrides(self.par.values)))

    def _check_comm(self, values: dict) -> None:
        """The comm_* values must make valid settings (CommError, a ValueError, otherwise)."""
        check_comm(self.rt.comm_base() if self.rt is not None else paper_comm(), comm_overrides(values))

    # ------------------------------------------------------------------ inputs
    def _on_mission(self, msg: Mission) -> None:
        self._emit(self.rt.on_mission(msg.name, msg.revision, lambda w: build_agent_mission(msg, self.uav_id, w)))

    def _on_graph(self, msg: CommGraph) -> None:
        self._emit(self.rt.on_graph(msg.name, msg.revision, lambda: graph_from_msg(msg)))

    # ------------------------------------------------------------------ outputs
    def _emit(self, out) -> None:
        """Carry out what the runtime returned: subscriptions, the timer, logs, messages."""
        for j in out.unlisten:
            self.destroy_subscription(self.nb_subs.pop(j))
            self.rt.set_alive(j, False)
        for j in out.listen:
            self.nb_subs[j] = self.create_subscription(
                PathParameter, gamma_topic(j), lambda m, j=j: self._emit(self.rt.on_gamma(j, m)), GAMMA_SUB_QOS,
                raw=True, event_callbacks=SubscriptionEventCallbacks(
                    liveliness=lambda info, j=j: self.rt.set_alive(j, info.alive_count > 0)))
        if out.timer == '':
            self._disarm_timeout()
        elif out.timer is not None:
            self._arm_timeout(out.timer)
        log_lines(self.get_logger(), self.throttle, out.logs)
        for raw in out.cmd:
            self.pub_cmd.publish(raw)
        for raw in out.gamma:
            self.pub_gamma.publish(raw)
        for fields in out.status:
            if fields['state'] == STATE_WAITING_FOR_MISSION:
                now = time.monotonic()             # at most once per second of wall time (step 0 comes every 0.5 s)
                if now - self._waiting_status_wall < 1.0:
                    continue
                self._waiting_status_wall = now
            self.pub_status.publish(status_msg(fields))


def status_msg(fields: dict) -> AgentStatus:
    """An AgentStatus from the runtime's fields (cpf_agent.runtime.AgentRuntime._status)."""
    s = AgentStatus()
    for key, value in fields.items():
        if key == 'stamp_ns':
            s.header.stamp.sec, s.header.stamp.nanosec = _split_ns(value)
        else:
            setattr(s, key, value)
    s.header.frame_id = 'ned'
    return s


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

"""ROS 2 node `/uav<i>/agent`: path following and coordination of UAV i (thin wrapper).

All math is in the pure modules (agent_core, controller, coordination); this node converts
messages, keeps the per-neighbour gamma buffers and follows the LOCKSTEP PROTOCOL of
docs/architecture.md:

* it answers each /cpf/state step once: steps <= the last answered one, and repeats of the
  pending one, are ignored (a start-up republish of step 0 only makes it republish gamma tagged 0
  while step 0 is still unanswered);
* for step k it needs each current neighbour's gamma tagged k. If some are missing it keeps the
  step pending and returns; the step completes in the gamma callback that brings the last one,
  or in a one-shot steady-clock timer after `gamma_timeout` (`startup_gamma_timeout` for the
  first step it answers), which uses the newest gamma it holds and flags those neighbours stale.
  Nothing sleeps in a callback;
* it publishes /uav<i>/cmd tagged k (first: the sim waits for it), then /uav<i>/gamma tagged
  k + 1, then /uav<i>/status
  (status every `status_period` s of sim time, and on every step with a stale neighbour).
In realtime mode (SystemState.mode == MODE_REALTIME) it uses the newest gamma without waiting.

The per-step messages (/cpf/state, the neighbours' gamma, its own gamma and cmd) are taken raw
and published as bytes through cpf_mission.cdr: no rclpy message object is built per step, which
made the lockstep several times faster (issue 7, bench/profile_notes.md). On the wire they are
the standard cpf_msgs types. Undecodable bytes are counted and logged like other bad input.
Before the mission and the graph are known it answers nothing, keeps the newest state pending and
logs why (throttled); it answers it as soon as both have arrived.

QoS of /uav<i>/gamma (publisher): reliable, transient_local, keep_last 1000.
* transient_local: a neighbour that subscribes after a graph swap, a restart or a slow discovery
  gets the latest gammas at once instead of timing out;
* keep_last 1000 (10 s of steps, as the other streams): that late joiner keeps the newest 10,
  which hold gamma k and k + 1 (a neighbour can be one step ahead, so both can be needed), and a
  recorder that falls behind or joins late loses no gamma (with keep_last 2 a bag of a run at 3x
  real time lost some);
* every subscriber QoS is compatible with it (best-effort or reliable, volatile or
  transient_local), so a recorder or monitor can subscribe.
The agent's own gamma subscriptions are reliable + transient_local with keep_last 10, so that a
gamma k + 1 arriving before gamma k is taken does not push it out of the reader's queue. A
publisher to /uav<j>/gamma must be transient_local to reach the agents (a volatile writer does
not match a transient_local reader).
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import replace

import numpy as np
import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from cpf_mission import cdr
from cpf_mission.qos import GAMMA_PUB_QOS, GAMMA_SUB_QOS, LATCHED_QOS, STATE_QOS, STREAM_PUB_QOS
from cpf_mission.spin import make_executor, spin
from cpf_msgs.msg import AgentStatus, CommGraph, ForceCommand, Mission, PathParameter, SystemState

from .agent_core import AgentCore, NeighborBuffer, NeighborGamma, valid_gamma
from .mission_model import DDP_WINDOW, MissionModelError, build_mission_model


LOG_THROTTLE = 5.0          # [s wall]
STATUS_PERIOD = 0.1         # [s sim] default period of /uav<i>/status


def gamma_topic(uav_id: int) -> str:
    return f'/uav{uav_id}/gamma'


def yaw_of(q) -> float:
    """Yaw of a body->world quaternion (x, y, z, w: geometry_msgs order), ZYX convention."""
    x, y, z, w = (float(c) for c in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


class AgentNode(Node):
    """Node `agent`; give namespace=f'/uav{i}' (main() does) so that it is /uav<i>/agent."""

    def __init__(self, namespace: str | None = None, **kwargs):
        super().__init__('agent', namespace=namespace, **kwargs)
        self.declare_parameter('uav_id', 0, ParameterDescriptor(
            description='Id of the UAV this agent controls (1..N). Required.', read_only=True,
            integer_range=[IntegerRange(from_value=0, to_value=1000, step=1)]))
        self.declare_parameter('gamma_timeout', 1.0, ParameterDescriptor(
            description='Lockstep: wall-clock time [s] to wait for the neighbours\' gamma of a step '
                        'before using the newest one held and flagging it stale.',
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=600.0, step=0.0)]))
        self.declare_parameter('startup_gamma_timeout', 10.0, ParameterDescriptor(
            description='Lockstep: as gamma_timeout, for the first step the agent answers (discovery '
                        'between the agent processes can take seconds on a loaded machine).',
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=600.0, step=0.0)]))
        self.declare_parameter('reference_window', DDP_WINDOW, ParameterDescriptor(
            description="Half-width [m of gamma] of the window over which p_d'' is averaged, so that the "
                        "commanded force stays continuous where the C2 speed profile changes phase; "
                        "0 = the exact p_d''. Read when a mission arrives.",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0, step=0.0)]))
        self.declare_parameter('status_period', STATUS_PERIOD, ParameterDescriptor(
            description='[s sim] period of /uav<i>/status (it is also published on every step with a '
                        'stale neighbour); 0 = every answered step.',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)]))
        self.declare_parameter('scenario', '', ParameterDescriptor(
            description='Accepted for uniformity with the other nodes and ignored: the agent takes '
                        'everything from the /cpf/mission broadcast.', read_only=True))
        self.uav_id = int(self.get_parameter('uav_id').value)
        if self.uav_id < 1:
            raise ValueError('parameter uav_id is required and must be an integer >= 1 '
                             '(e.g. --ros-args -p uav_id:=2)')
        self.timeouts = {name: float(self.get_parameter(name).value)
                         for name in ('gamma_timeout', 'startup_gamma_timeout')}
        self.status_period = float(self.get_parameter('status_period').value)
        self.last_status_ns = None
        self._waiting_status_wall = -math.inf
        self.add_on_set_parameters_callback(self._on_set_parameters)

        i = self.uav_id
        self.pub_cmd = self.create_publisher(ForceCommand, f'/uav{i}/cmd', STREAM_PUB_QOS)
        self.pub_gamma = self.create_publisher(PathParameter, gamma_topic(i), GAMMA_PUB_QOS)
        self.pub_status = self.create_publisher(AgentStatus, f'/uav{i}/status', STREAM_PUB_QOS)
        self.state_codec = cdr.SystemStateCodec()
        self.create_subscription(SystemState, '/cpf/state', self._on_state_raw, STATE_QOS, raw=True)
        self.create_subscription(Mission, '/cpf/mission', self._on_mission, LATCHED_QOS)
        self.create_subscription(CommGraph, '/cpf/comm_graph', self._on_graph, LATCHED_QOS)

        self.model = None            # MissionModel
        self.core: AgentCore | None = None
        self.graph_ok = False
        self.neighbors: list[int] = []
        self.nb_subs = {}            # j -> Subscription
        self.buffers: dict[int, NeighborBuffer] = {}
        self.own_step = 0            # step index the agent's gamma belongs to
        self.last_answered = -1
        self.pending: cdr.StateArrays | None = None
        self.last_state: cdr.StateArrays | None = None
        self.stale_steps = 0
        self.ignored_gammas = 0
        self.rejected_states = 0
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.armed = None
        self.timers_ = {}
        for name in self.timeouts:
            self._make_timer(name)
        self.get_logger().info(f'agent of UAV {i} up; waiting for /cpf/mission and /cpf/comm_graph')

    # ------------------------------------------------------------------ parameters
    def _make_timer(self, name: str) -> None:
        """One-shot wall-clock (steady) timers: created stopped, armed with reset(), cancelled when fired."""
        old = self.timers_.pop(name, None)
        if old is not None:
            old.cancel()
            self.destroy_timer(old)
        self.timers_[name] = self.create_timer(self.timeouts[name], self._on_timeout, clock=self.wall,
                                               autostart=False)

    def _arm_timeout(self) -> None:
        self._disarm_timeout()
        name = 'startup_gamma_timeout' if self.last_answered < 0 else 'gamma_timeout'
        self.armed = name
        self.timers_[name].reset()

    def _disarm_timeout(self) -> None:
        for t in self.timers_.values():
            t.cancel()
        self.armed = None

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == 'status_period':
                try:
                    v = float(p.value)
                except (TypeError, ValueError):
                    return SetParametersResult(successful=False, reason='status_period must be a number [s]')
                if not (math.isfinite(v) and v >= 0.0):
                    return SetParametersResult(successful=False, reason='status_period must be finite and >= 0 s')
            if p.name in ('gamma_timeout', 'startup_gamma_timeout'):
                try:
                    v = float(p.value)
                except (TypeError, ValueError):
                    return SetParametersResult(successful=False, reason=f'{p.name} must be a number [s]')
                if not (math.isfinite(v) and v > 0.0):
                    return SetParametersResult(successful=False, reason=f'{p.name} must be finite and > 0 s')
        for p in params:
            if p.name == 'status_period':
                self.status_period = float(p.value)
            if p.name in self.timeouts:
                self.timeouts[p.name] = float(p.value)
                self._make_timer(p.name)
        if self.pending is not None and self.armed is not None:
            self._arm_timeout()                      # restart the wait with the new timeout
        return SetParametersResult(successful=True, reason='accepted')

    # ------------------------------------------------------------------ mission and graph
    def _on_mission(self, msg: Mission) -> None:
        try:
            model = build_mission_model(msg, self.uav_id,
                                        float(self.get_parameter('reference_window').value))
        except MissionModelError as e:
            self.get_logger().error(f'mission "{msg.name}" rev {msg.revision} unusable, ignored: {e}')
            return
        if model.same_content(self.model):
            return                                   # e.g. a restarted mission node republished it
        self.model = model
        if self.core is None or self.last_answered < 0:
            self.core = AgentCore(model.ref_fn, model.mass, model.drag, model.gains, model.gravity,
                                  model.gamma0)
            self.own_step = 0
            self.get_logger().info(f'mission "{msg.name}" rev {msg.revision}: gamma0 = {model.gamma0:.3f} m, '
                                   f'{model.n} UAVs')
            self._publish_gamma()
        else:
            # mission content changed while running: new reference and model, continuous gamma
            g, gd = self.core.gamma, self.core.gamma_dot
            self.core = AgentCore(model.ref_fn, model.mass, model.drag, model.gains, model.gravity, g, gd)
            self.get_logger().warn(f'mission changed while running (now "{msg.name}" rev {msg.revision}); '
                                   f'keeping gamma = {g:.3f} m')
        self._try_pending()

    def _on_graph(self, msg: CommGraph) -> None:
        ids = [int(x) for x in msg.ids]
        if len(msg.edges_from) != len(msg.edges_to):
            self.get_logger().error('comm graph with edges_from/edges_to of different lengths ignored')
            return
        edges = list(zip((int(a) for a in msg.edges_from), (int(b) for b in msg.edges_to)))
        if self.uav_id not in ids:
            self.get_logger().error(f'comm graph "{msg.name}" rev {msg.revision} does not contain UAV '
                                    f'{self.uav_id}; ignored')
            return
        nbrs = sorted({b if a == self.uav_id else a for a, b in edges
                       if (a == self.uav_id) != (b == self.uav_id)})
        self.graph_ok = True
        if nbrs != self.neighbors:
            self._set_neighbors(nbrs)
            self.get_logger().info(f'comm graph "{msg.name}" rev {msg.revision}: neighbours {nbrs}')
        self._try_pending()

    def _set_neighbors(self, nbrs: list[int]) -> None:
        """Destroy the subscriptions of former neighbours, then create those of new ones."""
        for j in [j for j in self.nb_subs if j not in nbrs]:
            self.destroy_subscription(self.nb_subs.pop(j))
            self.buffers.pop(j, None)
        for j in nbrs:
            if j not in self.nb_subs:
                self.buffers[j] = NeighborBuffer()
                self.nb_subs[j] = self.create_subscription(
                    PathParameter, gamma_topic(j), lambda m, j=j: self._on_gamma(j, m), GAMMA_SUB_QOS, raw=True)
        self.neighbors = list(nbrs)

    # ------------------------------------------------------------------ neighbours' gamma
    def _on_gamma(self, j: int, raw: bytes) -> None:
        """A serialised PathParameter from neighbour j (raw subscription)."""
        if j not in self.buffers:
            return                                   # late delivery on a destroyed subscription
        try:
            _, (sec, nsec, uid, step, gamma, gamma_dot) = cdr.PATH_PARAMETER_CODEC.decode(raw)
        except cdr.CdrError as e:
            self.ignored_gammas += 1
            self.get_logger().warn(f'ignored gamma on {gamma_topic(j)}: {e}; {self.ignored_gammas} ignored so far',
                                   throttle_duration_sec=LOG_THROTTLE)
            return
        if uid != j or not valid_gamma(gamma, gamma_dot):
            self.ignored_gammas += 1
            self.get_logger().warn(
                f'ignored gamma on {gamma_topic(j)} (uav_id {uid}, gamma {gamma}, '
                f'gamma_dot {gamma_dot}); {self.ignored_gammas} ignored so far',
                throttle_duration_sec=LOG_THROTTLE)
            return
        self.buffers[j].add(NeighborGamma(gamma, gamma_dot, sec + 1e-9 * nsec, step))
        if self._ready() and not self._missing(self.pending.step):
            self._complete(self.pending, stale=[])

    def _ready(self) -> bool:
        """A step is pending and only waits for neighbours' gamma (mission and graph are known)."""
        return self.pending is not None and self.core is not None and self.graph_ok

    def _missing(self, step: int) -> list[int]:
        return [j for j in self.neighbors if step not in self.buffers[j].by_step]

    # ------------------------------------------------------------------ state steps
    def _on_state_raw(self, raw: bytes) -> None:
        """A serialised SystemState (raw subscription): decoded by cpf_mission.cdr."""
        try:
            msg = self.state_codec.decode(raw)
        except cdr.CdrError as e:
            self.rejected_states += 1
            self.get_logger().error(f'undecodable /cpf/state ignored: {e}', throttle_duration_sec=LOG_THROTTLE)
            return
        self._on_state(msg)

    def _on_state(self, msg: cdr.StateArrays) -> None:
        k = msg.step
        if k == 0 and self.own_step == 0 and self.pending is not None:
            self._publish_gamma()                    # start-up republish of step 0: gamma tagged 0 again
        if k <= self.last_answered:
            return                                   # answered already (or older)
        if self.pending is not None and k <= self.pending.step:
            return                                   # the same step again while it is pending
        problem = self._check_state(msg)
        if problem:
            self.rejected_states += 1
            self.get_logger().error(f'step {k} not answered: {problem}', throttle_duration_sec=LOG_THROTTLE)
            return
        if self.pending is not None and self.core is not None and self.graph_ok:
            self.get_logger().warn(f'step {self.pending.step} superseded by step {k} before it was answered')
        self._disarm_timeout()
        self.pending = None
        self.last_state = msg
        if self.core is None or not self.graph_ok:
            what = ' and '.join(w for w, ok in (('/cpf/mission', self.core is not None),
                                                ('/cpf/comm_graph', self.graph_ok)) if not ok)
            self.get_logger().info(f'step {k} not answered yet: waiting for {what}',
                                   throttle_duration_sec=LOG_THROTTLE)
            self.pending = msg                       # answered as soon as both have arrived
            self._publish_waiting_status(msg)
            return
        self._begin(msg)

    def _check_state(self, msg: cdr.StateArrays) -> str:
        if msg.index_of(self.uav_id) < 0:
            return f'/cpf/state has no UAV {self.uav_id}'
        if not (math.isfinite(msg.dt) and msg.dt > 0.0):
            return f'/cpf/state has a bad dt ({msg.dt})'
        return ''

    def _try_pending(self) -> None:
        if self._ready():
            msg, self.pending = self.pending, None
            self._begin(msg)

    def _begin(self, msg: cdr.StateArrays) -> None:
        k = msg.step
        if k != self.own_step:
            # first state seen is not step 0 (late start), or steps were skipped: dead-reckon gamma
            gap = k - self.own_step
            if self.last_answered >= 0 and gap > 0 and math.isfinite(msg.dt) and msg.dt > 0:
                self.core.gamma += self.core.gamma_dot * gap * msg.dt
            self.get_logger().warn(f'own gamma was at step {self.own_step}, state is step {k}: re-tagged')
            self.own_step = k
            self._publish_gamma()
        elif k == 0:
            self._publish_gamma()                    # gamma tagged 0 again for late subscribers
        if msg.mode == SystemState.MODE_REALTIME:
            self._complete(msg, stale=[j for j in self.neighbors if self.buffers[j].newest is None])
            return
        if not self._missing(k):
            self._complete(msg, stale=[])
            return
        self.pending = msg
        self._arm_timeout()

    def _on_timeout(self) -> None:
        name = self.armed
        self._disarm_timeout()
        if self.pending is None or name is None:
            return
        msg = self.pending
        missing = self._missing(msg.step)
        self.get_logger().warn(f'step {msg.step}: no gamma tagged {msg.step} from {missing} within '
                               f'{self.timeouts[name]:.3f} s ({name}); using the newest held (stale)',
                               throttle_duration_sec=LOG_THROTTLE)
        self._complete(msg, stale=missing)

    def _complete(self, msg: cdr.StateArrays, stale: list[int]) -> None:
        self._disarm_timeout()
        self.pending = None
        k = msg.step
        t = msg.stamp
        realtime = msg.mode == SystemState.MODE_REALTIME
        me = msg.index_of(self.uav_id)                # checked in _on_state
        nbs = {}
        for j in self.neighbors:
            buf = self.buffers[j]
            if realtime:
                nb = buf.newest
            elif k in buf.by_step:
                nb = replace(buf.by_step[k], t=t)    # the value at step k by definition: no extrapolation
            else:
                nb = buf.best_for(k)
            if nb is not None:
                nbs[j] = nb
        try:
            res = self.core.step(t, msg.dt, msg.p[me], msg.v[me], yaw_of(msg.q[me]), msg.cable_force[me], nbs)
        except ValueError as e:
            self.rejected_states += 1
            self.get_logger().error(f'step {k} not answered: {e}', throttle_duration_sec=LOG_THROTTLE)
            return
        self.last_answered = k
        self.own_step = k + 1
        if stale:
            self.stale_steps += 1
        fx, fy, fz = (float(x) for x in res.output.force)
        self.pub_cmd.publish(cdr.FORCE_COMMAND_CODEC.encode(
            (*_split_ns(msg.stamp_ns), self.uav_id, k, fx, fy, fz, float(res.output.yaw_rate))))
        self._publish_gamma(stamp_ns=msg.stamp_ns + int(round(msg.dt * 1e9)))
        if stale or status_due(self.last_status_ns, msg.stamp_ns, self.status_period):
            self.last_status_ns = msg.stamp_ns
            self._publish_status(msg, res, stale)

    # ------------------------------------------------------------------ publishing
    def _publish_gamma(self, stamp_ns: int | None = None) -> None:
        if self.core is None:
            return
        if stamp_ns is None:
            stamp_ns = self.last_state.stamp_ns if self.last_state is not None else 0
        self.pub_gamma.publish(cdr.PATH_PARAMETER_CODEC.encode(
            (*_split_ns(stamp_ns), self.uav_id, self.own_step, float(self.core.gamma),
             float(self.core.gamma_dot))))

    def _status(self, msg: cdr.StateArrays, state: int, stale: list[int]) -> AgentStatus:
        """The fields every /uav<i>/status carries: header, ids, state, neighbours (with the age
        of their newest gamma at the state's time, and their stale flags) and the counters."""
        s = AgentStatus()
        s.header.stamp.sec, s.header.stamp.nanosec = _split_ns(msg.stamp_ns)
        s.header.frame_id = 'ned'
        s.uav_id = self.uav_id
        s.step = msg.step
        s.state = state
        s.neighbors = [int(j) for j in self.neighbors]
        s.neighbor_gamma_age = [-1.0 if self.buffers[j].newest is None else
                                max(0.0, msg.stamp - self.buffers[j].newest.t) for j in self.neighbors]
        s.neighbor_stale = [j in stale for j in self.neighbors]
        s.stale_steps = self.stale_steps
        s.ignored_gammas = self.ignored_gammas
        return s

    def _publish_waiting_status(self, msg: cdr.StateArrays) -> None:
        """STATE_WAITING_FOR_MISSION while a state waits for /cpf/mission or /cpf/comm_graph: at
        most once per second of wall time (the sim republishes step 0 every 0.5 s at start-up).
        Errors and rates are NaN; gamma is the agent's own once it has the mission."""
        now = time.monotonic()
        if now - self._waiting_status_wall < 1.0:
            return
        self._waiting_status_wall = now
        s = self._status(msg, AgentStatus.STATE_WAITING_FOR_MISSION, stale=[])
        nan = float('nan')
        s.path_error = s.yaw_error = s.eta = s.v_tilde = nan
        s.gamma = float(self.core.gamma) if self.core is not None else nan
        s.gamma_dot = float(self.core.gamma_dot) if self.core is not None else nan
        self.pub_status.publish(s)

    def _publish_status(self, msg: cdr.StateArrays, res, stale: list[int]) -> None:
        finished = self.model is not None and res.gamma >= self.model.gamma_end
        s = self._status(msg, AgentStatus.STATE_FINISHED if finished else AgentStatus.STATE_RUNNING, stale)
        out = res.output
        s.path_error = float(np.linalg.norm(out.z1))
        s.yaw_error = float(out.z_psi)
        s.gamma = float(res.gamma)
        s.gamma_dot = float(res.gamma_dot)
        s.eta = float(out.eta)
        s.v_tilde = float(res.v_tilde)
        self.pub_status.publish(s)


def status_due(last_ns: int | None, now_ns: int, period: float) -> bool:
    """Whether /uav<i>/status is due at sim time now_ns [ns], the last one having been published
    at last_ns (None: never); period [s sim], 0 = every step. A clock that went back (a restarted
    sim) makes it due at once. 1 us of slack absorbs the rounding of stamps."""
    if last_ns is None or period <= 0.0 or now_ns < last_ns:
        return True
    return now_ns - last_ns >= int(round(period * 1e9)) - 1000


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


def main(args=None):
    argv = sys.argv if args is None else args
    rclpy.init(args=args)
    node = None
    try:
        uid = uav_id_from_argv(argv)
        if uid is None:
            # uav_id from a params file: read it at the root namespace, then move to /uav<i>
            probe = AgentNode()
            uid = probe.uav_id
            probe.destroy_node()
        node = AgentNode(namespace=f'/uav{uid}' if uid and uid >= 1 else None)
    except (ValueError, rclpy.exceptions.ParameterException) as e:
        print(f'agent: {e}', file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        sys.exit(2)
    executor = make_executor(os.environ.get('CPF_AGENT_EXECUTOR', 'events'))
    executor.add_node(node)
    try:
        spin(executor, node.context)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()

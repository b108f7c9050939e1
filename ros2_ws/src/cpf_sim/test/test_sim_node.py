"""Node tests of /cpf/sim with real processes: the sim runs as its console script, a scripted
commander in this process answers every /cpf/state step on /uav<i>/cmd.

Honours ROS_DOMAIN_ID from the environment; DDS stays on localhost."""
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import rclpy

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from cpf_core.ros.qos import CMD_PUB_QOS, CMD_SUB_DEPTH
from cpf_msgs.msg import ForceCommand, SystemState
from rosgraph_msgs.msg import Clock as ClockMsg

pytestmark = pytest.mark.system

HERE = os.path.dirname(os.path.abspath(__file__))
WS = os.path.abspath(os.path.join(HERE, '..', '..', '..'))
SIM_EXE = os.path.join(WS, 'install', 'cpf_sim', 'lib', 'cpf_sim', 'sim')
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
G = 9.81
N = 3
DEADLINE = 120.0      # [s wall] upper bound for one run on a loaded machine


def sim_command(*params):
    exe = [SIM_EXE] if os.access(SIM_EXE, os.X_OK) else [sys.executable, '-m', 'cpf_sim.sim_node']
    args = ['--ros-args', '-p', 'publish_markers:=false']
    for p in params:
        args += ['-p', p]
    return exe + args


class SimProcess:
    """The sim as a child process in its own session; always killed (process group) on exit."""

    def __init__(self, tmp_path, *params, name='sim'):
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.log_path = tmp_path / f'{name}.log'
        self.log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(sim_command(*params), stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True, env=dict(os.environ))

    def wait(self, timeout):
        return self.proc.wait(timeout=timeout)

    def output(self):
        self.log.flush()
        return self.log_path.read_text()

    def close(self):
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=5)
        self.log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def decode(msg):
    """A ROS message as nested plain Python values (fields, not bytes)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {k: decode(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == 'array':
        return [decode(x) for x in msg]
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    return msg


class Commander(Node):
    """Answers every new step of /cpf/state for each UAV with a formation-keeping force that
    cancels the measured cable force and tracks a slow circle (deterministic given the state).

    silent: {uav_id: step} stop answering for that UAV from that step on.
    leave: {uav_id: step} the same, and that UAV's publisher leaves (as an agent whose process died).
    late: {uav_id: (step, seconds)} that UAV answers that step ``seconds`` late (wall).
    bad: callable(step) -> list of (topic_id, ForceCommand) published before the good answers.
    pub_qos: the QoS of the command publishers."""

    def __init__(self, context, silent=None, bad=None, pub_qos=CMD_PUB_QOS, leave=None, late=None):
        super().__init__('scripted_commander', context=context)
        self.silent = dict(silent or {})
        self.leave = dict(leave or {})
        self.silent.update(self.leave)
        self.late = dict(late or {})
        self.delayed = []                  # one-shot timers of late answers
        self.bad = bad
        self.pubs = {i: self.create_publisher(ForceCommand, f'/uav{i}/cmd', pub_qos) for i in range(1, N + 1)}
        self.create_subscription(SystemState, '/cpf/state', self.on_state, QOS)
        self.clocks = []                   # /clock times [ns]
        self.create_subscription(ClockMsg, '/clock', lambda m: self.clocks.append(
            m.clock.sec * 1_000_000_000 + m.clock.nanosec), QOS)
        self.states = {}                   # step -> decoded state (first copy)
        self.repeats = []                  # decoded republications of a step already seen
        self.answered = -1
        self.p0 = None
        self.bad_sent = 0

    def on_state(self, msg):
        d = decode(msg)
        k = d['step']
        if k in self.states:
            self.repeats.append(d)
            return
        self.states[k] = d
        if k <= self.answered:
            return
        self.answered = k
        p = np.array([[u['pose']['position'][c] for c in 'xyz'] for u in d['uavs']])
        v = np.array([[u['velocity'][c] for c in 'xyz'] for u in d['uavs']])
        cf = np.array([[u['cable_force'][c] for c in 'xyz'] for u in d['uavs']])
        if self.p0 is None:
            self.p0 = p.copy()
        t = k * d['dt']
        off = np.array([0.5 * (math.cos(0.5 * t) - 1.0), 0.5 * math.sin(0.5 * t), 0.0])
        voff = np.array([-0.25 * math.sin(0.5 * t), 0.25 * math.cos(0.5 * t), 0.0])
        m = 4.0
        f = m * np.array([0.0, 0.0, -G]) - cf + m * (4.0 * (self.p0 + off - p) + 4.0 * (voff - v))
        if self.bad:
            for topic_id, bad in self.bad(k):
                self.pubs[topic_id].publish(bad)
                self.bad_sent += 1
        for i in range(1, N + 1):
            if i in self.leave and k == self.leave[i]:
                self.destroy_publisher(self.pubs.pop(i))
            if i in self.silent and k >= self.silent[i]:
                continue
            c = ForceCommand()
            c.header.stamp = msg.header.stamp
            c.header.frame_id = 'ned'
            c.uav_id = i
            c.step = k
            c.force.x, c.force.y, c.force.z = (float(x) for x in f[i - 1])
            c.yaw_rate = 0.1
            if self.late.get(i, (None,))[0] == k:
                self._publish_later(i, c, self.late[i][1])
                continue
            self.pubs[i].publish(c)

    def _publish_later(self, i, c, seconds):
        def fire():
            timer.cancel()
            self.pubs[i].publish(c)
        timer = self.create_timer(seconds, fire)
        self.delayed.append(timer)


@pytest.fixture(scope='module')
def ros():
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def run(ros, tmp_path, params, name, commander_kw=None, last_step=None, expect_rc=0):
    """Run the sim against a Commander until it exits; returns (commander, sim output)."""
    node = Commander(ros, **(commander_kw or {}))
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    try:
        with SimProcess(tmp_path, *params, name=name) as sim:
            t_end = time.monotonic() + DEADLINE
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
                if sim.proc.poll() is not None:
                    # exited: what it published is delivered within its linger time
                    t_end = min(t_end, time.monotonic() + 3.0)
                    if last_step is None or last_step in node.states:
                        break
            for _ in range(10):                     # drain what is still queued
                ex.spin_once(timeout_sec=0.02)
            rc = sim.proc.poll()
            out = sim.output()
            assert rc == expect_rc, f'sim exited with {rc}, expected {expect_rc}:\n{out[-3000:]}'
    finally:
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown()
    return node, out


STEPS = 200


@pytest.fixture(scope='module')
def reference_run(ros, tmp_path_factory):
    tmp = tmp_path_factory.mktemp('ref')
    return run(ros, tmp, [f'duration:={STEPS * 0.01}', 'lockstep_timeout:=30.0'], 'ref', last_step=STEPS)


def test_clock_every_step_by_default(reference_run):
    node, _ = reference_run
    ticks = sorted(set(node.clocks))
    assert ticks == [k * 10_000_000 for k in range(STEPS + 1)]


def test_clock_rate_decimates_clock(ros, tmp_path):
    steps = 95
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'lockstep_timeout:=30.0', 'clock_rate:=10.0'],
                    'clock10', last_step=steps)
    ticks = sorted(set(node.clocks))
    # every 10th step (100 ms of sim time), step 0, and the last step
    assert ticks == [k * 10_000_000 for k in list(range(0, steps, 10)) + [steps]]
    assert sorted(node.states) == list(range(steps + 1))       # the state still comes every step


def test_lockstep_is_deterministic(ros, tmp_path, reference_run):
    ref, out = reference_run
    again, _ = run(ros, tmp_path, [f'duration:={STEPS * 0.01}', 'lockstep_timeout:=30.0'], 'again',
                   last_step=STEPS)
    assert sorted(ref.states) == list(range(STEPS + 1))
    assert sorted(again.states) == list(range(STEPS + 1))
    for k in range(STEPS + 1):
        assert ref.states[k] == again.states[k], f'step {k} differs'
    for d in ref.repeats:                            # republished step 0 is the same state
        assert d == ref.states[d['step']]
    last = ref.states[STEPS]
    assert last['header']['stamp'] == {'sec': 2, 'nanosec': 0} and last['header']['frame_id'] == 'ned'
    assert last['mode'] == SystemState.MODE_LOCKSTEP and last['dt'] == 0.01
    assert last['rejected_commands'] == 0 and last['stale_commands'] == 0
    assert [u['id'] for u in last['uavs']] == [1, 2, 3]
    assert all(u['taut'] for u in last['uavs']) and last['max_constraint_residual'] < 1e-6
    # it flew: the commander moved the formation along its circle
    moved = last['load']['position']['y'] - ref.states[0]['load']['position']['y']
    assert moved > 0.3
    assert 'end of the run' in out


def test_a_gone_commander_goes_stale_and_sim_carries_on(ros, tmp_path):
    # UAV 2's publisher leaves at step 40 (as an agent whose process died): once DDS liveliness
    # says so (cpf_core.ros.qos.LIVELINESS_LEASE) and lockstep_timeout has passed, it is held.
    # lockstep_timeout: long enough that the answering UAVs are never late on a loaded machine
    # 210 silent steps: the sim waits one timeout for the episode, not one per step (else > DEADLINE)
    steps, stop = 250, 40
    # failsafe_timeout 0: the silent UAV is held for ever (its hook would release after 0.5 s)
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'lockstep_timeout:=1.0', 'failsafe_timeout:=0'],
                    'stale',
                    commander_kw=dict(leave={2: stop}), last_step=steps)
    assert sorted(node.states) == list(range(steps + 1))
    for k in range(1, steps + 1):
        flags = [u['command_stale'] for u in node.states[k]['uavs']]
        assert flags == [False, k > stop, False], k
        assert node.states[k]['stale_commands'] == max(0, k - stop)
    assert out.count('UAV 2: no command for step') == 1      # warned once per episode
    # the held command keeps UAV 2 flying: still taut, nothing blew up
    assert all(u['taut'] for u in node.states[steps]['uavs'])


def test_a_late_commander_that_is_alive_is_waited_for_and_changes_nothing(ros, tmp_path, reference_run):
    """In lockstep a slow agent slows the run, never changes it: UAV 2 answers step 30 three
    lockstep_timeouts late, and the sim waits (warning that names it) instead of holding its
    command: every state is the reference run's."""
    ref, _ = reference_run
    node, out = run(ros, tmp_path, [f'duration:={STEPS * 0.01}', 'lockstep_timeout:=1.0'], 'late',
                    commander_kw=dict(late={2: (30, 3.5)}), last_step=STEPS)
    assert 'step 30: no command yet from UAV(s) [2]' in out and 'waiting for them' in out
    assert 'holding its last command' not in out
    assert node.states[STEPS]['stale_commands'] == 0
    for k in range(STEPS + 1):
        assert node.states[k]['uavs'] == ref.states[k]['uavs'], k
        assert node.states[k]['load'] == ref.states[k]['load'], k


def test_realtime_mode_runs_with_latest_commands(ros, tmp_path):
    steps = 50
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'realtime:=true', 'lockstep_timeout:=1.0'],
                    'realtime', last_step=steps)
    # paced by the wall clock: a loaded test process may miss a state, so no "every step" check
    assert steps in node.states and len(node.states) > steps // 2
    assert all(d['mode'] == SystemState.MODE_REALTIME for d in node.states.values())
    last = node.states[steps]
    assert last['rejected_commands'] == 0 and all(u['taut'] for u in last['uavs'])
    # the commander's forces were applied (the formation moved along its circle)
    assert last['load']['position']['y'] - node.states[0]['load']['position']['y'] > 0.01


def _cmd(uav_id, step, force, yaw_rate=0.0):
    c = ForceCommand()
    c.uav_id = uav_id
    c.step = step
    c.force.x, c.force.y, c.force.z = force
    c.yaw_rate = yaw_rate
    return c


def test_bad_commands_rejected_counted_not_integrated(ros, tmp_path, reference_run):
    ref, _ = reference_run
    steps = 60

    def bad(k):
        if k % 10 != 3:
            return []
        return [(1, _cmd(1, k, (math.nan, 0.0, -40.0))),               # NaN
                (2, _cmd(2, k, (0.0, 0.0, -40.0), math.inf)),          # inf yaw rate
                (1, _cmd(9, k, (0.0, 0.0, -40.0))),                    # unknown uav_id
                (3, _cmd(2, k, (0.0, 0.0, -40.0))),                    # id of another topic
                (3, _cmd(3, k + 5, (0.0, 0.0, -40.0))),                # future step
                (2, _cmd(2, max(0, k - 1), (0.0, 0.0, -40.0))),         # late (older step)
                (1, serialize_message(_cmd(1, k, (0.0, 0.0, -40.0)))[:40])]   # truncated bytes
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'lockstep_timeout:=30.0'], 'bad',
                    commander_kw=dict(bad=bad), last_step=steps)
    assert node.bad_sent == 7 * 6
    last = node.states[steps]
    assert last['rejected_commands'] == node.bad_sent
    assert last['stale_commands'] == 0
    for k in range(steps + 1):       # never integrated: the same states as the clean run
        a, b = dict(node.states[k]), dict(ref.states[k])
        for d in (a, b):             # the counter differs, and the runs end at different steps
            d.pop('rejected_commands')
            d.pop('finished')
        assert a == b, f'step {k} differs'
    for reason in ('non-finite', 'unknown uav_id', 'uav_id mismatch', 'future step', 'late', 'malformed'):
        assert reason in out


def test_a_burst_of_bad_commands_almost_as_deep_as_the_sims_history_is_counted_in_full(ros, tmp_path):
    """A rogue's burst on one /uav<i>/cmd arrives faster than the sim checks it: every command of a
    burst up to the subscription's depth is counted (a depth of 10 had lost one of a burst of 9 once,
    in a realtime system test on a loaded machine), and the agent's own command after it stands."""
    steps, burst = 10, CMD_SUB_DEPTH - 10

    def bad(k):
        return [(1, _cmd(1, k, (math.nan, 0.0, -40.0)))] * burst if k == 3 else []
    node, _ = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'lockstep_timeout:=30.0'], 'burst',
                  commander_kw=dict(bad=bad), last_step=steps)
    assert node.bad_sent == burst
    assert node.states[steps]['rejected_commands'] == burst
    assert node.states[steps]['stale_commands'] == 0


BAD_SCENARIOS = {
    'stretched_initial_state': (
        'initial:\n  uav_positions: [[1.5, 0.0, -12.598], [-0.75, 1.299, -12.598], [-0.75, -1.299, -12.598]]\n'
        '  load_position: [0.0, 0.0, -9.99]\n', 'violation|stretched'),
    'unknown_key': ('uavs:\n  count: 3\n  colour: red\n', 'unknown key'),
    'negative_mass': ('uavs:\n  mass: -4.0\n', 'mass'),
    'wrong_array_size': ('uavs:\n  count: 3\nwires:\n  length: [3.0, 3.0]\n', 'wires.length'),
    'zero_wire_length': ('wires:\n  length: 0.0\n', 'wires.length'),
}


@pytest.mark.parametrize('case', sorted(BAD_SCENARIOS))
def test_invalid_scenario_exits_nonzero_with_reason(tmp_path, case):
    text, reason = BAD_SCENARIOS[case]
    f = tmp_path / f'{case}.yaml'
    f.write_text(text)
    with SimProcess(tmp_path, f'scenario:={f}') as sim:
        rc = sim.wait(timeout=60)
        out = sim.output()
    assert rc != 0
    assert 'invalid scenario' in out
    assert re.search(reason, out), out


def test_missing_scenario_file(tmp_path):
    with SimProcess(tmp_path, f'scenario:={tmp_path / "nope.yaml"}') as sim:
        rc = sim.wait(timeout=60)
        out = sim.output()
    assert rc != 0 and 'does not exist' in out


def test_parameters_validated_on_set(ros):
    from rclpy.parameter import Parameter

    from cpf_sim.sim_node import SimNode
    node = SimNode(context=ros, parameter_overrides=[Parameter('duration', value=3)])   # int accepted
    try:
        proto = node.proto
        assert proto.end_step == 300
        res = node.set_parameters([Parameter('realtime', value=True)])[0]
        assert not res.successful and 'read-only' in res.reason
        res = node.set_parameters([Parameter('lockstep_timeout', value=0.0)])[0]
        assert not res.successful and 'lockstep_timeout' in res.reason
        res = node.set_parameters([Parameter('marker_rate', value=500.0)])[0]
        assert not res.successful
        res = node.set_parameters([Parameter('marker_rate', value='fast')])[0]
        assert not res.successful and 'marker_rate must be a number' in res.reason
        res = node.set_parameters([Parameter('clock_rate', value=-1.0)])[0]
        assert not res.successful and 'clock_rate' in res.reason
        res = node.set_parameters([Parameter('clock_rate', value=10)])[0]         # int accepted
        assert res.successful and proto.clock_every == 10
        res = node.set_parameters([Parameter('clock_rate', value=1000.0)])[0]     # above 100 Hz: every step
        assert res.successful and proto.clock_every == 1
        res = node.set_parameters([Parameter('lockstep_timeout', value=0.25), Parameter('duration', value=0.0)])
        assert all(r.successful for r in res)
        assert proto.lockstep_timeout == 0.25 and proto.end_step == 0
        res = node.set_parameters([Parameter('duration', value=-1.0)])[0]       # back to the scenario's
        assert res.successful and proto.duration == node.scenario.duration
    finally:
        node.destroy_node()


def state_msg(node, stamp) -> SystemState:
    """The sim engine's current state as an rclpy message object, built field by field (the reference
    its CDR bytes are checked against)."""
    from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
    from std_msgs.msg import Header

    from cpf_msgs.msg import LoadState, UavState
    from cpf_sim.state import rotation_to_quaternion

    def v3(v):
        return Vector3(x=v[0], y=v[1], z=v[2])
    s, info, gate = node.state, node.info, node.gate
    q = rotation_to_quaternion(s.R).tolist()
    uavs = [UavState(
        id=i + 1,
        pose=Pose(position=Point(x=s.p[i][0], y=s.p[i][1], z=s.p[i][2]),
                  orientation=Quaternion(x=q[i][0], y=q[i][1], z=q[i][2], w=q[i][3])),
        velocity=v3(s.v[i].tolist()), angular_velocity=v3(s.w[i].tolist()),
        cable_force=v3(info.cable_force[i].tolist()), tension=float(info.tension[i]), taut=bool(info.taut[i]),
        constraint_residual=float(info.residual[i]), thrust=float(info.thrust[i]),
        commanded_force=v3(info.commanded_force[i].tolist()), command_stale=bool(node.proto.stale[i]),
        command_saturated=bool(node.saturated[i]), gamma_step=int(gate.gamma_step[i]),
        external_force=v3(node.outside.pushes[0][i].tolist()), wind=v3(node.outside.uav_wind[i].tolist()),
        drag_force=v3(node.outside.uav_drag[i].tolist()), fault=int(node.faults.fault[i]),
        released=bool(node.faults.released[i]), released_at=float(node.faults.released_at[i])) for i in range(node.n)]
    return SystemState(
        header=Header(stamp=stamp, frame_id='ned'), step=s.step, dt=node.params.dt,
        mode=SystemState.MODE_REALTIME if node.realtime else SystemState.MODE_LOCKSTEP, uavs=uavs,
        load=LoadState(position=Point(x=s.pl[0], y=s.pl[1], z=s.pl[2]), velocity=v3(s.vl.tolist()),
                       acceleration=v3(info.load_acceleration.tolist()),
                       external_force=v3(node.outside.pushes[1].tolist()),
                       wind=v3(node.outside.load_wind.tolist()), drag_force=v3(node.outside.load_drag.tolist())),
        slack_transitions=s.slack_transitions, rejected_commands=node.counted[0],
        saturated_commands=node.counted[1], stale_commands=node.proto.stale_commands,
        rejected_faults=node.faults.rejected, max_constraint_residual=info.max_residual, finished=node.finished)


def test_state_bytes_are_the_state_message(ros):
    """What the sim publishes (cpf_core.cdr bytes) deserialises to the message object it
    describes, field by field, also with saturated and slack wires after a few steps."""
    from cpf_sim.sim_node import SimNode, _time_msg
    node = SimNode(context=ros)
    try:
        rng = np.random.default_rng(5)
        for k in range(40):
            for i in range(1, node.n + 1):
                f = (60.0, 0.0, -300.0) if k > 30 and i == 2 else rng.normal(size=3) * 3 + (0.0, 0.0, -45.0)
                assert node.gate.offer(i, k, f, 0.1).accepted
            node._advance()
            eng = node.engine
            raw = eng.state_bytes()
            assert deserialize_message(raw, SystemState) == state_msg(eng, _time_msg(eng.stamp_ns)), f'step {k + 1}'
        assert node.gate.saturated > 0
    finally:
        node.destroy_node()


def test_min_subscribers_holds_step_zero_until_timeout(ros, tmp_path):
    """With more subscribers required than exist, step 0 is held until startup_timeout, then the
    run goes on (with a warning) and completes every step."""
    steps = 10
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'min_subscribers:=50',
                                    'startup_timeout:=8.0'], 'minsubs', last_step=steps)
    assert 'fewer than min_subscribers = 50; starting anyway' in out
    assert sorted(node.states) == list(range(steps + 1))


def test_min_subscribers_met_starts_at_once(ros, tmp_path):
    steps = 10
    node, out = run(ros, tmp_path, [f'duration:={steps * 0.01}', 'min_subscribers:=1',
                                    'startup_timeout:=60.0'], 'minsubs1', last_step=steps)
    assert 'starting anyway' not in out
    assert sorted(node.states) == list(range(steps + 1))

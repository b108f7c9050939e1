"""Node tests with real processes: 3 agent processes, driven by a scripted sim in this process.

The test publishes /cpf/mission and /cpf/comm_graph itself (transient_local, built from the
built-in paper scenario with cpf_core.ros.convert), publishes /cpf/state steps like the sim
does in lockstep, and collects /uav<i>/cmd and /uav<i>/status. The tests run in file order on
one set of agents (module fixture); the last one kills agent 3.
"""
import math
import os
import signal
import subprocess
import sys
import time

import pytest

import rclpy

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cpf_msgs.msg import AgentStatus, ForceCommand, PathParameter, SystemState, UavState
from cpf_core.formation import formation_paths
from cpf_core.graph import preset
from cpf_core.ros.convert import graph_to_msg, mission_from_msg, mission_to_msg
from cpf_core.ros.qos import GAMMA_PUB_QOS
from cpf_core.scenario import load_scenario

pytestmark = pytest.mark.system

IDS = [1, 2, 3]
DT = 0.01
GAMMA_TIMEOUT = 0.5          # [s wall] of the agents, only waited for when agent 3 is dead
DEADLINE = 30.0              # [s wall] for anything we wait for (discovery on a loaded machine)

RELIABLE10 = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED10 = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


def agent_command(uav_id):
    exe = os.path.join(os.path.dirname(__file__), '..', '..', '..', 'install', 'cpf_agent', 'lib',
                       'cpf_agent', 'agent')
    base = [exe] if os.access(exe, os.X_OK) else [sys.executable, '-m', 'cpf_agent.agent_node']
    return base + ['--ros-args', '-p', f'uav_id:={uav_id}', '-p', 'use_sim_time:=true',
                   '-p', f'gamma_timeout:={GAMMA_TIMEOUT}', '-p', 'status_period:=0.0']


def stop(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=5)
        except (subprocess.TimeoutExpired, ProcessLookupError):
            pass
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5)


class ScriptedSim:
    """Plays the sim's part of the lockstep protocol and the mission node's broadcasts."""

    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('scripted_sim', namespace='/cpf_test', context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.scn = load_scenario()
        self.mission = mission_to_msg(self.scn, revision=1)
        self.mission.comm_threshold = 0.0       # these tests drive the protocol with a gamma on every step
        self.fpaths = formation_paths(mission_from_msg(self.mission))
        self.pub_state = self.node.create_publisher(SystemState, '/cpf/state', RELIABLE10)
        self.pub_mission = self.node.create_publisher(type(self.mission), '/cpf/mission', LATCHED)
        self.pub_graph = self.node.create_publisher(type(graph_to_msg(preset('line', IDS))),
                                                    '/cpf/comm_graph', LATCHED)
        self.cmds = {i: [] for i in IDS}          # ForceCommand messages in arrival order
        self.status = {i: {} for i in IDS}        # step -> AgentStatus
        self.gammas = {i: [] for i in IDS}
        for i in IDS:
            self.node.create_subscription(ForceCommand, f'/uav{i}/cmd', lambda m, i=i: self.cmds[i].append(m),
                                          RELIABLE10)
            self.node.create_subscription(AgentStatus, f'/uav{i}/status',
                                          lambda m, i=i: self.status[i].__setitem__(m.step, m), RELIABLE10)
            self.node.create_subscription(PathParameter, f'/uav{i}/gamma',
                                          lambda m, i=i: self.gammas[i].append(m), LATCHED10)
        self.graph_rev = 0
        self.next_step = 0

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)

    def spin_until(self, pred, timeout=DEADLINE, what='condition'):
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}')
            self.ex.spin_once(timeout_sec=0.02)

    def publish_mission(self):
        self.pub_mission.publish(self.mission)

    def publish_graph(self, name):
        self.graph_rev += 1
        self.pub_graph.publish(graph_to_msg(preset(name, IDS), revision=self.graph_rev))

    def state(self, k, mode=SystemState.MODE_LOCKSTEP):
        m = SystemState()
        t = k * DT
        m.header.stamp.sec = int(t)
        m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
        m.header.frame_id = 'ned'
        m.step = k
        m.dt = DT
        m.mode = mode
        for i in IDS:
            u = UavState()
            u.id = i
            p = self.fpaths[i - 1].eval(0.0).p
            u.pose.position.x, u.pose.position.y, u.pose.position.z = (float(x) for x in p)
            u.pose.orientation.w = 1.0
            u.cable_force.z = 3.776
            u.tension = 3.776
            u.taut = True
            # as the sim does: the gamma tag of the UAV's newest command, and its command held
            # (stale) when it did not answer the previous step
            u.gamma_step = max((c.gamma_step for c in self.cmds[i]), default=0)
            u.command_stale = k > 0 and self.answered(i, k - 1) == 0 and bool(self.cmds[i])
            m.uavs.append(u)
        return m

    def answered(self, i, k):
        return sum(1 for c in self.cmds[i] if c.step == k)

    def step(self, expect=IDS, mode=SystemState.MODE_LOCKSTEP):
        """Publish the next state step and wait until every UAV in `expect` has answered it."""
        k = self.next_step
        self.pub_state.publish(self.state(k, mode))
        self.spin_until(lambda: all(self.answered(i, k) >= 1 for i in expect)
                        and all(k in self.status[i] for i in expect), what=f'answers to step {k}')
        self.next_step += 1
        return k

    def subscriber_nodes(self, topic):
        return {(e.node_namespace, e.node_name) for e in self.node.get_subscriptions_info_by_topic(topic)}


def start_agent(args, log_path):
    log = open(log_path, 'w')
    try:
        return subprocess.Popen(args, start_new_session=True, stdout=log, stderr=subprocess.STDOUT)
    finally:
        log.close()


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    logs = tmp_path_factory.mktemp('agents')
    sim = ScriptedSim()
    procs = {}
    try:
        for i in IDS:
            procs[i] = start_agent(agent_command(i), logs / f'agent{i}.log')
        yield sim, procs
    finally:
        for p in procs.values():
            stop(p)
        sim.close()


def test_agent_without_uav_id_exits_with_a_clear_error(tmp_path):
    args = agent_command(1)
    k = args.index('uav_id:=1')
    del args[k - 1:k + 1]
    p = start_agent(args, tmp_path / 'agent.log')
    try:
        assert p.wait(timeout=DEADLINE) == 2
    finally:
        stop(p)
    assert 'parameter uav_id is required and must be an integer >= 1' in (tmp_path / 'agent.log').read_text()


def test_waits_for_mission_then_answers_step0_once(rig):
    sim, procs = rig
    # the agents are up (their cmd publishers are discovered) but have no mission yet
    sim.spin_until(lambda: all(sim.pub_state.get_subscription_count() >= 3 for _ in [0]),
                   what='the agents to subscribe to /cpf/state')
    for _ in range(3):
        sim.pub_state.publish(sim.state(0))
        sim.spin_for(0.2)
    assert all(sim.cmds[i] == [] for i in IDS)
    assert all(p.poll() is None for p in procs.values())
    # ... and say so on /uav<i>/status
    sim.spin_until(lambda: all(0 in sim.status[i] for i in IDS), what='the waiting statuses')
    for i in IDS:
        s = sim.status[i][0]
        assert s.state == AgentStatus.STATE_WAITING_FOR_MISSION and s.uav_id == i
        assert math.isnan(s.path_error) and math.isnan(s.gamma)
    sim.publish_mission()
    sim.publish_graph('line')
    # like the sim at start-up: republish step 0 every 0.5 s until every UAV has answered
    end = time.monotonic() + DEADLINE
    while not all(sim.answered(i, 0) for i in IDS):
        assert time.monotonic() < end, 'no answer to step 0'
        sim.pub_state.publish(sim.state(0))
        sim.spin_for(0.5)
    for _ in range(2):                            # more start-up republishes of step 0
        sim.pub_state.publish(sim.state(0))
        sim.spin_for(0.2)
    sim.next_step = 1
    for i in IDS:
        assert sim.answered(i, 0) == 1
        # gamma tagged 0 is gamma0 of the mission
        g0 = [g for g in sim.gammas[i] if g.step == 0]
        assert g0 and g0[0].gamma == pytest.approx(sim.mission.formation[i - 1].gamma0)


def test_lockstep_answers_every_step_exactly_once(rig):
    sim, _ = rig
    first = sim.next_step
    for _ in range(30):
        k = sim.step()
        if k % 5 == 0:                            # a repeated and an older step: ignored
            sim.pub_state.publish(sim.state(k))
            sim.pub_state.publish(sim.state(k - 1))
    last = sim.next_step - 1
    sim.spin_for(0.3)
    for i in IDS:
        steps = [c.step for c in sim.cmds[i]]
        assert steps == list(range(0, last + 1)), f'UAV {i} answered {steps}'
        for c in sim.cmds[i]:
            assert c.uav_id == i
            assert all(math.isfinite(x) for x in (c.force.x, c.force.y, c.force.z, c.yaw_rate))
        for k in range(first, last + 1):
            s = sim.status[i][k]
            assert s.step == k and not any(s.neighbor_stale)
        # gamma k+1 is published after answering step k
        tagged = {g.step for g in sim.gammas[i]}
        assert set(range(1, last + 2)) <= tagged
    assert list(sim.status[1][last].neighbors) == [2]
    assert list(sim.status[2][last].neighbors) == [1, 3]
    assert list(sim.status[3][last].neighbors) == [2]
    # the agents' gammas got closer (coordination on the line graph). The scripted sim holds
    # the UAVs still, so h3 also pulls every gamma back towards its UAV.
    g_first = [sim.status[i][first].gamma for i in IDS]
    g_last = [sim.status[i][last].gamma for i in IDS]
    assert max(g_last) - min(g_last) < 0.5 * (max(g_first) - min(g_first))


def test_graph_swap_changes_the_gamma_subscriptions(rig):
    sim, _ = rig
    a1, a2 = ('/uav1', 'agent'), ('/uav2', 'agent')
    # line 1-2-3: agent 2 listens to /uav3/gamma, agent 1 does not
    sim.spin_until(lambda: a2 in sim.subscriber_nodes('/uav3/gamma'), what='agent 2 on /uav3/gamma')
    assert a1 not in sim.subscriber_nodes('/uav3/gamma')
    assert a1 in sim.subscriber_nodes('/uav2/gamma')

    sim.publish_graph('complete')
    sim.spin_for(0.3)
    k = sim.step()                                # the very next step uses the new neighbour
    s = sim.status[1][k]
    assert list(s.neighbors) == [2, 3] and not any(s.neighbor_stale)
    assert s.neighbor_gamma_age[1] == pytest.approx(0.0, abs=1e-6)
    sim.spin_until(lambda: a1 in sim.subscriber_nodes('/uav3/gamma'), what='agent 1 on /uav3/gamma')
    sim.step()

    sim.publish_graph('line')
    sim.spin_for(0.3)
    k = sim.step()
    assert list(sim.status[1][k].neighbors) == [2]
    sim.spin_until(lambda: a1 not in sim.subscriber_nodes('/uav3/gamma'),
                   what='agent 1 to leave /uav3/gamma')
    assert a2 in sim.subscriber_nodes('/uav3/gamma')
    for _ in range(3):
        sim.step()


def test_malformed_gamma_is_ignored_and_counted(rig):
    sim, _ = rig
    sim.publish_graph('complete')
    sim.spin_for(0.3)
    k = sim.step()
    before = sim.status[1][k].ignored_gammas
    rogue = sim.node.create_publisher(PathParameter, '/uav3/gamma', GAMMA_PUB_QOS)  # as the agents'
    try:
        sim.spin_until(lambda: rogue.get_subscription_count() >= 3, what='the rogue publisher to match')
        nan = PathParameter(uav_id=3, step=k + 1, gamma=float('nan'), gamma_dot=1.0)
        foreign = PathParameter(uav_id=7, step=k + 1, gamma=1.0, gamma_dot=1.0)
        inf = PathParameter(uav_id=3, step=k + 1, gamma=1.0, gamma_dot=float('inf'))
        for m in (nan, foreign, inf):
            rogue.publish(m)
        sim.spin_until(lambda: len(sim.gammas[3]) and any(g.uav_id == 7 for g in sim.gammas[3]),
                       what='the rogue gammas to go out')
        sim.spin_for(0.3)
        k = sim.step()
        s = sim.status[1][k]
        assert s.ignored_gammas - before == 3
        assert not any(s.neighbor_stale)
        assert all(math.isfinite(x) for x in (s.gamma, s.gamma_dot, s.v_tilde))
    finally:
        sim.node.destroy_publisher(rogue)


def test_mission_node_restart_keeps_the_agents_going(rig):
    """A restarted mission node republishes the same mission: the agents carry on, no reset."""
    sim, _ = rig
    sim.node.destroy_publisher(sim.pub_mission)
    sim.pub_mission = sim.node.create_publisher(type(sim.mission), '/cpf/mission', LATCHED)
    sim.spin_until(lambda: sim.pub_mission.get_subscription_count() >= 3, what='agents on the new /cpf/mission')
    sim.publish_mission()
    sim.spin_for(0.3)
    k = sim.step()
    for i in IDS:
        sent = [g for g in sim.gammas[i] if g.step == k]
        assert sent and sim.status[i][k].gamma == pytest.approx(sent[-1].gamma, abs=0.0)
        assert sim.status[i][k].state == AgentStatus.STATE_RUNNING


def test_dead_neighbour_is_flagged_stale_and_the_agents_go_on(rig):
    sim, procs = rig
    stop(procs[3])
    sim.spin_until(lambda: ('/uav3', 'agent') not in sim.subscriber_nodes('/uav2/gamma'),
                   what='agent 3 to leave the graph')
    stale_before = sim.status[1][sim.next_step - 1].stale_steps
    k = sim.step(expect=[1, 2])                   # agent 3 had published gamma for this step
    assert not any(sim.status[1][k].neighbor_stale)
    for _ in range(3):
        k = sim.step(expect=[1, 2])               # 3 is not waited for: its newest gamma is held
        for i in (1, 2):
            s = sim.status[i][k]
            assert dict(zip(s.neighbors, s.neighbor_stale))[3] is True
            assert [c.step for c in sim.cmds[i]].count(k) == 1
    assert sim.status[1][k].stale_steps - stale_before == 3
    ages = dict(zip(sim.status[1][k].neighbors, sim.status[1][k].neighbor_gamma_age))
    assert ages[3] == pytest.approx(3 * DT, abs=1e-6)
    assert ages[2] == pytest.approx(0.0, abs=1e-6)
    # realtime mode: no waiting, the newest gamma used; agent 3 is flagged stale because the sim
    # holds its command (UavState.command_stale), agent 2 is not
    k = sim.step(expect=[1, 2], mode=SystemState.MODE_REALTIME)
    s = sim.status[2][k]
    assert dict(zip(s.neighbors, s.neighbor_stale)) == {1: False, 3: True}

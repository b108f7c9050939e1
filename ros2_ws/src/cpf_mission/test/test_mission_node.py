"""The /cpf/mission node as a real process, driven with rclpy from the test."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

import rclpy

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cpf_core.scenario import RESCALED_GAMMA_SPREAD
from cpf_msgs.msg import CommGraph, Mission
from cpf_msgs.srv import SetCommGraph

pytestmark = pytest.mark.system

HERE = os.path.dirname(os.path.abspath(__file__))
WS = os.path.abspath(os.path.join(HERE, '..', '..', '..'))
REPO = os.path.dirname(WS)
INSTALLED = os.path.join(WS, 'install', 'cpf_mission', 'lib', 'cpf_mission')
SET_GRAPH_SH = os.path.join(REPO, 'scripts', 'set_graph.sh')
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 30.0


def _cmd(exe):
    path = os.path.join(INSTALLED, exe)
    if os.access(path, os.X_OK):
        return [path]
    module = {'mission': 'cpf_mission.mission_node', 'set_graph': 'cpf_mission.set_graph'}[exe]
    return [sys.executable, '-m', module]


class Proc:
    """A child process in its own session, always stopped (whole process group) on close()."""

    def __init__(self, args, log_path):
        self.log_path = log_path
        self._log = open(log_path, 'w')
        env = dict(os.environ)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        env['PYTHONUNBUFFERED'] = '1'
        self.p = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                  start_new_session=True)

    def log(self):
        self._log.flush()
        with open(self.log_path) as f:
            return f.read()

    def close(self):
        if self.p.poll() is None:
            for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                try:
                    os.killpg(self.p.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.p.wait(timeout=wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self._log.close()


@pytest.fixture(scope='module')
def ros():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('test_mission_client', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def spin_until(ex, pred, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        ex.spin_once(timeout_sec=0.05)
    return pred()


def start_mission(tmp_path, *params, name='mission'):
    args = _cmd('mission')
    if params:
        args += ['--ros-args'] + [x for p in params for x in ('-p', p)]
    return Proc(args, str(tmp_path / f'{name}.log'))


def call(ros, req, timeout=TIMEOUT):
    node, ex = ros
    cli = node.create_client(SetCommGraph, '/cpf/set_comm_graph')
    try:
        assert spin_until(ex, cli.service_is_ready, timeout), 'no /cpf/set_comm_graph service'
        fut = cli.call_async(req)
        assert spin_until(ex, fut.done, timeout), 'no answer from /cpf/set_comm_graph'
        return fut.result()
    finally:
        node.destroy_client(cli)


class Latest:
    """Transient-local subscriber that keeps every message it got."""

    def __init__(self, ros, msg_type, topic):
        self.node, self.ex = ros
        self.msgs = []
        self.sub = self.node.create_subscription(msg_type, topic, self.msgs.append, LATCHED)

    def wait(self, pred=lambda m: True, timeout=TIMEOUT):
        assert spin_until(self.ex, lambda: any(pred(m) for m in self.msgs), timeout), \
            f'no matching message on {self.sub.topic_name} (got {len(self.msgs)})'
        return [m for m in self.msgs if pred(m)][-1]

    def close(self):
        self.node.destroy_subscription(self.sub)


def wait_ready(ros, proc):
    node, ex = ros
    cli = node.create_client(SetCommGraph, '/cpf/set_comm_graph')
    try:
        ok = spin_until(ex, lambda: cli.service_is_ready() or proc.p.poll() is not None)
        assert ok and proc.p.poll() is None, f'mission node did not come up:\n{proc.log()}'
    finally:
        node.destroy_client(cli)


@pytest.fixture
def mission(ros, tmp_path):
    proc = start_mission(tmp_path)
    try:
        wait_ready(ros, proc)
        yield proc
    finally:
        proc.close()


@pytest.fixture(scope='class')
def shared_mission(ros, tmp_path_factory):
    """One node for a class of tests that do not change its state (torn down with the class,
    so that no two mission nodes ever run at once)."""
    proc = start_mission(tmp_path_factory.mktemp('shared'))
    try:
        wait_ready(ros, proc)
        yield proc
    finally:
        proc.close()


def edges_of(g):
    return sorted(zip(g.edges_from, g.edges_to))


# ------------------------------------------------------------------------------------- tests
def test_late_joiner_gets_mission_and_graph(ros, tmp_path):
    proc = start_mission(tmp_path, 'uav_count:=4')
    try:
        wait_ready(ros, proc)
        time.sleep(0.5)                      # the node published long before we subscribe
        m = Latest(ros, Mission, '/cpf/mission')
        g = Latest(ros, CommGraph, '/cpf/comm_graph')
        mm = m.wait(lambda x: len(x.formation) == 4)
        gg = g.wait(lambda x: len(x.ids) == 4)
        assert mm.name == 'paper_sec8' and mm.path_kind == Mission.PATH_CIRCLE and mm.revision == 1
        assert [s.uav_id for s in mm.formation] == [1, 2, 3, 4]
        s = RESCALED_GAMMA_SPREAD
        assert [round(sl.gamma0, 9) for sl in mm.formation] == [0.0, s, 0.0, s]
        assert gg.revision == 1 and gg.name == 'complete' and len(gg.edges_from) == 6
        assert gg.algebraic_connectivity == pytest.approx(4.0)
        m.close()
        g.close()
        # the agent's view: a MissionSpec whose formation paths work
        from cpf_core.formation import formation_paths
        from cpf_core.ros.convert import mission_from_msg
        fps = formation_paths(mission_from_msg(mm))
        assert len(fps) == 4 and fps[3].eval(1.5).p.shape == (3,)
    finally:
        proc.close()


@pytest.mark.parametrize('graph, edges', [
    ('line', [(1, 2), (2, 3)]),
    ('yaml', [(1, 3), (2, 3)]),
])
def test_initial_graph_parameter(ros, tmp_path, graph, edges):
    if graph == 'yaml':
        f = tmp_path / 'g.yaml'
        f.write_text('ids: [1, 2, 3]\nedges: [[1, 3], [3, 2]]\n')
        graph = str(f)
    proc = start_mission(tmp_path, f'graph:={graph}')
    try:
        wait_ready(ros, proc)
        g = Latest(ros, CommGraph, '/cpf/comm_graph')
        got = g.wait()
        assert edges_of(got) == edges and got.revision == 1
        g.close()
    finally:
        proc.close()


def test_rejection_keeps_graph_and_acceptance_swaps_it(ros, mission):
    g = Latest(ros, CommGraph, '/cpf/comm_graph')
    first = g.wait(lambda x: x.revision == 1)
    assert first.name == 'complete' and edges_of(first) == [(1, 2), (1, 3), (2, 3)]

    bad = SetCommGraph.Request(edges_from=[1], edges_to=[2])
    resp = call(ros, bad)
    assert not resp.accepted
    assert 'not connected' in resp.reason and '{3}' in resp.reason
    assert resp.graph.revision == 1 and edges_of(resp.graph) == edges_of(first)
    # nothing was republished, and a late joiner still gets the same graph
    late = Latest(ros, CommGraph, '/cpf/comm_graph')
    again = late.wait()
    assert again.revision == 1 and edges_of(again) == edges_of(first)
    late.close()
    spin_until(ros[1], lambda: False, timeout=0.3)
    assert all(m.revision == 1 for m in g.msgs)

    resp = call(ros, SetCommGraph.Request(preset='line'))
    assert resp.accepted and resp.reason == 'accepted'
    assert resp.graph.revision == 2 and resp.graph.name == 'line'
    assert edges_of(resp.graph) == [(1, 2), (2, 3)]
    assert resp.graph.algebraic_connectivity == pytest.approx(1.0)
    new = g.wait(lambda x: x.revision == 2)
    assert edges_of(new) == [(1, 2), (2, 3)]
    late = Latest(ros, CommGraph, '/cpf/comm_graph')
    assert late.wait().revision == 2
    late.close()
    g.close()

    yaml_req = SetCommGraph.Request(yaml='ids: [1, 2, 3]\nedges: [[1, 3], [3, 2]]\n')
    resp = call(ros, yaml_req)
    assert resp.accepted and resp.graph.revision == 3 and edges_of(resp.graph) == [(1, 3), (2, 3)]
    log = mission.log()
    assert "'complete' [1-2, 1-3, 2-3] lambda_2 = 3.0000 -> 'line' [1-2, 2-3] lambda_2 = 1.0000" in log
    assert 'rejected graph swap: graph is not connected' in log


class TestOneNode:
    @pytest.mark.parametrize('req, match', [
        (dict(edges_from=[1, 2], edges_to=[2, 7]), r'edge \(2, 7\) names unknown UAV id 7'),
        (dict(edges_from=[1, 2, 3], edges_to=[2, 3, 3]), r'edge \(3, 3\) is a self-loop'),
        (dict(edges_from=[1, 2, 2], edges_to=[2, 3, 1]), r'duplicate edge \(2, 1\)'),
        (dict(yaml='edges: [[1, 2], [2, 3]'), 'malformed graph YAML'),
        (dict(yaml='ids: [1, 2, 3]\nedges: []\n'), 'graph is empty'),
        (dict(), 'empty request'),
        (dict(preset='line', yaml='edges: [[1, 2], [2, 3]]'), 'give only one of preset, yaml, edges'),
        (dict(preset='tree'), "unknown graph preset 'tree'"),
        (dict(edges_from=[1, 2], edges_to=[2]), 'differ in length'),
        (dict(yaml='/etc/graph.yaml'), 'looks like a file name'),
    ])
    def test_service_rejections(self, ros, shared_mission, req, match):
        resp = call(ros, SetCommGraph.Request(**req))
        assert not resp.accepted
        assert re.search(match, resp.reason), resp.reason
        assert resp.graph.revision == 1 and resp.graph.name == 'complete'

    def test_parameters_are_read_only(self, ros, shared_mission):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        node, ex = ros
        cli = node.create_client(SetParameters, '/cpf/mission/set_parameters')
        try:
            assert spin_until(ex, cli.service_is_ready)
            req = SetParameters.Request(parameters=[Parameter(
                name='uav_count', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=5))])
            fut = cli.call_async(req)
            assert spin_until(ex, fut.done)
            res = fut.result().results[0]
            assert not res.successful and 'read-only' in res.reason
        finally:
            node.destroy_client(cli)


@pytest.mark.parametrize('content, params, match', [
    ('name: bad\nuavs: {mass: -4.0}\n', [], r'uavs\.mass: must be > 0'),
    ('name: bad\nsurprise: 1\n', [], 'surprise: unknown key'),
    (None, ['uav_count:=99'], 'uav_count'),
])
def test_invalid_scenario_exits_nonzero(tmp_path, content, params, match):
    ps = list(params)
    if content is not None:
        f = tmp_path / 'bad.yaml'
        f.write_text(content)
        ps.append(f'scenario:={f}')
    proc = start_mission(tmp_path, *ps)
    try:
        try:
            rc = proc.p.wait(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            pytest.fail('the mission node did not exit on an invalid scenario')
        assert rc != 0
        assert re.search(match, proc.log()), proc.log()
    finally:
        proc.close()


def _set_graph(*args, timeout=TIMEOUT):
    if os.path.isfile(SET_GRAPH_SH):
        cmd = ['bash', SET_GRAPH_SH, *args]
    else:
        cmd = _cmd('set_graph') + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 30,
                          start_new_session=True)


def test_set_graph_script_exit_codes(mission, tmp_path):
    r = _set_graph('star', '--timeout', '20')
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith("accepted: 'star' revision 2") and 'lambda_2 = 1.0000' in r.stdout
    bad = tmp_path / 'bad.yaml'
    bad.write_text('ids: [1, 2, 3]\nedges: [[1, 2], [1, 2], [2, 3]]\n')
    r = _set_graph(str(bad), '--timeout', '20')
    assert r.returncode == 1, r.stdout + r.stderr
    assert 'rejected: duplicate edge (1, 2)' in r.stdout and "graph in force: 'star' revision 2" in r.stdout
    good = tmp_path / 'good.yaml'
    good.write_text('ids: [1, 2, 3]\nedges: [[1, 2], [2, 3], [3, 1]]\n')
    r = _set_graph(str(good), '--timeout', '20')
    assert r.returncode == 0 and "revision 3" in r.stdout, r.stdout + r.stderr
    r = _set_graph(str(tmp_path / 'missing.yaml'))
    assert r.returncode == 1 and 'cannot read graph file' in r.stderr
    r = _set_graph('ring', '--service', '/cpf/no_such_service', '--timeout', '1')
    assert r.returncode == 2 and 'no service' in r.stderr


def test_set_graph_script_help():
    if not os.path.isfile(SET_GRAPH_SH):
        pytest.skip('scripts/set_graph.sh not found')
    r = subprocess.run(['bash', SET_GRAPH_SH, '--help'], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and 'complete|line|ring|star|FILE.yaml' in r.stdout
    assert 'ros2 service call /cpf/set_comm_graph' in r.stdout

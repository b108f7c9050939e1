"""scripts/echo.sh and scripts/topics.sh against a running system (no `ros2` command needed):
YAML of /cpf/state and of one field, the rate, a transient_local topic seen late, clear errors,
the topic list with types, and which agent listens to which /uav<j>/gamma before and after a
graph swap. Uses the ROS_DOMAIN_ID of the test environment (scripts/test.sh sets one per run)."""
import math
import os
import re
import subprocess
import time

import pytest
import yaml

from cpf_testutil import ROOT
from launchutil import Launch

pytestmark = pytest.mark.system


def script(name, *args, timeout=90):
    """Run scripts/<name> and return the CompletedProcess (the deadline is the subprocess's)."""
    return subprocess.run(['bash', os.path.join(ROOT, 'scripts', name), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL,
                          env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get(
                              'ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')))


def retry(fn, timeout, step=0.5):
    """Deadline loop over a check that runs a script: the first truthy result, else the last one."""
    deadline = time.monotonic() + timeout
    while True:
        val = fn()
        if val or time.monotonic() > deadline:
            return val
        time.sleep(step)


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    run = Launch(tmp_path_factory.mktemp('inspect'), ['--duration', '0'])
    try:
        run.wait_running()
        yield run
    finally:
        run.close()


def test_help_and_bad_arguments():
    for name, prog in (('echo.sh', 'echo'), ('topics.sh', 'topics')):
        r = script(name, '--help', timeout=60)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith(f'usage: {prog} ') and 'ros2 topic' in r.stdout, r.stdout[:300]
    r = script('echo.sh', timeout=60)
    assert r.returncode == 2 and 'topic' in r.stderr
    r = script('echo.sh', 'cpf/state', timeout=60)
    assert r.returncode == 2 and "absolute name starting with '/'" in r.stderr
    r = script('echo.sh', '/cpf/state', '--field', '.', timeout=60)
    assert r.returncode == 2 and 'invalid field' in r.stderr
    r = script('topics.sh', '--wait', '-1', timeout=60)
    assert r.returncode == 2 and '--wait must be >= 0' in r.stderr


def test_echo_state_once_is_one_yaml_document(system):
    r = script('echo.sh', '/cpf/state', '--once', '--timeout', '60')
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines.count('---') == 1 and lines[-1] == '---', r.stdout[-500:]
    assert lines[0] == 'header:' and any(re.fullmatch(r'step: \d+', ln) for ln in lines)
    assert 'uavs:' in lines and [ln for ln in lines if ln.startswith('- id: ')] == ['- id: 1', '- id: 2', '- id: 3']
    doc = yaml.safe_load(r.stdout.rsplit('---', 1)[0])
    assert [u['id'] for u in doc['uavs']] == [1, 2, 3]
    assert doc['header']['frame_id'] == 'ned' and isinstance(doc['load']['position']['z'], float)
    assert doc['step'] > 0 and doc['finished'] is False


def test_echo_one_field_prints_one_float(system):
    r = script('echo.sh', '/uav2/status', '--field', 'path_error', '--once', '--timeout', '60')
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and lines[1] == '---', r.stdout
    assert math.isfinite(float(lines[0]))


def test_echo_a_nested_field_as_yaml(system):
    r = script('echo.sh', '/cpf/state', '--field', 'load.position', '--once', '--timeout', '60')
    assert r.returncode == 0, r.stderr
    assert [ln.split(':')[0] for ln in r.stdout.splitlines()] == ['x', 'y', 'z', '---'], r.stdout


def test_hz_reports_a_rate(system):
    r = script('echo.sh', '/cpf/state', '--hz', '--once', '--timeout', '60')
    assert r.returncode == 0, r.stderr
    m = re.search(r'^average rate: ([0-9.]+)\n\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: (\d+)$',
                  r.stdout, re.M)
    assert m, r.stdout
    assert float(m.group(1)) > 0 and int(m.group(2)) >= 1


def test_transient_local_mission_seen_by_a_late_echo(system):
    # the mission node published its Mission once, long before this echo starts
    r = script('echo.sh', '/cpf/mission', '--once', '--timeout', '30')
    assert r.returncode == 0, r.stderr
    assert 'transient_local' in r.stderr
    doc = yaml.safe_load(r.stdout.rsplit('---', 1)[0])
    assert doc['revision'] >= 1 and len(doc['formation']) == 3 and doc['profile']
    r = script('echo.sh', '/cpf/comm_graph', '--field', 'ids', '--once', '--timeout', '30')
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == '---'


def test_clear_errors(system):
    r = script('echo.sh', '/cpf/no_such_topic', '--timeout', '3', timeout=60)
    assert r.returncode == 1
    assert 'unknown topic /cpf/no_such_topic' in r.stderr and r.stdout == ''
    r = script('echo.sh', '/cpf/state', 'no_such_pkg/msg/Nothing', '--timeout', '20', timeout=60)
    assert r.returncode == 1 and 'cannot import no_such_pkg/msg/Nothing' in r.stderr
    r = script('echo.sh', '/cpf/state', '--field', 'nope', '--timeout', '20', timeout=60)
    assert r.returncode == 1 and "invalid field 'nope'" in r.stderr
    r = script('topics.sh', '/cpf/no_such_topic', '--wait', '1', timeout=60)
    assert r.returncode == 1 and "Unknown topic '/cpf/no_such_topic'" in r.stderr


def test_topics_with_types(system):
    wanted = ['/cpf/state [cpf_msgs/msg/SystemState]', '/clock [rosgraph_msgs/msg/Clock]',
              '/cpf/mission [cpf_msgs/msg/Mission]', '/uav1/cmd [cpf_msgs/msg/ForceCommand]',
              '/uav3/gamma [cpf_msgs/msg/PathParameter]']
    seen = {}

    def listing():
        r = script('topics.sh', '-t')
        assert r.returncode == 0, r.stderr
        seen['out'] = r.stdout
        return all(w in r.stdout.splitlines() for w in wanted)
    assert retry(listing, 60), seen['out']

    def info():                     # a fresh process discovers the endpoints one by one
        r = script('topics.sh', '/cpf/state')
        assert r.returncode == 0, r.stderr
        seen['info'] = r.stdout
        return r.stdout.startswith('Type: cpf_msgs/msg/SystemState\nPublisher count: 1\nSubscription count: ')
    assert retry(info, 60), seen['info']


def endpoints_of(topic):
    """{'publishers': [...], 'subscribers': [...]} node names, from topics.sh -v TOPIC."""
    r = script('topics.sh', '-v', topic)
    assert r.returncode == 0, r.stderr
    out, section = {'publishers': [], 'subscribers': []}, None
    lines = r.stdout.splitlines()
    assert lines[0].startswith(f'{topic} [cpf_msgs/msg/PathParameter]'), r.stdout
    for line in lines[1:]:
        m = re.match(r'^  (publishers|subscribers) \(\d+\):$', line)
        if m:
            section = m.group(1)
        elif line.startswith('    '):
            name, qos = line.split(None, 1)
            out[section].append(name)
            assert qos.startswith('RELIABLE TRANSIENT_LOCAL') or section == 'subscribers', line
    return out


def test_topics_show_which_agent_listens_to_which_gamma_across_a_graph_swap(system):
    # Each topics.sh is a fresh process that discovers the endpoints one by one: every check is a
    # deadline loop on the whole expected picture.
    def shows(topic, publisher, listening, not_listening=()):
        e = endpoints_of(topic)
        return (e['publishers'] == [publisher] and set(listening) <= set(e['subscribers'])
                and not set(not_listening) & set(e['subscribers']))

    # the complete graph: agents 1 and 3 listen to /uav2/gamma, 1 and 2 to /uav3/gamma
    assert retry(lambda: shows('/uav2/gamma', '/uav2/agent', {'/uav1/agent', '/uav3/agent'}), 60), \
        endpoints_of('/uav2/gamma')
    assert retry(lambda: shows('/uav3/gamma', '/uav3/agent', {'/uav1/agent', '/uav2/agent'}), 60), \
        endpoints_of('/uav3/gamma')

    r = script('set_graph.sh', 'line', timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    # line 1-2-3: UAV 1 is no longer a neighbour of 3, so agent 1 unsubscribes /uav3/gamma
    assert retry(lambda: shows('/uav3/gamma', '/uav3/agent', {'/uav2/agent'}, {'/uav1/agent'}), 60), \
        endpoints_of('/uav3/gamma')
    assert retry(lambda: shows('/uav2/gamma', '/uav2/agent', {'/uav1/agent', '/uav3/agent'}), 60), \
        endpoints_of('/uav2/gamma')

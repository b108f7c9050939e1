"""launch.sh as a user runs it: Ctrl-C stops everything, a dying node stops everything with its
name and a non-zero exit, and no process is left behind either way."""
import os
import signal
import subprocess
import time
import uuid

import pytest

from cpf_testutil import ROOT, wait_until
from launchutil import procs_with as _procs_with

pytestmark = pytest.mark.system


@pytest.fixture
def launch(tmp_path):
    marker = uuid.uuid4().hex
    out = open(tmp_path / 'launch.log', 'w')
    env = dict(os.environ, CPF_TEST_MARKER=marker)
    p = subprocess.Popen(['bash', 'scripts/launch.sh', '--duration', '0', '--log-dir', str(tmp_path / 'logs')],
                         cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    p.marker, p.out_path = marker, out.name
    try:
        yield p
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
        for pid, _ in _procs_with(marker):   # whatever a failed test left
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        out.close()


def _running(p):
    """Wait until the mission is flying: the sim logs that every UAV answered."""
    log = os.path.join(os.path.dirname(p.out_path), 'logs', 'sim.log')
    ok = wait_until(lambda: os.path.exists(log) and 'running' in open(log).read(), 120)
    assert ok, open(p.out_path).read()[-2000:]


def test_ctrl_c_stops_everything(launch):
    _running(launch)
    names = ' '.join(cmd for _, cmd in _procs_with(launch.marker))
    for exe in ('cpf_sim/sim', 'cpf_mission/mission', 'uav_id:=1', 'uav_id:=2', 'uav_id:=3'):
        assert exe in names, exe
    launch.send_signal(signal.SIGINT)
    assert launch.wait(60) == 130
    assert wait_until(lambda: not _procs_with(launch.marker), 10), _procs_with(launch.marker)
    assert 'CPF run summary' in open(launch.out_path).read()


def test_a_dying_node_stops_everything_with_its_name(launch):
    _running(launch)
    agent2 = [pid for pid, cmd in _procs_with(launch.marker) if 'uav_id:=2' in cmd and 'agent' in cmd]
    assert agent2
    for pid in agent2:
        os.kill(pid, signal.SIGKILL)
    assert launch.wait(60) == 1
    text = open(launch.out_path).read()
    assert "node 'uav2/agent' died unexpectedly" in text
    assert wait_until(lambda: not _procs_with(launch.marker), 10), _procs_with(launch.marker)


def test_compose_agents_runs_the_same_mission_in_one_agent_process(tmp_path):
    """--compose-agents: one `composed_agents` process hosts /uav1..3/agent; the mission runs as usual."""
    marker = uuid.uuid4().hex
    env = dict(os.environ, CPF_TEST_MARKER=marker)
    logs = tmp_path / 'logs'
    p = subprocess.Popen(['bash', 'scripts/launch.sh', '--compose-agents', '--duration', '7', '--quiet',
                          '--log-dir', str(logs)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         stdin=subprocess.DEVNULL, env=env, text=True)
    seen = set()
    try:
        deadline = time.monotonic() + 240
        while p.poll() is None and time.monotonic() < deadline:
            seen |= {cmd.split(' --ros-args')[0] for _, cmd in _procs_with(marker) if 'cpf_agent' in cmd}
            time.sleep(0.5)
        out = p.communicate(timeout=60)[0]
    finally:
        if p.poll() is None:
            p.kill()
        for pid, _ in _procs_with(marker):
            os.kill(pid, signal.SIGKILL)
    assert p.returncode == 0, out[-3000:]
    assert len(seen) == 1 and 'cpf_agent/composed_agents --ids 1,2,3' in seen.pop()
    assert '3 agents in one process: UAVs [1, 2, 3]' in (logs / 'agents.log').read_text()
    assert not (logs / 'agent1.log').exists()
    sim_log = (logs / 'sim.log').read_text()
    # the composed agents share one /cpf/state subscription: the sim's min_subscribers counts one
    # for them (it waited its whole startup_timeout for 3 when it counted one per agent)
    assert 'min_subscribers' not in sim_log and 'every UAV has answered' in sim_log, sim_log[-2000:]
    summary = (logs / 'summary.txt').read_text()
    worst = float(summary.split('worst after 5 s')[1].split()[0])
    assert worst < 1e-3, summary
    assert 'rejected/saturated/stale  0 / 12 / 0' in summary

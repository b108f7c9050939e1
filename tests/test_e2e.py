"""The paper's scenario through the real multi-process system (scripts/launch.sh: sim, mission,
3 agents, recorder, monitor), lockstep, short runs: the launch, the record, the monitor's end of
mission and the exit code; a bag every topic of which decodes without ROS; a graph swapped by the
service during a run. The paper's bounds over the whole mission are checked on the in-process loop
(tests/test_targets.py), which gives a lockstep bag's data field by field
(tests/test_loop_data_equals_bag.py).
"""
import os
import signal
import subprocess
import sys

import pytest

from cpf_tools import bagmetrics
from cpf_tools import targets

pytestmark = [pytest.mark.system, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DURATION = 6.0   # [s sim] a short run: the start, the transient of coordination, past the 5 s mark
RUN_TIMEOUT = 900.0  # [s wall] far above a normal run; a deadline, not a timing assertion


def _launch(tmp, name, extra=(), during=None, duration=DURATION):
    """Run launch.sh to the end of the mission; `during(proc)` runs while it goes. Returns the bag."""
    bag = os.path.join(tmp, f'{name}_bag')
    logdir = os.path.join(tmp, f'{name}_logs')
    args = ['bash', 'scripts/launch.sh', '--record', bag, '--log-dir', logdir,
            '--duration', str(duration), *extra]
    out = open(os.path.join(tmp, f'{name}_launch.log'), 'w')
    p = subprocess.Popen(args, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                         stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        if during is not None:
            during(p)
        p.wait(RUN_TIMEOUT)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
        out.close()
    log = open(out.name).read()
    assert p.returncode == 0, f'launch.sh exited {p.returncode}:\n{log[-3000:]}'
    assert 'mission complete' in log
    return bag, log


@pytest.fixture(scope='module')
def paper_run(tmp_path_factory):
    bag, log = _launch(str(tmp_path_factory.mktemp('e2e')), 'run_a')
    return bag, bagmetrics.load_bag(bag), log


def test_a_short_paper_run_completes_and_is_recorded(paper_run):
    _, data, log = paper_run
    assert data['t'][-1] == pytest.approx(DURATION, abs=0.011)
    assert data['step'].tolist() == list(range(int(DURATION * 100) + 1))
    assert len(data['ids']) == 3 and bool(data['finished'][-1])
    assert 'mission complete' in log


def test_bag_decodes_without_msg_files(paper_run):
    """Every recorded topic decodes in a process that has neither ROS nor cpf_msgs."""
    bag = paper_run[0]
    code = (
        'import sys\n'
        'from pathlib import Path\n'
        'from rosbags.highlevel import AnyReader\n'
        'n = {}\n'
        'with AnyReader([Path(sys.argv[1])]) as r:\n'
        '    for c, t, raw in r.messages():\n'
        '        r.deserialize(raw, c.msgtype)\n'
        '        n[c.topic] = n.get(c.topic, 0) + 1\n'
        'print(sorted(n.items()))\n'
        'import importlib.util\n'
        'assert importlib.util.find_spec("cpf_msgs") is None\n'
    )
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH', 'CMAKE_PREFIX_PATH')}
    # without the workspace overlay, cpf_msgs cannot be imported: the types come from the bag
    r = subprocess.run([sys.executable, '-c', code, bag], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    topics = dict(eval(r.stdout.strip()))  # noqa: S307 - our own printout
    for t in ['/clock', '/cpf/state', '/cpf/mission', '/cpf/comm_graph'] + \
             [f'/uav{i}/{k}' for i in (1, 2, 3) for k in ('cmd', 'gamma', 'status')]:
        assert topics.get(t, 0) > 0, t
    assert topics['/cpf/state'] >= int(DURATION * 100)
    for i in (1, 2, 3):     # nothing of the agents is lost either (the recorder matches them first)
        assert topics[f'/uav{i}/cmd'] >= int(DURATION * 100), i
        assert topics[f'/uav{i}/gamma'] >= int(DURATION * 2), i     # event-triggered: at least every heartbeat (0.5 s)
        assert int(DURATION * 10) <= topics[f'/uav{i}/status'] <= int(DURATION * 10) + 5, i   # every 0.1 s


def _swap_at(t_swap, preset):
    def during(proc):
        r = subprocess.run(['bash', 'scripts/set_graph.sh', preset, '--at-time', str(t_swap),
                            '--timeout', '300'],
                           cwd=ROOT, capture_output=True, text=True, timeout=RUN_TIMEOUT)
        during.result = r
    return during


T_SWAP = 4.0           # [s sim] the graph is swapped to a line ...
SWAP_DURATION = 10.0   # [s sim] ... and the team stays coordinated after t_settle = 5 s, to the end


def test_graph_swap_during_run(tmp_path):
    during = _swap_at(T_SWAP, 'line')
    bag, log = _launch(str(tmp_path), 'swap', during=during, duration=SWAP_DURATION)
    r = during.result
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'accepted' in r.stdout
    data = bagmetrics.load_bag(bag)
    graphs = data['graphs']
    assert [g['name'] for g in graphs][:1] == ['complete']
    assert len(graphs) >= 2, graphs
    line = graphs[-1]
    assert sorted(map(sorted, line['edges'])) == [[1, 2], [2, 3]]
    # t_recv is the newest sim time the recorder had seen when the swap arrived: it may trail a step
    assert T_SWAP - 0.1 <= line['t_recv'] < T_SWAP + 2.0
    m = bagmetrics.compute_metrics(data)
    assert targets.check(m, targets.COORDINATED) == []

"""The paper's scenario through the real multi-process system (scripts/launch.sh: sim, mission,
3 agents, recorder, monitor), lockstep, short runs: a graph swapped by the service during a run,
the launch to the monitor's end of mission and the exit code. The short paper run, recorded, and
its bag decoded without ROS: tests/test_loop_data_equals_bag.py. The paper's bounds over the whole mission are checked on the in-process loop
(tests/test_targets_*.py), which gives a lockstep bag's data field by field
(tests/test_loop_data_equals_bag.py).
"""
import os
import signal
import subprocess

import pytest

from cpf_tools import bagmetrics
from cpf_tools import targets

pytestmark = [pytest.mark.system, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

RUN_TIMEOUT = 900.0  # [s wall] far above a normal run; a deadline, not a timing assertion


def _launch(tmp, name, duration, extra=(), during=None):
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
    bag, log = _launch(str(tmp_path), 'swap', SWAP_DURATION, during=during)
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

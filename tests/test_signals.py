"""launch.sh under signals, and a killed launch (issue: reliability). An agent that dies and is
restarted by hand, with --keep-going: tests/test_rejoin.py.

Every test starts its own launch.sh (tests/launchutil.Launch) and stops and kills whatever is
left of it, even when it fails."""
import os
import signal

import pytest

from cpf_testutil import alive, wait_until
from launchutil import Launch

pytestmark = pytest.mark.system


@pytest.fixture
def runs(tmp_path):
    made = []

    def start(args, shell=False):
        r = Launch(tmp_path / f'run{len(made)}', args, shell=shell)
        made.append(r)
        return r
    try:
        yield start
    finally:
        for r in made:
            r.close()



@pytest.mark.parametrize('sig, code', [(signal.SIGTERM, 143), (signal.SIGINT, 130), (signal.SIGHUP, 129)])
def test_each_signal_stops_every_node_and_prints_the_summary(runs, tmp_path, sig, code):
    run = runs(['--duration', '0'])
    run.wait_running()
    names = ' '.join(cmd for _, cmd in run.alive())
    for exe in ('cpf_sim/sim', 'cpf_mission/mission', 'uav_id:=1', 'uav_id:=2', 'uav_id:=3', 'monitor'):
        assert exe in names, exe
    os.kill(run.pid, sig)
    assert run.wait(60) == code
    assert wait_until(lambda: not run.alive(), 10), run.alive()
    out = run.output()
    assert f'launch.sh: {signal.Signals(sig).name}, stopping all nodes' in out
    assert 'CPF run summary' in out


def test_sigkill_of_launch_leaves_no_node_alive(runs, tmp_path):
    run = runs(['--duration', '0'])
    run.wait_running()
    children = [pid for pid, _ in run.alive() if pid != run.pid]
    assert len(children) >= 6, run.alive()              # sim, mission, 3 agents, monitor
    os.kill(run.pid, signal.SIGKILL)
    survivors = lambda: [pid for pid in children if alive(pid)]  # noqa: E731
    # each node's guardian SIGKILLs it PARENT_GRACE s after launch.sh died, and polls launch.sh every
    # 0.5 s: a node slow to tear down (a loaded machine) may take that long, and no longer
    from cpf_core.ros.spin import PARENT_GRACE
    assert wait_until(lambda: not survivors(), PARENT_GRACE + 2.0), \
        [c for p, c in run.alive() if p in survivors()]


def test_a_backgrounded_launch_stops_on_sigterm(runs, tmp_path):
    """`scripts/launch.sh &` from a script: SIGINT is ignored there, SIGTERM stops it cleanly."""
    run = runs(['--duration', '0'], shell=True)
    run.wait_running()
    with open(f'/proc/{run.pid}/status') as f:
        ignored = int(next(line for line in f if line.startswith('SigIgn:')).split()[1], 16)
    assert ignored & (1 << (signal.SIGINT - 1)), 'bash should start a background job with SIGINT ignored'
    os.kill(run.pid, signal.SIGTERM)
    assert run.shell.wait(60) == 143
    assert wait_until(lambda: not run.alive(), 10), run.alive()
    assert 'CPF run summary' in run.output()

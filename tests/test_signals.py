"""launch.sh under signals, a killed launch, and an agent that dies and reboots (issue: reliability).

Every test starts its own launch.sh (tests/launchutil.Launch) and stops and kills whatever is
left of it, even when it fails."""
import os
import signal
import subprocess

import numpy as np
import pytest

from cpf_testutil import wait_until
from launchutil import Launch, Listener, agent_command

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


@pytest.fixture
def listener():
    lis = Listener()
    try:
        yield lis
    finally:
        lis.close()


def _alive(pid):
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] != b'Z'
    except OSError:
        return False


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
    survivors = lambda: [pid for pid in children if _alive(pid)]  # noqa: E731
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


def _kill_agent(run, i):
    pids = run.pids('cpf_agent/agent', f'uav_id:={i}')
    assert pids, run.alive()
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    assert wait_until(lambda: not any(_alive(p) for p in pids), 5)


def _restart_agent(run, i, tmp_path):
    log = open(tmp_path / f'agent{i}-restarted.log', 'w')
    env = dict(os.environ, CPF_TEST_MARKER=run.marker)
    return subprocess.Popen(agent_command(i), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env, start_new_session=True), log


def _gap_to_neighbours(lis, i, since_step):
    """max over the restarted agent's statuses since since_step of |gamma_i - gamma_j|, gamma_j
    taken at the same step (from j's nearest status, carried with its gamma_dot)."""
    worst = 0.0
    for k, s in lis.status[i].items():
        if k < since_step:
            continue
        for j in lis.status:
            if j == i or not lis.status[j]:
                continue
            kj = min(lis.status[j], key=lambda q: abs(q - k))
            sj = lis.status[j][kj]
            gj = sj.gamma + sj.gamma_dot * (k - kj) * 0.01
            worst = max(worst, abs(s.gamma - gj))
    return worst


def test_realtime_an_agent_killed_and_restarted_rejoins(runs, listener, tmp_path):
    run = runs(['--realtime', '--keep-going', '--failsafe-timeout', '0', '--duration', '45'])
    run.wait_running()
    listener.spin_until(lambda: listener.t() >= 8.0, 60, 'sim time 8 s')
    _kill_agent(run, 3)
    listener.spin_until(lambda: listener.state.stale[2], 10, 'UAV 3 flagged stale')
    listener.spin_for(3.0)
    assert run.shell.poll() is None, run.output()[-2000:]   # --keep-going: the team flies on
    assert "--keep-going: the rest of the team flies on" in run.output()
    assert not listener.state.stale[:2].any()
    proc, log = _restart_agent(run, 3, tmp_path)
    try:
        # timed from the restarted process's own readiness line, not from its spawn
        listener.spin_until(lambda: 'agent of UAV 3 up' in open(log.name).read(), 60, 'the restarted agent up')
        t_restart = listener.t()
        listener.spin_until(lambda: any(k * 0.01 > t_restart for k in listener.status[3]), 30,
                            'a status of the restarted agent')
        first = min(k for k in listener.status[3] if k * 0.01 > t_restart)
        # within 10 s of its readiness: path error < 0.1 m and gamma within 0.05 m of the neighbours'
        listener.spin_until(lambda: listener.t() >= t_restart + 10.0, 30, '10 s after its readiness')
        late = int(round((t_restart + 8.0) / 0.01))
        err, gap = listener.path_error(late, ids=[3]), _gap_to_neighbours(listener, 3, late)
        print(f'restarted agent, 8-10 s after the restart: path error {err:.4f} m, gamma gap {gap:.4f} m')
        assert err < 0.1 and gap < 0.05
        assert not listener.state.stale.any()
        assert 'joining a run in progress' in open(log.name).read()
        assert first * 0.01 < t_restart + 10.0
        assert np.isfinite(listener.state.p).all()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
        log.close()


def test_lockstep_holds_a_dead_agent_stale_goes_on_and_the_restarted_agent_rejoins(runs, listener, tmp_path):
    run = runs(['--keep-going', '--failsafe-timeout', '0', '--duration', '40'])
    run.wait_running()
    listener.spin_until(lambda: listener.t() >= 6.0, 60, 'sim time 6 s')
    _kill_agent(run, 3)
    listener.spin_until(lambda: listener.state is not None and listener.state.stale[2], 20, 'UAV 3 stale')
    t_dead = listener.t()
    listener.spin_until(lambda: listener.t() >= t_dead + 1.0, 20, 'the run to go on without UAV 3')
    assert listener.state.stale[2] and not listener.state.stale[:2].any()
    proc, log = _restart_agent(run, 3, tmp_path)
    try:
        listener.spin_until(lambda: not listener.state.stale[2], 60, 'the restarted agent to answer')
        t_back = listener.t()
        listener.spin_until(lambda: run.shell.poll() is not None, 180, 'the end of the mission')
        assert run.wait(10) == 0, run.output()[-3000:]       # the mission ran to its end
        assert 'mission complete' in run.output()
        last = max(listener.status[3])
        assert listener.status[3][last].step * 0.01 > t_back
        settle = int(round((t_back + 10.0) / 0.01))
        err, gap = listener.path_error(settle, ids=[3]), _gap_to_neighbours(listener, 3, settle)
        print(f'restarted agent, from 10 s after it answered again: path error {err:.4f} m, gamma gap {gap:.4f} m')
        assert err < 0.1 and gap < 0.05
        assert 'answers again' in run.log('sim')
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
        log.close()

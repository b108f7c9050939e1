"""A SIGKILLed agent restarted by hand rejoins the team (issue 19, item 6).

The default scenario, as the issue reproduces it: launch.sh starts the sim, the mission and
agents 1 and 2 (`--nodes sim,mission,uav1,uav2`); agent 3 is started by hand with the command
line launch.sh uses, killed with SIGKILL mid-run and started again RESTART_AFTER s (wall) later.
From 10 s of sim time after the restart on, its gamma must be within GAP_BOUND of each
neighbour's at the same step, as the agents report it in /uav<i>/status; and what it broadcasts
on /uav3/gamma from its restart on must be the team's gamma, not the mission's gamma0 (in
realtime the neighbours use the newest gamma that has arrived: gamma0 tagged with the join step
jerked them back by metres). Lockstep once;
realtime REALTIME_RUNS times, since a realtime rejoin depends on the timing of discovery and of
the first states the new process sees (it is no luck if it holds every time).

Every process is started with the run's marker and killed at the end, even on failure
(launchutil.Launch.close, and the restarted agent in a finally)."""
import os
import signal
import subprocess

import pytest

from cpf_testutil import wait_until
from launchutil import Launch, Listener, agent_command

pytestmark = pytest.mark.system

GAP_BOUND = 0.01          # [m] issue 19's target, 10 s after the restart
SETTLE = 10.0             # [s sim] after the restart
KILL_AT = 6.0             # [s sim]
RESTART_AFTER = 3.0       # [s wall] between the SIGKILL and the restart
DT = 0.01                 # [s sim] the scenario's step
REALTIME_RUNS = 4


def _start_agent(run, i, log_path):
    """Agent i by hand, as a user does, with the run's marker (so that the run's cleanup finds it)."""
    log = open(log_path, 'w')
    env = dict(os.environ, CPF_TEST_MARKER=run.marker)
    cmd = agent_command(i)
    p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                         env=env, start_new_session=True)
    p.log_file = log
    return p


def _stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(10)
    p.log_file.close()


def _gaps(lis, i, since_step):
    """{step: max over i's neighbours of |gamma_i - gamma_j|} at the steps >= since_step at which
    i and every one of its neighbours reported (the status is due on the same grid for all)."""
    out = {}
    for k, s in sorted(lis.status[i].items()):
        if k < since_step or s.state != s.STATE_RUNNING:
            continue
        nbrs = list(s.neighbors)
        if nbrs and all(k in lis.status[j] for j in nbrs):
            out[k] = max(abs(s.gamma - lis.status[j][k].gamma) for j in nbrs)
    return out


def _team_gamma(lis, k, ids=(1, 2)):
    """The neighbours' mean gamma at step k, from each one's nearest status carried with its gamma_dot."""
    g = []
    for j in ids:
        q = min(lis.status[j], key=lambda q: abs(q - k))
        g.append(lis.status[j][q].gamma + lis.status[j][q].gamma_dot * (k - q) * DT)
    return sum(g) / len(g)


def _run(tmp_path, realtime, duration):
    """One run: agent 3 killed at KILL_AT s, restarted RESTART_AFTER s (wall) later. Returns the
    restart time [s sim], the Listener (closed; its statuses), the restarted agent's broadcasts
    [(step, gamma)] and its log."""
    # no failsafe: the silent vehicle holds its last command until its agent is back (it would
    # release its hook after uavs.failsafe_timeout otherwise, and the team re-plan without it)
    args = ['--duration', f'{duration:g}', '--nodes', 'sim,mission,uav1,uav2', '--failsafe-timeout', '0']
    run = Launch(tmp_path, (['--realtime'] if realtime else []) + args)
    lis = None
    agents = []
    try:
        # launch.sh builds the workspace first if a source changed: start agent 3 once it is built
        assert wait_until(lambda: 'launch.sh: 3 UAVs' in run.output(), 300), run.output()[-3000:]
        agents.append(_start_agent(run, 3, tmp_path / 'agent3.log'))
        run.wait_running()
        from cpf_core.ros.qos import GAMMA_SUB_QOS
        from cpf_msgs.msg import PathParameter
        lis = Listener()
        sent = []
        lis.node.create_subscription(PathParameter, '/uav3/gamma', lambda m: sent.append((m.step, m.gamma)),
                                     GAMMA_SUB_QOS)
        lis.spin_until(lambda: lis.t() >= KILL_AT, 60, f'sim time {KILL_AT} s')
        agents[0].send_signal(signal.SIGKILL)
        agents[0].wait(10)
        lis.spin_for(RESTART_AFTER)
        t_restart = lis.t()
        del sent[:]
        agents.append(_start_agent(run, 3, tmp_path / 'agent3-restarted.log'))
        lis.spin_until(lambda: run.shell.poll() is not None, duration + 120, 'the end of the run')
        log = open(tmp_path / 'agent3-restarted.log').read()
        assert run.wait(10) == 0, run.output()[-3000:] + log[-3000:]
        assert 'mission complete' in run.output()
        return t_restart, lis, sent, log
    finally:
        for p in reversed(agents):
            _stop(p)
        if lis is not None:
            lis.close()
        run.close()


def _check(tmp_path, realtime, duration):
    t_restart, lis, sent, log = _run(tmp_path, realtime, duration)
    mode = 'realtime' if realtime else 'lockstep'
    restart_step = int(round(t_restart / DT))
    for k in [k for k in lis.status[3] if k <= restart_step]:
        del lis.status[3][k]                     # what the killed process reported
    assert 'joining a run in progress' in log, log[-3000:]
    # what it broadcast since its restart (its transient_local history, so every one): the team's gamma
    after = sorted((k, g) for k, g in sent if k > restart_step)
    assert after, (sent, log[-3000:])
    jumps = [(k, g, _team_gamma(lis, k)) for k, g in after]
    worst_jump = max(jumps, key=lambda x: abs(x[1] - x[2]))
    print(f'{mode}: the restarted agent broadcast {len(after)} gammas from step {after[0][0]} on; the farthest '
          f'from the neighbours: step {worst_jump[0]}, {worst_jump[1]:.3f} m against {worst_jump[2]:.3f} m')
    assert abs(worst_jump[1] - worst_jump[2]) < 1.0, (jumps[:5], log[-3000:])
    # from SETTLE s after the restart to the end: within GAP_BOUND of each neighbour, on every
    # common status step (status_period 0.1 s: about 30)
    gaps = _gaps(lis, 3, int(round((t_restart + SETTLE) / DT)))
    first = min(lis.status[3]) * DT
    print(f'{mode}: restarted at t = {t_restart:.2f} s, first status at {first:.2f} s; gamma gap to the '
          f'neighbours {gaps[min(gaps)] if gaps else float("nan"):.5f} m {SETTLE:g} s after, at most '
          f'{max(gaps.values(), default=float("nan")):.5f} m over the {len(gaps)} common status steps to the end')
    assert len(gaps) >= 15, (len(gaps), log[-3000:])
    assert min(gaps) * DT < t_restart + SETTLE + 0.5
    assert max(gaps.values()) < GAP_BOUND, (gaps, log[-3000:])


def test_lockstep_a_sigkilled_agent_restarted_by_hand_rejoins(tmp_path):
    # lockstep runs at about real time on 2 cores: the restart comes at about KILL_AT + 1 s
    _check(tmp_path, realtime=False, duration=KILL_AT + RESTART_AFTER + SETTLE + 4.0)


@pytest.mark.parametrize('attempt', range(REALTIME_RUNS))
def test_realtime_a_sigkilled_agent_restarted_by_hand_rejoins_every_time(tmp_path, attempt):
    # restart at about KILL_AT + RESTART_AFTER s, SETTLE s to settle, then about 3 s of statuses
    _check(tmp_path, realtime=True, duration=KILL_AT + RESTART_AFTER + SETTLE + 4.0)

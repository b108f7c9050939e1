"""A SIGKILLed agent restarted by hand rejoins the team (issue 19, item 6; and launch.sh's
--keep-going, issue: reliability).

The default scenario, as a user runs it: `launch.sh --keep-going --failsafe-timeout 0` starts every
node; launch.sh's agent 3 is killed with SIGKILL mid-run. The run goes on (launch.sh says why),
the sim flags UAV 3 stale and its teammates not, and agent 3 is started again by hand, with the
command line launch.sh uses, RESTART_AFTER s (wall) later. It must join within JOIN_WITHIN s of
sim time of its readiness line (`agent of UAV 3 up`: no bound is measured from a process's
spawn). Its first broadcast must be the team's gamma (within JOIN_GAP), not the mission's
gamma0 (in realtime the neighbours use the newest gamma that has arrived: gamma0 tagged with
the join step jerked them back by metres), and what it broadcasts after that must follow on
without a jump (STEP_SPEED). From SETTLE s after it joined on, its gamma must be within
GAP_BOUND of each neighbour's at the same step, as the agents report it in /uav<i>/status, its
path error below PATH_BOUND, and the sim must say that it answers again. The mission then runs
to its end and launch.sh exits 0. Lockstep once; realtime REALTIME_RUNS times
(CPF_TEST_REJOIN_RUNS, 1 by default: every suite run is one more), since a realtime rejoin
depends on the timing of discovery and of the first states the new process sees (it is no luck
if it holds every time: CPF_TEST_REJOIN_RUNS=10 tries it ten times).

The outage is wall time: the kill, RESTART_AFTER s, and a new process's start-up and DDS
discovery (seconds). A lockstep sim that waits for nobody while agent 3 is down turns each wall
second into as many seconds of sim time as the machine's speed allows: 7 to 17 s of outage on
this machine, and the held vehicle drifts off the team's path for as long. So the lockstep run
is paced (LOCKSTEP_PACE: agent 1 takes that much more wall time for every answer, launch.sh's
--slow-agent), which bounds its sim time to about the wall time on any machine: the outage is
then as long as in realtime (a slower machine only shortens it), and the run stays
deterministic but for it.

Every process is started with the run's marker and killed at the end, even on failure
(launchutil.Launch.close, and the restarted agent in a finally)."""
import os
import re
import signal
import subprocess

import numpy as np
import pytest

from cpf_testutil import alive, wait_until
from launchutil import Launch, Listener, agent_command

pytestmark = pytest.mark.system

GAP_BOUND = 0.01          # [m] issue 19's target, 10 s after the restart
JOIN_GAP = 0.1            # [m] the first broadcast after the restart, from the neighbours' gamma
STEP_SPEED = 6.0          # [m/s] between two of its broadcasts, gamma moves no faster than this (twice
                          # the profile's cruise speed, 3 m/s; gamma0 instead would jump back by metres)
PATH_BOUND = 0.1          # [m] the restarted agent's path error, from SETTLE s after the join
SETTLE = 10.0             # [s sim] after the join
JOIN_WITHIN = 10.0        # [s sim] from the readiness line to the join
LOCKSTEP_PACE = 0.01      # [s wall] added to agent 1's every answer in lockstep: at most 100 steps per wall second
KILL_AT = 6.0             # [s sim]
RESTART_AFTER = 3.0       # [s wall] between the SIGKILL and the restart
DT = 0.01                 # [s sim] the scenario's step
REALTIME_RUNS = int(os.environ.get('CPF_TEST_REJOIN_RUNS', '1'))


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


def _kill_agent(run, i):
    """SIGKILL launch.sh's agent i, and wait until it is gone."""
    pids = run.pids('cpf_agent/agent', f'uav_id:={i}')
    assert pids, run.alive()
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    assert wait_until(lambda: not any(alive(p) for p in pids), 5)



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
    args = ['--duration', f'{duration:g}', '--keep-going', '--failsafe-timeout', '0']
    pace = ['--realtime'] if realtime else ['--slow-agent', f'1:{LOCKSTEP_PACE:g}']
    run = Launch(tmp_path, pace + args)
    lis = None
    agents = []
    try:
        run.wait_running()
        from cpf_core.ros.qos import GAMMA_SUB_QOS
        from cpf_msgs.msg import PathParameter
        lis = Listener()
        sent = []
        lis.node.create_subscription(PathParameter, '/uav3/gamma', lambda m: sent.append((m.step, m.gamma)),
                                     GAMMA_SUB_QOS)
        lis.spin_until(lambda: lis.t() >= KILL_AT, 60, f'sim time {KILL_AT} s')
        _kill_agent(run, 3)
        lis.spin_until(lambda: lis.state.stale[2], 120, 'UAV 3 flagged stale')   # a deadline, not a bound
        lis.spin_for(RESTART_AFTER)
        assert run.shell.poll() is None, run.output()[-3000:]   # --keep-going: the team flies on
        assert '--keep-going: the rest of the team flies on' in run.output()
        assert lis.state.stale[2] and not lis.state.stale[:2].any()
        t_restart = lis.t()
        del sent[:]
        agents.append(_start_agent(run, 3, tmp_path / 'agent3-restarted.log'))
        lis.spin_until(lambda: 'agent of UAV 3 up' in open(tmp_path / 'agent3-restarted.log').read(), 120,
                       'the restarted agent\'s readiness line')
        t_ready = lis.t()
        lis.spin_until(lambda: run.shell.poll() is not None, duration + 120, 'the end of the run')
        log = open(tmp_path / 'agent3-restarted.log').read()
        assert run.wait(10) == 0, run.output()[-3000:] + log[-3000:]
        assert 'mission complete' in run.output()
        if not realtime:
            assert 'answers again' in run.log('sim'), run.log('sim')[-3000:]
        return t_restart, t_ready, lis, sent, log
    finally:
        for p in reversed(agents):
            _stop(p)
        if lis is not None:
            lis.close()
        run.close()


def _check(tmp_path, realtime, duration):
    t_restart, t_ready, lis, sent, log = _run(tmp_path, realtime, duration)
    mode = 'realtime' if realtime else 'lockstep'
    restart_step = int(round(t_restart / DT))
    for k in [k for k in lis.status[3] if k <= restart_step]:
        del lis.status[3][k]                     # what the killed process reported
    joined = re.search(r'joining a run in progress at step (\d+)', log)
    assert joined, log[-3000:]
    join_step = int(joined.group(1))
    print(f'{mode}: restarted at t = {t_restart:.2f} s, joined at step {join_step} ({join_step * DT - t_restart:.2f} s '
          f'of sim time later)')
    ready_step = int(round(t_ready / DT))
    assert restart_step < join_step <= ready_step + JOIN_WITHIN / DT, (join_step, ready_step, log[-3000:])
    # what it broadcast since its restart (its transient_local history, so every one): the team's
    # gamma at its first, and no jump from one to the next. (It may fall behind the team after
    # that: its vehicle held its last command while it was down, and the law slows the gamma of
    # a vehicle that is off its path, eq. 44's h3; SETTLE s later it must have caught up.)
    after = sorted((k, g) for k, g in sent if k > restart_step)
    assert after, (sent, log[-3000:])
    k0, g0 = after[0]
    team0 = _team_gamma(lis, k0)
    print(f'{mode}: the restarted agent broadcast {len(after)} gammas from step {k0} on, the first '
          f'{g0:.3f} m against the neighbours\' {team0:.3f} m')
    assert k0 >= join_step and abs(g0 - team0) < JOIN_GAP, (after[:5], team0, log[-3000:])
    speeds = [(k2, abs(g2 - g1) / ((k2 - k1) * DT)) for (k1, g1), (k2, g2) in zip(after, after[1:])]
    fastest = max(speeds, key=lambda x: x[1], default=(k0, 0.0))
    print(f'{mode}: its gamma moved at most {fastest[1]:.2f} m/s between two broadcasts (step {fastest[0]})')
    assert fastest[1] < STEP_SPEED, (after[:20], log[-3000:])
    # from SETTLE s after the join to the end: within GAP_BOUND of each neighbour, on every
    # common status step (status_period 0.1 s: 30 and more)
    settled = join_step + int(round(SETTLE / DT))
    gaps = _gaps(lis, 3, settled)
    print(f'{mode}: gamma gap to the neighbours {gaps[min(gaps)] if gaps else float("nan"):.5f} m {SETTLE:g} s '
          f'after the join, at most {max(gaps.values(), default=float("nan")):.5f} m over the {len(gaps)} common '
          f'status steps to the end')
    assert len(gaps) >= 15, (len(gaps), log[-3000:])
    assert min(gaps) < settled + 50
    assert max(gaps.values()) < GAP_BOUND, (gaps, log[-3000:])
    err = lis.path_error(settled, ids=[3])
    print(f'{mode}: the restarted agent\'s path error from {SETTLE:g} s after the join: {err:.4f} m')
    assert err < PATH_BOUND
    assert not lis.state.stale.any() and np.isfinite(lis.state.p).all()


def _duration():
    """[s sim] long enough for a join as late as JOIN_WITHIN, SETTLE, and 3 s of statuses. The
    restart comes RESTART_AFTER s of wall time after KILL_AT: as much sim time in realtime and
    in the paced lockstep (LOCKSTEP_PACE), or less on a slower machine."""
    return KILL_AT + RESTART_AFTER + JOIN_WITHIN + SETTLE + 3.0


def test_lockstep_a_sigkilled_agent_restarted_by_hand_rejoins(tmp_path):
    _check(tmp_path, realtime=False, duration=_duration())


@pytest.mark.parametrize('attempt', range(REALTIME_RUNS))
def test_realtime_a_sigkilled_agent_restarted_by_hand_rejoins_every_time(tmp_path, attempt):
    _check(tmp_path, realtime=True, duration=_duration())

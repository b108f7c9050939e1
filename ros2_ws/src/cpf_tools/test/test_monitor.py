"""cpf_tools.monitor without a running system: the live lines and the summary of a RunWatch fed
encoded states (cdr.SystemStateCodec) and AgentStatus messages, as /cpf/state and /uav<i>/status
bring them.

A run without faults prints, character for character, what the monitor printed before it knew of
faults (the expected texts below were produced by that version from the same input). With a
vehicle lost (a `release` fault; an `agent_dies` fault and the failsafe release that follows it;
a silence and its failsafe) the warnings are printed at once and once each, also with --quiet, and
every number is the survivors': the expected values are computed here from the synthetic run's
own formulas, not from the monitor."""
import math

import numpy as np
import pytest

from cpf_core import cdr
from cpf_msgs.msg import AgentStatus
from cpf_tools import monitor

DT = 0.01
STEPS = 800                  # 8 s
STATUS_EVERY = 10            # steps (the agents' 0.1 s)
GAMMA_END = 10.0


def _gamma(i, t):
    """gamma [m] of UAV i (1-based) at t [s]: the team's, with a spread of 1e-4 i m."""
    return 0.5 * t + 1e-4 * i * math.sin(t)


def _tension(i, t):
    return 2.0 + 0.1 * (i - 1) + 0.01 * math.cos(t)


def _status(uid, k, t, gamma, state=AgentStatus.STATE_RUNNING):
    m = AgentStatus()
    ns = int(round(t * 1e9))
    m.header.stamp.sec, m.header.stamp.nanosec = ns // 10**9, ns % 10**9
    m.header.frame_id = 'ned'
    m.uav_id, m.step, m.state = uid, k, state
    m.gamma, m.gamma_dot = float(gamma), 0.5
    m.path_error = 0.001 * uid + 0.0005 * math.sin(t)
    m.compute_time = 1e-4 * uid
    m.gammas_sent = int(4 * t) + uid
    m.gammas_received = int(8 * t)
    m.transition = 1.0
    if state == AgentStatus.STATE_LEFT_TEAM:
        m.path_error = m.yaw_error = m.eta = m.v_tilde = float('nan')
    return m


def run_events(n=3, release=None, dies=None, failsafe_after=50, agent_dies_flag=True, refused_at=None,
               slack_at=None, late_at=None, statuses_first=False):
    """The events of a synthetic run of STEPS steps: ('state', bytes, wall) and ('status', msg, wall).

    release: (uav, step) its hook releases on request (fault release); its agent says STATE_LEFT_TEAM
    at that step with its gamma frozen at its last status, then nothing. dies: (uav, step) its agent
    stops answering (fault agent_dies if agent_dies_flag, else a plain silence) and the failsafe
    releases the hook failsafe_after steps later (None: never); each step of its held command counts
    as a late and a stale command, up to and with the release step. refused_at: a fault request is
    refused at that step. slack_at: one more slack transition from that step on; late_at: 3 late
    commands at that step (command age 2 for one step). statuses_first: the statuses of a step come
    before its state (a monitor that sees a state late)."""
    codec = cdr.SystemStateCodec()
    ids = np.arange(1, n + 1, dtype=np.uint32)
    fault = np.zeros(n, np.uint8)
    released = np.zeros(n, bool)
    released_at = np.full(n, -1.0)
    age = np.zeros(n, np.uint32)
    late = stale = refused = 0
    last_gamma, gone = {}, set()
    out = []
    for k in range(STEPS + 1):
        t = k * DT
        if release and k == release[1]:
            i = release[0] - 1
            fault[i], released[i], released_at[i] = 1, True, t
        if dies:
            i = dies[0] - 1
            if k == dies[1] and agent_dies_flag:
                fault[i] = 2
            if failsafe_after is not None and k == dies[1] + failsafe_after:
                fault[i], released[i], released_at[i] = 3, True, t
            if k > dies[1]:
                age[i] = k - dies[1]
                if failsafe_after is None or k <= dies[1] + failsafe_after:
                    late += 1
                    stale += 1
        if refused_at is not None and k == refused_at:
            refused += 1
        if late_at is not None and k == late_at:
            late += 3
            age[0] = 2
        elif late_at is not None and k == late_at + 1:
            age[0] = 0
        slack = 1 + (slack_at is not None and k >= slack_at)
        p = np.zeros((n, 3))
        p[:, 0] = [_gamma(i, t) for i in ids]
        z3 = np.zeros((n, 3))
        tension = np.array([_tension(i, t) for i in ids])
        tension[released] = 0.0
        raw = codec.encode(stamp_ns=int(round(t * 1e9)), step=k, dt=DT, mode=0, ids=ids, p=p,
                           q=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), v=z3, w=z3, cable_force=z3, tension=tension,
                           residual=np.full(n, 1e-9), thrust=np.full(n, 5.0), commanded_force=z3, taut=~released,
                           stale=np.zeros(n, bool), saturated=np.zeros(n, bool), load_p=np.zeros(3),
                           load_v=np.array([0.5, 0.0, 0.0]), load_a=np.zeros(3),
                           counters=[slack, 0, 2, stale, late, 0, 0, refused], max_residual=2e-9,
                           gamma_step=np.full(n, k), latency=np.zeros(n, np.uint32), age=age.copy(),
                           fault=fault.copy(), released=released.copy(), released_at=released_at.copy(),
                           finished=(k == STEPS))
        wall = 100.0 + t / 2.0                       # RTF 2
        statuses = []
        if k % STATUS_EVERY == 0:
            for uid in (int(j) for j in ids):
                if uid in gone or (dies and uid == dies[0] and k >= dies[1]):
                    continue
                if released[uid - 1]:
                    statuses.append(_status(uid, k, t, last_gamma[uid], AgentStatus.STATE_LEFT_TEAM))
                    gone.add(uid)
                else:
                    last_gamma[uid] = _gamma(uid, t)
                    statuses.append(_status(uid, k, t, last_gamma[uid]))
        state = [('state', raw, wall)]
        stat = [('status', m, wall) for m in statuses]
        out += stat + state if statuses_first else state + stat
    return out


def feed(n=3, quiet=False, progress_every=100, **kw):
    """(printed lines, summary text) of a RunWatch fed the run, progress() called every
    progress_every steps (the wall-clock timer of the node: every second of sim time at RTF 1)."""
    lines = []
    w = monitor.RunWatch(n, quiet, emit=lines.append)
    w.on_mission_end(GAMMA_END)
    last = -1
    for kind, payload, wall in run_events(n=n, **kw):
        if kind == 'state':
            w.on_state_raw(payload, wall)
            tick = w.last_state.step // progress_every
            if tick != last:
                last = tick
                w.progress()
        else:
            w.on_status(payload)
    return lines, w.summary()


def _line(summary, label):
    hits = [ln for ln in summary.splitlines() if ln.startswith(label)]
    assert len(hits) == 1, summary
    return hits[0]


def _worst_coord(members_at, n):
    """Worst over the status steps from 5 s on of max - min of the members' gammas at that step."""
    worst = 0.0
    for k in range(0, STEPS + 1, STATUS_EVERY):
        t = k * DT
        g = [_gamma(i, t) for i in range(1, n + 1) if members_at(i, k)]
        if t >= monitor.SETTLE:
            worst = max(worst, max(g) - min(g))
    return worst


def _mean_tension(attached_at, n):
    s, c = 0.0, 0
    for k in range(STEPS + 1):
        for i in range(1, n + 1):
            if attached_at(i, k):
                s += _tension(i, k * DT)
                c += 1
    return s / c


# ------------------------------------------------------------------ a run without faults
LIVE_OK = """\
[monitor] t=   0.00 s  gamma=    nan/10.00 m (  nan%)  RTF=  nanx  coord err=nan m (worst after 5 s 0.00e+00)  path err=nan m
[monitor] t=   1.00 s  gamma=   0.45/10.00 m (  4.5%)  RTF=  2.0x  coord err=1.57e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   2.00 s  gamma=   0.95/10.00 m (  9.5%)  RTF=  2.0x  coord err=1.89e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   3.00 s  gamma=   1.45/10.00 m ( 14.5%)  RTF=  2.0x  coord err=4.78e-05 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   4.00 s  gamma=   1.95/10.00 m ( 19.5%)  RTF=  2.0x  coord err=1.38e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   5.00 s  gamma=   2.45/10.00 m ( 24.5%)  RTF=  2.0x  coord err=1.96e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   6.00 s  gamma=   2.95/10.00 m ( 29.5%)  RTF=  2.0x  coord err=7.48e-05 m (worst after 5 s 1.92e-04)  path err=0.003 m
[monitor] t=   7.00 s  gamma=   3.45/10.00 m ( 34.5%)  RTF=  2.0x  coord err=1.16e-04 m (worst after 5 s 1.92e-04)  path err=0.003 m
[monitor] t=   8.00 s  gamma=   3.95/10.00 m ( 39.5%)  RTF=  2.0x  coord err=2.00e-04 m (worst after 5 s 2.00e-04)  path err=0.003 m"""

SUMMARY_OK = """
==== CPF run summary ====
simulated time           8.00 s (800 steps, 3 UAVs)
real-time factor         2.0x
mission progress (gamma) 4.00 / 10.00 m
coordination error       now 1.98e-04 m, worst after 5 s 2.00e-04 m
path-following error     worst after 5 s 0.0035 m
load speed (last)        0.500 m/s
mean wire tension        2.101 N
max wire residual        2.00e-09 m
slack transitions        1
commands rejected/saturated/stale  0 / 2 / 0
latency                  0 steps; late commands 0, paced steps 0
verdict                  ok (no chatter, residual and coordination within bounds, no late command)
agents behind            states skipped 0; slowest answer 0.3 ms (of the last statuses)
gamma messages per s     sent per agent 1: 4.1, 2: 4.2, 3: 4.4
gamma received/dropped   192 / 0 (dropped by the link model)
"""

LIVE_WARN = """\
[monitor] t=   0.00 s  gamma=    nan/10.00 m (  nan%)  RTF=  nanx  coord err=nan m (worst after 5 s 0.00e+00)  path err=nan m
[monitor] t=   1.00 s  gamma=   0.45/10.00 m (  4.5%)  RTF=  2.0x  coord err=1.57e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   2.00 s  gamma=   0.95/10.00 m (  9.5%)  RTF=  2.0x  coord err=1.89e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m
[monitor] t=   3.00 s  gamma=   1.45/10.00 m ( 14.5%)  RTF=  2.0x  coord err=4.78e-05 m (worst after 5 s 0.00e+00)  path err=0.003 m  SLACK: 1 transitions after 2 s
[monitor] t=   4.00 s  gamma=   1.95/10.00 m ( 19.5%)  RTF=  2.0x  coord err=1.38e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m  SLACK: 1 transitions after 2 s
[monitor] t=   5.00 s  gamma=   2.45/10.00 m ( 24.5%)  RTF=  2.0x  coord err=1.96e-04 m (worst after 5 s 0.00e+00)  path err=0.003 m  LATE: 3 commands, 0 paced steps, 0 states skipped, command age 0 steps  SLACK: 1 transitions after 2 s
[monitor] t=   6.00 s  gamma=   2.95/10.00 m ( 29.5%)  RTF=  2.0x  coord err=7.48e-05 m (worst after 5 s 1.92e-04)  path err=0.003 m  LATE: 3 commands, 0 paced steps, 0 states skipped, command age 0 steps  SLACK: 1 transitions after 2 s
[monitor] t=   7.00 s  gamma=   3.45/10.00 m ( 34.5%)  RTF=  2.0x  coord err=1.16e-04 m (worst after 5 s 1.92e-04)  path err=0.003 m  LATE: 3 commands, 0 paced steps, 0 states skipped, command age 0 steps  SLACK: 1 transitions after 2 s
[monitor] t=   8.00 s  gamma=   3.95/10.00 m ( 39.5%)  RTF=  2.0x  coord err=2.00e-04 m (worst after 5 s 2.00e-04)  path err=0.003 m  LATE: 3 commands, 0 paced steps, 0 states skipped, command age 0 steps  SLACK: 1 transitions after 2 s"""

QUIET_WARN = """\
[monitor] WARNING at t = 3.00 s: SLACK: 1 transitions after 2 s
[monitor] WARNING at t = 5.00 s: LATE: 3 commands, 0 paced steps, 0 states skipped, command age 0 steps"""

SUMMARY_WARN = SUMMARY_OK.replace(
    'slack transitions        1', 'slack transitions        2').replace(
    'late commands 0', 'late commands 3').replace(
    'verdict                  ok (no chatter, residual and coordination within bounds, no late command)',
    'verdict                  WIRES CHATTERED: 1 slack transitions after 2 s; LATE: 3 commands acted later '
    'than their latency')


def test_a_run_without_faults_prints_what_it_always_did():
    lines, summary = feed()
    assert '\n'.join(lines) == LIVE_OK
    assert summary == SUMMARY_OK
    lines, summary = feed(quiet=True)
    assert lines == [] and summary == SUMMARY_OK


def test_a_run_without_faults_warns_of_slack_and_lateness_as_before():
    lines, summary = feed(slack_at=300, late_at=450)
    assert '\n'.join(lines) == LIVE_WARN
    assert summary == SUMMARY_WARN
    lines, summary = feed(quiet=True, slack_at=300, late_at=450)
    assert '\n'.join(lines) == QUIET_WARN
    assert summary == SUMMARY_WARN


# ------------------------------------------------------------------ a hook released
RELEASE = (3, 600)                    # UAV 3's hook releases at 6 s


def _attached_release(i, k):
    return not (i == RELEASE[0] and k >= RELEASE[1])


@pytest.mark.parametrize('quiet', [False, True])
def test_a_released_hook_is_warned_at_once_and_the_numbers_are_the_survivors(quiet):
    lines, summary = feed(n=4, quiet=quiet, release=RELEASE)
    warning = '[monitor] WARNING at t = 6.00 s: LOST: UAV 3 (hook released: release fault); the team re-plans for 3'
    assert [ln for ln in lines if 'WARNING' in ln] == [warning]          # once, with --quiet too
    if quiet:
        assert lines == [warning]
    else:
        live = [ln for ln in lines if 'WARNING' not in ln]
        # printed when the state came, before the progress line of that second
        assert lines.index(warning) == lines.index(live[6]) - 1
        assert all(ln.endswith('path err=0.004 m') for ln in live[1:6]), live
        assert all(ln.endswith('path err=0.004 m  team 3/4') for ln in live[6:]), live
        # the coordination error goes on being judged (the frozen gamma of UAV 3 is not waited for)
        assert live[-1] == ('[monitor] t=   8.00 s  gamma=   3.95/10.00 m ( 39.5%)  RTF=  2.0x  coord err=3.00e-04 m '
                            '(worst after 5 s 3.00e-04)  path err=0.004 m  team 3/4')
    assert _line(summary, 'vehicles lost') == ('vehicles lost            UAV 3 at 6.00 s (release); survivors 3 of 4; '
                                               'fault requests refused 0')
    survivors_gamma = sum(_gamma(i, 8.0) for i in (1, 2, 4)) / 3
    assert _line(summary, 'mission progress') == (f'mission progress (gamma) {survivors_gamma:.2f} / 10.00 m '
                                                  f'(mean of the 3 in the team)')
    assert survivors_gamma == pytest.approx(4.0, abs=1e-3)      # UAV 3's frozen 2.95 m is not in it
    worst = _worst_coord(lambda i, k: _attached_release(i, k), 4)
    assert _line(summary, 'coordination error') == (f'coordination error       now {_gamma(4, 8.0) - _gamma(1, 8.0):.2e} m, '
                                                    f'worst after 5 s {worst:.2e} m')
    assert _line(summary, 'path-following error') == 'path-following error     worst after 5 s 0.0045 m'
    tension = _mean_tension(_attached_release, 4)
    assert _line(summary, 'mean wire tension') == f'mean wire tension        {tension:.3f} N (attached wires only)'
    assert f'{tension:.3f}' != f'{_mean_tension(lambda i, k: True, 4):.3f}'   # the zeros would lower it
    assert _line(summary, 'verdict') == ('verdict                  ok for the 3 survivors (no chatter, residual and '
                                         'coordination within bounds, no late command)')
    # UAV 3 sent 27 gammas in its 6 s in the team
    assert _line(summary, 'gamma messages per s') == 'gamma messages per s     sent per agent 1: 4.1, 2: 4.2, 3: 4.5, 4: 4.5'
    assert summary.splitlines()[3].startswith('vehicles lost')           # right below the simulated time


def test_the_live_line_shows_the_move_to_the_new_slots():
    w = monitor.RunWatch(4, False, emit=[].append)
    for kind, payload, wall in run_events(n=4, release=RELEASE):
        (w.on_state_raw(payload, wall) if kind == 'state' else w.on_status(payload))
    assert w.team_text() == '  team 3/4'
    w.last_status[1].transition = 0.4269
    w.last_status[3].transition = 0.1                  # UAV 3 (lost) is not asked
    assert w.team_text() == '  team 3/4, re-forming 42%'


def test_a_release_seen_after_the_survivors_statuses_of_its_step_is_judged_all_the_same():
    _, summary = feed(n=4, release=RELEASE, statuses_first=True)
    worst = _worst_coord(lambda i, k: _attached_release(i, k), 4)
    assert _line(summary, 'coordination error') == (f'coordination error       now {_gamma(4, 8.0) - _gamma(1, 8.0):.2e} m, '
                                                    f'worst after 5 s {worst:.2e} m')
    # the step of the release: its statuses waited for UAV 3 until the state said it is gone
    w = monitor.RunWatch(4, True, emit=[].append)
    for kind, payload, wall in run_events(n=4, release=RELEASE, statuses_first=True):
        if kind == 'state':
            w.on_state_raw(payload, wall)
            if w.last_state.step == RELEASE[1]:
                break
        else:
            w.on_status(payload)
    g = [_gamma(i, 6.0) for i in (1, 2, 4)]
    assert w.coord_error() == pytest.approx(max(g) - min(g), rel=1e-12)
    assert w.by_step == {}


# ------------------------------------------------------------------ an agent dies, the failsafe releases
DIES = (2, 600)                       # UAV 2's agent dies at 6 s; the failsafe releases at 6.5 s


@pytest.mark.parametrize('quiet', [False, True])
def test_an_agent_that_dies_is_warned_of_and_so_is_its_failsafe_release(quiet):
    lines, summary = feed(n=4, quiet=quiet, dies=DIES)
    warnings = [
        '[monitor] WARNING at t = 6.00 s: UAV 2: agent not answering (agent_dies); the failsafe releases its hook '
        'after uavs.failsafe_timeout of held commands (never if 0)',
        '[monitor] WARNING at t = 6.50 s: LOST: UAV 2 (hook released: failsafe after agent_dies, its command held '
        '0.50 s); the team re-plans for 3',
    ]
    # its 50 held commands are the loss's: no LATE warning
    assert [ln for ln in lines if 'WARNING' in ln] == warnings
    if not quiet:
        live = [ln for ln in lines if 'WARNING' not in ln]
        assert live[6].endswith('path err=0.004 m  team 4/4, UAV 2 not answering'), live[6]
        assert live[7].endswith('path err=0.004 m  team 3/4'), live[7]
    assert _line(summary, 'vehicles lost') == ('vehicles lost            UAV 2 at 6.50 s (failsafe after agent_dies at '
                                               '6.00 s); survivors 3 of 4; fault requests refused 0')
    # from its death on, the dead agent's gamma is not compared (it has none)
    worst = _worst_coord(lambda i, k: not (i == 2 and k >= DIES[1]), 4)
    assert _line(summary, 'coordination error').endswith(f'worst after 5 s {worst:.2e} m')
    tension = _mean_tension(lambda i, k: not (i == 2 and k >= DIES[1] + 50), 4)
    assert _line(summary, 'mean wire tension') == f'mean wire tension        {tension:.3f} N (attached wires only)'
    assert _line(summary, 'commands rejected') == 'commands rejected/saturated/stale  0 / 2 / 50'
    assert _line(summary, 'latency') == ('latency                  0 steps; late commands 50 (50 of them held for the '
                                         'failed UAV 2), paced steps 0')
    assert _line(summary, 'verdict') == ('verdict                  ok for the 3 survivors (no chatter, residual and '
                                         'coordination within bounds, no late command)')


def test_a_silent_agent_released_by_its_failsafe_and_a_refused_request():
    lines, summary = feed(n=4, quiet=True, progress_every=30, dies=DIES, agent_dies_flag=False, refused_at=150)
    assert lines == [
        '[monitor] WARNING at t = 1.50 s: REFUSED: 1 fault request(s) refused (1 so far; the sim log says why)',
        # a silence (a killed process, a cut link) is lateness to the monitor until the failsafe
        '[monitor] WARNING at t = 6.30 s: LATE: 30 commands, 0 paced steps, 0 states skipped, command age 30 steps',
        '[monitor] WARNING at t = 6.50 s: LOST: UAV 2 (hook released: failsafe after silence, its command held '
        '0.50 s); the team re-plans for 3',
    ]
    assert _line(summary, 'vehicles lost') == ('vehicles lost            UAV 2 at 6.50 s (failsafe after 0.50 s of '
                                               'silence); survivors 3 of 4; fault requests refused 1')
    assert _line(summary, 'verdict') == ('verdict                  ok for the 3 survivors (no chatter, residual and '
                                         'coordination within bounds, no late command)')


def test_a_dead_agent_whose_hook_holds_is_no_survivor_of_a_loss_but_a_problem():
    lines, summary = feed(n=4, quiet=True, dies=DIES, failsafe_after=None)
    assert lines == ['[monitor] WARNING at t = 6.00 s: UAV 2: agent not answering (agent_dies); the failsafe releases '
                     'its hook after uavs.failsafe_timeout of held commands (never if 0)']
    assert _line(summary, 'vehicles lost') == ('vehicles lost            none; UAV 2 not answering since 6.00 s '
                                               '(agent_dies), its hook attached; survivors 4 of 4; fault requests '
                                               'refused 0')
    answering = sum(_gamma(i, 8.0) for i in (1, 3, 4)) / 3
    assert _line(summary, 'mission progress') == (f'mission progress (gamma) {answering:.2f} / 10.00 m '
                                                  f'(mean of the 3 answering)')
    assert _line(summary, 'mean wire tension') == f'mean wire tension        {_mean_tension(lambda i, k: True, 4):.3f} N'
    assert _line(summary, 'verdict') == ('verdict                  NOT ANSWERING: UAV 2 since 6.00 s (agent_dies), '
                                         'its hook still attached')


def test_only_a_refused_request_still_gets_its_line():
    lines, summary = feed(quiet=True, refused_at=150)
    assert lines == ['[monitor] WARNING at t = 1.50 s: REFUSED: 1 fault request(s) refused (1 so far; the sim log '
                     'says why)']
    assert summary == SUMMARY_OK.replace(
        '3 UAVs)\n', '3 UAVs)\nvehicles lost            none; survivors 3 of 3; fault requests refused 1\n')


# ------------------------------------------------------------------ its bounds: cpf_tools.targets.MONITOR
def test_the_verdict_judges_the_residual_and_the_coordination_by_the_monitor_table():
    from cpf_tools import targets
    res, coord = targets.RESIDUAL.bound, targets.COORDINATION.bound
    assert targets.MONITOR == (targets.COORDINATION, targets.RESIDUAL) and monitor.SETTLE == targets.T_SETTLE
    below = (np.nextafter(res, 0.0), np.nextafter(coord, 0.0))
    assert monitor._problems(0, *below, 0, 0, 0) == []
    assert monitor._problems(0, res, below[1], 0, 0, 0) == [f'PHYSICS LEFT ITS MODEL: wire residual {res:.2g} m']
    assert monitor._problems(0, below[0], coord, 0, 0, 0) == [
        f'DIVERGED: coordination error {coord:.2g} m after {targets.T_SETTLE:g} s']
    assert len(monitor._problems(0, float('nan'), float('nan'), 0, 0, 0)) == 2     # NaN misses both

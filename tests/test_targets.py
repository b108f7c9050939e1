"""Every whole-mission target, checked on the in-process loop (cpf_tools.loop_data: the data a
lockstep bag of the multi-process system gives, field by field, tests/test_loop_data_equals_bag.py),
where it is cheapest to check it. No process is started.

* the paper's mission (Sec. VIII, issue 6): every bound, the analytic cruise tension;
* larger teams (issue 14): rings of 6 and 12, every wire its share, none slack after 2 s;
* the radio: event-triggered broadcasting, delay + loss, jitter + bursts + an outage, the loss rate;
* latency (issue 20): 3 steps, N = 3 (the paper's bounds) and a ring of 6 (the large-team bounds);
* losing a vehicle (issue 21): a ring of 6 loses UAV 3's hook, 4 lose UAV 2 to a dead agent;
* from the ground and back (issue 22): N = 3 and a ring of 6, and a load too heavy to lift;
* nothing changes in what the loop computes (issue 28): five of these runs reproduce, bit for bit,
  the digests of whole lockstep bags of the multi-process system (tests/digests.py), checked on
  the same runs as the targets.

The bounds are written once, in cpf_tools.targets, whose ``check`` judges them (a test restates
none). The multi-process suite keeps one short run per feature (the shells carry the bytes).
"""
import functools
import json
import math
import os
import tempfile

import numpy as np
import pytest

from cpf_core.faults import faults_from_text
from cpf_core.phases import PHASE_NAMES
from cpf_core.scenario import RESCALED_GAMMA_SPREAD
from cpf_tools import bagmetrics, loop_data, targets
from cpf_testutil import ROOT
import digests

pytestmark = pytest.mark.slow
# the statistical test of the loss rate (not a target of a run): dropped gammas within this many
# standard deviations of the binomial count, over at least this many gammas per agent
LOSS_SIGMAS = 4.0
LOSS_SAMPLES_MIN = 1000


# ------------------------------------------------------------------ the runs
PICKUP = os.path.join(ROOT, 'config', 'pickup.yaml')
# the radio (tests/digests.py's: delay, jitter, loss, bursts) with an outage of UAV 2
OUTAGE_UAV, OUTAGE_START, OUTAGE_END = (float(x) for x in digests.RADIO['outages'].split(':'))
LATENCY = 'uavs:\n  latency_steps: 3\n'
# name -> (scenario text (None: none) or file, loop_data.run keyword arguments)
RUNS = {
    'paper': (None, {'duration': 45.0}),
    'ring6': ('graph: ring\n', {'n': 6, 'duration': 21.0}),
    'ring12': ('graph: ring\n', {'n': 12}),                       # the whole mission: a digest too
    'event': (None, {'duration': 30.0}),
    'delay_loss': (None, {'duration': 15.0, 'comm': {'delay': 0.1, 'loss': 0.3, 'seed': 7}}),
    'radio': (None, {'comm': digests.RADIO}),                       # the whole mission: a digest too
    'loss_rate': (None, {'duration': 30.0, 'comm': {'threshold': 0, 'loss': 0.3, 'delay': 0.02, 'seed': 7}}),
    'latency3': (LATENCY, {'duration': 25.0}),
    'latency6': ('graph: ring\n' + LATENCY, {'n': 6, 'duration': 21.0}),
    'fault_ring6': (os.path.join(ROOT, 'config', 'fault_ring6.yaml'), {}),
    'fault_complete4': (os.path.join(ROOT, 'config', 'fault_complete4.yaml'), {}),
    'pickup3': (PICKUP, {}),
    'pickup6': (PICKUP, {'n': 6}),
    'heavy': (open(PICKUP).read() + '\nload:\n  mass: 30.0\n', {'duration': 40.0}),   # 30 kg: cannot be lifted
}
# tests/digests.py's cases -> the run above that is that case (its ClosedLoop arguments)
DIGEST_RUNS = {'paper': 'paper', 'radio': 'radio', 'fault': 'fault_complete4', 'pickup': 'pickup3',
               'ring12': 'ring12'}
DIGESTS = {}                     # run name -> the digest of its states (tests/digests.py), filled by run()


@functools.lru_cache(maxsize=None)
def run(name, t_settle=5.0):
    """(data, metrics) of the in-process loop's run of RUNS[name] (compute_metrics with t_settle)."""
    if t_settle != 5.0:
        data, _ = run(name)
        return data, bagmetrics.compute_metrics(data, t_settle=t_settle)
    scenario, kw = RUNS[name]
    with tempfile.TemporaryDirectory() as tmp:
        if scenario is not None and not os.path.isfile(scenario):
            path = os.path.join(tmp, f'{name}.yaml')
            with open(path, 'w') as f:
                f.write(scenario)
            scenario = path
        digest = digests.Digest()
        data = loop_data.run(scenario=scenario, on_state=digest.add, **kw)
    DIGESTS[name] = digest.result()
    return data, bagmetrics.compute_metrics(data)


# ------------------------------------------------------------------ the same results (issue 28)
def test_every_digest_case_is_one_of_these_runs():
    assert sorted(DIGEST_RUNS) == sorted(digests.CASES)


@pytest.mark.parametrize('case', sorted(DIGEST_RUNS))
def test_the_in_process_loop_reproduces_the_bags_digest(case):
    want = json.load(open(digests.DATA))['cases'][case]
    run(DIGEST_RUNS[case])
    why = digests.first_difference(want, DIGESTS[DIGEST_RUNS[case]])
    assert why == '', f'{case}: {why}'


def _analytic_tension(n):
    """m_l |g e3 - a| / (N sin mu): the mean wire tension in cruise at 3 m/s on R = 10 m."""
    return 1.0 * math.hypot(9.81, 3.0 ** 2 / 10.0) / (n * math.sin(math.radians(60.0)))


# ------------------------------------------------------------------ the paper's mission (was test_e2e.py)
def test_the_papers_mission_meets_every_bound():
    data, m = run('paper')
    assert data['t'][-1] == pytest.approx(45.0, abs=0.011) and len(data['ids']) == 3
    assert targets.check(m, targets.PAPER) == []
    assert targets.check(m, targets.tension_share(_analytic_tension(3))) == []


def test_coordination_had_work_to_do():
    """The agents started 1 m apart (the mission says so), and the first error is orders of
    magnitude above the settled one."""
    data, m = run('paper')
    g0 = [slot['gamma0'] for slot in data['mission']['formation']]
    assert max(g0) - min(g0) == pytest.approx(1.0)
    assert m['series']['coordination_error'][0] > 100 * m['coordination_error_max']


# ------------------------------------------------------------------ larger teams (was test_large_teams.py)
@pytest.mark.parametrize('n', [6, 12])
def test_a_larger_team_starts_a_quarter_metre_apart(n):
    data, _ = run(f'ring{n}')
    assert RESCALED_GAMMA_SPREAD == 0.25
    assert [f['gamma0'] for f in data['mission']['formation']] == [0.25 * (k % 2) for k in range(n)]
    assert data['graphs'][0]['name'] == 'ring' and len(data['ids']) == n


@pytest.mark.parametrize('n', [6, 12])
def test_every_wire_of_a_larger_team_carries_its_share_and_none_goes_slack_after_2_s(n):
    data, m = run(f'ring{n}')
    assert targets.check(m, targets.LARGE_TEAM_WINDOW) == []
    assert targets.check(m, targets.LARGE_TEAM) == []
    t, slack = data['t'], data['slack_transitions']
    assert int(slack[-1] - slack[t <= 2.0][-1]) == 0
    if n == 12:
        assert targets.check(m, targets.tension_share(_analytic_tension(12))) == []


# ------------------------------------------------------------------ the radio (was test_comm.py)
def test_event_triggered_broadcasting_is_sparse_and_coordinated():
    _, m = run('event')
    assert len(m['gamma_messages_per_s_cruise']) == 3
    assert targets.check(m, targets.COMM_EVENT) == []


def test_delay_and_loss_with_the_papers_gains_stays_coordinated():
    """0.1 s of delay and 30 % loss on every link, the default scenario (K1 = K2 = 30): the
    neighbour estimate of cpf_agent.estimate is stable for every delay."""
    _, m = run('delay_loss')
    assert targets.check(m, targets.COMM) == []
    assert sum(m['agent_gammas_dropped'].values()) > 0


def test_jitter_bursts_and_an_outage_are_recovered_from():
    data, m = run('radio')
    _, after = run('radio', t_settle=OUTAGE_END + 5.0)
    assert targets.check(m, targets.COMM) == [] and targets.check(after, targets.COMM) == []
    # the outage of UAV 2 took every broadcast it made in [3, 4) s: its neighbours booked them dropped
    assert OUTAGE_UAV == 2
    tags = data['gamma'][2]['step']
    n_out = int(np.sum((tags >= OUTAGE_START * 100) & (tags < OUTAGE_END * 100)))
    assert n_out >= 2                                       # at least the heartbeats
    for i in (1, 3):
        st = data['status'][i]
        at = lambda t: st['gammas_dropped'][np.searchsorted(st['t'], t, side='right') - 1]  # noqa: E731
        assert at(OUTAGE_END + 1.0) - at(OUTAGE_START) >= n_out, (i, at(OUTAGE_START), at(OUTAGE_END + 1.0), n_out)


def test_link_loss_drops_gammas_at_the_loss_rate():
    loss = RUNS['loss_rate'][1]['comm']['loss']
    _, m = run('loss_rate')
    for i in (1, 2, 3):
        dropped, received = m['agent_gammas_dropped'][i], m['agent_gammas_received'][i]
        n = dropped + received
        assert n > LOSS_SAMPLES_MIN
        assert abs(dropped - loss * n) < LOSS_SIGMAS * math.sqrt(n * loss * (1 - loss)), (i, dropped, n)
    assert targets.check(m, (targets.COORDINATION, targets.RESIDUAL)) == []


# ------------------------------------------------------------------ latency (was test_latency.py, lockstep)
def test_three_steps_of_latency_n3_holds_the_papers_bounds():
    _, m = run('latency3')
    assert m['command_latency'] == {1: 3, 2: 3, 3: 3} and m['command_age_max'] == 3
    assert targets.check(m, targets.LATENCY) == []


def test_three_steps_of_latency_n6_ring_holds_the_large_team_bounds():
    _, m = run('latency6')
    assert set(m['command_latency'].values()) == {3} and len(m['command_latency']) == 6
    assert targets.check(m, targets.LATENCY) == []


# ------------------------------------------------------------------ losing a vehicle (was test_faults.py)
def _check_loss(m, n, lost, kind, t_loss):
    f = m['fault']
    assert [(x['uav'], x['kind']) for x in f['losses']] == [(lost, kind)]
    assert f['losses'][0]['t'] == pytest.approx(t_loss, abs=1e-9)
    assert f['survivors'] == n - 1
    assert targets.check(m, targets.FAULT) == []


def test_a_ring_of_six_loses_uav_3_and_five_complete_the_mission():
    data, m = run('fault_ring6')
    _check_loss(m, 6, 3, 'release', 20.0)
    assert data['released'][-1].tolist() == [False, False, True, False, False, False]


def test_four_lose_uav_2_to_a_dead_agent_and_three_complete_the_mission():
    _, m = run('fault_complete4')
    _check_loss(m, 4, 2, 'failsafe', 20.5)              # agent dead at 20 s, held 0.5 s, released
    assert m['stale_commands'] == 50                    # the 50 steps its command was held


def test_a_fault_given_to_the_loop_replaces_the_scenarios():
    """What `--fault 2:agent_dies:3` gives the sim (tests/test_faults.py launches it): the loss at 3.5 s."""
    data = loop_data.run(scenario=RUNS['fault_complete4'][0], duration=7.0, faults=faults_from_text('2:agent_dies:3', 4))
    assert bagmetrics.losses(data) == [{'uav': 2, 't': pytest.approx(3.5), 'kind': 'failsafe'}]


# ------------------------------------------------------------------ from the ground and back (was test_pickup.py)
ORDER = ['TAKEOFF', 'PRETENSION', 'LIFT', 'TRANSPORT', 'LOWER', 'RELEASE', 'LAND', 'DONE']


@pytest.mark.parametrize('n', [3, 6])
def test_the_team_lifts_the_load_flies_the_circle_sets_it_down_and_lands(n):
    _, m = run(f'pickup{n}')
    g = m['ground']
    assert [PHASE_NAMES[p] for _, p, _ in g['phases']] == ORDER
    # the ground's targets (agents agree, DONE, snatch, drag, swing, touchdown, set-down, landing,
    # residual), the issue-6 bounds of TRANSPORT and, for a ring of 6, the larger teams' (issue 14)
    assert targets.check(m, targets.PICKUP if n == 3 else targets.PICKUP_LARGE) == []


def test_a_load_too_heavy_to_lift_holds_the_team_with_the_reason():
    # 30 kg: three 4 kg UAVs with 120 N of thrust each cannot lift it (3 x 120 N < (12 + 30) g)
    data, m = run('heavy')
    g = m['ground']
    assert g['final_phase'] == 'HOLD'
    assert g['hold_reason'].startswith('LIFT stopped: the load is still on the ground')
    assert bool(data['load_on_ground'][-1]) and not data['uav_on_ground'][-1].any()
    # the safe state: backed off to the pick-up pose, wires slack, hovering
    assert not data['taut'][-1].any() and data['tension'][-1].max() == 0.0
    assert abs(data['uav_vel'][-1]).max() < 0.01 and m['model_breaks'] == 0


def test_the_monitor_reports_the_whole_pickup_ending_in_done():
    """What launch.sh printed at the end of a whole pickup ('DONE' in its output): the monitor's
    phases (cpf_tools.monitor.RunWatch, fed the agents' statuses in step order, as they arrive in
    lockstep) name every phase and end landed (tests/test_pickup.py shows a live monitor's summary)."""
    from types import SimpleNamespace

    from cpf_tools import monitor
    data, m = run('pickup3')
    w = monitor.RunWatch(3, True, emit=[].append)
    rows = sorted((int(k), i, j) for i, s in data['status'].items() for j, k in enumerate(s['step']))
    for _, i, j in rows:
        s = data['status'][i]
        sec, nsec = divmod(int(round(s['t'][j] * 1e9)), 10 ** 9)
        w.on_status(SimpleNamespace(
            uav_id=i, step=int(s['step'][j]), state=int(s['state'][j]), path_error=s['path_error'][j],
            gamma=s['gamma'][j], phase=int(s['phase'][j]), phase_time=s['phase_time'][j],
            phase_reason=s['phase_reason'][j], header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nsec))))
    t_done = m['ground']['phases'][-1][0]
    assert [p for _, p, _ in w.phases] == [p for _, p, _ in m['ground']['phases']]
    assert w.phases_text().startswith('TAKEOFF ') and w.phases_text().endswith(f', DONE from {t_done:.2f} s')

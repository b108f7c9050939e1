"""Every whole-mission target, checked on the in-process loop (cpf_tools.loop_data: the data a
lockstep bag of the multi-process system gives, field by field, tests/test_loop_data_equals_bag.py),
where it is cheapest to check it. No process is started.

* the paper's mission (Sec. VIII, issue 6): every bound, the analytic cruise tension;
* larger teams (issue 14): rings of 6 and 12, every wire its share, none slack after 2 s;
* the radio: event-triggered broadcasting, delay + loss, jitter + bursts + an outage, the loss rate;
* latency (issue 20): 3 steps, N = 3 (the paper's bounds) and a ring of 6 (the large-team bounds);
* losing a vehicle (issue 21): a ring of 6 loses UAV 3's hook, 4 lose UAV 2 to a dead agent;
* from the ground and back (issue 22): N = 3 and a ring of 6, and a load too heavy to lift.

The bounds are written once, in TARGETS (bagmetrics' where it has them); ``failed`` judges a set
of them. The multi-process suite keeps one short run per feature (the shells carry the bytes).
"""
import functools
import math
import os
import tempfile

import numpy as np
import pytest

from cpf_core.faults import faults_from_text
from cpf_core.phases import PHASE_NAMES
from cpf_core.scenario import RESCALED_GAMMA_SPREAD
from cpf_tools import bagmetrics, loop_data
from cpf_testutil import ROOT

pytestmark = pytest.mark.slow
A = bagmetrics.ACCEPTANCE


def _take(*keys):
    return {k: A[k][:2] for k in keys}


# key of compute_metrics (dotted: into m['fault'], m['ground']...) -> (op, bound); a dict value
# (one per UAV) meets it in every entry
TARGETS = {
    'paper': {k: v[:2] for k, v in A.items()},                                  # issue 6, README
    'coordinated': _take('coordination_error_max', 'path_error_max', 'wire_residual_max'),
    'large_team': {**_take('tension_spread_cruise_max', 'tension_spread_accel_max', 'wire_residual_max'),
                   'slack_transitions_after_2s': ('==', 0)},                    # issue 14
    'large_team_samples': {'cruise_samples': ('>', 50), 'accel_samples': ('>', 500)},
    'event_triggered': {'gamma_messages_per_s_cruise': ('<=', 10.0), 'gamma_messages_per_s': ('<=', 10.0),
                        'coordination_error_max': ('<=', 2e-3), **_take('path_error_max', 'wire_residual_max')},
    'latency': {'late_commands': ('==', 0), **_take('coordination_error_max', 'path_error_max',
                                                    'tension_spread_cruise_max', 'tension_spread_accel_max',
                                                    'wire_residual_max'),
                'slack_transitions_after_2s': ('==', 0)},                       # issue 20
    'fault': {'fault.completed': ('==', True), 'fault.load_path_error_peak': ('<', 0.5),   # issue 21
              'fault.load_path_error_after': ('<', 0.05), 'fault.slack_transitions_after_2s': ('==', 0),
              'slack_transitions': ('==', 0), 'fault.tension_spread_cruise_after': ('<', 0.02),
              'fault.coordination_error_after': ('<', 0.01),
              'fault.tension_peak_ratio': ('<', bagmetrics.FAULT_TENSION_BOUND),
              'wire_residual_max': A['wire_residual_max'][:2], 'model_breaks': ('==', 0),
              'rejected_commands': ('==', 0), 'fault.rejected_faults': ('==', 0)},
    'ground_extra': {'ground.hold_reason': ('==', ''), 'ground.model_breaks': ('==', 0),
                     'rejected_commands': ('==', 0)},                           # issue 22, with GROUND_TARGETS
    'ground_large_team': {'ground.transport.tension_spread_cruise_max': A['tension_spread_cruise_max'][:2],
                          'ground.transport.tension_spread_accel_max': A['tension_spread_accel_max'][:2],
                          'ground.transport.slack_transitions_after_2s': ('==', 0)},
    'analytic_tension_rel': 0.01,        # mean cruise tension vs m_l |g e3 - a| / (N sin mu)
    'loss_sigmas': 4.0,                  # dropped gammas vs the loss rate: binomial bound
    'loss_samples_min': 1000,
}
_OPS = {'<': lambda v, b: v < b, '<=': lambda v, b: v <= b, '>': lambda v, b: v > b, '>=': lambda v, b: v >= b,
        '==': lambda v, b: v == b}


def failed(m, targets):
    """[(key, value, op, bound)] of the targets that m does not meet (NaN and missing fail)."""
    out = []
    for key, (op, bound) in targets.items():
        v = m
        for part in key.split('.'):
            v = v.get(part) if isinstance(v, dict) else None
        values = list(v.values()) if isinstance(v, dict) else [v]
        if not values or any(x is None or not _OPS[op](x, bound) for x in values):
            out.append((key, v, op, bound))
    return out


def test_failed_names_what_misses_its_bound():
    t = {'a': ('<', 1.0), 'b.c': ('==', 0), 'd': ('<=', 10.0)}
    assert failed({'a': 0.5, 'b': {'c': 0}, 'd': {1: 9.0, 2: 10.0}}, t) == []
    assert [k for k, *_ in failed({'a': math.nan, 'b': {'c': 1}, 'd': {1: 9.0, 2: 11.0}}, t)] == ['a', 'b.c', 'd']
    assert [k for k, *_ in failed({'a': None}, t)] == ['a', 'b.c', 'd']


# ------------------------------------------------------------------ the runs
PICKUP = os.path.join(ROOT, 'config', 'pickup.yaml')
COMM_RADIO = {'delay': 0.05, 'jitter': 0.15, 'loss': 0.3, 'burst': 0.2, 'outages': '2:4:6', 'seed': 7}
OUTAGE_END = 6.0
LATENCY = 'uavs:\n  latency_steps: 3\n'
# name -> (scenario text (None: none) or file, loop_data.run keyword arguments)
RUNS = {
    'paper': (None, {'duration': 45.0}),
    'ring6': ('graph: ring\n', {'n': 6, 'duration': 21.0}),
    'ring12': ('graph: ring\n', {'n': 12, 'duration': 21.0}),
    'event': (None, {'duration': 30.0}),
    'delay_loss': (None, {'duration': 15.0, 'comm': {'delay': 0.1, 'loss': 0.3, 'seed': 7}}),
    'radio': (None, {'duration': 15.0, 'comm': COMM_RADIO}),
    'loss_rate': (None, {'duration': 30.0, 'comm': {'threshold': 0, 'loss': 0.3, 'delay': 0.02, 'seed': 7}}),
    'latency3': (LATENCY, {'duration': 25.0}),
    'latency6': ('graph: ring\n' + LATENCY, {'n': 6, 'duration': 21.0}),
    'fault_ring6': (os.path.join(ROOT, 'config', 'fault_ring6.yaml'), {}),
    'fault_complete4': (os.path.join(ROOT, 'config', 'fault_complete4.yaml'), {}),
    'pickup3': (PICKUP, {}),
    'pickup6': (PICKUP, {'n': 6}),
    'heavy': (open(PICKUP).read() + '\nload:\n  mass: 30.0\n', {'duration': 40.0}),   # 30 kg: cannot be lifted
}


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
        data = loop_data.run(scenario=scenario, **kw)
    return data, bagmetrics.compute_metrics(data)


def _analytic_tension(n):
    """m_l |g e3 - a| / (N sin mu): the mean wire tension in cruise at 3 m/s on R = 10 m."""
    return 1.0 * math.hypot(9.81, 3.0 ** 2 / 10.0) / (n * math.sin(math.radians(60.0)))


# ------------------------------------------------------------------ the paper's mission (was test_e2e.py)
def test_the_papers_mission_meets_every_bound():
    data, m = run('paper')
    assert data['t'][-1] == pytest.approx(45.0, abs=0.011) and len(data['ids']) == 3
    assert failed(m, TARGETS['paper']) == []
    assert m['tension_mean_cruise'] == pytest.approx(_analytic_tension(3), rel=TARGETS['analytic_tension_rel'])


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
    assert failed(m, TARGETS['large_team_samples']) == []
    assert failed(m, TARGETS['large_team']) == []
    t, slack = data['t'], data['slack_transitions']
    assert int(slack[-1] - slack[t <= 2.0][-1]) == 0
    if n == 12:
        assert m['tension_mean_cruise'] == pytest.approx(_analytic_tension(12), rel=TARGETS['analytic_tension_rel'])


# ------------------------------------------------------------------ the radio (was test_comm.py)
def test_event_triggered_broadcasting_is_sparse_and_coordinated():
    _, m = run('event')
    assert len(m['gamma_messages_per_s_cruise']) == 3
    assert failed(m, TARGETS['event_triggered']) == []


def test_delay_and_loss_with_the_papers_gains_stays_coordinated():
    """0.1 s of delay and 30 % loss on every link, the default scenario (K1 = K2 = 30): the
    neighbour estimate of cpf_agent.estimate is stable for every delay."""
    _, m = run('delay_loss')
    assert failed(m, TARGETS['coordinated']) == []
    assert sum(m['agent_gammas_dropped'].values()) > 0


def test_jitter_bursts_and_an_outage_are_recovered_from():
    data, m = run('radio')
    _, after = run('radio', t_settle=OUTAGE_END + 5.0)
    assert failed(m, TARGETS['coordinated']) == [] and failed(after, TARGETS['coordinated']) == []
    # the outage of UAV 2 took every broadcast it made in [4, 6) s: its neighbours booked them dropped
    tags = data['gamma'][2]['step']
    n_out = int(np.sum((tags >= 400) & (tags < 600)))
    assert n_out >= 4                                       # at least the heartbeats
    for i in (1, 3):
        st = data['status'][i]
        at = lambda t: st['gammas_dropped'][np.searchsorted(st['t'], t, side='right') - 1]  # noqa: E731
        assert at(7.0) - at(4.0) >= n_out, (i, at(4.0), at(7.0), n_out)


def test_link_loss_drops_gammas_at_the_loss_rate():
    loss = RUNS['loss_rate'][1]['comm']['loss']
    _, m = run('loss_rate')
    for i in (1, 2, 3):
        dropped, received = m['agent_gammas_dropped'][i], m['agent_gammas_received'][i]
        n = dropped + received
        assert n > TARGETS['loss_samples_min']
        assert abs(dropped - loss * n) < TARGETS['loss_sigmas'] * math.sqrt(n * loss * (1 - loss)), (i, dropped, n)
    assert failed(m, _take('coordination_error_max', 'wire_residual_max')) == []


# ------------------------------------------------------------------ latency (was test_latency.py, lockstep)
def test_three_steps_of_latency_n3_holds_the_papers_bounds():
    _, m = run('latency3')
    assert m['command_latency'] == {1: 3, 2: 3, 3: 3} and m['command_age_max'] == 3
    assert failed(m, TARGETS['latency']) == []


def test_three_steps_of_latency_n6_ring_holds_the_large_team_bounds():
    _, m = run('latency6')
    assert set(m['command_latency'].values()) == {3} and len(m['command_latency']) == 6
    assert failed(m, TARGETS['latency']) == []


# ------------------------------------------------------------------ losing a vehicle (was test_faults.py)
def _check_loss(m, n, lost, kind, t_loss):
    f = m['fault']
    assert [(x['uav'], x['kind']) for x in f['losses']] == [(lost, kind)]
    assert f['losses'][0]['t'] == pytest.approx(t_loss, abs=1e-9)
    assert f['survivors'] == n - 1
    assert failed(m, TARGETS['fault']) == []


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
    # GROUND_TARGETS (agents_agree, final_phase DONE, snatch, drag, swing, touchdown, set-down,
    # landing, residual) and the issue-6 bounds of TRANSPORT
    assert [row for row in bagmetrics.ground_acceptance_table(g) if not row[4]] == []
    assert failed(m, TARGETS['ground_extra']) == []
    if n == 6:                                   # issue 14 (the larger teams)
        assert failed(m, TARGETS['ground_large_team']) == []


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

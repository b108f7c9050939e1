"""Losing a vehicle in flight (issue 21), from recorded bags of the real system.

* The targets, lockstep, whole missions (config/fault_ring6.yaml: a ring of 6, UAV 3's hook
  releases at 20 s; config/fault_complete4.yaml: 4 UAVs, every one talking to every other, UAV 2's
  agent dies at 20 s and its failsafe releases the hook 0.5 s later): the load's path error stays
  < 0.5 m and is < 0.05 m from 10 s after the loss, no wire goes slack, the cruise tension spread
  from 10 s after is < 2 %, and the team completes the mission with N - 1.
* Two lockstep runs with the same fault are identical field by field.
* Bad fault requests to /cpf/inject_fault (scripts/inject_fault.sh) are refused with the reason
  and counted; a good one releases the hook at the time it asked for.
"""
import re
import subprocess

import numpy as np
import pytest

from cpf_tools import bagmetrics
from cpf_testutil import assert_identical_runs
from launchutil import ROOT, Launch, Listener, recorded_run

pytestmark = pytest.mark.system


def _run(tmp_path, name, args, timeout=900):
    return recorded_run(tmp_path, name, ['--compose-agents', *args], timeout)


def _check_target(m, n, lost, kind, t_loss):
    f = m['fault']
    print(f'{n} -> {n - 1}: load path error peak {f["load_path_error_peak"]:.3g} m, from 10 s after '
          f'{f["load_path_error_after"]:.3g} m, slack {f["slack_transitions_after_2s"]}, cruise spread after '
          f'{f["tension_spread_cruise_after"]:.3g}, peak tension {f["tension_peak_transition"]:.3g} N '
          f'(share {f["tension_share_after"]:.3g} N), coordination after {f["coordination_error_after"]:.3g} m')
    assert [(x['uav'], x['kind']) for x in f['losses']] == [(lost, kind)]
    assert f['losses'][0]['t'] == pytest.approx(t_loss, abs=1e-9)
    assert f['survivors'] == n - 1 and f['completed']
    assert f['load_path_error_peak'] < 0.5 and f['load_path_error_after'] < 0.05
    assert f['slack_transitions_after_2s'] == 0 and m['slack_transitions'] == 0
    assert f['tension_spread_cruise_after'] < 0.02
    assert f['coordination_error_after'] < 0.01
    assert f['tension_peak_ratio'] < bagmetrics.FAULT_TENSION_BOUND
    assert m['wire_residual_max'] < 1e-6 and m['model_breaks'] == 0
    assert m['rejected_commands'] == 0 and f['rejected_faults'] == 0


def test_a_ring_of_six_loses_uav_3_and_five_complete_the_mission(tmp_path):
    data, m, out = _run(tmp_path, 'ring6', ['--config', 'config/fault_ring6.yaml'])
    _check_target(m, 6, 3, 'release', 20.0)
    assert data['released'][-1].tolist() == [False, False, True, False, False, False]
    assert 'LOST: UAV 3' in out


def test_four_lose_uav_2_to_a_dead_agent_and_three_complete_the_mission(tmp_path):
    data, m, out = _run(tmp_path, 'complete4', ['--config', 'config/fault_complete4.yaml'])
    _check_target(m, 4, 2, 'failsafe', 20.5)            # agent dead at 20 s, held 0.5 s, released
    assert m['stale_commands'] == 50                    # the 50 steps its command was held


def test_two_lockstep_runs_with_the_same_fault_are_identical(tmp_path):
    args = ['--config', 'config/fault_complete4.yaml', '--fault', '2:agent_dies:3', '--duration', '7']
    a, ma, _ = _run(tmp_path, 'a', args)
    b, _, _ = _run(tmp_path, 'b', args)
    assert ma['fault']['losses'] == [{'uav': 2, 't': pytest.approx(3.5), 'kind': 'failsafe'}]
    assert_identical_runs(a, b)
    for key in ('released', 'fault', 'released_at'):
        assert np.array_equal(a[key], b[key]), key


def _inject(*args):
    r = subprocess.run(['bash', 'scripts/inject_fault.sh', *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, stdin=subprocess.DEVNULL)
    return r.returncode, r.stdout + r.stderr


def test_bad_fault_requests_are_refused_and_counted_and_a_good_one_is_carried_out(tmp_path):
    bag = tmp_path / 'req' / 'bag'
    run = Launch(tmp_path / 'req', ['--realtime', '--duration', '36', '--record', str(bag)])
    lis = Listener()
    try:
        run.wait_running()
        lis.spin_until(lambda: lis.t() >= 2.0, 120, 'sim time 2 s')
        t_rel = float(int(lis.t()) + 20)                   # a whole number of steps ahead
        rc, text = _inject('2', 'release', '--at', f'{t_rel:g}')      # a good one first: each call takes seconds
        assert rc == 0 and 'accepted: UAV 2 release' in text, text
        refused = [(('7', 'release'), 'unknown UAV 7: the team has UAVs 1..3'),
                   (('1', 'explode'), "unknown kind 'explode': one of release, agent_dies"),
                   (('1', 'release', '--at', '0.5'), '0.5 s is in the past'),
                   (('2', 'agent_dies', '--at', '1000'), 'UAV 2 already has a fault: one per UAV'),
                   (('3', 'agent_dies', '--at', '1000'), 'a fault on UAV 3 would leave one UAV to carry the load')]
        for args, reason in refused:
            rc, text = _inject(*args)
            assert rc == 1 and f'refused: {reason}' in text, text
        assert '(5 requests refused so far)' in text
        assert run.wait(180) == 0, run.output()[-3000:]
    finally:
        lis.close()
        run.close()
    data = bagmetrics.load_bag(str(bag))
    assert int(data['rejected_faults'][-1]) == 5
    k = int(np.argmax(data['released'][:, 1]))
    assert data['released'][k - 1].tolist() == [False, False, False]
    assert data['t'][k] == pytest.approx(t_rel, abs=1e-9) and data['released_at'][-1][1] == pytest.approx(t_rel)
    assert not data['released'][-1][0] and not data['released'][-1][2]
    assert re.search(r'fault request refused \(UAV 7', run.log('sim'))


def test_a_scenario_with_a_bad_fault_is_refused_with_the_key(tmp_path):
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text('faults:\n  - {uav: 2, at: 5, kind: release}\n  - {uav: 2, at: 9, kind: agent_dies}\n')
    r = subprocess.run(['bash', 'scripts/launch.sh', '--config', str(cfg), '--duration', '1'], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert 'faults[1].uav: UAV 2 already has a fault: one per UAV' in r.stderr

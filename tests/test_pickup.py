"""From the ground and back (issue 22), from recorded bags of the real system.

config/pickup.yaml, lockstep, whole missions, N = 3 and N = 6 (a ring): the load starts on the
ground below the start of the paper's circle and the UAVs on pads around it; TAKEOFF,
PRETENSION, LIFT, TRANSPORT, LOWER, RELEASE, LAND (cpf_core.phases). The targets, from the bag
alone (cpf_tools.bagmetrics.ground_metrics):

* the snatch: no wire's peak tension from PRETENSION to the end of LIFT above 1.3 x its designed
  share at hover;
* the load moves less than 5 cm horizontally before it leaves the ground;
* its swing from the vertical of the formation's centre stays below 5 deg during LIFT;
* it touches down at < 0.3 m/s, within 0.2 m of the set-down point; the UAVs land at < 0.5 m/s;
* TRANSPORT meets the issue-6 bounds (N = 3) and the issue-14 bounds (N = 6);
* every agent reports the same phases at the same times, and two lockstep runs are identical
  field by field.

A load too heavy to lift holds the team (PHASE_HOLD) with the reason, the tensions ramped to 0.
"""
import os
import subprocess

import pytest

from cpf_core.phases import DONE, HOLD, PHASE_NAMES
from cpf_tools import bagmetrics
from cpf_testutil import assert_identical_runs
from launchutil import ROOT, recorded_run

pytestmark = pytest.mark.system

ORDER = ['TAKEOFF', 'PRETENSION', 'LIFT', 'TRANSPORT', 'LOWER', 'RELEASE', 'LAND', 'DONE']


def _run(tmp_path, name, args, timeout=1200, config='config/pickup.yaml'):
    return recorded_run(tmp_path, name, ['--compose-agents', '--config', str(config), *args], timeout)


def _check_targets(m, n):
    g = m['ground']
    print(f'N = {n}: ' + ', '.join(f'{k} {g[k]}' for k in (
        'snatch_ratio', 'liftoff_drag', 'lift_swing_max_deg', 'touchdown_speed', 'set_down_error',
        'uav_landing_speed_max')))
    assert [PHASE_NAMES[p] for _, p, _ in g['phases']] == ORDER and g['agents_agree']
    assert g['final_phase'] == 'DONE' and g['hold_reason'] == ''
    fails = [row for row in bagmetrics.ground_acceptance_table(g) if not row[4]]
    assert not fails, fails
    assert g['snatch_ratio'] <= 1.3
    assert g['liftoff_drag'] < 0.05
    assert g['lift_swing_max_deg'] < 5.0
    assert g['touchdown_speed'] < 0.3 and g['set_down_error'] < 0.2
    assert g['uav_landing_speed_max'] < 0.5
    assert g['max_constraint_residual'] < 1e-6 and g['model_breaks'] == 0
    tr = g['transport']
    if n == 3:
        assert not bagmetrics.check_acceptance(tr), bagmetrics.check_acceptance(tr)
    else:                                   # issue 14 (tests/test_large_teams.py)
        assert tr['tension_spread_cruise_max'] < 0.02 and tr['tension_spread_accel_max'] < 0.05
        assert tr['slack_transitions_after_2s'] == 0
    assert m['rejected_commands'] == 0


@pytest.fixture(scope='module')
def three(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('pickup3')
    return _run(tmp, 'a', []), _run(tmp, 'b', [])


def test_three_lift_the_load_fly_the_circle_set_it_down_and_land(three):
    (data, m, out), _ = three
    _check_targets(m, 3)
    assert 'DONE' in out


def test_two_lockstep_pickups_are_identical_field_by_field(three):
    (a, _, _), (b, _, _) = three
    assert_identical_runs(a, b)
    for key in ('load_on_ground', 'uav_on_ground', 'load_normal_force', 'contact_events'):
        assert (a[key] == b[key]).all(), key


def test_six_in_a_ring_do_the_same(tmp_path):
    data, m, out = _run(tmp_path, 'six', ['--uavs', '6'])
    _check_targets(m, 6)


def test_a_load_too_heavy_to_lift_holds_the_team_with_the_reason(tmp_path):
    # 30 kg: three 4 kg UAVs with 120 N of thrust each cannot lift it (3 x 120 N < (12 + 30) g)
    heavy = tmp_path / 'heavy.yaml'
    heavy.write_text(open(os.path.join(ROOT, 'config', 'pickup.yaml')).read() + '\nload:\n  mass: 30.0\n')
    data, m, out = _run(tmp_path, 'heavy', ['--duration', '40'], timeout=600, config=heavy)
    g = m['ground']
    assert g['final_phase'] == 'HOLD'
    assert g['hold_reason'].startswith('LIFT stopped: the load is still on the ground')
    assert 'HOLD' in out
    assert bool(data['load_on_ground'][-1]) and not data['uav_on_ground'][-1].any()
    # the safe state: backed off to the pick-up pose, wires slack, hovering
    assert not data['taut'][-1].any() and data['tension'][-1].max() == 0.0
    assert abs(data['uav_vel'][-1]).max() < 0.01 and m['model_breaks'] == 0


@pytest.mark.parametrize('text, message', [
    ('ground: {height: 0.0}\n', 'ground.friction: is required (the ground has no default)'),
    ('ground: {height: 0.0, friction: 0.5}\nphases: {lift_time: -2}\n', 'phases.lift_time: must be > 0, got -2'),
])
def test_a_bad_ground_or_phase_setting_is_refused_with_the_key(tmp_path, text, message):
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text(text)
    r = subprocess.run(['bash', 'scripts/launch.sh', '--config', str(cfg), '--duration', '1'], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert message in r.stderr

"""From the ground and back (issue 22), from recorded bags of the real system.

The targets of config/pickup.yaml over whole missions, N = 3 and N = 6 (a ring): the snatch, the
drag before lift-off, the swing in LIFT, the touchdown, the set-down, the landing, TRANSPORT's
bounds, every agent reporting the same phases, and a load too heavy to lift holding the team with
the tensions ramped to 0, are checked on the in-process loop (tests/test_targets_*.py), whose data a
lockstep bag of the pickup gives field by field (tests/test_loop_data_equals_bag.py, 15 s).

Here: a short run with a load too heavy to lift (the HOLD, as the monitor reports it) and bad
ground or phase settings refused with the key.
"""
import os
import subprocess

import pytest

from cpf_core.phases import PHASE_NAMES
from cpf_tools import loop_data
from launchutil import ROOT, recorded_run
from test_loop_data_equals_bag import diff

pytestmark = pytest.mark.system


def _run(tmp_path, name, args, timeout=1200, config='config/pickup.yaml'):
    return recorded_run(tmp_path, name, ['--compose-agents', '--config', str(config), *args], timeout)


HEAVY_DURATION = 16.0    # [s sim]: TAKEOFF, PRETENSION, LIFT, and the HOLD from 14.65 s


def test_a_load_too_heavy_to_lift_holds_the_team_and_the_monitor_says_why(tmp_path):
    """30 kg (three 4 kg UAVs with 120 N of thrust each cannot lift it): LIFT times out and the
    team holds; the monitor warns of the HOLD at once with its reason and lists the phases in its
    summary, and the bag is the in-process loop's data of the same run, field by field."""
    heavy = tmp_path / 'heavy.yaml'
    heavy.write_text(open(os.path.join(ROOT, 'config', 'pickup.yaml')).read() + '\nload:\n  mass: 30.0\n')
    data, m, out = _run(tmp_path, 'heavy', ['--duration', f'{HEAVY_DURATION:g}'], timeout=600, config=heavy)
    g = m['ground']
    assert [PHASE_NAMES[p] for _, p, _ in g['phases']] == ['TAKEOFF', 'PRETENSION', 'LIFT', 'HOLD']
    t_hold, _, reason = g['phases'][-1]
    assert reason.startswith('LIFT stopped: the load is still on the ground')
    assert f'[monitor] WARNING at t = {t_hold:.2f} s: HOLD: {reason}' in out, out[-3000:]
    assert f'HOLD from {t_hold:.2f} s: {reason}' in out, out[-3000:]
    loop = loop_data.run(scenario=str(heavy), duration=HEAVY_DURATION)
    assert diff(data, loop) == []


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

"""From the ground and back (issue 22): what is left to check on the real system.

The targets of config/pickup.yaml over whole missions, N = 3 and N = 6 (a ring): the snatch, the
drag before lift-off, the swing in LIFT, the touchdown, the set-down, the landing, TRANSPORT's
bounds, every agent reporting the same phases, and a load too heavy to lift holding the team with
the tensions ramped to 0, are checked on the in-process loop (tests/test_targets_*.py), whose data a
lockstep bag of the pickup gives field by field (tests/test_loop_data_equals_bag.py, 15 s).

The monitor's warning of a HOLD, with its reason, is checked on the in-process run of the load too
heavy to lift (tests/test_targets_pickup.py, RunWatch fed its statuses). Here: bad ground or phase
settings refused with the key, by launch.sh.
"""
import subprocess

import pytest

from launchutil import ROOT

pytestmark = pytest.mark.system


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

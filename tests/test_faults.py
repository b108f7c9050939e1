"""Losing a vehicle in flight (issue 21), from recorded bags of the real system.

* The targets over whole missions (config/fault_ring6.yaml, config/fault_complete4.yaml: the load's
  path error, no wire slack, the cruise tension spread, the team completing with N - 1) are
  checked on the in-process loop (tests/test_targets_*.py); a short launch with faults given on the
  command line (a dead agent, its failsafe's release, a released hook, the monitor's warnings) is
  the in-process loop's data field by field (tests/test_loop_data_equals_bag.py).
* Bad fault requests to /cpf/inject_fault (scripts/inject_fault.sh) are refused with the reason
  and counted; a good one releases the hook at the time it asked for.
"""
import re
import subprocess

import numpy as np
import pytest

from cpf_tools import bagmetrics
from launchutil import ROOT, Launch, Listener

pytestmark = pytest.mark.system


def _inject(*args):
    r = subprocess.run(['bash', 'scripts/inject_fault.sh', *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, stdin=subprocess.DEVNULL)
    return r.returncode, r.stdout + r.stderr


def _inject_together(calls):
    """The calls of inject_fault.sh, all at once (each takes seconds): [(exit code, output)] in order."""
    procs = [subprocess.Popen(['bash', 'scripts/inject_fault.sh', *args], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL) for args in calls]
    try:
        return [(p.wait(60), p.stdout.read()) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(10)
            p.stdout.close()


REFUSED = [(('7', 'release'), 'unknown UAV 7: the team has UAVs 1..3'),
           (('1', 'explode'), "unknown kind 'explode': one of release, agent_dies"),
           (('1', 'release', '--at', '0.5'), '0.5 s is in the past'),
           (('2', 'agent_dies', '--at', '1000'), 'UAV 2 already has a fault: one per UAV'),
           (('3', 'agent_dies', '--at', '1000'), 'a fault on UAV 3 would leave one UAV to carry the load')]


def test_bad_fault_requests_are_refused_and_counted_and_a_good_one_is_carried_out(tmp_path):
    """A good request first (10 s ahead), then five bad ones at once: each is refused with its
    reason, the sim counts each once (the replies say 1 to 5 refused so far, one each), and the
    hook is released at the time asked for."""
    bag = tmp_path / 'req' / 'bag'
    run = Launch(tmp_path / 'req', ['--realtime', '--duration', '22', '--record', str(bag)])
    lis = Listener()
    try:
        run.wait_running()
        lis.spin_until(lambda: lis.t() >= 2.0, 120, 'sim time 2 s')
        t_rel = float(int(lis.t()) + 10)                   # a whole number of steps ahead
        rc, text = _inject('2', 'release', '--at', f'{t_rel:g}')      # a good one first: each call takes seconds
        assert rc == 0 and 'accepted: UAV 2 release' in text, text
        answers = _inject_together([args for args, _ in REFUSED])
        for (args, reason), (rc, text) in zip(REFUSED, answers):
            assert rc == 1 and f'refused: {reason}' in text, (args, text)
        counts = sorted(int(re.search(r'\((\d+) requests? refused so far\)', text).group(1)) for _, text in answers)
        assert counts == [1, 2, 3, 4, 5], answers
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

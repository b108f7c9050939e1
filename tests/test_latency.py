"""Latency between a state and its command (issue 20), from recorded bags of the real system.

* Lockstep with a state-to-command latency of 3 steps (30 ms) on every UAV (``--latency 3``): the
  command for state k acts from step k + 3 (cpf_sim.commands), the agents predict their UAV over
  those steps (cpf_agent.latency). Its targets (N = 3: the paper scenario's bounds; N = 6 on a
  ring: the large-team bounds) are checked on the in-process loop (tests/test_targets_*.py), whose
  data a lockstep bag with ``--latency 3`` gives field by field (tests/test_loop_data_equals_bag.py).
* Realtime with an agent slowed on purpose (``--slow-agent 2:0.02``: 20 ms more per answer, twice
  the physics step): under the default policy (pace) the sim waits for the late commands, so
  none acts late, the wires stay taut, and the live line, the summary and the bag say that
  realtime ran below 1x; under ``--realtime-policy stop`` the run ends with exit code 4 and the
  reason.
"""
import re

import pytest

from cpf_tools import targets

from launchutil import Launch, recorded_run

pytestmark = pytest.mark.system
SLOW = ['--slow-agent', '2:0.02']


def _run(tmp_path, name, args, duration, timeout=600):
    return recorded_run(tmp_path, name, ['--duration', duration, *args], timeout)


def test_a_slow_agent_in_realtime_is_waited_for_and_reported(tmp_path):
    data, m, out = _run(tmp_path, 'slow', ['--realtime', *SLOW], '2', timeout=300)
    steps = int(data['step'][-1])
    assert steps == 200
    # every step from the first one waited for the slow agent's command: none acted late
    assert m['paced_steps'] >= 0.9 * steps
    # none late, stale or aged; below 1x (20 ms per answer cannot keep 10 ms steps); no slack
    assert targets.check(m, targets.PACED) == []
    assert m['agent_compute_time_max'][2] >= 0.02
    # live (launch.sh --quiet: the monitor's one warning) and in the summary
    assert re.search(r'\[monitor\] WARNING at t = [0-9.]+ s: LATE: 0 commands, \d+ paced steps', out), out[-2000:]
    assert re.search(r'paced steps \d+ \(realtime ran below 1x to keep every command on time\)', out), out[-2000:]


def test_a_slow_agent_under_the_stop_policy_ends_the_run_with_the_reason(tmp_path):
    run = Launch(tmp_path / 'stop', ['--duration', '2', '--realtime', '--realtime-policy', 'stop', *SLOW])
    try:
        rc = run.wait(300)
    finally:
        run.close()
    out = run.output()
    assert rc == 4, out[-3000:]
    # UAV 2 is among the late (on a busy machine the others may be late at the first steps too)
    assert re.search(r'realtime is late at step \d+ .*no command yet from UAV\(s\) (\d+ for state \d+ \(newest: '
                     r'state \d+\), )*2 for state \d+', out), out[-3000:]

"""Latency between a state and its command (issue 20), from recorded bags of the real system.

* Lockstep with a state-to-command latency of 3 steps (30 ms) on every UAV (``--latency 3``): the
  command for state k acts from step k + 3 (cpf_sim.commands), the agents predict their UAV over
  those steps (cpf_agent.latency). N = 3 holds the paper scenario's bounds (tests/test_e2e.py),
  and N = 6 on a ring the large-team bounds (tests/test_large_teams.py); two N = 3 runs are
  identical field by field.
* Realtime with an agent slowed on purpose (``--slow-agent 2:0.02``: 20 ms more per answer, twice
  the physics step): under the default policy (pace) the sim waits for the late commands, so
  none acts late, the wires stay taut, and the live line, the summary and the bag say that
  realtime ran below 1x; under ``--realtime-policy stop`` the run ends with exit code 4 and the
  reason.
"""
import re

import pytest

from cpf_testutil import assert_identical_runs
from launchutil import Launch, recorded_run

pytestmark = pytest.mark.system
LATENCY = '3'
DURATION = '25'        # [s sim]: the acceleration (to t ~ 18 s) and the start of the cruise
LARGE = '21'           # [s sim]: as tests/test_large_teams.py
SLOW = ['--slow-agent', '2:0.02']


def _run(tmp_path, name, args, duration, timeout=600):
    return recorded_run(tmp_path, name, ['--duration', duration, *args], timeout)


def test_three_steps_of_latency_n3_holds_the_paper_bounds_and_is_deterministic(tmp_path):
    a, m, _ = _run(tmp_path, 'a', ['--latency', LATENCY], DURATION)
    b, _, _ = _run(tmp_path, 'b', ['--latency', LATENCY], DURATION)
    assert_identical_runs(a, b)
    assert m['command_latency'] == {1: 3, 2: 3, 3: 3}
    assert m['command_age_max'] == 3 and m['late_commands'] == 0
    assert m['coordination_error_max'] < 0.01
    assert m['path_error_max'] < 0.05
    assert m['tension_spread_accel_max'] < 0.05 and m['tension_spread_cruise_max'] < 0.02
    assert m['slack_transitions_after_2s'] == 0 and m['wire_residual_max'] < 1e-6
    print(f'latency 3, N = 3: coordination {m["coordination_error_max"]:.3g} m, path {m["path_error_max"]:.3g} m, '
          f'spread accel {m["tension_spread_accel_max"]:.3g}, cruise {m["tension_spread_cruise_max"]:.3g}')


def test_three_steps_of_latency_n6_ring_holds_the_large_team_bounds(tmp_path):
    data, m, _ = _run(tmp_path, 'n6', ['--latency', LATENCY, '--uavs', '6', '--graph', 'ring',
                                       '--compose-agents'], LARGE, timeout=900)
    assert set(m['command_latency'].values()) == {3} and m['late_commands'] == 0
    assert m['tension_spread_cruise_max'] < 0.02 and m['tension_spread_accel_max'] < 0.05
    assert m['slack_transitions_after_2s'] == 0 and m['wire_residual_max'] < 1e-6
    assert m['coordination_error_max'] < 0.01 and m['path_error_max'] < 0.05
    print(f'latency 3, N = 6 ring: coordination {m["coordination_error_max"]:.3g} m, path '
          f'{m["path_error_max"]:.3g} m, spread accel {m["tension_spread_accel_max"]:.3g}')


def test_a_slow_agent_in_realtime_is_waited_for_and_reported(tmp_path):
    data, m, out = _run(tmp_path, 'slow', ['--realtime', *SLOW], '4', timeout=300)
    steps = int(data['step'][-1])
    assert steps == 400
    # every step from the first one waited for the slow agent's command: none acted late
    assert m['paced_steps'] >= 0.9 * steps and m['late_commands'] == 0 and m['stale_commands'] == 0
    assert m['command_age_max'] == 0
    assert m['real_time_factor'] < 0.9                  # 20 ms per answer cannot keep 10 ms steps
    assert m['slack_transitions'] == 0 and m['wire_residual_max'] < 1e-6
    assert m['agent_compute_time_max'][2] >= 0.02
    # live (launch.sh --quiet: the monitor's one warning) and in the summary
    assert re.search(r'\[monitor\] WARNING at t = [0-9.]+ s: LATE: 0 commands, \d+ paced steps', out), out[-2000:]
    assert re.search(r'paced steps \d+ \(realtime ran below 1x to keep every command on time\)', out), out[-2000:]


def test_a_slow_agent_under_the_stop_policy_ends_the_run_with_the_reason(tmp_path):
    run = Launch(tmp_path / 'stop', ['--duration', '4', '--realtime', '--realtime-policy', 'stop', *SLOW])
    try:
        rc = run.wait(300)
    finally:
        run.close()
    out = run.output()
    assert rc == 4, out[-3000:]
    assert re.search(r'realtime is late at step \d+ .*no command yet from UAV\(s\) 2 for state \d+', out), out[-3000:]

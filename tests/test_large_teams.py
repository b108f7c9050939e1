"""Tension sharing in larger teams (issue 14), measured from recorded bags of the real system.

scripts/launch.sh --uavs N --graph ring --record, lockstep, the rescaled team starting 0.25 m apart
in gamma between neighbours (cpf_core.scenario.RESCALED_GAMMA_SPREAD). The run is cut after 21 s:
it covers the acceleration after t = 5 s and the start of the cruise (from t ~ 18 s; the cruise
window is trimmed by 1 s at both ends). The metrics come from the bag alone (cpf_tools.bagmetrics).
"""
import math
import os

import pytest

from cpf_core.scenario import RESCALED_GAMMA_SPREAD
from cpf_tools import bagmetrics
from launchutil import Launch

pytestmark = pytest.mark.system

DURATION = 21.0       # [s] acceleration after 5 s and 1 s of cruise (after the trim)
RUN_TIMEOUT = 900.0   # [s wall] a deadline, not a timing assertion


def _launch(tmp, n):
    """Run launch.sh to its end (tests/launchutil.Launch: every process of the run is cleaned up)."""
    bag = os.path.join(tmp, f'n{n}_bag')
    run = Launch(os.path.join(tmp, f'n{n}'), ['--uavs', str(n), '--graph', 'ring', '--record', bag,
                                              '--duration', str(DURATION), '--compose-agents'])
    try:
        rc = run.wait(RUN_TIMEOUT)
    finally:
        run.close()
    assert rc == 0, f'launch.sh exited {rc}:\n{run.output()[-3000:]}'
    return bag


@pytest.fixture(scope='module', params=[6, 12])
def team(request, tmp_path_factory):
    n = request.param
    data = bagmetrics.load_bag(_launch(str(tmp_path_factory.mktemp(f'large{n}')), n))
    return n, data, bagmetrics.compute_metrics(data)


def test_the_team_starts_a_quarter_metre_apart(team):
    n, data, m = team
    assert RESCALED_GAMMA_SPREAD == 0.25
    assert [f['gamma0'] for f in data['mission']['formation']] == [0.25 * (k % 2) for k in range(n)]


def test_every_wire_carries_its_share(team):
    n, data, m = team
    assert m['cruise_samples'] > 50 and m['accel_samples'] > 500
    assert m['tension_spread_cruise_max'] < 0.02
    assert m['tension_spread_accel_max'] < 0.05
    if n == 12:
        # m_l |g e3 - a| / (N sin mu) at 3 m/s on R = 10 m
        expected = 1.0 * math.hypot(9.81, 3.0 ** 2 / 10.0) / (n * math.sin(math.radians(60.0)))
        assert m['tension_mean_cruise'] == pytest.approx(expected, rel=0.01)


def test_no_wire_goes_slack_after_2_s(team):
    n, data, m = team
    t, slack = data['t'], data['slack_transitions']
    after = int(slack[-1] - slack[t <= 2.0][-1])
    assert after == 0
    assert m['wire_residual_max'] < 1e-6

"""gamma over a link a radio can carry (event-triggered broadcasting, delay, jitter, loss, bursts,
outages), measured from recorded bags of the real multi-process system in lockstep.

* Two runs are identical field by field, for the default settings (config/paper.yaml, comm:),
  for delay + loss, and for jitter + Gilbert-Elliott bursts + an outage; each stays coordinated
  (after 5 s, and from 5 s after the outage ends) with the paper's gains.
* The default sends at most 10 gamma messages per agent per second in cruise.
* The gammas the link model drops match the loss rate within binomial bounds.
"""
import math

import numpy as np
import pytest

from cpf_tools import bagmetrics
from cpf_testutil import assert_identical_runs as _identical
from launchutil import Launch

pytestmark = pytest.mark.system
DURATION = '30'          # [s sim]: start-up, acceleration (to t = 18 s) and 10 s of cruise
SHORT = '15'             # [s sim]: the transient, and 10 s after it
RADIO = ['--comm-delay', '0.05', '--comm-jitter', '0.15', '--comm-loss', '0.3', '--comm-burst', '0.2',
         '--comm-outage', '2:4:6', '--comm-seed', '7']
OUTAGE_END = 6.0


def _run(tmp_path, name, args, duration=DURATION, settle=5.0):
    run = Launch(tmp_path / name, ['--duration', duration, '--record', str(tmp_path / name / 'bag'), *args])
    try:
        assert run.wait(300) == 0, run.output()[-3000:]
    finally:
        run.close()
    data = bagmetrics.load_bag(str(tmp_path / name / 'bag'), read_commands=True)
    return data, bagmetrics.compute_metrics(data, t_settle=settle)


def test_event_triggered_lockstep_is_deterministic_sparse_and_coordinated(tmp_path):
    a, ma = _run(tmp_path, 'a', [])
    b, _ = _run(tmp_path, 'b', [])
    _identical(a, b)
    rates = ma['gamma_messages_per_s_cruise']
    assert len(rates) == 3 and all(r <= 10.0 for r in rates.values()), rates
    assert all(r <= 10.0 for r in ma['gamma_messages_per_s'].values()), ma['gamma_messages_per_s']
    assert ma['coordination_error_max'] <= 2e-3 and ma['path_error_max'] < 0.05
    assert ma['wire_residual_max'] < 1e-6
    print(f'event-triggered: gamma/s per agent {ma["gamma_messages_per_s"]} (cruise {rates}), coordination '
          f'error {ma["coordination_error_max"]:.3g} m, path error {ma["path_error_max"]:.3g} m')


def test_delay_and_loss_with_the_papers_gains_is_deterministic_and_coordinated(tmp_path):
    """0.1 s of delay and 30 % loss on every link, the default scenario (K1 = K2 = 30): the
    neighbour estimate of cpf_agent.estimate is stable for every delay. Two runs are identical
    (they differed from step 2 on when a delayed lost gamma left the choice to DDS timing)."""
    args = ['--comm-delay', '0.1', '--comm-loss', '0.3', '--comm-seed', '7']
    a, ma = _run(tmp_path, 'dl_a', args, SHORT)
    b, _ = _run(tmp_path, 'dl_b', args, SHORT)
    _identical(a, b)
    assert ma['coordination_error_max'] < 0.01, ma['coordination_error_max']
    assert ma['path_error_max'] < 0.05 and ma['wire_residual_max'] < 1e-6
    assert sum(ma['agent_gammas_dropped'].values()) > 0
    print(f'delay 0.1 s + loss 0.3: coordination error {ma["coordination_error_max"]:.3g} m, path error '
          f'{ma["path_error_max"]:.3g} m')


def test_jitter_bursts_and_an_outage_are_deterministic_and_recovered_from(tmp_path):
    a, ma = _run(tmp_path, 'radio_a', RADIO, SHORT)
    b, _ = _run(tmp_path, 'radio_b', RADIO, SHORT)
    _identical(a, b)
    after = bagmetrics.compute_metrics(a, t_settle=OUTAGE_END + 5.0)
    for m in (ma, after):
        assert m['coordination_error_max'] < 0.01, m['coordination_error_max']
        assert m['path_error_max'] < 0.05 and m['wire_residual_max'] < 1e-6
    # the outage of UAV 2 took every broadcast it made in [4, 6) s: its neighbours booked them dropped
    tags = a['gamma'][2]['step']
    n_out = int(np.sum((tags >= 400) & (tags < 600)))
    assert n_out >= 4                                       # at least the heartbeats
    for i in (1, 3):
        st = a['status'][i]
        at = lambda t: st['gammas_dropped'][np.searchsorted(st['t'], t, side='right') - 1]  # noqa: E731
        assert at(7.0) - at(4.0) >= n_out, (i, at(4.0), at(7.0), n_out)
    print(f'jitter + bursts + outage: coordination error {ma["coordination_error_max"]:.3g} m after 5 s, '
          f'{after["coordination_error_max"]:.3g} m from 5 s after the outage')


def test_link_loss_drops_gammas_at_the_loss_rate(tmp_path):
    loss = 0.3
    _, m = _run(tmp_path, 'lossy', ['--comm-threshold', '0', '--comm-loss', f'{loss}', '--comm-delay', '0.02',
                                    '--comm-seed', '7'])
    for i in (1, 2, 3):
        dropped, received = m['agent_gammas_dropped'][i], m['agent_gammas_received'][i]
        n = dropped + received
        assert n > 1000
        assert abs(dropped - loss * n) < 4 * math.sqrt(n * loss * (1 - loss)), (i, dropped, n)
    assert m['coordination_error_max'] < 0.01, m['coordination_error_max']
    assert m['wire_residual_max'] < 1e-6

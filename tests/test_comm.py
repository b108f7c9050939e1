"""gamma over a link a radio can carry (event-triggered broadcasting, delay and loss), measured
from recorded bags of the real multi-process system in lockstep.

* Two event-triggered runs with the default settings (config/paper.yaml, comm:) are identical
  field by field, send at most 20 gamma messages per agent per second in cruise, and keep the
  coordination error after 5 s under 0.01 m.
* With link delay and loss, the gammas the link model drops match the loss rate within binomial
  bounds, and the run stays coordinated.
"""
import math
import os

import numpy as np
import pytest

from cpf_tools import bagmetrics
from cpf_testutil import ROOT
from launchutil import Launch

pytestmark = pytest.mark.system
DURATION = '30'          # [s sim]: start-up, acceleration (to t = 18 s) and 10 s of cruise


def _run(tmp_path, name, args):
    run = Launch(tmp_path / name, ['--duration', DURATION, '--record', str(tmp_path / name / 'bag'), *args])
    try:
        assert run.wait(300) == 0, run.output()[-3000:]
    finally:
        run.close()
    data = bagmetrics.load_bag(str(tmp_path / name / 'bag'), read_commands=True)
    return data, bagmetrics.compute_metrics(data)


def _arrays(data, prefix=''):
    """{name: array} of every field of a loaded bag (nested series included), for comparison."""
    out = {}
    for k, v in data.items():
        if k in ('recv_ns', 'topics'):          # wall-clock receive times differ between runs
            continue
        if isinstance(v, dict):
            out.update(_arrays(v, f'{prefix}{k}.'))
        elif isinstance(v, np.ndarray):
            out[prefix + k] = v
    return out


def test_event_triggered_lockstep_is_deterministic_sparse_and_coordinated(tmp_path):
    a, ma = _run(tmp_path, 'a', [])
    b, mb = _run(tmp_path, 'b', [])
    fa, fb = _arrays(a), _arrays(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        assert np.array_equal(fa[k], fb[k], equal_nan=True), f'{k} differs between the two runs'
    rates = ma['gamma_messages_per_s_cruise']
    assert len(rates) == 3 and all(r <= 20.0 for r in rates.values()), rates
    assert all(r < 100.0 for r in ma['gamma_messages_per_s'].values())        # not every step
    assert ma['coordination_error_max'] < 0.01 and ma['path_error_max'] < 0.05
    assert ma['wire_residual_max'] < 1e-6
    print(f'event-triggered: gamma/s per agent in cruise {rates}, coordination error '
          f'{ma["coordination_error_max"]:.3g} m, path error {ma["path_error_max"]:.3g} m')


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


def test_delay_and_loss_with_the_delay_tolerant_gains(tmp_path):
    """0.1 s of delay and 30 % loss on every link: with the paper's K1 = K2 = 30 the consensus
    is unstable beyond ~0.05 s (bench/comm_theory.py); config/lossy_radio.yaml's K1 = 2,
    K2 = 10 keep the coordination error after 5 s under 0.01 m."""
    _, m = _run(tmp_path, 'radio', ['--config', os.path.join(ROOT, 'config', 'lossy_radio.yaml')])
    assert m['coordination_error_max'] < 0.01, m['coordination_error_max']
    assert m['path_error_max'] < 0.05 and m['wire_residual_max'] < 1e-6
    assert sum(m['agent_gammas_dropped'].values()) > 0

"""The radio: event-triggered broadcasting, delay and loss, jitter, bursts and an outage, the loss
rate: their targets over whole missions, on the in-process loop's runs (tests/target_runs.py). The
bounds are cpf_tools.targets'; a test restates none."""
import math

import numpy as np
import pytest

from cpf_tools import targets
from target_runs import OUTAGE_END, OUTAGE_START, OUTAGE_UAV, RUNS, digest_test, run

pytestmark = pytest.mark.slow
# the statistical test of the loss rate (not a target of a run): dropped gammas within this many
# standard deviations of the binomial count, over at least this many gammas per agent
LOSS_SIGMAS = 4.0
LOSS_SAMPLES_MIN = 1000


test_the_in_process_loop_reproduces_the_bags_digest = digest_test('radio')


# ------------------------------------------------------------------ the radio (was test_comm.py)
def test_event_triggered_broadcasting_is_sparse_and_coordinated():
    _, m = run('event')
    assert len(m['gamma_messages_per_s_cruise']) == 3
    assert targets.check(m, targets.COMM_EVENT) == []


def test_delay_and_loss_with_the_papers_gains_stays_coordinated():
    """0.1 s of delay and 30 % loss on every link, the default scenario (K1 = K2 = 30): the
    neighbour estimate of cpf_agent.estimate is stable for every delay."""
    _, m = run('delay_loss')
    assert targets.check(m, targets.COMM) == []
    assert sum(m['agent_gammas_dropped'].values()) > 0


def test_jitter_bursts_and_an_outage_are_recovered_from():
    data, m = run('radio')
    _, after = run('radio', t_settle=OUTAGE_END + 5.0)
    assert targets.check(m, targets.COMM) == [] and targets.check(after, targets.COMM) == []
    # the outage of UAV 2 took every broadcast it made in [3, 4) s: its neighbours booked them dropped
    assert OUTAGE_UAV == 2
    tags = data['gamma'][2]['step']
    n_out = int(np.sum((tags >= OUTAGE_START * 100) & (tags < OUTAGE_END * 100)))
    assert n_out >= 2                                       # at least the heartbeats
    for i in (1, 3):
        st = data['status'][i]
        at = lambda t: st['gammas_dropped'][np.searchsorted(st['t'], t, side='right') - 1]  # noqa: E731
        assert at(OUTAGE_END + 1.0) - at(OUTAGE_START) >= n_out, (i, at(OUTAGE_START), at(OUTAGE_END + 1.0), n_out)


def test_link_loss_drops_gammas_at_the_loss_rate():
    loss = RUNS['loss_rate'][1]['comm']['loss']
    _, m = run('loss_rate')
    for i in (1, 2, 3):
        dropped, received = m['agent_gammas_dropped'][i], m['agent_gammas_received'][i]
        n = dropped + received
        assert n > LOSS_SAMPLES_MIN
        assert abs(dropped - loss * n) < LOSS_SIGMAS * math.sqrt(n * loss * (1 - loss)), (i, dropped, n)
    assert targets.check(m, (targets.COORDINATION, targets.RESIDUAL)) == []

"""cpf_core.link: the deterministic link model (delay, jitter, Gilbert-Elliott bursts, outages)."""
import pytest

from cpf_core.link import LinkModel, Outage, arrival, lost, uniform

DT = 0.01


def test_draws_are_a_function_of_seed_sender_receiver_tag():
    assert uniform(1, 1, 2, 5) == uniform(1, 1, 2, 5)
    assert len({uniform(1, 1, 2, 5), uniform(2, 1, 2, 5), uniform(1, 2, 1, 5), uniform(1, 1, 2, 6)}) == 4
    assert all(0.0 <= uniform(7, 1, 2, k) < 1.0 for k in range(1000))


def test_fixed_delay_and_no_loss():
    lk = LinkModel(0.1, 0.0, 0.0, 0.0)
    assert arrival(1, 1, 2, 30, lk, DT) == pytest.approx(0.4)
    assert not any(lost(1, 1, 2, k, lk, DT) for k in range(1000))


def test_jitter_stays_in_its_interval_and_lets_messages_overtake():
    lk = LinkModel(0.02, 0.2, 0.0, 0.0)
    arr = [arrival(3, 1, 2, k, lk, DT) for k in range(2000)]
    delays = [a - k * DT for k, a in enumerate(arr)]
    assert min(delays) >= 0.02 - 1e-12 and max(delays) < 0.22
    assert 0.11 == pytest.approx(sum(delays) / len(delays), abs=0.01)       # uniform: mean in the middle
    overtaken = sum(1 for k in range(1999) if arr[k + 1] < arr[k])
    assert overtaken > 500                                                   # out of order, often


@pytest.mark.parametrize('loss', [0.1, 0.3, 0.5])
def test_independent_loss_rate(loss):
    lk = LinkModel(0.0, 0.0, loss, 0.0)
    n = 20000
    frac = sum(lost(5, 1, 2, k, lk, DT) for k in range(n)) / n
    assert frac == pytest.approx(loss, abs=0.015)


@pytest.mark.parametrize('loss, burst', [(0.1, 0.2), (0.3, 0.1), (0.5, 0.5)])
def test_gilbert_elliott_has_the_long_run_loss_and_the_mean_burst(loss, burst):
    lk = LinkModel(0.0, 0.0, loss, burst)
    n = 100000
    seq = [lost(9, 1, 2, k, lk, DT) for k in range(n)]
    assert sum(seq) / n == pytest.approx(loss, rel=0.15)
    bursts, run = [], 0
    for x in seq:
        if x:
            run += 1
        elif run:
            bursts.append(run)
            run = 0
    assert sum(bursts) / len(bursts) * DT == pytest.approx(burst, rel=0.15)
    # bursty: a loss is far more likely right after a loss than on average
    after = sum(1 for k in range(n - 1) if seq[k] and seq[k + 1]) / max(sum(seq[:-1]), 1)
    assert after == pytest.approx(1.0 - DT / burst, abs=0.02)


def test_the_chain_is_the_same_whatever_order_it_is_asked_in():
    lk = LinkModel(0.0, 0.0, 0.3, 0.2)
    forward = [lost(11, 2, 3, k, lk, DT) for k in range(3000)]
    from cpf_core import link
    link._CHAINS.clear()
    backward = [lost(11, 2, 3, k, lk, DT) for k in reversed(range(3000))][::-1]
    assert forward == backward


def test_outages_of_a_link_and_of_a_uav():
    lk = LinkModel(0.0, 0.0, 0.0, 0.0, outages=(Outage(1.0, 2.0, sender=1, receiver=2), Outage(5.0, 6.0, uav=3)))
    assert not lost(1, 1, 2, 99, lk, DT) and lost(1, 1, 2, 100, lk, DT) and lost(1, 1, 2, 199, lk, DT)
    assert not lost(1, 1, 2, 200, lk, DT)
    assert not lost(1, 2, 1, 150, lk, DT)                      # the other direction is up
    assert lost(1, 3, 1, 550, lk, DT) and lost(1, 1, 3, 550, lk, DT) and not lost(1, 1, 2, 550, lk, DT)
    assert arrival(1, 1, 2, 150, lk, DT) is None

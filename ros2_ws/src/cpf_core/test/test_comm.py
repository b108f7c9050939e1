"""cpf_core.comm: the event trigger, the deterministic link model and the comm: settings."""
import math

import pytest

from cpf_core.comm import (BroadcastTrigger, CommError, CommSettings, Link, apply_overrides, comm_from_dict,
                           lost)
from cpf_core.scenario import ScenarioError, load_scenario, scenario_from_dict


def test_trigger_every_step_with_threshold_0():
    tr = BroadcastTrigger(threshold=0.0, heartbeat=0.5)
    assert tr.reason(0.0, 0.0) == 'forced'                 # the first broadcast
    tr.sent(0.0, 0.0, 1.0, 0)
    assert tr.reason(0.01, 0.01) == 'every step'


def test_trigger_threshold_heartbeat_and_force():
    tr = BroadcastTrigger(threshold=1e-3, heartbeat=0.5)
    tr.sent(1.0, 2.0, 3.0, 100)
    assert tr.estimate(1.2) == pytest.approx(2.6)          # gamma_b + gamma_dot_b (t - t_b)
    assert tr.reason(1.2, 2.6 + 0.9e-3) == ''              # within the threshold
    assert tr.reason(1.2, 2.6 + 1.1e-3) == 'threshold'
    assert tr.reason(1.2, 2.6 - 1.1e-3) == 'threshold'
    assert tr.reason(1.5, 2.0 + 3.0 * 0.5) == 'heartbeat'  # on the estimate, but 0.5 s old
    tr.force = True                                        # graph change, restart
    assert tr.reason(1.21, 2.63) == 'forced'


def test_loss_is_a_deterministic_function_of_seed_sender_receiver_tag():
    draws = [lost(7, 1, 2, tag, 0.3) for tag in range(20000)]
    assert draws == [lost(7, 1, 2, tag, 0.3) for tag in range(20000)]
    n, p = len(draws), 0.3
    k = sum(draws)
    assert abs(k - n * p) < 4 * math.sqrt(n * p * (1 - p))     # binomial, 4 sigma
    assert draws != [lost(8, 1, 2, tag, 0.3) for tag in range(20000)]    # the seed matters
    assert draws != [lost(7, 2, 1, tag, 0.3) for tag in range(20000)]    # so does the direction
    assert not any(lost(7, 1, 2, t, 0.0) for t in range(100)) and all(lost(7, 1, 2, t, 1.0) for t in range(100))


PAPER_COMM = {'threshold': 1e-3, 'heartbeat': 0.5, 'delay': 0.0, 'loss': 0.0, 'seed': 1}


def test_comm_section_links_and_errors():
    c = comm_from_dict({'threshold': 1e-3, 'heartbeat': 0.25, 'delay': 0.02, 'loss': 0.1, 'seed': 3,
                        'links': [{'from': 1, 'to': 2, 'delay': 0.1}]}, ids=(1, 2, 3))
    assert c.link(1, 2) == Link(0.1, 0.1) and c.link(2, 1) == Link(0.02, 0.1)
    assert c.max_delay == 0.1
    for bad, match in [({'threshold': -1}, 'comm.threshold'), ({'heartbeat': 0}, 'comm.heartbeat'),
                       ({'loss': 1.5}, 'comm.loss'), ({'seed': 1.5}, 'comm.seed'), ({'delay': math.nan}, 'comm.delay'),
                       ({'links': [{'from': 1, 'to': 9}]}, 'names 9'), ({'links': [{'from': 1, 'to': 1}]}, 'to itself'),
                       ({'speed': 1}, 'unknown key'), ({'seed': None}, 'comm.seed is required')]:
        with pytest.raises(CommError, match=match):
            comm_from_dict(dict(PAPER_COMM, **bad), ids=(1, 2, 3))
    with pytest.raises(CommError, match='comm must be a mapping'):
        comm_from_dict(None)


def test_the_settings_have_no_defaults_but_the_papers():
    with pytest.raises(TypeError):
        CommSettings()                                  # noqa: the paper's are CommSettings.paper()
    assert CommSettings.paper() == comm_from_dict(PAPER_COMM) == load_scenario(None).comm
    assert CommSettings.paper().threshold == 1e-3       # not 0: event-triggered, as paper.yaml says


def test_overrides_keep_negative_values_and_replace_the_links():
    c = comm_from_dict(dict(PAPER_COMM, links=[{'from': 1, 'to': 2, 'delay': 0.1}]), ids=(1, 2, 3))
    assert apply_overrides(c, {'threshold': -1.0, 'seed': -1.0}) is c
    d = apply_overrides(c, {'delay': 0.05, 'seed': 9.0})
    assert (d.threshold, d.delay, d.seed, d.links) == (1e-3, 0.05, 9, ())
    with pytest.raises(CommError, match='comm_seed must be an integer'):
        apply_overrides(c, {'seed': 2.5})


def test_the_paper_scenario_carries_its_comm_section():
    scn = load_scenario(None)
    assert scn.comm.threshold > 0 and scn.comm.delay == 0 and scn.comm.loss == 0
    with pytest.raises(ScenarioError, match='comm.loss'):
        scenario_from_dict({'comm': {'loss': 2}})


def test_a_file_without_comm_gets_the_papers_event_trigger():
    """A user's file without comm: (config/gust.yaml) used to send gamma on every step (threshold 0)."""
    assert scenario_from_dict({'name': 'no_comm'}).comm == load_scenario(None).comm
    lossy = scenario_from_dict({'comm': {'loss': 0.3}}).comm
    assert (lossy.loss, lossy.threshold, lossy.heartbeat, lossy.seed) == (0.3, 1e-3, 0.5, 1)

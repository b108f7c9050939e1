"""cpf_agent.estimate: nominal propagation, the neighbour filter and the broadcast trigger."""
import math

import pytest

from cpf_agent.estimate import (NeighborEstimate, NominalTrack, Trigger, filter_time_constant,
                                nominal_step)
from cpf_core.profile import SpeedProfile

DT = 0.01
PAPER = SpeedProfile([(0.0, 20.943951, 0.5, 3.0), (20.943951, 41.887902, 3.0, 3.0),
                      (41.887902, 62.831853, 3.0, 0.0)])


def const(v):
    return lambda g: v


def test_filter_time_constant_of_the_papers_gains():
    assert filter_time_constant(20.0, 30.0) == pytest.approx(0.04)


def test_nominal_track_is_exact_on_a_constant_profile():
    tr = NominalTrack(const(2.0), DT, 10, 1.0)
    assert tr.value(10) == 1.0
    assert tr.value(60) == pytest.approx(1.0 + 2.0 * 0.5, abs=1e-12)
    assert tr.value(20) == pytest.approx(1.2, abs=1e-12)                # back again: recomputed
    assert tr.value(5) == pytest.approx(0.9, abs=1e-12)                 # before the broadcast


def test_nominal_track_follows_the_papers_profile():
    from scipy.integrate import solve_ivp
    sol = solve_ivp(lambda t, y: [PAPER(y[0])], (0.0, 3.0), [5.0], rtol=1e-12, atol=1e-12)
    tr = NominalTrack(PAPER, DT, 0, 5.0)
    assert tr.value(300) == pytest.approx(sol.y[0, -1], abs=1e-9)


def test_the_filter_adds_no_lag_on_the_nominal_motion():
    est = NeighborEstimate(PAPER, DT, 0.04)
    tr = NominalTrack(PAPER, DT, 0, 3.0)
    for k in range(0, 200):                     # the neighbour broadcasts every step, on its nominal motion
        z, zd = est.at(k, k, tr.value(k))
        assert z == pytest.approx(tr.value(k), abs=1e-12)
        assert zd == pytest.approx(PAPER(tr.value(k)), abs=1e-9)


def test_the_filter_follows_a_jump_with_its_time_constant():
    T = 0.04
    est = NeighborEstimate(const(1.0), DT, T)
    assert est.at(0, 0, 0.0) == (0.0, 1.0)
    # a new broadcast 0.1 m ahead of the nominal motion: zeta approaches it as exp(-t / T)
    errs = []
    for k in range(1, 30):
        z, zd = est.at(k, 1, 0.01 + 0.1)
        errs.append((0.01 * k + 0.1) - z)
    alpha = 1.0 - math.exp(-DT / T)
    for n, e in enumerate(errs, start=1):
        assert e == pytest.approx(0.1 * (1 - alpha) ** n, abs=1e-12)
    # the reported rate is v_L + (r - zeta) / T
    assert zd == pytest.approx(1.0 + errs[-1] / T, abs=1e-12)


def test_skipped_steps_are_filtered_step_by_step():
    a, b = NeighborEstimate(const(1.0), DT, 0.04), NeighborEstimate(const(1.0), DT, 0.04)
    a.at(0, 0, 0.0)
    b.at(0, 0, 0.0)
    for k in range(1, 11):
        za = a.at(k, 0, 0.05)
    assert b.at(10, 0, 0.05) == za


def test_trigger_threshold_heartbeat_and_repeats():
    tr = Trigger(const(1.0), DT, threshold=1e-3, heartbeat=0.5, repeat=2, repeat_interval=0.03)
    assert tr.reason(0, 0.0) == 'forced'
    tr.sent(0, 0.0, 'forced')
    assert tr.reason(10, 0.1) == ''                         # on the nominal motion: nothing to say
    assert tr.reason(10, 0.1 + 2e-3) == 'threshold'
    tr.sent(10, 0.102, 'threshold')
    assert tr.reason(11, 0.112) == '' and tr.reason(12, 0.122) == ''
    assert tr.reason(13, 0.132) == 'repeat'
    tr.sent(13, 0.132, 'repeat')
    assert tr.reason(16, 0.162) == 'repeat'
    tr.sent(16, 0.162, 'repeat')
    assert tr.reason(19, 0.192) == ''                       # repeats used up
    assert tr.reason(66, 0.662) == 'heartbeat'
    tr.force = True
    assert tr.reason(67, 0.672) == 'forced'
    every = Trigger(const(1.0), DT, threshold=0.0, heartbeat=0.5, repeat=0, repeat_interval=0.0)
    every.sent(0, 0.0)
    assert every.reason(1, 0.01) == 'every step'


def test_nominal_step_is_rk4():
    # r' = r: one RK4 step is the 4th-order Taylor polynomial of e^h
    h = 0.1
    assert nominal_step(lambda g: g, 1.0, h) == pytest.approx(1 + h + h * h / 2 + h ** 3 / 6 + h ** 4 / 24, abs=1e-15)


def test_without_a_filter_the_estimate_is_the_broadcast_carried_nominally():
    est = NeighborEstimate(PAPER, DT, 0.0)
    tr = NominalTrack(PAPER, DT, 3, 4.0)
    est.at(3, 3, 4.0)
    z, zd = est.at(40, 3, 4.0)
    assert z == tr.value(40) and zd == PAPER(z)
    z, _ = est.at(41, 41, 9.0)                  # a new broadcast is taken at once
    assert z == 9.0


"""analysis/latency_theory.py against the continuous closed loop it discretises."""
import importlib.util
import math
import os

import numpy as np
import pytest

# loaded by file path, as analysis/test_comm_theory.py loads comm_theory (analysis/ is not a package)
_spec = importlib.util.spec_from_file_location('latency_theory',
                                               os.path.join(os.path.dirname(__file__), 'latency_theory.py'))
lt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lt)


@pytest.fixture(scope='module')
def P():
    return lt.paper_values()


def continuous_decay(P) -> float:
    """Slowest decay rate [1/s] of the design's error dynamics (module doc of cpf_agent.controller):
    z1' = z2 - kp z1 - eta, m z2' = -z1 - (kd + D) z2 - m kp eta, eta' = -(k_eta + K2) eta - h3,
    h3 = -z1 - m kp z2 (straight path, p_d' = 1, no latency, the force applied at once)."""
    m, D, kp, kd, a = P['m'], P['D'], P['kp'], P['kd'], P['k_eta'] + P['k2']
    A = np.array([[-kp, 1.0, -1.0],
                  [-1.0 / m, -(kd + D) / m, -kp],
                  [1.0, m * kp, -a]])
    return float(-max(np.linalg.eigvals(A).real))


def test_no_latency_no_lag_matches_the_continuous_design(P):
    rho = lt.spectral_radius(lt.step_map(0, False, False, P))
    assert -math.log(rho) / P['dt'] == pytest.approx(continuous_decay(P), rel=0.05)


def test_compensation_changes_nothing_without_latency(P):
    for lag in (True, False):
        assert np.array_equal(lt.step_map(0, True, lag, P), lt.step_map(0, False, lag, P))


def test_the_law_at_the_measured_state_loses_stability_within_the_sweep_and_compensation_keeps_it(P):
    measured = {d: lt.spectral_radius(lt.step_map(d, False, True, P)) for d in range(0, 25)}
    compensated = {d: lt.spectral_radius(lt.step_map(d, True, True, P)) for d in range(0, 25)}
    assert 3 <= lt.margin(measured) < 24           # the 3 steps hold; the margin is finite
    assert lt.margin(compensated) == 24             # every latency of the range holds
    assert all(compensated[d] < measured[d] for d in range(8, 25))

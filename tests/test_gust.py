"""A gust on the load in cruise (config/gust.yaml, cpf_tools.gust): the formation recovers.

The gust tool runs the scenario in the single-process closed loop (cpf_tools.single_process: the
sim's physics with the disturbance applied as sim_node applies it, and the agents' AgentCore in
lockstep), which is deterministic."""
import os

import numpy as np
import pytest

from cpf_tools import gust

pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_path_error_is_back_under_5_cm_within_5_s_of_the_gust_end():
    r = gust.run(os.path.join(ROOT, 'config', 'gust.yaml'))
    s = gust.summarize(r, recovered=0.05)
    assert s['gust_amplitude'] == 2.0 and s['gust_end'] - s['gust_start'] == 2.0
    assert s['path_peak'] > 3 * s['path_before']                 # the gust does push the formation
    assert s['gust_start'] <= s['path_peak_t'] <= s['gust_end'] + 1.0
    assert s['recovery_time'] < 5.0
    assert s['max_residual'] < 1e-6
    # the load force seen in the loop is the 1 - cos gust: 2 N at mid-gust, zero outside
    t, f = r['t'], r['load_force']
    assert np.max(f) == np.max(f[(t >= 19.0) & (t <= 21.0)]) and abs(np.max(f) - 2.0) < 1e-3
    assert not np.any(f[(t < 19.0) | (t > 21.0)])

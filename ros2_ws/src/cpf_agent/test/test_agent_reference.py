"""The p_d'' averaging window (mission_model.smoothed_reference) on the paper's formation path."""
import math

import numpy as np
import pytest

from cpf_agent.agent_mission import DDP_WINDOW, smoothed_reference
from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario

R = 10.0
GAMMA_B = 2 * math.pi * R / 3        # end of the acceleration phase (v''' jumps here)


@pytest.fixture(scope='module')
def path():
    return formation_paths(load_scenario(None))[0]


def test_exact_ddp_jumps_at_a_phase_boundary_and_the_window_removes_the_jump(path):
    eps = 1e-6
    exact = np.linalg.norm(path.eval(GAMMA_B + eps).ddp - path.eval(GAMMA_B - eps).ddp)
    ref = smoothed_reference(path.eval, DDP_WINDOW)
    smooth = np.linalg.norm(ref(GAMMA_B + eps).ddp - ref(GAMMA_B - eps).ddp)
    assert exact > 1e-3               # the C2 profile makes p_d'' discontinuous (with the tilt)
    assert smooth < 1e-3 * exact


@pytest.mark.parametrize('gamma', [5.0, 30.0, 55.0])
def test_window_leaves_ddp_unchanged_away_from_boundaries(path, gamma):
    ref = smoothed_reference(path.eval, DDP_WINDOW)
    exact = path.eval(gamma).ddp
    # O(w^2 p''''): w^2 / (6 R^2) ~ 1.7e-3 relative on the circle, a little more where the tilt varies
    assert np.linalg.norm(ref(gamma).ddp - exact) < 5e-3 * np.linalg.norm(exact)
    r, e = ref(gamma), path.eval(gamma)
    assert np.array_equal(r.p, e.p) and np.array_equal(r.dp, e.dp) and r.v == e.v and r.psi == e.psi


def test_window_zero_is_exact_and_bad_windows_rejected(path):
    assert smoothed_reference(path.eval, 0.0) == path.eval
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match='window must be finite and >= 0'):
            smoothed_reference(path.eval, bad)

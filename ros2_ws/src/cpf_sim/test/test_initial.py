"""The sim's initial state for a scenario: at rest in the formation's first pose, static tensions."""
import math

import numpy as np
import pytest

from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import SetupError, initial_state


def test_paper_scenario_starts_at_rest_in_the_first_pose():
    scn = load_scenario(None)
    params, state, hover, imbalance = initial_state(scn)
    refs = [fp.eval(0.0) for fp in formation_paths(scn)]
    assert np.allclose(state.p, [r.p for r in refs], atol=1e-12)
    assert np.allclose(state.v, 0.0) and np.allclose(state.vl, 0.0)
    assert imbalance < 1e-6
    info = Dynamics(params).evaluate(state, (hover, np.zeros(3)))
    # the first pose is tilted by a hair (kappa v^2 / g = 0.15 deg) for the start of the path, so
    # at rest the tensions differ by up to 1 % around m_l g / (3 sin 60 deg); their vertical sum
    # carries the load exactly
    hover_t = 9.81 / (3 * math.sin(math.radians(60)))
    assert info.tension == pytest.approx(hover_t, rel=0.01)
    assert np.mean(info.tension) == pytest.approx(hover_t, rel=1e-3)
    # the wires pull the UAVs down (+z in NED) by the load's weight in all
    assert np.sum(info.cable_force[:, 2]) == pytest.approx(9.81, rel=1e-6)
    assert np.all(info.taut)


def test_initial_state_rejects_a_stretched_wire():
    scn = load_scenario(None)
    p = np.array([fp.eval(0.0).p for fp in formation_paths(scn)])
    p[0, 2] -= 0.01                      # 1 cm: violates the wire constraint by more than 1 mm
    from dataclasses import replace
    bad = replace(scn, uav_positions=p, load_position=formation_paths(scn)[0].load_position(0.0))
    with pytest.raises((SetupError, ValueError), match='(?i)wire|constraint|length'):
        initial_state(bad)

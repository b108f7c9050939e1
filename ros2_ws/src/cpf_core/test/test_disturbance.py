"""cpf_core.disturbance: the scenario's disturbance: section, pushes of the 1 - cos form in newtons
(the air is the wind: section, test_wind.py)."""

import pytest

from cpf_core.disturbance import DisturbanceError, disturbance_from_dict, no_disturbance
from cpf_core.scenario import ScenarioError, scenario_from_dict


def test_no_push_is_zero_everywhere():
    d = no_disturbance(3)
    fu, fl = d.forces(12.3)
    assert not d.active and fu.shape == (3, 3) and fl.shape == (3,)
    assert not fu.any() and not fl.any()


def test_one_minus_cosine_push_shape():
    d = disturbance_from_dict({'pushes': [{'target': 'load', 'shape': 'one_minus_cos', 'amplitude': 2.0, 'direction': [0, 3, 0],
                                           'start': 10.0, 'duration': 2.0}]}, 2)
    assert not d.forces(9.999)[1].any() and not d.forces(12.001)[1].any()
    assert d.forces(11.0)[1] == pytest.approx([0, 2.0, 0])                 # peak at mid-push
    assert d.forces(10.5)[1] == pytest.approx([0, 1.0, 0])                 # A/2 (1 - cos(pi/2))
    assert not d.forces(11.0)[0].any()                                     # not on the UAVs


def test_a_constant_push_is_its_amplitude_over_its_span():
    d = disturbance_from_dict({'pushes': [{'target': 'all', 'shape': 'constant', 'amplitude': 0.5, 'direction': [0, 2, 0],
                                           'start': 1.0, 'duration': 3.0}]}, 2)
    assert not d.forces(0.999)[1].any() and not d.forces(4.001)[1].any()
    for t in (1.0, 2.5, 4.0):
        fu, fl = d.forces(t)
        assert fl.tolist() == [0, 0.5, 0] and fu.tolist() == [[0, 0.5, 0]] * 2


def test_push_on_listed_uavs_only():
    d = disturbance_from_dict({'pushes': [{'target': [2], 'shape': 'one_minus_cos', 'amplitude': 1.0, 'direction': [1, 0, 0],
                                           'start': 0.0, 'duration': 1.0}]}, 3)
    fu, fl = d.forces(0.5)
    assert fu.tolist() == [[0, 0, 0], [1, 0, 0], [0, 0, 0]] and not fl.any()


@pytest.mark.parametrize('spec, key', [
    ({'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [0, 0, 0], 'start': 0, 'duration': 1}]}, 'disturbance.pushes[0].direction'),
    ({'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 0}]}, 'disturbance.pushes[0].duration'),
    ({'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0}]}, 'disturbance.pushes[0].duration'),
    ({'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1, 'target': [4]}]},
     'disturbance.pushes[0].target[0]'),
    ({'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1}]}, 'disturbance.pushes[0].target'),
    ({'pushes': [{'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1, 'target': 'load'}]}, 'disturbance.pushes[0].shape: is required'),
    ({'pushes': [{'shape': 'step', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1, 'target': 'load'}]},
     'disturbance.pushes[0].shape: must be one of one_minus_cos, constant'),
    ({'storm': 1}, 'disturbance.storm'),
    # the retired force-based air, refused with where it went
    ({'wind': {'load': [0, 1, 0]}}, r"disturbance.wind: is retired: wind is air now: the scenario's wind: section"),
    ({'turbulence': {'intensity': 0.2}}, 'disturbance.turbulence: is retired: turbulence is air now: wind.turbulence'),
    ({'gusts': [{'amplitude': 1}]}, 'disturbance.gusts: is retired: a gust is air now: wind.gusts'),
])
def test_bad_sections_name_the_key(spec, key):
    with pytest.raises(DisturbanceError, match='^' + key.replace('[', r'\[').replace(']', r'\]')):
        disturbance_from_dict(spec, 3)


def test_the_scenario_carries_its_pushes():
    push = {'target': 'load', 'shape': 'one_minus_cos', 'amplitude': 0.5, 'direction': [1, 0, 0], 'start': 1.0, 'duration': 2.0}
    scn = scenario_from_dict({'disturbance': {'pushes': [push]}})
    assert scn.disturbance.forces(2.0)[1].tolist() == [0.5, 0, 0]
    with pytest.raises(ScenarioError, match=r'^disturbance.pushes\[0\].amplitude'):
        scenario_from_dict({'disturbance': {'pushes': [dict(push, amplitude='x')]}})
    with pytest.raises(ScenarioError, match='^disturbance.wind: is retired'):
        scenario_from_dict({'disturbance': {'wind': {'load': [0.5, 0, 0]}}})
    assert not scenario_from_dict({}).disturbance.active

"""cpf_core.disturbance: the scenario's disturbance: section (wind, 1 - cos gusts, seeded turbulence)."""

import numpy as np
import pytest

from cpf_core.disturbance import DisturbanceError, disturbance_from_dict, no_disturbance
from cpf_core.scenario import ScenarioError, scenario_from_dict


def test_calm_air_is_zero_everywhere():
    d = no_disturbance(3)
    fu, fl = d.forces(12.3)
    assert not d.active and fu.shape == (3, 3) and fl.shape == (3,)
    assert not fu.any() and not fl.any()


def test_constant_wind_on_load_and_uavs():
    d = disturbance_from_dict({'wind': {'load': [0, 1, 0], 'uavs': [[1, 0, 0], [0, 0, 0], [0, 0, -2]]}}, 3)
    fu, fl = d.forces(0.0)
    assert fl.tolist() == [0, 1, 0]
    assert fu.tolist() == [[1, 0, 0], [0, 0, 0], [0, 0, -2]]
    assert np.array_equal(d.forces(99.0)[0], fu)


def test_one_minus_cosine_gust_shape():
    d = disturbance_from_dict({'gusts': [{'target': 'load', 'amplitude': 2.0, 'direction': [0, 3, 0],
                                          'start': 10.0, 'duration': 2.0}]}, 2)
    assert not d.forces(9.999)[1].any() and not d.forces(12.001)[1].any()
    assert d.forces(11.0)[1] == pytest.approx([0, 2.0, 0])                 # peak at mid-gust
    assert d.forces(10.5)[1] == pytest.approx([0, 1.0, 0])                 # A/2 (1 - cos(pi/2))
    assert not d.forces(11.0)[0].any()                                     # not on the UAVs


def test_gust_on_listed_uavs_only():
    d = disturbance_from_dict({'gusts': [{'target': [2], 'amplitude': 1.0, 'direction': [1, 0, 0],
                                          'start': 0.0, 'duration': 1.0}]}, 3)
    fu, fl = d.forces(0.5)
    assert fu.tolist() == [[0, 0, 0], [1, 0, 0], [0, 0, 0]] and not fl.any()


def test_turbulence_is_seeded_and_has_its_rms():
    spec = {'turbulence': {'intensity': 0.3, 'seed': 7, 'target': 'all', 'bandwidth': 2.0}}
    a, b = disturbance_from_dict(spec, 2), disturbance_from_dict(spec, 2)
    c = disturbance_from_dict({'turbulence': dict(spec['turbulence'], seed=8)}, 2)
    ts = np.arange(0.0, 2000.0, 0.05)
    fa = np.array([a.forces(t)[1] for t in ts])
    assert np.array_equal(fa[:100], np.array([b.forces(t)[1] for t in ts[:100]]))
    assert not np.allclose(fa[:100], np.array([c.forces(t)[1] for t in ts[:100]]))
    assert np.sqrt(np.mean(fa ** 2, axis=0)) == pytest.approx([0.3] * 3, rel=0.1)


@pytest.mark.parametrize('spec, key', [
    ({'wind': {'load': [0, 1]}}, 'disturbance.wind.load'),
    ({'wind': {'uavs': [[0, 0, 0]]}}, 'disturbance.wind.uavs'),
    ({'gusts': [{'amplitude': 1, 'direction': [0, 0, 0], 'start': 0, 'duration': 1}]}, 'disturbance.gusts[0].direction'),
    ({'gusts': [{'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 0}]}, 'disturbance.gusts[0].duration'),
    ({'gusts': [{'amplitude': 1, 'direction': [1, 0, 0], 'start': 0}]}, 'disturbance.gusts[0].duration'),
    ({'gusts': [{'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1, 'target': [4]}]},
     'disturbance.gusts[0].target[0]'),
    ({'turbulence': {'intensity': -1}}, 'disturbance.turbulence.intensity'),
    ({'storm': 1}, 'disturbance.storm'),
])
def test_bad_sections_name_the_key(spec, key):
    with pytest.raises(DisturbanceError, match=key.replace('[', r'\[').replace(']', r'\]')):
        disturbance_from_dict(spec, 3)


def test_the_scenario_carries_its_disturbance():
    scn = scenario_from_dict({'disturbance': {'wind': {'load': [0.5, 0, 0]}}})
    assert scn.disturbance.forces(0.0)[1].tolist() == [0.5, 0, 0]
    with pytest.raises(ScenarioError, match='disturbance.wind.load'):
        scenario_from_dict({'disturbance': {'wind': {'load': 'x'}}})
    assert not scenario_from_dict({}).disturbance.active

"""Scenario loading and validation (pure, no rclpy)."""
import copy
import dataclasses
import math
import os

import numpy as np
import pytest
import yaml

from cpf_core.scenario import (RESCALED_GAMMA_SPREAD, Scenario, ScenarioError, builtin_scenario_path,
                                  check_initial_state, load_scenario, paper_scenario, scenario_from_dict)

HERE = os.path.dirname(os.path.abspath(__file__))
REPO_CONFIG = os.path.join(HERE, '..', '..', '..', '..', 'config', 'paper.yaml')


@pytest.fixture(scope='module')
def paper_dict():
    with open(builtin_scenario_path()) as f:
        return yaml.safe_load(f)


def test_builtin_is_the_paper_scenario():
    for arg in (None, ''):
        scn = load_scenario(arg)
        assert scn.name == 'paper_sec8' and scn.n == 3 and scn.ids == (1, 2, 3)
        assert scn.duration == 45.0 and scn.load_mass == 1.0
        assert all(u.mass == 4.0 for u in scn.uavs)
        assert np.allclose(scn.uavs[0].inertia, [0.08, 0.08, 0.14])
        assert np.allclose(scn.uavs[2].drag, [0.3, 0.3, 0.3])
        assert scn.uavs[0].max_tilt == pytest.approx(math.radians(30.0))
        assert scn.uavs[0].max_thrust == 120.0
        assert scn.uavs[0].att_natural_frequency == 25.0 and scn.uavs[0].att_damping_ratio == 0.9
        assert np.allclose(scn.wire_lengths, 3.0)
        assert np.allclose(scn.mu, math.radians(60.0))
        assert np.allclose(scn.l, np.radians([0.0, 120.0, -120.0]))
        assert scn.tilt is True
        assert scn.path == {'kind': 'circle', 'center': [0.0, 0.0, -10.0], 'radius': 10.0,
                            'start_angle': 0.0, 'direction': 1}
        assert len(scn.profile) == 3 and scn.profile[0] == (0.0, 20.943951, 0.5, 3.0)
        assert scn.gains == {'kp': 5.0, 'kd': 5.0, 'k_psi': 1.0, 'k_eta': 20.0, 'k1': 30.0, 'k2': 30.0}
        assert scn.graph == 'complete'
        assert np.allclose(scn.gamma0, [0.0, 0.5, 1.0])
        assert scn.uav_positions is None and scn.load_position is None
        assert (scn.rate, scn.gravity, scn.baumgarte_omega, scn.baumgarte_zeta) == (100.0, 9.81, 20.0, 1.0)
        assert (scn.lockstep_timeout, scn.startup_timeout) == (2.0, 60.0)
        assert scn.gamma_end == pytest.approx(62.831853)


def test_repo_config_is_the_packaged_scenario():
    """config/paper.yaml, the file users edit a copy of, is the packaged scenario itself (a link):
    one copy of the paper's scenario."""
    assert os.path.samefile(REPO_CONFIG, os.path.join(os.path.dirname(REPO_CONFIG), '..', 'ros2_ws', 'src',
                                                      'cpf_core', 'cpf_core', 'scenarios', 'paper.yaml'))


def test_frozen_and_read_only():
    scn = load_scenario()
    with pytest.raises(Exception):
        scn.name = 'x'
    with pytest.raises(ValueError):
        scn.mu[0] = 0.0


@pytest.mark.parametrize('n', [1, 2, 4, 6, 9])
def test_uav_count_rescales_to_a_symmetric_formation(n):
    scn = load_scenario(None, uav_count=n)
    assert scn.n == n and scn.ids == tuple(range(1, n + 1))
    assert np.allclose(scn.l, [2 * math.pi * k / n for k in range(n)])
    assert np.allclose(scn.mu, math.radians(60.0) if n > 1 else math.pi / 2)
    assert np.allclose(scn.gamma0, [RESCALED_GAMMA_SPREAD * (k % 2) for k in range(n)])   # any N
    assert RESCALED_GAMMA_SPREAD == 0.25
    assert np.allclose(scn.wire_lengths, 3.0)
    assert all(u.mass == 4.0 for u in scn.uavs)
    assert scn.graph == 'complete'


@pytest.mark.parametrize('count', [None, 0, 3])
def test_uav_count_as_in_file(count):
    scn = load_scenario(None, uav_count=count)
    assert scn.n == 3 and np.allclose(scn.l, np.radians([0.0, 120.0, -120.0]))


def test_per_uav_lists_and_scalars(paper_dict):
    d = copy.deepcopy(paper_dict)
    d['uavs']['mass'] = [4.0, 4.5, 5.0]
    d['uavs']['drag'] = [[0.1, 0.1, 0.2], [0.2, 0.2, 0.3], [0.3, 0.3, 0.4]]
    d['wires']['length'] = [3.0, 2.5, 2.0]
    d['formation'] = {'mu': [1.0, 1.1, 1.2], 'l_deg': 0.0, 'tilt': False}
    d['formation']['l_deg'] = [0.0, 90.0, 180.0]
    scn = scenario_from_dict(d)
    assert [u.mass for u in scn.uavs] == [4.0, 4.5, 5.0]
    assert np.allclose(scn.uavs[1].drag, [0.2, 0.2, 0.3])
    assert np.allclose(scn.wire_lengths, [3.0, 2.5, 2.0])
    assert np.allclose(scn.mu, [1.0, 1.1, 1.2])          # radians without _deg
    assert np.allclose(scn.l, np.radians([0.0, 90.0, 180.0]))
    assert scn.tilt is False
    # rescaling lists of another length: first value, symmetric formation
    s6 = scenario_from_dict(d, uav_count=6)
    assert [u.mass for u in s6.uavs] == [4.0] * 6
    assert np.allclose(s6.wire_lengths, 3.0) and np.allclose(s6.mu, 1.0)
    assert np.allclose(s6.l, [2 * math.pi * k / 6 for k in range(6)])


def _differences(a, b, where='scn') -> list:
    """Where a and b differ, field by field: dataclasses by their fields (also Disturbance, which compares by
    identity), numpy arrays, mappings and sequences element by element; the fields that take no
    part in comparisons (Scenario.source, the file's path) are left out."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return [f'{where}: {type(a).__name__} != {type(b).__name__}']
        return [d for f in dataclasses.fields(a) if f.compare          # not Scenario.source
                for d in _differences(getattr(a, f.name), getattr(b, f.name), f'{where}.{f.name}')]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        ok = np.shape(a) == np.shape(b) and np.array_equal(a, b)
        return [] if ok else [f'{where}: {a!r} != {b!r}']
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f'{where}: keys {sorted(a)} != {sorted(b)}']
        return [d for k in a for d in _differences(a[k], b[k], f'{where}[{k!r}]')]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f'{where}: {len(a)} != {len(b)} entries']
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f'{where}[{k}]')]
    return [] if a == b and type(a) is type(b) else [f'{where}: {a!r} != {b!r}']


def test_an_almost_empty_file_gets_the_papers_value_for_every_key(tmp_path):
    """paper.yaml is the one source of defaults: every field of the Scenario (enumerated from the
    dataclass, recursively through UavParams, CommSettings, Disturbance, ...) is the paper's."""
    (tmp_path / 'tiny.yaml').write_text('name: tiny\n')
    tiny, paper = load_scenario(str(tmp_path / 'tiny.yaml')), load_scenario(None)
    assert tiny.name == 'tiny'
    assert _differences(dataclasses.replace(tiny, name=paper.name), paper) == []
    assert [f.name for f in dataclasses.fields(Scenario) if f.default is not dataclasses.MISSING] == ['source']
    for empty in ({}, None, {'comm': None, 'uavs': {}}):          # null and empty sections: the paper's
        assert _differences(scenario_from_dict(empty), paper) == []
    assert _differences(paper_scenario(), paper) == []
    # the paper's scenario parses to what paper.yaml says (a few keys the dataclass renames)
    with open(builtin_scenario_path()) as f:
        doc = yaml.safe_load(f)
    assert paper.comm.threshold == doc['comm']['threshold'] == 1e-3
    assert paper.gains == doc['gains'] and paper.rate == doc['sim']['rate'] and paper.n == doc['uavs']['count']


def test_a_nested_override_keeps_its_siblings():
    scn, paper = scenario_from_dict({'uavs': {'attitude': {'damping_ratio': 0.7}}, 'comm': {'loss': 0.2},
                                     'gains': {'k1': 2.0}, 'sim': {'rate': 50.0}}), load_scenario(None)
    u, p = scn.uavs[0], paper.uavs[0]
    assert (u.att_damping_ratio, u.att_natural_frequency, u.mass, u.max_thrust) == \
        (0.7, p.att_natural_frequency, p.mass, p.max_thrust)
    assert (scn.comm.loss, scn.comm.threshold, scn.comm.heartbeat) == (0.2, paper.comm.threshold, paper.comm.heartbeat)
    assert scn.gains == dict(paper.gains, k1=2.0)
    assert (scn.rate, scn.gravity, scn.lockstep_timeout) == (50.0, paper.gravity, paper.lockstep_timeout)
    assert _differences(dataclasses.replace(scn, uavs=paper.uavs, comm=paper.comm, gains=paper.gains, rate=paper.rate),
                        paper) == []


def test_lists_replace_and_a_deg_twin_is_one_key():
    phase = {'gamma_start': 0.0, 'gamma_end': 10.0, 'v_start': 1.0, 'v_end': 1.0}
    scn = scenario_from_dict({'profile': [phase], 'formation': {'mu': 1.0}, 'uavs': {'max_tilt': 0.4}})
    assert scn.profile == ((0.0, 10.0, 1.0, 1.0),)              # the paper's three phases are gone
    assert np.allclose(scn.mu, 1.0) and np.allclose(scn.l, np.radians([0.0, 120.0, -120.0]))
    assert scn.uavs[0].max_tilt == 0.4
    # a path of another kind replaces the paper's; its start is the paper's center
    line = scenario_from_dict({'path': {'kind': 'line', 'length': 80.0}})
    assert line.path == {'kind': 'line', 'start': [0.0, 0.0, -10.0], 'heading': 0.0, 'length': 80.0}
    assert scenario_from_dict({'path': {'radius': 12.0}}).path == dict(load_scenario().path, radius=12.0)


def test_team_size_and_the_papers_per_uav_lists():
    scn = scenario_from_dict({'name': 'tiny', 'uavs': {'count': 4}})
    assert scn.n == 4 and np.allclose(scn.l, [0, math.pi / 2, math.pi, 3 * math.pi / 2])
    assert np.allclose(scn.mu, math.radians(60.0))                          # the paper's first mu
    assert np.allclose(scn.gamma0, [0.0, RESCALED_GAMMA_SPREAD, 0.0, RESCALED_GAMMA_SPREAD])
    assert scn.path['kind'] == 'circle' and len(scn.profile) == 3
    assert scenario_from_dict({'wires': {'length': [3, 3, 3, 3, 3]}}).n == 5   # N from the user's list
    # the user's own list of N is kept, the paper's that does not fit is rescaled
    own = scenario_from_dict({'uavs': {'count': 4}, 'formation': {'mu_deg': [50, 55, 60, 65]}})
    assert np.allclose(own.mu, np.radians([50, 55, 60, 65])) and np.allclose(own.l, scn.l)
    assert np.allclose(scenario_from_dict({'uavs': {'count': 3}}).gamma0, [0.0, 0.5, 1.0])  # the paper's N
    one = scenario_from_dict({'uavs': {'count': 1}})
    assert np.allclose(one.mu, math.pi / 2) and np.allclose(one.gamma0, 0.0)    # hangs above the load
    with pytest.raises(ScenarioError, match=r'formation\.mu_deg: must be a scalar or a list of 4'):
        scenario_from_dict({'uavs': {'count': 4}, 'formation': {'mu_deg': [60, 60, 60]}})


@pytest.mark.parametrize('d, match', [
    ({'uavs': {'attitude': {'damping_ratio': -1}}}, r'^uavs\.attitude\.damping_ratio: must be > 0'),
    ({'comm': {'threshold': -1}}, r'^comm\.threshold must be in'),
    ({'comm': {'links': [{'from': 1, 'to': 4}]}}, r'^comm\.links\[0\] names 4'),
    ({'gains': {'k1': 'x'}}, r"^gains\.k1: must be a number, got str 'x'"),
    ({'gains': {'kp': 0}}, r'^gains\.kp: must be > 0'),
    ({'sim': {'gravity': -9.81}}, r'^sim\.gravity: must be > 0'),
    ({'disturbance': {'pushes': [{'shape': 'constant', 'amplitude': 1, 'direction': [1, 0, 0], 'start': 0, 'duration': 1}]}},
     r'^disturbance\.pushes\[0\]\.target: is required'),
    ({'disturbance': {'turbulence': {'intensity': 0.1}}}, r'^disturbance\.turbulence: is retired'),
    # the wind: section's bad settings (issue 29), refused with the key named
    ({'wind': {'mean': {'speed': 5.0, 'direction': [0, 1, 0], 'height': 6.0},
               'turbulence': {'seed': 1, 'sigma': -0.5}}}, r'^wind\.turbulence\.sigma: must be >= 0'),
    ({'wind': {'mean': {'speed': 5.0, 'direction': [0, 0, 0], 'height': 6.0}}},
     r'^wind\.mean\.direction: must not be of zero length'),
    ({'wind': {'gusts': [{'amplitude': 4.0, 'direction': [0, 1, 0], 'start': 45.0, 'duration': 2.0}]}},
     r'^wind\.gusts\[0\]\.start: 45 s is not before the end of the mission \(45 s\)'),
    ({'uavs': {'drag_area': -0.1}}, r'^uavs\.drag_area\[0\]: must be >= 0'),
    ({'load': {'drag_area': [0.1, -0.1, 0.1]}}, r'^load\.drag_area\[1\]: must be >= 0'),
    ({'sim': {'air_density': 0.0}}, r'^sim\.air_density: must be > 0'),
    # the law (issue 30)
    ({'load_control': {'law': 'pid'}}, r'^load_control\.law: must be one of paper, tilt'),
    ({'load_control': {'kd': -1.0}}, r'^load_control\.kd: must be >= 0'),
    ({'load_control': {'filter': 0.0}}, r'^load_control\.filter: must be > 0'),
    ({'load_control': {'gain': 1.0}}, r'^load_control\.gain: unknown key'),
    ({'load_control': {'pair_kp': 'x'}}, r'^load_control\.pair_kp: must be a number'),
    ({'load_control': {'pair_delay': -1.0}}, r'^load_control\.pair_delay: must be >= 0'),
    ({'load_control': {'pair_ki': -1.0}}, r'^load_control\.pair_ki: must be >= 0'),
    ({'load_control': {'swing_limit': -0.5}}, r'^load_control\.swing_limit: must be >= 0'),
    ({'load_control': {'tension_yield': -1.5}}, r'^load_control\.tension_yield: must be in \[-1, 1\]'),
    ({'load_control': {'tension_yield': 'stiff'}}, r'^load_control\.tension_yield: must be a number'),
    ({'load_control': {'shift_kp': -3.0}}, r'^load_control\.shift_kp: must be >= 0'),
    ({'load_control': {'shift_kd': math.inf}}, r'^load_control\.shift_kd: must be finite'),
    ({'load_control': {'tension_yield': 1.5}}, r'^load_control\.tension_yield: must be in \[-1, 1\]'),
    ({'load_control': {'tension_yield': True}}, r'^load_control\.tension_yield: must be a number'),
    ({'load_control': {'tension_yield': float('nan')}}, r'^load_control\.tension_yield: must be finite'),
    ({'path': {'kind': 'lemniscate'}}, r'^path\.a: is required'),
    ({'formation': {'mu': 1.0, 'mu_deg': 60.0}}, r'^formation\.mu: give either'),
    ({'load': 3.0}, r'^load: must be a mapping'),
    # a rigid load (issue 32)
    ({'load': {'kind': 'box'}}, r'^load\.kind: must be one of point, rigid'),
    ({'load': {'sides': [1, 1, 1]}}, r'^load\.sides: is a rigid load'),
    ({'load': {'kind': 'rigid', 'mass': 1.0}}, r'^load\.sides: must be a list of 3 numbers'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': 'top_corners'}}, r'^load\.attach: top_corners needs 4 UAVs, the team has 3'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': [[0.4, 0.3, -0.15]] * 2}}, r'^load\.attach: must be one point .* per UAV \(3\)'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.5, 0.0, 0.0]]}},
     r'^load\.attach\[2\]: \[0\.5, 0\.0, 0\.0\] m is outside the box'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'inertia': [0.1, 0.1, -0.1],
               'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]}}, r'^load\.inertia: must be positive definite'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'inertia': 'heavy',
               'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]}}, r'^load\.inertia: '),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]},
      'ground': {'height': 0.0, 'friction': 0.5}, 'initial': {'gamma': 0.0}, 'phases': {'pad_radius': 0.9}},
     r"^phases\.pad_radius: 0\.9 m puts a pad within 0\.5 m of the load's box \(its corners are 0\.5 m from its centre\)"),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': [[0.0, 0.0, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]}},
     r'^formation\.l: is required with a rigid load attached on its vertical axis'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'drag_coefficient': -1.0,
               'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]}},
     r'^load\.drag_coefficient: must be >= 0'),
    ({'load': {'drag_coefficient': 'flat'}}, r'^load\.drag_coefficient: must be a number'),
    ({'load': {'heading': 'north'}}, r'^load\.heading: must be one of path, fixed'),
    ({'load': {'heading_angle_deg': 'east'}}, r'^load\.heading_angle_deg: must be a number'),
    ({'load': {'heading_angle': 0.1, 'heading_angle_deg': 5.0}}, r'^load\.heading_angle: give either'),
    ({'load': {'kind': 'rigid', 'mass': 1.0, 'sides': [0.8, 0.6, 0.3], 'attach': [[0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [0.0, -0.3, -0.15]]},
      'load_control': {'law': 'tilt', 'pair_kp': 0.0}}, r'^load_control\.pair_kp: must not be 0 with a rigid load'),
])
def test_a_sparse_file_with_a_bad_value_names_the_key(d, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(d)


@pytest.mark.parametrize('kappa', [-1.0, 1.0, 0, -0.5])
def test_the_tension_yields_range_is_closed(kappa):
    """load_control.tension_yield in [-1, 1], both ends included (-1 the paper's law along the wire)."""
    assert scenario_from_dict({'load_control': {'tension_yield': kappa}}).load_control.tension_yield == kappa


def test_other_path_kinds_angles_in_radians():
    scn = scenario_from_dict({'path': {'kind': 'line', 'start': [0, 0, -5], 'heading_deg': 90.0}})
    assert scn.path == {'kind': 'line', 'start': [0.0, 0.0, -5.0], 'heading': pytest.approx(math.pi / 2),
                        'length': math.inf}
    scn = scenario_from_dict({'path': {'kind': 'lemniscate', 'a': 15.0, 'heading': 0.3}})
    assert scn.path['a'] == 15.0 and scn.path['heading'] == 0.3
    wp = [[0, 0, -10], [30, 10, -10], [60, 0, -10], [90, 10, -10]]
    scn = scenario_from_dict({'path': {'kind': 'spline', 'waypoints': wp}})
    assert scn.path['waypoints'] == [[float(x) for x in w] for w in wp]


def test_graph_dict_and_file(tmp_path, paper_dict):
    d = copy.deepcopy(paper_dict)
    d['graph'] = {'ids': [1, 2, 3], 'edges': [[1, 2], [2, 3]]}
    assert scenario_from_dict(d).graph == {'ids': [1, 2, 3], 'edges': [[1, 2], [2, 3]]}
    (tmp_path / 'line.yaml').write_text('edges: [[1, 3], [3, 2]]\n')
    d['graph'] = 'line.yaml'
    (tmp_path / 'scn.yaml').write_text(yaml.safe_dump(d))
    scn = load_scenario(str(tmp_path / 'scn.yaml'))
    assert scn.graph == {'ids': [1, 2, 3], 'edges': [[1, 3], [2, 3]]}


def test_initial_state(paper_dict):
    d = copy.deepcopy(paper_dict)
    pl = [0.0, 10.0, -10.0]
    pos = [[1.5, 10.0, -12.598076], [-0.75, 11.299038, -12.598076], [-0.75, 8.700962, -12.598076]]
    d['initial'] = {'gamma': 0.0, 'uav_positions': pos, 'load_position': pl}
    scn = scenario_from_dict(d)
    assert np.allclose(scn.gamma0, 0.0)
    assert scn.uav_positions.shape == (3, 3) and np.allclose(scn.load_position, pl)
    check_initial_state(scn, scn.uav_positions, scn.load_position)
    bad = np.array(pos)
    bad[1, 2] -= 0.01
    with pytest.raises(ScenarioError, match=r'UAV 2 is .* from the load .* 3.0000 m long'):
        check_initial_state(scn, bad, pl)


BAD = [
    (lambda d: d.update(colour='red'), r'^colour: unknown key'),
    (lambda d: d['uavs']['attitude'].update(kp=1), r'uavs\.attitude\.kp: unknown key'),
    (lambda d: d['profile'][0].update(accel=1), r'profile\[0\]\.accel: unknown key'),
    (lambda d: d['path'].update(a=3), r'path\.a: unknown key'),
    (lambda d: d['uavs'].update(mass=[4.0, 4.0]), r'uavs\.mass: must be a scalar or a list of 3'),
    (lambda d: d['formation'].update(mu_deg=[60, 60]), r'formation\.mu_deg: must be a scalar or a list of 3'),
    (lambda d: d['initial'].update(gamma=[0, 1]), r'initial\.gamma: must be a scalar or a list of 3'),
    (lambda d: d['uavs'].update(mass=0.0), r'uavs\.mass: must be > 0'),
    (lambda d: d['uavs'].update(mass=[4.0, -1.0, 4.0]), r'uavs\.mass\[1\]: must be > 0'),
    (lambda d: d['wires'].update(length=-3.0), r'wires\.length: must be > 0'),
    (lambda d: d['uavs'].update(inertia=[0.1, 0.0, 0.1]), r'uavs\.inertia\[1\]: must be > 0'),
    (lambda d: d['uavs'].update(inertia=[0.1, 0.1]), r'uavs\.inertia: must have 3 elements'),
    (lambda d: d['sim'].update(rate=0.0), r'sim\.rate: must be > 0'),
    (lambda d: d['load'].update(mass=-1), r'load\.mass: must be > 0'),
    (lambda d: d['uavs'].update(drag=[0.3, -0.1, 0.3]), r'uavs\.drag\[1\]: must be >= 0'),
    (lambda d: d['uavs'].update(max_tilt_deg=90.0), r'uavs\.max_tilt_deg: must be in \(0, 90\)'),
    (lambda d: d['uavs'].update(max_tilt_deg=0.0), r'uavs\.max_tilt_deg: must be in \(0, 90\)'),
    (lambda d: d['path'].update(kind='helix'), r"path\.kind: unknown path kind 'helix'"),
    (lambda d: d['path'].update(direction=0), r'path\.direction: must be \+1 or -1'),
    (lambda d: d['path'].update(radius=0), r'path\.radius: must be > 0'),
    (lambda d: d['profile'][1].update(gamma_start=5.0), r'profile\[1\]: phases must be increasing'),
    (lambda d: d['profile'][0].update(gamma_end=0.0), r'profile\[0\]: phases must be increasing'),
    (lambda d: d['profile'][1].update(v_start=2.0), r'profile\[1\]: v_start .* continuous'),
    (lambda d: d['profile'][0].update(v_start=-1.0), r'profile\[0\]\.v_start: must be >= 0'),
    (lambda d: d['profile'][0].pop('v_end'), r'profile\[0\]\.v_end: is required'),
    (lambda d: d.update(profile=[]), r'profile: must have at least one phase'),
    (lambda d: d.update(graph='tree'), r"graph: unknown graph preset 'tree'"),
    (lambda d: d.update(graph={'ids': [1, 2, 3], 'edges': [[1, 2]]}), r'graph: graph is not connected'),
    (lambda d: d.update(graph={'edges': [[1, 2], [2, 2], [2, 3]]}), r'graph: edge \(2, 2\) is a self-loop'),
    (lambda d: d.update(graph=5), r'graph: must be a preset name'),
    (lambda d: d['gains'].update(kp=float('nan')), r'gains\.kp: must be finite'),
    (lambda d: d['sim'].update(gravity=float('inf')), r'sim\.gravity: must be finite'),
    (lambda d: d['uavs'].update(mass='heavy'), r"uavs\.mass: must be a number, got str 'heavy'"),
    (lambda d: d['uavs'].update(max_thrust=True), r'uavs\.max_thrust: must be a number, got bool'),
    (lambda d: d['uavs'].update(count=2.5), r'uavs\.count: must be an integer'),
    (lambda d: d['formation'].update(tilt='yes'), r'formation\.tilt: must be true or false'),
    (lambda d: d['formation'].update(mu_deg=-10.0), r'formation\.mu_deg\[0\]: elevation must be in \(0, 90\]'),
    (lambda d: d['formation'].update(l_deg=[0.0, 0.0, 120.0]), r'UAV 1 and UAV 2 have the same formation slot'),
    (lambda d: d['formation'].update(mu=1.0), r'formation\.mu: give either mu_deg'),
    (lambda d: d.update(uavs=[1, 2]), r'uavs: must be a mapping'),
    (lambda d: d['initial'].update(uav_positions=[[0, 0, 0]] * 3), r'initial\.load_position: is required'),
    (lambda d: d['initial'].update(load_position=[0, 0]), r'initial\.load_position: must have 3 elements'),
    (lambda d: d.update(path={'kind': 'line', 'length': 20.0}), r'profile: the last phase ends .* beyond the end'),
    (lambda d: d.update(path={'kind': 'spline', 'waypoints': [[0, 0, 0], [1, 0, 0]]}), r'path\.waypoints: a spline needs at least 3'),
    (lambda d: d.update(name=''), r'name: must be a non-empty string'),
    (lambda d: d.update(duration=-1.0), r'duration: must be > 0'),
]


@pytest.mark.parametrize('mutate, match', BAD)
def test_rejects_with_the_key_named(paper_dict, mutate, match):
    d = copy.deepcopy(paper_dict)
    mutate(d)
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(d)


@pytest.mark.parametrize('count, match', [(-1, 'uav_count: must be in 1..64'), (65, 'uav_count'),
                                          (2.0, 'uav_count: must be an integer')])
def test_rejects_bad_uav_count(count, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(None, uav_count=count)


def test_rescale_with_an_explicit_graph_is_refused(paper_dict):
    d = copy.deepcopy(paper_dict)
    d['graph'] = {'ids': [1, 2, 3], 'edges': [[1, 2], [2, 3]]}
    with pytest.raises(ScenarioError, match='graph: it lists 3 ids but the team has 5'):
        scenario_from_dict(d, uav_count=5)


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match='does not exist'):
        load_scenario(str(tmp_path / 'missing.yaml'))
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nuavs: [1, 2\n')
    with pytest.raises(ScenarioError, match='malformed YAML'):
        load_scenario(str(bad))
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text('- 1\n- 2\n')
    with pytest.raises(ScenarioError, match='wrong.yaml: scenario must be a mapping'):
        load_scenario(str(wrong))
    unknown = tmp_path / 'unknown.yaml'
    unknown.write_text('name: x\nsim: {rate: 100, dt: 0.01}\n')
    with pytest.raises(ScenarioError, match=r'unknown.yaml: sim\.dt: unknown key'):
        load_scenario(str(unknown))

"""cpf_core.mission_msg.spec_from_mission reads an rclpy Mission and the same message as rosbags
decodes it from a bag alike, field by field; bagmetrics' mission dict gives the same load path
(cpf_tools.bag_read.load_path_spec); the path kinds and the phase fields are those of Mission.msg."""
import math
import os
import re

import numpy as np
import pytest
from rosbags.typesys.store import Nodetype

from cpf_core.mission import MissionSpecError
from cpf_core.mission_msg import PATH_KINDS, PHASE_FIELDS, path_from_mission, spec_from_mission
from cpf_core.ros.convert import mission_from_msg, mission_to_msg
from cpf_core.scenario import load_scenario, scenario_from_dict
from cpf_msgs.msg import Mission
from cpf_testutil import ROOT
from cpf_tools import bag_read, record

PROFILE = [{'gamma_start': 0.0, 'gamma_end': 10.0, 'v_start': 0.5, 'v_end': 2.0},
           {'gamma_start': 10.0, 'gamma_end': 20.0, 'v_start': 2.0, 'v_end': 0.0}]
SCENARIOS = {
    'paper': lambda: load_scenario(),
    'line': lambda: scenario_from_dict({'path': {'kind': 'line', 'start': [1, 2, -3], 'heading_deg': 30},
                                        'profile': PROFILE}),
    'line_bounded': lambda: scenario_from_dict({'path': {'kind': 'line', 'length': 25.0}, 'profile': PROFILE}),
    'lemniscate': lambda: scenario_from_dict({'path': {'kind': 'lemniscate', 'a': 8.0, 'heading_deg': 10},
                                              'profile': PROFILE}),
    'spline': lambda: scenario_from_dict({'path': {'kind': 'spline', 'waypoints': [[0, 0, -5], [10, 4, -6],
                                                                                  [20, 0, -5], [30, 3, -5]]},
                                          'profile': PROFILE}),
    'pickup': lambda: scenario_from_dict({'ground': {'height': -1.0, 'friction': 0.3},
                                          'phases': {'set_down': [3.0, -4.0], 'timeout': 7.5},
                                          'initial': {'gamma': 0.0}}),
    'radio': lambda: scenario_from_dict({'comm': {'delay': 0.05, 'jitter': 0.1, 'loss': 0.2, 'burst': 0.3,
                                                  'outages': [{'uav': 2, 'start': 4.0, 'end': 6.0}]}}),
}


@pytest.fixture(scope='module')
def typestore():
    return record.make_typestore()


_NP = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'float32': np.float32, 'float64': np.float64,
       **{f'{s}int{b}': getattr(np, f'{s}int{b}') for s in ('', 'u') for b in (8, 16, 32, 64)}}


def _copy(ts, node, v):
    """v (a field of an rclpy message) as rosbags holds it: messages of its types, numpy arrays of numbers."""
    kind, spec = node
    if kind == Nodetype.NAME:
        _, fields = ts.fielddefs[spec]
        return ts.types[spec](**{name: _copy(ts, sub, getattr(v, name)) for name, sub in fields})
    if kind in (Nodetype.SEQUENCE, Nodetype.ARRAY):
        sub = spec[0]
        if sub[0] == Nodetype.BASE and sub[1][0] in _NP:
            return np.asarray(v, dtype=_NP[sub[1][0]])
        return [_copy(ts, sub, x) for x in v]
    return v


def as_from_a_bag(ts, msg):
    """The message as rosbags decodes it from a bag: copied structurally into rosbags' type, written
    to CDR by rosbags and read back."""
    t = 'cpf_msgs/msg/Mission'
    return ts.deserialize_cdr(ts.serialize_cdr(_copy(ts, (Nodetype.NAME, t), msg), t), t)


def _fields(spec):
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(spec).items()}


@pytest.mark.parametrize('name', sorted(SCENARIOS))
def test_an_rclpy_and_a_rosbags_message_give_the_same_spec_field_by_field(typestore, name):
    msg = mission_to_msg(SCENARIOS[name](), revision=4)
    bag = as_from_a_bag(typestore, msg)
    assert type(bag).__module__ != type(msg).__module__            # not the same kind of object
    a, b = spec_from_mission(msg), spec_from_mission(bag)
    assert _fields(a) == _fields(b) and a.revision == b.revision == 4
    assert mission_from_msg is spec_from_mission                     # the agents' reader is this one
    assert path_from_mission(bag) == a.path


@pytest.mark.parametrize('name', sorted(SCENARIOS))
def test_the_mission_dict_of_a_bag_gives_the_agents_load_path(typestore, name):
    msg = mission_to_msg(SCENARIOS[name]())
    mission = bag_read.mission_dict(as_from_a_bag(typestore, msg))
    assert bag_read.load_path_spec(mission) == spec_from_mission(msg).path
    if name == 'line':
        assert mission['path']['length'] == math.inf and bag_read.load_path_spec(mission)['length'] == math.inf


def test_an_unknown_path_kind_is_refused_and_reads_as_no_path(typestore):
    msg = mission_to_msg(load_scenario())
    msg.path_kind = 9
    with pytest.raises(MissionSpecError, match='unknown path_kind 9'):
        spec_from_mission(as_from_a_bag(typestore, msg))
    mission = bag_read.mission_dict(as_from_a_bag(typestore, msg))
    assert bag_read.load_path_spec(mission) is None and bag_read.load_path(mission) is None


def test_the_path_kinds_and_phase_fields_are_those_of_mission_msg():
    with open(os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_msgs', 'msg', 'Mission.msg'), encoding='utf-8') as f:
        text = f.read()
    consts = {int(v): k.lower() for k, v in re.findall(r'^uint8 PATH_([A-Z]+) = ([0-9]+)', text, re.M)}
    assert consts == PATH_KINDS
    assert {getattr(Mission, f'PATH_{k.upper()}'): k for k in PATH_KINDS.values()} == PATH_KINDS
    fields = Mission.get_fields_and_field_types()
    assert all(fields.get(f) == 'double' for f in PHASE_FIELDS.values()), PHASE_FIELDS
    assert bag_read.MISSION_PHASE_KEYS == tuple(PHASE_FIELDS.values())

"""Scenario -> cpf_msgs/Mission -> MissionSpec round trip (needs the generated messages)."""
import dataclasses
import math
import os

import numpy as np
import pytest

from cpf_core.formation import formation_paths
from cpf_core.graph import GraphError, preset
from cpf_core.ros.convert import (graph_from_msg, graph_to_msg, mission_from_msg,
                                       mission_to_msg)
from cpf_core.mission import MissionSpec, MissionSpecError
from cpf_core.scenario import load_scenario, scenario_from_dict
from cpf_msgs.msg import Mission

BOX = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..', 'config', 'box.yaml')
PROFILE = [{'gamma_start': 0.0, 'gamma_end': 10.0, 'v_start': 0.5, 'v_end': 2.0},
           {'gamma_start': 10.0, 'gamma_end': 20.0, 'v_start': 2.0, 'v_end': 0.0}]
SCENARIOS = {
    'paper': lambda: load_scenario(),
    'paper6': lambda: load_scenario(None, uav_count=6),
    'line': lambda: scenario_from_dict({'path': {'kind': 'line', 'start': [1, 2, -3], 'heading_deg': 30},
                                        'profile': PROFILE}),
    'line_bounded': lambda: scenario_from_dict({'path': {'kind': 'line', 'length': 25.0}, 'profile': PROFILE}),
    'lemniscate': lambda: scenario_from_dict({'path': {'kind': 'lemniscate', 'a': 8.0, 'heading_deg': 10},
                                              'profile': PROFILE}),
    'pickup': lambda: scenario_from_dict({'ground': {'height': 0.0, 'friction': 0.5}, 'initial': {'gamma': 0.0}}),
    'pickup_set_down': lambda: scenario_from_dict({'ground': {'height': -1.0, 'friction': 0.3},
                                                   'phases': {'set_down': [3.0, -4.0], 'timeout': 7.5},
                                                   'initial': {'gamma': 0.0}}),
    'spline': lambda: scenario_from_dict({'path': {'kind': 'spline', 'waypoints': [[0, 0, -5], [10, 4, -6],
                                                                                  [20, 0, -5], [30, 3, -5]]},
                                          'profile': PROFILE, 'formation': {'tilt': False}}),
    'box': lambda: load_scenario(BOX),        # a rigid load: the attachment points cross in the slots
}


@pytest.mark.parametrize('name', sorted(SCENARIOS))
def test_round_trip(name):
    scn = SCENARIOS[name]()
    msg = mission_to_msg(scn, revision=3)
    assert isinstance(msg, Mission) and msg.revision == 3 and msg.header.frame_id == 'ned'
    assert len(msg.formation) == scn.n and [s.uav_id for s in msg.formation] == list(scn.ids)
    spec = mission_from_msg(msg)
    assert spec.same_content(MissionSpec.from_scenario(scn))
    assert spec.revision == 3 and spec.tilt == scn.tilt and spec.gains == scn.gains
    a, b = formation_paths(scn), formation_paths(spec)
    for g in np.linspace(0.0, scn.gamma_end, 9):
        for fa, fb in zip(a, b):
            ra, rb = fa.eval(g), fb.eval(g)
            assert np.allclose(ra.p, rb.p, atol=1e-12) and np.allclose(ra.ddp, rb.ddp, atol=1e-12)
            assert ra.psi == pytest.approx(rb.psi, abs=1e-12)


def test_a_rigid_loads_attachment_points_cross_the_mission_and_a_point_mass_has_none():
    box = load_scenario(BOX)
    msg = mission_to_msg(box)
    got = [(s.attach.x, s.attach.y, s.attach.z) for s in msg.formation]
    assert got == [tuple(a) for a in box.load_body.attach.tolist()]
    np.testing.assert_array_equal(mission_from_msg(msg).attach, box.load_body.attach)
    paper = mission_to_msg(load_scenario())
    assert all((s.attach.x, s.attach.y, s.attach.z) == (0.0, 0.0, 0.0) for s in paper.formation)
    assert mission_from_msg(paper).attach is None and MissionSpec.from_scenario(load_scenario()).attach is None


def test_a_rigid_loads_heading_crosses_the_mission():
    box = load_scenario(BOX)
    assert (box.load_heading_fixed, box.load_heading) == (False, 0.0)           # paper.yaml's: along the path
    for fixed, angle in ((True, -0.7), (False, math.pi / 2)):
        spec = MissionSpec.from_scenario(dataclasses.replace(box, load_heading_fixed=fixed, load_heading=angle))
        msg = mission_to_msg(spec)
        assert (msg.load_heading_fixed, msg.load_heading) == (fixed, angle)
        back = mission_from_msg(msg)
        assert (back.load_heading_fixed, back.load_heading) == (fixed, angle) and back.same_content(spec)
        assert not back.same_content(MissionSpec.from_scenario(box))


def test_the_law_and_its_gains_cross_the_mission():
    scn = scenario_from_dict({'load_control': {'law': 'tilt', 'kp': 1.5, 'ki': 0.25, 'pair_kp': -2.0, 'pair_ki': 3.0,
                                               'swing_limit': 0.75, 'tension_yield': -0.5, 'shift_kp': 3.0,
                                               'shift_kd': 0.5}})
    msg = mission_to_msg(scn)
    assert (msg.law, msg.load_kp, msg.load_kd, msg.load_ki, msg.load_dob) == (Mission.LAW_TILT, 1.5, 3.0, 0.25, 2.0)
    assert (msg.load_pair_kp, msg.load_pair_delay, msg.load_pair_ki) == (-2.0, 1.6, 3.0)
    assert msg.load_swing_limit == 0.75 and msg.load_tension_yield == -0.5
    assert (msg.load_shift_kp, msg.load_shift_kd) == (3.0, 0.5)
    from types import SimpleNamespace                 # a Mission from before load_pair_ki (load_swing_limit): 0
    for field, key in (('load_pair_ki', 'pair_ki'), ('load_swing_limit', 'swing_limit'), ('load_shift_kp', 'shift_kp'),
                       ('load_shift_kd', 'shift_kd')):
        older = SimpleNamespace(**{f: getattr(msg, f) for f in msg.get_fields_and_field_types() if f != field})
        assert getattr(mission_from_msg(older).load_control, key) == 0.0
    older = SimpleNamespace(**{f: getattr(msg, f) for f in msg.get_fields_and_field_types() if f != 'load_tension_yield'})
    assert mission_from_msg(older).load_control.tension_yield is None     # before it: the sharing's own
    unset = dataclasses.replace(scn, load_control=dataclasses.replace(scn.load_control, tension_yield=None))
    assert math.isnan(mission_to_msg(unset).load_tension_yield)             # None crosses as NaN, and back
    assert mission_from_msg(mission_to_msg(unset)).load_control == unset.load_control
    for inf in (math.inf, -math.inf):                 # only NaN means none: an infinity is refused
        bad = mission_to_msg(scn)
        bad.load_tension_yield = inf
        with pytest.raises(ValueError, match='load_control.tension_yield: must be finite'):
            mission_from_msg(bad)
    assert mission_from_msg(msg).load_control == scn.load_control
    paper = mission_to_msg(load_scenario())
    assert paper.law == Mission.LAW_PAPER and mission_from_msg(paper).load_control == load_scenario().load_control
    old = mission_to_msg(load_scenario())             # a Mission from before the law's fields: the paper's
    old.law, old.load_filter = 0, 0.0
    assert mission_from_msg(old).load_control is None
    old.law = 1
    with pytest.raises(ValueError, match='law: tilt without its gains'):
        mission_from_msg(old)


def test_ground_fields():
    msg = mission_to_msg(SCENARIOS['pickup_set_down']())
    assert msg.ground and (msg.ground_height, msg.ground_friction) == (-1.0, 0.3)
    assert (msg.set_down.x, msg.set_down.y, msg.set_down.z) == (3.0, -4.0, 1.0)
    assert (msg.phase_timeout, msg.pad_radius, msg.lift_time) == (7.5, 2.0, 14.0)
    spec = mission_from_msg(msg)
    assert spec.ground.z == 1.0 and spec.phases.set_down == (3.0, -4.0)
    paper = mission_to_msg(load_scenario())
    assert not paper.ground and mission_from_msg(paper).ground is None


def test_paper_fields():
    msg = mission_to_msg(load_scenario())
    assert msg.path_kind == Mission.PATH_CIRCLE and msg.path_radius == 10.0 and msg.path_direction == 1
    assert (msg.path_origin.x, msg.path_origin.y, msg.path_origin.z) == (0.0, 0.0, -10.0)
    assert len(msg.profile) == 3 and msg.profile[0].v_start == 0.5 and msg.gamma_end == pytest.approx(62.831853)
    s = msg.formation[1]
    assert s.mu == pytest.approx(math.radians(60)) and s.l == pytest.approx(math.radians(120))
    assert (s.wire_length, s.mass, s.drag.x, s.gamma0) == (3.0, 4.0, 0.3, 0.5)
    assert msg.tilt_enabled and msg.gravity == 9.81 and (msg.kp, msg.k1) == (5.0, 30.0)


def test_unbounded_line_survives_the_wire():
    msg = mission_to_msg(SCENARIOS['line']())
    assert msg.path_length == math.inf
    assert mission_from_msg(msg).path['length'] == math.inf


@pytest.mark.parametrize('mutate, match', [
    (lambda m: setattr(m, 'path_kind', 9), 'unknown path_kind'),
    (lambda m: setattr(m, 'formation', []), 'no formation slots'),
    (lambda m: setattr(m, 'profile', []), 'bad speed profile'),
    (lambda m: setattr(m, 'path_radius', 0.0), 'bad load path'),
    (lambda m: setattr(m.formation[0], 'wire_length', -1.0), 'wire lengths must be > 0'),
    (lambda m: setattr(m.formation[1], 'uav_id', 1), 'twice'),
    (lambda m: setattr(m.formation[0], 'mu', float('nan')), 'non-finite'),
    (lambda m: setattr(m, 'gravity', 0.0), 'gravity'),
    (lambda m: (setattr(m, 'ground', True), setattr(m, 'ground_friction', -1.0)), 'ground.friction'),
    (lambda m: (setattr(m, 'ground', True), setattr(m, 'pad_radius', 1.0)), 'phases.pickup_slack'),
])
def test_bad_mission_messages(mutate, match):
    msg = mission_to_msg(load_scenario())
    mutate(msg)
    with pytest.raises(MissionSpecError, match=match):
        mission_from_msg(msg)


def test_graph_round_trip():
    g = preset('ring', [1, 2, 3, 4, 5])
    msg = graph_to_msg(g, revision=7)
    assert msg.revision == 7 and msg.name == 'ring' and list(msg.ids) == [1, 2, 3, 4, 5]
    assert msg.algebraic_connectivity == pytest.approx(g.algebraic_connectivity)
    assert graph_from_msg(msg) == g
    msg.edges_to = msg.edges_to[:-1]
    with pytest.raises(GraphError, match='differ in length'):
        graph_from_msg(msg)


def test_a_rigid_loads_rest_height_crosses_the_mission_and_a_point_mass_cannot_have_one():
    """Mission.load_rest_height: the box's half height from config/pickup_box.yaml, 0 for the paper's
    point mass, through the message and back; a point-mass mission with one is refused."""
    pickup_box = load_scenario(os.path.join(os.path.dirname(BOX), 'pickup_box.yaml'))
    spec = MissionSpec.from_scenario(pickup_box)
    msg = mission_to_msg(spec)
    assert msg.load_rest_height == 0.15 and mission_from_msg(msg).load_rest_height == 0.15
    back = mission_from_msg(msg)
    assert back.same_content(spec)
    msg.load_rest_height = 0.2
    assert not mission_from_msg(msg).same_content(spec)
    assert mission_to_msg(load_scenario()).load_rest_height == 0.0
    point = mission_to_msg(load_scenario())
    point.load_rest_height = 0.15
    with pytest.raises(MissionSpecError, match=r"^load_rest_height 0\.15 m is a rigid load's, and the mission has a point mass"):
        mission_from_msg(point)

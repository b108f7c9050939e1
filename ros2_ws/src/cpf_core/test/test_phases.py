"""cpf_core.phases: the ground: and phases: sections, the poses, the moves, and the phase rule
(PhaseMachine) against hand-computed answers."""
import math

import numpy as np
import pytest

from cpf_core.phases import (DONE, HOLD, LAND, LIFT, LOWER, PHASE_NAMES, PRETENSION, RELEASE, TAKEOFF,
                             TIGHT_GAP, TRANSPORT, Move, PhaseMachine, PhaseRunner, Sample, blend, machine_for,
                             pickup_poses, set_down_point, transport_time)
from cpf_core.mission import MissionSpec
from cpf_core.profile import SpeedProfile
from cpf_core.scenario import ScenarioError, paper_scenario, scenario_from_dict

GROUND = {'height': 0.0, 'friction': 0.5}


def pickup(**over):
    d = {'ground': dict(GROUND), 'initial': {'gamma': 0.0}}
    d.update(over)
    return scenario_from_dict(d)


def test_the_paper_has_no_ground():
    scn = paper_scenario()
    assert scn.ground is None and MissionSpec.from_scenario(scn).ground is None


def test_blend_is_a_rest_to_rest_quintic():
    assert blend(0.0) == (0.0, 0.0, 0.0) and blend(1.0) == (1.0, 0.0, 0.0)
    assert blend(0.5)[0] == pytest.approx(0.5, abs=1e-15) and blend(0.5)[1] == pytest.approx(1.875)
    assert blend(-1.0) == (0.0, 0.0, 0.0) and blend(2.0) == (1.0, 0.0, 0.0)
    h = 1e-6
    for tau in np.linspace(0.05, 0.95, 7):
        b, db, ddb = blend(tau)
        assert db == pytest.approx((blend(tau + h)[0] - blend(tau - h)[0]) / (2 * h), rel=1e-6)
        assert ddb == pytest.approx((blend(tau + h)[1] - blend(tau - h)[1]) / (2 * h), rel=1e-5, abs=1e-6)


def test_a_move_starts_and_ends_at_rest_where_it_says():
    m = Move((0.0, 0.0, 0.0), (3.0, -6.0, 9.0), 2.0, 4.0)
    p, v, a = m.at(2.0)
    assert np.array_equal(p, [0, 0, 0]) and not v.any() and not a.any()
    p, v, a = m.at(6.0)
    assert np.allclose(p, [3, -6, 9]) and not v.any() and not a.any()
    p, v, a = m.at(4.0)            # half way: peak speed 1.875 * distance / T
    assert np.allclose(p, [1.5, -3, 4.5]) and np.allclose(v, np.array([3, -6, 9]) * 1.875 / 4.0)
    held = Move((1.0, 2.0, 3.0), (9.0, 9.0, 9.0), 0.0, math.inf)
    assert np.array_equal(held.at(5.0)[0], [1, 2, 3])


def test_the_poses_of_the_pick_up():
    scn = pickup()
    P = pickup_poses(scn, scn.ground, scn.phases)
    L = scn.wire_lengths
    assert np.allclose(P.pickup, [10.0, 0.0, 0.0])              # below the start of the circle
    assert np.allclose(np.linalg.norm(P.pads - P.pickup, axis=1), scn.phases.pad_radius)
    assert np.all(P.pads[:, 2] == 0.0)
    assert np.allclose(np.linalg.norm(P.slack - P.pickup, axis=1), L - scn.phases.pickup_slack)
    assert np.allclose(np.linalg.norm(P.taut - P.pickup, axis=1), L - TIGHT_GAP)
    at_length = P.pickup + (P.taut - P.pickup) * (L / (L - TIGHT_GAP))[:, None]
    assert np.allclose(P.start - at_length, [0.0, 0.0, -10.0])  # LIFT: 10 m straight up
    # each pad lies in its slot's direction from the load
    for k in range(scn.n):
        a, b = P.pads[k, :2] - P.pickup[:2], P.taut[k, :2] - P.pickup[:2]
        assert a[0] * b[1] - a[1] * b[0] == pytest.approx(0.0, abs=1e-9) and a @ b > 0
    assert np.allclose(set_down_point(scn, scn.ground, scn.phases), [10.0, 0.0, 0.0], atol=1e-6)
    sd = pickup(phases={'set_down': [1.0, 2.0]})
    assert np.array_equal(set_down_point(sd, sd.ground, sd.phases), [1.0, 2.0, 0.0])


def test_transport_time_of_a_constant_speed():
    prof = SpeedProfile([(0.0, 12.0, 2.0, 2.0)])
    assert transport_time(prof, 0.0, 12.0, 0.05) == pytest.approx(6.0, rel=1e-9)
    assert transport_time(prof, 0.0, 12.0, 3.0) == 0.0              # never as fast as "at rest"
    paper = SpeedProfile(paper_scenario().profile)
    t1, t2 = transport_time(paper, 0.0, 62.831853, 0.05), transport_time(paper, 0.0, 62.831853, 0.2)
    assert 40.0 < t2 < t1 < 80.0


@pytest.mark.parametrize('over, key', [
    ({'ground': {'height': 0.0}}, 'ground.friction: is required'),
    ({'ground': {'height': 0.0, 'friction': -0.1}}, 'ground.friction: must be >= 0'),
    ({'ground': {'height': 'low', 'friction': 0.5}}, 'ground.height: must be a number'),
    ({'ground': {'height': 0.0, 'friction': 0.5, 'mu': 1}}, 'ground.mu: unknown key'),
    ({'ground': 3.0}, 'ground: must be null'),
    ({'ground': {'height': 11.0, 'friction': 0.5}}, 'ground.height: the ground'),
    ({'phases': {'takeoff_time': 0.0}}, 'phases.takeoff_time: must be > 0'),
    ({'phases': {'touch_depth': -0.1}}, 'phases.touch_depth: must be >= 0'),
    ({'phases': {'pad_radius': 3.0}}, 'phases.pad_radius'),
    ({'phases': {'pickup_slack': 1.6}}, 'phases.pickup_slack'),
    ({'phases': {'set_down': [1.0]}}, 'phases.set_down'),
    ({'phases': {'lift_time': float('nan')}}, 'phases.lift_time: must be finite'),
    ({'phases': {'speed': 1.0}}, 'phases.speed: unknown key'),
    ({'faults': [{'uav': 1, 'at': 30.0, 'kind': 'release'}]}, 'faults: a vehicle loss with ground'),
    ({'initial': {'gamma': 0.0, 'uav_positions': [[0, 0, -3]] * 3, 'load_position': [0, 0, 0]}},
     'initial.uav_positions: not with ground'),
    ({'initial': {'gamma': 0.0, 'load_velocity': [0, 0, 1]}}, 'initial.load_velocity: not with ground'),
    ({'phases': {'pad_radius': 0.001}}, 'phases.pad_radius: 0.001 m puts each UAV closer to the load'),
    ({'phases': {'pickup_slack': 0.0001}}, 'phases.pickup_slack: 0.0001 m is less than 0.01 m'),
    ({'ground': {'height': 9.9, 'friction': 0.5}}, "phases.lift_check: 0.5 m is not less than LIFT's climb (0.1 m"),
    ({'phases': {'lift_check': 50.0}}, "phases.lift_check: 50 m is not less than LIFT's climb (10 m"),
    ({'phases': {'lift_time': 2.0}}, 'phases.lift_time: 2 s lifts the load 10 m at up to 9.38 m/s'),
    ({'phases': {'set_down': [1e6, 0.0]}}, 'phases.set_down: LOWER would move the load'),
])
def test_bad_ground_and_phase_settings_name_the_key(over, key):
    d = {'ground': dict(GROUND), 'initial': {'gamma': 0.0}}
    d.update(over)
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d)
    assert key in str(e.value)


# ------------------------------------------------------------------------------------ the rule
S = paper_scenario().phases        # takeoff 6, pretension 6, lift 14, ... timeout 15


def machine(transport=50.0, lift=10.0):
    return PhaseMachine(S, lift, transport, ids=(1, 2, 3))


def sample(t, uav_down=(False,) * 3, taut=(True,) * 3, load_down=False, speed=0.0, height=5.0):
    return Sample(t=t, uav_on_ground=tuple(uav_down), taut=tuple(taut), load_on_ground=load_down, load_speed=speed,
                  load_height=0.0 if load_down else height)


def test_the_phases_in_order_each_on_the_state_that_opens_its_gate():
    m = machine()
    # TAKEOFF: 6 s and every UAV off its pad; UAV 2 still down at 6 s, up at 6.5 s
    assert m.update(sample(0.0, uav_down=(True,) * 3, taut=(False,) * 3, load_down=True)) == TAKEOFF
    assert m.update(sample(6.0, uav_down=(False, True, False), taut=(False,) * 3, load_down=True)) == TAKEOFF
    assert m.update(sample(6.5, taut=(False,) * 3, load_down=True)) == PRETENSION and m.since == 6.5
    # PRETENSION: 6 s and every wire taut
    assert m.update(sample(12.5, taut=(True, True, False), load_down=True)) == PRETENSION
    assert m.update(sample(12.6, load_down=True)) == LIFT
    # LIFT: 14 s, the load off the ground and at rest
    assert m.update(sample(26.6, speed=0.06)) == LIFT
    assert m.update(sample(26.7, speed=0.04)) == TRANSPORT
    assert m.update(sample(76.6, speed=0.01)) == TRANSPORT          # 49.9 s < 50 s
    assert m.update(sample(76.7, speed=0.01)) == LOWER
    # LOWER: 14 s, the load on the ground and at rest
    assert m.update(sample(90.7, speed=0.0)) == LOWER                   # 13.9 s < 14 s
    assert m.update(sample(90.8, speed=0.01, height=0.06)) == LOWER      # 6 cm above: not yet
    assert m.update(sample(90.9, speed=0.01, height=0.04)) == RELEASE    # 4 cm < touch_depth
    assert m.update(sample(94.9, load_down=False, taut=(False,) * 3)) == RELEASE   # not settled yet
    assert m.update(sample(95.0, load_down=True, taut=(False,) * 3)) == LAND
    assert m.update(sample(102.9, uav_down=(True, True, False), load_down=True)) == LAND
    assert m.update(sample(103.0, uav_down=(True,) * 3, load_down=True)) == DONE
    assert m.update(sample(200.0, load_down=True)) == DONE
    assert [PHASE_NAMES[p] for _, p, _ in m.changes] == [
        'TAKEOFF', 'PRETENSION', 'LIFT', 'TRANSPORT', 'LOWER', 'RELEASE', 'LAND', 'DONE']
    assert [t for t, _, _ in m.changes] == [0.0, 6.5, 12.6, 26.7, 76.7, 90.9, 95.0, 103.0]


def test_a_wire_that_never_goes_taut_holds_the_team_with_its_reason():
    m = machine()
    m.update(sample(6.0, taut=(False,) * 3, load_down=True))
    assert m.phase == PRETENSION
    assert m.update(sample(26.99, taut=(True, True, False), load_down=True)) == PRETENSION
    assert m.update(sample(27.0, taut=(True, True, False), load_down=True)) == HOLD     # 6 + 6 + 15
    assert m.reason == 'PRETENSION timed out: the wire of UAV 3 never went taut' and m.held_from == PRETENSION
    assert m.update(sample(40.0)) == HOLD


def test_a_load_too_heavy_to_lift_holds_once_the_formation_is_lift_check_up():
    m = machine(lift=10.0)
    m.update(sample(6.0, load_down=True))
    m.update(sample(12.0, load_down=True))
    assert m.phase == LIFT
    # blend(tau) * 10 m = 0.5 m: tau = 0.2215..., so at 12 + 14 tau s
    tau = float(next(x for x in np.linspace(0, 1, 2_000_001) if blend(x)[0] * 10.0 >= 0.5))
    t_hold = 12.0 + 14.0 * tau
    assert m.update(sample(t_hold - 0.01, load_down=True)) == LIFT
    assert m.update(sample(t_hold + 1e-6, load_down=True)) == HOLD
    assert m.reason.startswith('LIFT stopped: the load is still on the ground with the formation 0.50 m up')


def test_a_uav_stuck_on_its_pad_and_a_landing_that_fails():
    m = machine()
    assert m.update(sample(20.99, uav_down=(False, False, True), load_down=True)) == TAKEOFF
    assert m.update(sample(21.0, uav_down=(False, False, True), load_down=True)) == HOLD
    assert m.reason == 'TAKEOFF timed out: UAV 3 is still on its pad'


def test_the_agents_fly_continuous_references_through_the_phases():
    scn = pickup()
    spec = MissionSpec.from_scenario(scn)
    r = PhaseRunner(spec, 2, spec.ground, spec.phases, SpeedProfile(spec.profile))
    P = r.P
    assert np.array_equal(r.reference(0.0).p, P.pads[1]) and r.reference(0.0).tension_per_kg == 0.0
    assert np.allclose(r.reference(6.0).p, P.slack[1])
    # PRETENSION from 6 s: out to the wire's length over 3 s, then the tension ramps over 3 s
    r.machine._go(6.0, PRETENSION)
    r._entered(PRETENSION, 6.0, None)
    assert np.allclose(r.reference(6.0).p, P.slack[1]) and np.allclose(r.reference(9.0).p, P.taut[1])
    assert r.reference(9.0).factor == 0.0 and r.reference(10.5).factor == pytest.approx(0.5)
    assert r.reference(12.0).tension_per_kg == pytest.approx(P.tension_per_kg[1])
    r.machine._go(12.0, LIFT)
    r._entered(LIFT, 12.0, None)
    assert np.allclose(r.reference(26.0).p, P.start[1])
    from cpf_core.formation import formation_paths
    assert np.allclose(P.start[1], formation_paths(spec)[1].eval(0.0).p)     # TRANSPORT's first reference


def test_the_feed_forward_is_capped_by_the_wire_while_the_load_is_set_down():
    scn = pickup()
    spec = MissionSpec.from_scenario(scn)
    r = PhaseRunner(spec, 1, spec.ground, spec.phases, SpeedProfile(spec.profile))
    assert not r.reference(0.0).capped                      # TAKEOFF
    from cpf_core.formation import formation_paths
    ref_at = formation_paths(spec)[0].eval
    r._gamma = 60.0
    r.machine._go(80.0, LOWER)
    r._entered(LOWER, 80.0, lambda: ref_at(60.0))
    assert not r.reference(86.9).capped and r.reference(87.0).capped      # LOWER's second half
    r.machine._go(94.0, RELEASE)
    r._entered(RELEASE, 94.0, None)
    assert r.reference(95.0).capped and r.reference(95.0).factor < 1.0


class _State:
    """The fields of a cpf_core.cdr.StateArrays the phase rule reads."""
    def __init__(self, step, p, load_on_ground=True):
        self.step, self.stamp = step, step * 0.01
        self.p = np.asarray(p, dtype=float)
        self.ids = np.arange(1, len(p) + 1)
        self.on_ground = np.zeros(len(p), bool)
        self.taut = np.zeros(len(p), bool)
        self.load_on_ground = load_on_ground
        self.load_v = np.zeros(3)
        self.load_p = np.zeros(3)

    def index_of(self, uid):
        return int(uid) - 1


def test_an_agent_started_in_the_middle_of_a_ground_mission_holds_where_its_uav_is():
    scn = pickup()
    spec = MissionSpec.from_scenario(scn)
    r = PhaseRunner(spec, 2, spec.ground, spec.phases, SpeedProfile(spec.profile))
    p = [[1.0, 2.0, -3.0], [4.0, 5.0, -6.0], [7.0, 8.0, -9.0]]
    assert r.update(_State(5000, p), None) == HOLD
    assert r.machine.reason.startswith('this agent started in the middle of a mission from the ground')
    assert np.array_equal(r.reference(50.0).p, [4.0, 5.0, -6.0]) and not r.reference(50.0).dp.any()
    assert r.update(_State(5001, p), None) == HOLD                     # for good
    fresh = PhaseRunner(spec, 2, spec.ground, spec.phases, SpeedProfile(spec.profile))
    assert fresh.update(_State(0, fresh.P.pads), None) == TAKEOFF      # a start at step 0 is a start


def test_hold_from_transport_holds_transport_s_reference_not_lift_s():
    scn = pickup()
    spec = MissionSpec.from_scenario(scn)
    r = PhaseRunner(spec, 1, spec.ground, spec.phases, SpeedProfile(spec.profile))
    from cpf_core.formation import formation_paths
    here = formation_paths(spec)[0].eval(40.0)
    r.machine._go(26.0, TRANSPORT)
    r._entered(TRANSPORT, 26.0, None, LIFT)
    r.machine._go(90.0, HOLD, 'TRANSPORT timed out')
    r._load_on_ground = False
    r._entered(HOLD, 90.0, lambda: here, TRANSPORT)
    ref = r.reference(95.0)
    assert np.allclose(ref.p, here.p) and not ref.dp.any() and ref.factor == 1.0
    assert ref.psi == pytest.approx(here.psi) and ref.tension_per_kg == pytest.approx(here.tension_per_kg)


# ------------------------------------------------------------------ a rigid box (issue 32, config/pickup_box.yaml)
BOX = {'uavs': {'count': 4}, 'load': {'kind': 'rigid', 'mass': 2.0, 'sides': [0.8, 0.6, 0.3], 'attach': 'top_corners'},
       'load_control': {'law': 'tilt'}}


def test_the_poses_of_a_box_put_each_wire_at_its_length_from_its_corner_with_the_box_flat_on_the_ground():
    """The box's centre rests half its height (0.15 m) above the ground below the start of the
    path; each UAV's pick-up poses are its wire's length less the slack (TIGHT_GAP, pickup_slack)
    from its attachment point on the box lying there level, along the first pose's wire; LIFT
    raises the whole formation straight up to the first pose, the box's centre from 0.15 to 10 m."""
    from cpf_core.formation import formation_paths
    scn = pickup(**BOX)
    spec = MissionSpec.from_scenario(scn)
    assert spec.load_rest_height == pytest.approx(0.15, abs=1e-15)
    for src in (scn, spec):
        P = pickup_poses(src, src.ground, src.phases)
        L = scn.wire_lengths
        assert np.allclose(P.pickup, [10.0, 0.0, -0.15], atol=1e-12)
        fps = formation_paths(src)
        att = np.array([fp.attach_offset(0.0) for fp in fps])
        corner = P.pickup + att                              # the attachment points of the box on the ground
        assert np.allclose(corner[:, 2], -0.3, atol=1e-12)    # the top corners, 0.3 m up
        assert np.allclose(np.linalg.norm(P.taut - corner, axis=1), L - TIGHT_GAP, atol=1e-12)
        assert np.allclose(np.linalg.norm(P.slack - corner, axis=1), L - scn.phases.pickup_slack, atol=1e-12)
        u = np.array([fp.eval(0.0).wire_dir for fp in fps])
        assert np.allclose((P.taut - corner) / (L - TIGHT_GAP)[:, None], u, atol=1e-12)
        at_length = corner + u * L[:, None]
        assert np.allclose(P.start - at_length, [0.0, 0.0, -9.85], atol=1e-9)   # the centre from 0.15 to 10 m
        assert np.allclose(np.linalg.norm(P.pads[:, :2] - P.pickup[:2], axis=1), scn.phases.pad_radius)


def test_a_box_at_rest_on_the_ground_is_at_zero_height_and_is_set_down_with_its_centre_half_its_height_up():
    from cpf_core.formation import formation_paths
    scn = pickup(**BOX)
    spec = MissionSpec.from_scenario(scn)
    s = _State(0, np.zeros((4, 3)))
    s.load_p = np.array([10.0, 0.0, -0.15])
    assert Sample.of_state(s, 0.0, spec.load_rest_height).load_height == pytest.approx(0.0, abs=1e-15)
    assert Sample.of_state(s, 0.0).load_height == pytest.approx(0.15)          # a point mass's
    r = PhaseRunner(spec, 3, spec.ground, spec.phases, SpeedProfile(spec.profile))
    fp = formation_paths(spec)[2]
    r._gamma = 62.0
    r.machine._go(100.0, LOWER)
    r._entered(LOWER, 100.0, lambda: fp.eval(62.0))
    assert np.allclose(r.set_down, [10.0, 0.0, -0.15], atol=1e-6)              # the circle's end, the centre up
    corner = r.set_down + fp.attach_offset(62.0)
    end = r.reference(114.0).p
    assert np.linalg.norm(end - corner) == pytest.approx(scn.wire_lengths[2] - TIGHT_GAP, abs=1e-12)
    r.machine._go(114.0, RELEASE)
    r._entered(RELEASE, 114.0, None)
    assert np.linalg.norm(r.reference(118.0).p - corner) == pytest.approx(scn.wire_lengths[2] - scn.phases.pickup_slack,
                                                                          abs=1e-12)


def test_a_box_on_the_ground_needs_one_start_gamma_and_pads_clear_of_it():
    with pytest.raises(ScenarioError, match=r'^initial\.gamma: a rigid load starts lying level on the ground'):
        pickup(**dict(BOX, initial={'gamma': [0.0, 0.1, 0.0, 0.0]}))
    with pytest.raises(ScenarioError, match=r"^phases\.pad_radius: 0\.8 m puts a pad within 0\.5 m of the load's box"):
        pickup(**dict(BOX, phases={'pad_radius': 0.8}))

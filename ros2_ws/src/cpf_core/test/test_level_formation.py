"""The formation that holds a rigid load level (cpf_core.level_formation; issue 32, item 3;
docs/rigid_load.md, "Holding the load level"), against the equilibrium it is designed for: at
every gamma the wires' forces per kg of load carry its effective gravity w = g e3 - a_L exactly
and make no moment about the centre of the level load (the bar's: exactly the roll moment that
forces on its line of attachments cannot cancel), each UAV sits at its wire's length from its
attachment point, and at rest the slots are the point mass's frame's."""
import math
import os

import numpy as np
import pytest

from cpf_core.formation import FormationPath, formation_paths
from cpf_core.level_formation import FD_STEP, LevelFormationPath
from cpf_core.scenario import load_scenario, scenario_from_dict

CONFIG = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..', 'config')
GAMMAS = (2.0, 10.0, 30.0, 50.0, 60.0)      # [m] accelerating, cruising at 3 m/s and braking


def _paths(name, **load):
    if not load:
        return formation_paths(load_scenario(os.path.join(CONFIG, f'{name}.yaml')))
    import yaml
    with open(os.path.join(CONFIG, f'{name}.yaml')) as f:
        d = yaml.safe_load(f)
    d['load'].update(load)
    return formation_paths(scenario_from_dict(d))


def _wrench(fps, gamma):
    """(sum t_i + w, sum a_i x t_i in the load's body frame, t (N,3), u, T) per kg at gamma."""
    lv = fps[0].level
    off, u, T = lv.slots(gamma)
    t = T[:, None] * u
    Rd = lv.attitude(gamma)
    arms = lv.attach @ Rd.T
    w = np.array([0.0, 0.0, fps[0].gravity]) - fps[0].frame.load_acceleration(gamma)
    return t.sum(axis=0) + w, Rd.T @ np.cross(arms, t).sum(axis=0), t, u, T, w, Rd


@pytest.mark.parametrize('name', ['box', 'plate'])
def test_the_wires_carry_the_load_with_no_moment_about_its_centre(name):
    fps = _paths(name)
    assert all(isinstance(f, LevelFormationPath) for f in fps)
    for g in GAMMAS:
        force, moment, t, u, T, w, Rd = _wrench(fps, g)
        assert np.abs(force).max() < 1e-12 and np.abs(moment).max() < 1e-12
        assert T.min() > 0.0
        np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-14)
        for k, f in enumerate(fps):                     # each UAV at its wire's length from its attachment point
            r = f.eval(g)
            a = fps[0].load_position(g) + Rd @ f.attach
            assert np.linalg.norm(r.p - a) == pytest.approx(f.wire_length, abs=1e-12)
            np.testing.assert_allclose(r.wire_dir, u[k], atol=1e-15)
            assert r.tension_per_kg == pytest.approx(T[k], abs=1e-15)


def test_the_boxs_redundant_wires_share_it_evenly():
    fps = _paths('box')
    for g in GAMMAS:
        T = _wrench(fps, g)[4]
        assert (T.max() - T.min()) / T.mean() < 0.015        # cruise: 0.26 %; braking: 1.3 %


def test_the_bars_line_of_attachments_leaves_only_its_roll_moment():
    # held across the track (config/bar.yaml): the wires end on a line 0.025 m above the bar's axis,
    # so a force F_y across the bar makes a roll moment 0.025 F_y that no tension cancels; the
    # force is carried exactly and every other moment is zero
    fps = _paths('bar')
    for g in GAMMAS:
        force, moment, t, u, T, w, Rd = _wrench(fps, g)
        assert np.abs(force).max() < 1e-11
        assert moment[0] == pytest.approx(0.025 * (Rd.T @ -w)[1], abs=1e-12)
        assert abs(moment[1]) < 1e-12 and abs(moment[2]) < 1e-12
    assert abs(_wrench(fps, 30.0)[1][0]) < 1e-12          # the cruise's force lies along the bar


@pytest.mark.parametrize('name, tol', [('box', 1e-12), ('bar', 1e-12),
                                       ('plate', 5e-7)])   # its corners are given to 7 digits: 1e-7 off one circle
def test_at_rest_the_slots_are_the_point_mass_frames_and_its_tensions(name, tol):
    fps = _paths(name)
    lv = fps[0].level
    off, u, T = lv.slots(30.0, w=(0.0, 0.0, fps[0].gravity))
    Rd = lv.attitude(30.0)
    for k, f in enumerate(fps):
        np.testing.assert_allclose(off[k], Rd @ (f.attach + f.rho), atol=tol)
        assert f.rest_tension_per_kg(30.0) == pytest.approx(fps[0].gravity * f.share[2], abs=tol)


def test_the_derivatives_are_those_of_the_path_to_the_differences_accuracy():
    fps = _paths('box')
    for g in GAMMAS:
        for f in fps:
            r = f.eval(g)
            h = 0.05                                       # a five-point stencil, another step
            p = [f.eval(g + j * h).p for j in (-2, -1, 1, 2)]
            dp = (p[0] - 8.0 * p[1] + 8.0 * p[2] - p[3]) / (12.0 * h)
            ddp = (-p[0] + 16.0 * p[1] - 30.0 * r.p + 16.0 * p[2] - p[3]) / (12.0 * h * h)
            np.testing.assert_allclose(r.dp, dp, atol=1e-6)     # h^2 p''' / 6 of FD_STEP
            np.testing.assert_allclose(r.ddp, ddp, atol=1e-5)
            assert f.eval_dp(g) == tuple(float(x) for x in r.dp)    # the same numbers
    assert FD_STEP == 1e-2


def test_the_heading_is_the_paths_plus_an_angle_or_fixed():
    tangent = [f.level.attitude(g) for f in _paths('box')[:1] for g in GAMMAS]
    turned = _paths('box', heading_angle_deg=30.0)
    fixed = _paths('box', heading='fixed', heading_angle_deg=-45.0)
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    Rz30 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = math.cos(math.radians(-45.0)), math.sin(math.radians(-45.0))
    Rz45 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for k, g in enumerate(GAMMAS):
        np.testing.assert_allclose(turned[0].load_attitude(g), tangent[k] @ Rz30, atol=1e-12)
        np.testing.assert_allclose(fixed[0].load_attitude(g), Rz45, atol=1e-15)
        for fps in (turned, fixed):
            force, moment = _wrench(fps, g)[:2]
            assert np.abs(force).max() < 1e-12 and np.abs(moment).max() < 1e-12


def test_a_point_mass_keeps_the_papers_formation():
    fps = formation_paths(load_scenario())
    assert all(type(f) is FormationPath for f in fps)
    box = _paths('box')
    assert box[1].mu == box[1].base.mu and box[1].share == box[1].base.share and box[1].frame is box[0].frame


def test_the_kernels_solver_is_numpys_and_takes_a_singular_consistent_system():
    from cpf_core.level_kernel import _solve_full_pivot
    rng = np.random.default_rng(32)
    M = rng.normal(size=(6, 6))
    b = rng.normal(size=6)
    np.testing.assert_allclose(_solve_full_pivot(M, b), np.linalg.solve(M, b), rtol=1e-12, atol=1e-12)
    B = rng.normal(size=(6, 5))
    S = B @ B.T                                    # symmetric, rank 5, as the bar's A Q A^T
    c = S @ rng.normal(size=6)                     # in its range: consistent
    x = _solve_full_pivot(S, c)
    np.testing.assert_allclose(S @ x, c, atol=1e-11)


def test_a_transition_blends_the_two_paths_with_exact_derivatives():
    from cpf_core.level_formation import LevelTransition
    a, b = _paths('box')[0], _paths('box', heading_angle_deg=20.0)[0]
    tr = LevelTransition(a, b, 25.0, 5.0, 4)
    assert tr.blend(24.0) == (0.0, 0.0, 0.0) and tr.blend(31.0) == (1.0, 0.0, 0.0)
    np.testing.assert_array_equal(tr.eval(24.0).p, a.eval(24.0).p)
    np.testing.assert_array_equal(tr.eval(30.5).p, b.eval(30.5).p)
    for g in (25.5, 27.5, 29.0):
        r = tr.eval(g)
        h = 0.05
        p = [tr.eval(g + j * h).p for j in (-2, -1, 1, 2)]
        np.testing.assert_allclose(r.dp, (p[0] - 8.0 * p[1] + 8.0 * p[2] - p[3]) / (12.0 * h), atol=1e-6)
        np.testing.assert_allclose(r.ddp, (-p[0] + 16.0 * p[1] - 30.0 * r.p + 16.0 * p[2] - p[3]) / (12.0 * h * h),
                                   atol=1e-4)
        np.testing.assert_allclose(tr.eval_dp(g), r.dp, atol=1e-15)
        assert np.linalg.norm(r.wire_dir) == pytest.approx(1.0, abs=1e-15)
    assert tr.uav_count == 4 and tr.frame is b.frame


def test_three_corners_of_the_box_share_it_evenly_where_the_point_mass_share_would_not():
    # the box after losing UAV 2: corners 1, 3, 4; the point mass's minimum-norm shares along the
    # radial wires give corner 4, off the diagonal 1-3 through the centre, a quarter of corner 1's
    from cpf_core.mission import MissionSpec
    from cpf_core.replan import replan_spec
    spec = replan_spec(MissionSpec.from_scenario(load_scenario(os.path.join(CONFIG, 'box.yaml'))), [2])
    assert spec.ids == (1, 3, 4) and spec.attach.shape == (3, 3)
    fps = formation_paths(spec)
    point = [f.base.rest_tension_per_kg(30.0) for f in fps]
    level = [f.rest_tension_per_kg(30.0) for f in fps]
    assert min(point) < 0.3 * max(point) and min(level) > 0.7 * max(level)
    for g in GAMMAS:
        force, moment, t, u, T, w, Rd = _wrench(fps, g)
        assert np.abs(force).max() < 1e-12 and np.abs(moment).max() < 1e-12
        assert T.min() > 0.7 * T.max()


@pytest.mark.parametrize('name', ['box', 'plate', 'bar'])
def test_the_attachment_offset_is_where_the_slot_puts_the_wires_end(name):
    """attach_offset(gamma) = R_d(gamma) r_i, the slot's offset from p_L less its wire L_i u_i: the
    point the tilt law on a rigid load measures its wire's end against (cpf_agent.load_law). A
    transition's is the survivors' path's."""
    from cpf_core.level_formation import LevelTransition
    fps = _paths(name)
    for g in GAMMAS:
        off, u, _ = fps[0].level.slots(g)
        for i, f in enumerate(fps):
            np.testing.assert_allclose(f.attach_offset(g), off[i] - f.wire_length * u[i], atol=1e-12)
    if name == 'box':                                    # level, along the tangent: the corner's r_i turned by psi_h
        psi = math.atan2(*fps[0].frame.path.jet_list_third_order(GAMMAS[1])[1][1::-1])
        c, s = math.cos(psi), math.sin(psi)
        r = fps[0].level.attach[0]
        np.testing.assert_allclose(fps[0].attach_offset(GAMMAS[1]), [c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]],
                                   atol=1e-15)
        turned = _paths('box', heading_angle_deg=20.0)[0]           # a transition's is its target's, not its start's
        tr = LevelTransition(fps[0], turned, 25.0, 5.0, 4)
        for g in (24.0, 27.0, 31.0):
            np.testing.assert_array_equal(tr.attach_offset(g), turned.attach_offset(g))
        assert np.linalg.norm(turned.attach_offset(27.0) - fps[0].attach_offset(27.0)) > 0.1


@pytest.mark.parametrize('name', ['box', 'plate', 'bar'])
def test_the_smoothed_reference_in_one_call_is_the_straightforward_one_bit_for_bit(name):
    """LevelFormationPath.eval_smoothed (its seven allocations in one compiled call,
    level_kernel.slots_many) against eval with p_d'' replaced by (eval_dp(gamma + w) - eval_dp(gamma
    - w)) / (2 w), what cpf_agent.agent_mission.smoothed_reference computed from them: every field
    equal, at 50 seeded gammas over the mission, with and without a load law's bias."""
    fps = _paths(name)
    rng = np.random.default_rng(32)
    w = 0.5
    for bias in (None, (0.3, -0.2, 0.1)):
        for fp in fps:
            fp.frame.set_bias(bias)
            for g in rng.uniform(0.0, 62.8, 50):
                r = fp.eval(g)
                ax, ay, az = fp.eval_dp(g + w)
                bx, by, bz = fp.eval_dp(g - w)
                want = r._replace(ddp=np.array(((ax - bx) / (2 * w), (ay - by) / (2 * w), (az - bz) / (2 * w))))
                got = fp.eval_smoothed(g, w)
                for a, b in zip(got, want):
                    assert np.array_equal(np.asarray(a), np.asarray(b)), (name, bias, g, a, b)
            fp.frame.set_bias(None)


def test_the_agents_reference_takes_the_one_call_path_of_a_level_path_only():
    """cpf_agent.agent_mission.smoothed_reference: a LevelFormationPath's eval goes to its own
    eval_smoothed; a LevelTransition's (which hands unknown attributes on to the path it blends
    to) does not, and blends."""
    from unittest import mock
    from cpf_agent.agent_mission import smoothed_reference
    from cpf_core.level_formation import LevelTransition
    fps = _paths('box')
    with mock.patch.object(LevelFormationPath, 'eval_smoothed', autospec=True,
                           side_effect=LevelFormationPath.eval_smoothed) as spy:
        r = smoothed_reference(fps[0].eval, 0.5)(10.0)
        assert spy.call_count == 1 and np.array_equal(r.p, fps[0].eval(10.0).p)
        tr = LevelTransition(fps[1], fps[0], 9.0, 4.0, 4)
        got = smoothed_reference(tr.eval, 0.5)(10.0)
        assert spy.call_count == 1                          # the transition's own eval, not its target's
        assert not np.allclose(got.p, fps[0].eval(10.0).p)  # blended, a quarter of the way

"""Formation paths of Sec. VI with the load-frame tilt (pure, no rclpy)."""
import math

import numpy as np
import pytest

from cpf_core.geometry import formation_offsets
from cpf_core.formation import (FormationPath, LoadFrame, formation_paths,
                                   tensions_along_path, tension_spread)
from cpf_core.mission import MissionSpec
from cpf_core.scenario import load_scenario, scenario_from_dict

G = 9.81


def _mission_gammas(scn, n=500):
    """The whole mission, acceleration and deceleration included, plus every phase boundary."""
    g = np.linspace(0.0, scn.gamma_end, n)
    bounds = [b for ph in scn.profile for b in ph[:2]]
    return np.unique(np.concatenate([g, bounds]))


def _max_spread(fps, scn, gammas):
    return max(tension_spread(tensions_along_path(fps, g, scn.load_mass)) for g in gammas)


@pytest.mark.parametrize('n_uavs', [3, 4, 6])
def test_equal_tensions_along_the_paper_mission(n_uavs):
    scn = load_scenario(None, uav_count=n_uavs)
    assert scn.n == n_uavs
    fps = formation_paths(scn)
    spread = _max_spread(fps, scn, _mission_gammas(scn))
    assert spread < 0.005            # acceptance: 0.5 %
    assert spread < 1e-9             # the exact tilt leaves none at all


def test_tilt_disabled_shows_the_spread_it_removes():
    scn = load_scenario()
    gam = _mission_gammas(scn)
    with_tilt = _max_spread(formation_paths(scn), scn, gam)
    without = _max_spread(formation_paths(scn, tilt=False), scn, gam)
    print(f'max tension spread along the mission: tilt {with_tilt:.2e}, no tilt {without:.1%}')
    assert without > 0.3             # ~55 % in cruise at 3 m/s on R = 10 m
    assert without > 1e6 * with_tilt
    # in cruise, analytically: a level frame sees the centripetal 0.9 m/s^2 only through the wires
    cruise = 0.5 * (scn.profile[1][0] + scn.profile[1][1])
    T = tensions_along_path(formation_paths(scn, tilt=False), cruise, scn.load_mass)
    assert tension_spread(T) == pytest.approx(0.5504587, abs=1e-6)


def test_tilt_flag_from_the_scenario():
    d = {'formation': {'tilt': False}}
    scn = scenario_from_dict(d)
    assert not scn.tilt
    assert all(not f.tilt for f in formation_paths(scn))


def test_cruise_tension_matches_the_analytic_value():
    scn = load_scenario()
    fps = formation_paths(scn)
    cruise = 0.5 * (scn.profile[1][0] + scn.profile[1][1])
    T = tensions_along_path(fps, cruise, scn.load_mass)
    expected = scn.load_mass * math.hypot(G, 3.0 ** 2 / 10.0) / (3 * math.sin(math.radians(60)))
    assert T == pytest.approx([expected] * 3, rel=1e-12)
    assert expected == pytest.approx(3.79, abs=0.005)    # ERRATA's reference figure


def test_tilt_angles_and_signs():
    """phi = +atan(kappa v^2 / g); theta = -atan(v v' / sqrt(g^2 + (kappa v^2)^2))."""
    scn = load_scenario()
    frame = formation_paths(scn)[0].frame
    path, prof = frame.path, frame.profile
    for g in (1.0, 7.0, 15.0, 30.0, 50.0, 60.0):
        v, v1, _ = prof.eval(g)
        kap = path.curvature(g)
        psi, phi, th = frame.angles(g)
        assert phi == pytest.approx(math.atan(kap * v * v / G), abs=1e-12)
        assert th == pytest.approx(-math.atan(v * v1 / math.hypot(G, kap * v * v)), abs=1e-12)
        assert psi == pytest.approx(path.tangent_angle(g), abs=1e-12)
        # the frame's z axis is the load's effective gravity g e3 - a
        R = frame.matrix(g)
        w = np.array([0.0, 0.0, G]) - frame.load_acceleration(g)
        assert np.allclose(R[:, 2], w / np.linalg.norm(w), atol=1e-12)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    # the circle turns right (kappa > 0), so the frame banks into the turn: phi > 0; it pitches
    # back (theta < 0) while accelerating and forward while decelerating
    assert frame.angles(10.0)[1] > 0
    assert frame.angles(10.0)[2] < 0 < frame.angles(52.0)[2]


def test_wire_geometry_and_slot():
    scn = load_scenario()
    fps = formation_paths(scn)
    rho = formation_offsets(math.radians(60), 0.0, 3.0)[0]
    assert np.allclose(rho, [1.5, 0.0, -3.0 * math.sin(math.radians(60))])   # (51), above the load
    for g in np.linspace(0.0, scn.gamma_end, 37):
        pl = fps[0].load_position(g)
        for f, L in zip(fps, scn.wire_lengths):
            p = f.eval(g).p
            assert np.linalg.norm(p - pl) == pytest.approx(L, abs=1e-12)
            assert p[2] < pl[2]                                             # NED: above the load
            assert np.allclose(p, pl + f.load_frame(g) @ f.rho, atol=1e-12)  # (56)


def _fd_check(fp, gammas, h=1e-4, tol=1e-6):
    for g in gammas:
        r = fp.eval(g)
        a, b = fp.eval(g + h), fp.eval(g - h)
        a2, b2 = fp.eval(g + 2 * h), fp.eval(g - 2 * h)

        def d(x):
            return (8 * (x[0] - x[1]) - (x[2] - x[3])) / (12 * h)
        assert np.allclose(d((a.p, b.p, a2.p, b2.p)), r.dp, atol=tol), g
        assert np.allclose(d((a.dp, b.dp, a2.dp, b2.dp)), r.ddp, atol=tol), g
        dpsi = d([math.remainder(x.psi - r.psi, 2 * math.pi) for x in (a, b, a2, b2)])
        assert dpsi == pytest.approx(r.dpsi, abs=tol)
        assert d((a.v, b.v, a2.v, b2.v)) == pytest.approx(r.dv, abs=tol)
        assert d((a.dpsi, b.dpsi, a2.dpsi, b2.dpsi)) == pytest.approx(r.ddpsi, abs=tol)


def _interior(scn, n):
    """Sample points away from the phase boundaries (where v_L''' and so p_d'' jump)."""
    bounds = np.array([b for ph in scn.profile for b in ph[:2]])
    g = np.linspace(0.05, scn.gamma_end + 3.0, n)
    return [x for x in g if np.min(np.abs(bounds - x)) > 1e-3]


@pytest.mark.parametrize('tilt', [True, False])
def test_derivatives_match_finite_differences_paper(tilt):
    scn = load_scenario()
    for fp in formation_paths(scn, tilt=tilt):
        _fd_check(fp, _interior(scn, 61))


PATH_SPECS = {
    'lemniscate': {'kind': 'lemniscate', 'center': [0.0, 0.0, -10.0], 'a': 12.0, 'heading_deg': 20.0},
    'spline': {'kind': 'spline', 'waypoints': [[0, 0, -10], [15, 5, -12], [30, -5, -10], [45, 0, -11],
                                               [55, 15, -10]]},
    'line': {'kind': 'line', 'start': [0.0, 0.0, -10.0], 'heading_deg': -45.0, 'length': 100.0},
    'circle_ccw': {'kind': 'circle', 'center': [5.0, 0.0, -8.0], 'radius': 8.0, 'direction': -1},
}


@pytest.mark.parametrize('kind', sorted(PATH_SPECS))
def test_other_paths_derivatives_and_tensions(kind):
    d = {'path': PATH_SPECS[kind],
         'profile': [{'gamma_start': 0.0, 'gamma_end': 12.0, 'v_start': 0.5, 'v_end': 2.5},
                     {'gamma_start': 12.0, 'gamma_end': 30.0, 'v_start': 2.5, 'v_end': 2.5},
                     {'gamma_start': 30.0, 'gamma_end': 45.0, 'v_start': 2.5, 'v_end': 0.0}]}
    for n in (3, 5):
        scn = scenario_from_dict(d, uav_count=n)
        fps = formation_paths(scn)
        _fd_check(fps[0], _interior(scn, 23))
        assert _max_spread(fps, scn, _mission_gammas(scn, 120)) < 1e-9


def test_shared_frame_and_cache_consistency():
    scn = load_scenario()
    fps = formation_paths(scn)
    assert all(f.frame is fps[0].frame for f in fps)
    alone = FormationPath(scn.path, scn.profile, scn.mu[1], scn.l[1], scn.wire_lengths[1], scn.gravity,
                          scn.tilt)
    for g in (0.0, 3.3, 3.3, 40.0):
        a, b = alone.eval(g), fps[1].eval(g)
        assert np.allclose(a.p, b.p) and np.allclose(a.ddp, b.ddp) and a.psi == b.psi


def test_formation_paths_from_mission_spec_equal_scenario():
    scn = load_scenario(None, uav_count=4)
    spec = MissionSpec.from_scenario(scn)
    a, b = formation_paths(scn), formation_paths(spec)
    for g in (0.0, 11.0, 47.0):
        for fa, fb in zip(a, b):
            ra, rb = fa.eval(g), fb.eval(g)
            assert np.array_equal(ra.p, rb.p) and np.array_equal(ra.ddp, rb.ddp)


def test_no_tilt_at_rest():
    prof = [(0.0, 1.0, 0.0, 0.0)]
    fr = LoadFrame({'kind': 'circle', 'center': [0, 0, -10], 'radius': 10.0, 'start_angle': 0.0,
                    'direction': 1}, prof, 9.81, tilt=True)
    psi, phi, th = fr.angles(0.5)
    assert phi == 0.0 and th == 0.0


def test_rejects_bad_inputs():
    scn = load_scenario()
    with pytest.raises(ValueError, match='wire_length'):
        FormationPath(scn.path, scn.profile, 1.0, 0.0, 0.0, scn.gravity)
    with pytest.raises(ValueError, match='gravity'):
        FormationPath(scn.path, scn.profile, 1.0, 0.0, 3.0)
    with pytest.raises(ValueError, match='gravity'):
        FormationPath(scn.path, scn.profile, 1.0, 0.0, 3.0, gravity=-1.0)
    with pytest.raises(ValueError, match='one entry per UAV'):
        formation_paths({'path': scn.path, 'profile': scn.profile, 'mu': [1.0, 1.0], 'l': [0.0],
                         'wire_lengths': [3.0], 'gravity': 9.81, 'tilt': True})


# --------------------------------------------------------------- designed tensions (tension sharing)
@pytest.mark.parametrize('n', [1, 2, 3, 4, 6, 12])
def test_designed_tension_of_each_slot_is_tensions_along_path(n):
    from cpf_core.formation import formation_paths, tensions_along_path
    from cpf_core.scenario import load_scenario
    scn = load_scenario(None, uav_count=n)
    fps = formation_paths(scn)
    for gamma in (0.0, 7.0, 21.0, 30.0, 50.0):
        refs = [f.eval(gamma) for f in fps]
        T = scn.load_mass * np.array([r.tension_per_kg for r in refs])
        assert T == pytest.approx(tensions_along_path(fps, gamma, scn.load_mass), rel=1e-10, abs=1e-12)
        U = (np.array([r.p for r in refs]) - fps[0].load_position(gamma)) / scn.wire_lengths[:, None]
        assert np.array([r.wire_dir for r in refs]) == pytest.approx(U, abs=1e-12)
    # cruise: m_l |g e3 - a| / (N sin mu) on every wire (the paper's 3.79 N for N = 3)
    if n >= 3:
        w = np.linalg.norm(np.array([0, 0, scn.gravity]) - fps[0].load_acceleration(30.0))
        assert fps[0].eval(30.0).tension_per_kg == pytest.approx(w / (n * math.sin(scn.mu[0])), rel=1e-12)



# --------------------------------------------------------------- a frame tilted for an outside force (issue 30)
@pytest.mark.parametrize('n', [3, 6])
def test_a_bias_tilts_the_formation_to_carry_a_steady_push_with_equal_tensions(n):
    """LoadFrame.set_bias(F / m_l): the wires' resultant balances the weight, the load's acceleration
    and the push F together, every wire with the same tension m_l |g e3 - a + F/m_l| / (N sin mu),
    and the UAVs turned about the load point by the lean atan(|F| / m_l g) (in hover)."""
    scn = load_scenario(None, uav_count=n)
    fps = formation_paths(scn)
    m, F = scn.load_mass, np.array([0.0, 0.5, 0.0])             # 0.5 N east
    for gamma in (0.0, 30.0):
        before = [f.eval(gamma) for f in fps]
        fps[0].frame.set_bias(F / m)
        refs = [f.eval(gamma) for f in fps]
        T = m * np.array([r.tension_per_kg for r in refs])
        U = (np.array([r.p for r in refs]) - fps[0].load_position(gamma)) / scn.wire_lengths[:, None]
        a = fps[0].load_acceleration(gamma)
        np.testing.assert_allclose(U.T @ T, m * (a - [0.0, 0.0, scn.gravity]) - F, atol=1e-12)   # the balance
        w = np.array([0.0, 0.0, scn.gravity]) - a + F / m
        assert T == pytest.approx(np.full(n, m * np.linalg.norm(w) / (n * math.sin(scn.mu[0]))), rel=1e-12)
        assert tension_spread(T) < 1e-12
        assert np.linalg.norm(refs[0].p - fps[0].load_position(gamma)) == pytest.approx(scn.wire_lengths[0], rel=1e-12)
        fps[0].frame.set_bias(None)                               # None: the paper's frame again, the same numbers
        again = [f.eval(gamma) for f in fps]
        for r0, r1 in zip(before, again):
            assert np.array_equal(r0.p, r1.p) and r0.tension_per_kg == r1.tension_per_kg
    # the formation leans along w: its centroid is above the load point along -w / |w| (by
    # atan(|F| / m_l g) from the vertical for a load at rest)
    fps[0].frame.set_bias(F / m)
    for gamma in (0.0, 30.0):
        c = np.mean([f.eval(gamma).p for f in fps], axis=0) - fps[0].load_position(gamma)
        w = np.array([0.0, 0.0, scn.gravity]) - fps[0].load_acceleration(gamma) + F / m
        np.testing.assert_allclose(c / np.linalg.norm(c), -w / np.linalg.norm(w), atol=1e-12)
    fps[0].frame.set_bias(None)

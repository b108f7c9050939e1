"""Arc-length load paths (pure, no rclpy)."""
import math

import numpy as np
import pytest

from cpf_core.paths import Circle, Lemniscate, Line, Spline, make_path

WAYPOINTS = [[0, 0, -10], [10, 5, -12], [20, -5, -10], [30, 0, -11], [35, 10, -10], [25, 20, -10]]
# half the lemniscate constant: one loop of Bernoulli's lemniscate of half-width a is 4 a * this
LEMNISCATE_QUARTER = 1.31102877714605990523

PATHS = {
    'circle_cw': lambda: Circle([1.0, 2.0, -10.0], 10.0, 0.3, 1),
    'circle_ccw': lambda: Circle([0.0, 0.0, -5.0], 4.0, -1.0, -1),
    'line': lambda: Line([1.0, -2.0, -8.0], math.radians(30.0), 50.0),
    'lemniscate': lambda: Lemniscate([0.0, 0.0, -10.0], 10.0, 0.4),
    'lemniscate_small': lambda: Lemniscate([5.0, 0.0, -3.0], 3.0, 0.0),
    'spline': lambda: Spline(WAYPOINTS),
}


def _samples(path, n=41):
    top = path.length if math.isfinite(path.length) else 60.0
    return np.linspace(0.013 * top, 0.987 * top, n)


def _richardson(f, s, h):
    """Fourth-order central difference of f at s."""
    return (8 * (f(s + h) - f(s - h)) - (f(s + 2 * h) - f(s - 2 * h))) / (12 * h)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_unit_speed(name):
    path = PATHS[name]()
    for s in _samples(path, 201):
        _, dp, _ = path.eval(s)
        assert np.linalg.norm(dp) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_derivatives_match_finite_differences(name):
    path = PATHS[name]()
    h = 1e-3
    for s in _samples(path):
        J = path.jet(s)
        for k in range(4):
            fd = _richardson(lambda x: path.jet(x)[k], s, h)
            scale = max(1.0, np.abs(J[k + 1]).max())
            assert np.allclose(fd, J[k + 1], atol=1e-6 * scale), (s, k, fd, J[k + 1])
        # and arc length really is arc length: the chord over a short step is the step
        ds = 1e-3
        chord = np.linalg.norm(path.jet(s + ds)[0] - path.jet(s)[0])
        assert chord == pytest.approx(ds, rel=1e-6)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_eval_d3_curvature_consistent(name):
    path = PATHS[name]()
    for s in _samples(path, 9):
        p, dp, ddp = path.eval(s)
        J = path.jet(s)
        assert np.array_equal(p, J[0]) and np.array_equal(dp, J[1]) and np.array_equal(ddp, J[2])
        assert np.array_equal(path.d3(s), J[3])
        k = (dp[0] * ddp[1] - dp[1] * ddp[0]) / np.hypot(dp[0], dp[1]) ** 3
        assert path.curvature(s) == pytest.approx(k, abs=1e-12)
        assert path.tangent_angle(s) == pytest.approx(math.atan2(dp[1], dp[0]), abs=1e-15)


@pytest.mark.parametrize('direction', [1, -1])
def test_circle_closed_form(direction):
    c = Circle([1.0, 2.0, -10.0], 10.0, 0.0, direction)
    assert c.length == pytest.approx(2 * math.pi * 10.0)
    p, dp, ddp = c.eval(0.0)
    assert np.allclose(p, [11.0, 2.0, -10.0])
    assert np.allclose(dp, [0.0, direction, 0.0])          # +1: north -> east
    assert np.allclose(ddp, [-0.1, 0.0, 0.0])              # centripetal, towards the centre
    # kappa > 0 when turning right (clockwise seen from above in NED)
    assert c.curvature(3.0) == pytest.approx(direction / 10.0)
    assert c.tangent_angle(0.0) == pytest.approx(direction * math.pi / 2)
    assert np.allclose(c.eval(c.length)[0], p)              # closed, periodic
    assert np.allclose(c.eval(c.length / 4)[0], [1.0, 2.0 + direction * 10.0, -10.0])


def test_line():
    ln = Line([0.0, 0.0, -10.0], math.radians(90.0))
    assert ln.length == math.inf
    p, dp, ddp = ln.eval(7.0)
    assert np.allclose(p, [0.0, 7.0, -10.0]) and np.allclose(dp, [0.0, 1.0, 0.0]) and not ddp.any()
    assert ln.curvature(3.0) == 0.0
    assert ln.tangent_angle(0.0) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize('a', [1.0, 10.0, 25.0])
def test_lemniscate_geometry(a):
    lem = Lemniscate([1.0, -1.0, -10.0], a, 0.0)
    assert lem.length == pytest.approx(4 * a * LEMNISCATE_QUARTER, rel=1e-11)
    # starts at the tip, crosses the centre at a quarter and three quarters, closed
    assert np.allclose(lem.eval(0.0)[0], [1.0 + a, -1.0, -10.0], atol=1e-12)
    assert np.allclose(lem.eval(lem.length / 4)[0], [1.0, -1.0, -10.0], atol=1e-9)
    assert np.allclose(lem.eval(3 * lem.length / 4)[0], [1.0, -1.0, -10.0], atol=1e-9)
    assert np.allclose(lem.eval(lem.length / 2)[0], [1.0 - a, -1.0, -10.0], atol=1e-9)
    s = 0.37 * lem.length
    assert np.allclose(lem.jet(s + lem.length), lem.jet(s), atol=1e-9)
    # first a right turn, then a left turn: a figure eight
    assert lem.curvature(0.1 * lem.length) > 0 > lem.curvature(0.6 * lem.length)
    # it crosses the centre at 45 degrees
    assert abs(lem.tangent_angle(lem.length / 4)) == pytest.approx(3 * math.pi / 4, abs=1e-9)


def test_lemniscate_heading_rotates():
    a = Lemniscate([0.0, 0.0, 0.0], 5.0, 0.0)
    b = Lemniscate([0.0, 0.0, 0.0], 5.0, math.pi / 2)
    for s in (0.0, 3.0, 11.0):
        pa, pb = a.eval(s)[0], b.eval(s)[0]
        assert np.allclose(pb, [-pa[1], pa[0], pa[2]], atol=1e-12)


def test_spline_interpolates_and_is_c2():
    sp = Spline(WAYPOINTS)
    for s, w in zip(sp.waypoint_s, WAYPOINTS):
        assert np.allclose(sp.eval(s)[0], w, atol=1e-9)
    # C^2 (in fact C^4) across the waypoints
    for s in sp.waypoint_s[1:-1]:
        lo, hi = sp.jet(s - 1e-7), sp.jet(s + 1e-7)
        assert np.allclose(lo[:3], hi[:3], atol=1e-5)
    # it starts and ends straight, and is extended straight beyond its ends
    assert np.allclose(sp.eval(0.0)[2], 0.0, atol=1e-9)
    p, dp, _ = sp.eval(sp.length)
    q, dq, ddq = sp.eval(sp.length + 2.0)
    assert np.allclose(q, p + 2.0 * dp) and np.allclose(dq, dp) and not ddq.any()
    assert sp.length > sum(np.linalg.norm(np.diff(np.array(WAYPOINTS, float), axis=0), axis=1))


def test_make_path_from_scenario_dicts():
    c = make_path({'kind': 'circle', 'center': [0, 0, -10], 'radius': 10.0, 'start_angle': 0.0,
                   'direction': 1})
    assert isinstance(c, Circle) and c.radius == 10.0
    ln = make_path({'kind': 'line', 'start': [0, 0, -1], 'heading': 0.5, 'length': None})
    assert isinstance(ln, Line) and ln.length == math.inf
    assert isinstance(make_path({'kind': 'lemniscate', 'center': [0, 0, -1], 'a': 4.0, 'heading': 0.0}),
                      Lemniscate)
    assert isinstance(make_path({'kind': 'spline', 'waypoints': WAYPOINTS}), Spline)


C = [0.0, 0.0, -10.0]    # [m, ned] (a path has no default: the scenario's paper.yaml gives it)


@pytest.mark.parametrize('spec, match', [
    ({'kind': 'helix'}, 'unknown path kind'),
    ({'radius': 3.0}, 'kind'),
    ({'kind': 'circle', 'center': C, 'radius': -1.0, 'start_angle': 0.0, 'direction': 1}, 'radius must be'),
    ({'kind': 'circle', 'center': C, 'radius': 10.0, 'start_angle': 0.0, 'direction': 2}, 'direction must be'),
    ({'kind': 'circle', 'center': [0, 0], 'radius': 10.0, 'start_angle': 0.0, 'direction': 1}, 'center must be 3'),
    ({'kind': 'circle', 'center': C, 'radius': 10.0, 'start_angle': 0.0, 'direction': 1, 'bogus': 1}, 'bad parameters'),
    ({'kind': 'circle', 'center': C, 'radius': 10.0},
     "missing 2 required positional arguments: 'start_angle' and 'direction'"),
    ({'kind': 'circle', 'radius': 10.0, 'start_angle': 0.0, 'direction': 1},
     "missing 1 required positional argument: 'center'"),
    ({'kind': 'line', 'start': C, 'heading': 0.0, 'length': 0.0}, 'length must be'),
    ({'kind': 'line', 'start': C}, "missing 1 required positional argument: 'heading'"),
    ({'kind': 'lemniscate', 'center': C, 'a': 0.0, 'heading': 0.0}, 'half-width'),
    ({'kind': 'spline', 'waypoints': [[0, 0, 0], [1, 0, 0]]}, 'at least 3 waypoints'),
    ({'kind': 'spline', 'waypoints': [[0, 0, 0], [1, 0, 0], [1, 0, 0]]}, 'repeats'),
])
def test_make_path_rejects(spec, match):
    with pytest.raises(ValueError, match=match):
        make_path(spec)

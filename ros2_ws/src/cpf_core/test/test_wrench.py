"""Wrench allocation for a rigid load (cpf_core.wrench; issue 32) against the equilibrium
equations: the issue's box, plate and bar held still, the minimum-norm (even) share between
redundant wires, and the wrenches no tensions can supply refused with the key named."""
import math

import numpy as np
import pytest

from cpf_core.wrench import WrenchError, allocate, wrench_matrix

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])


def _through(point, arms):
    """Unit directions from each attachment point towards ``point`` (the wires' lines meet there)."""
    v = np.asarray(point, dtype=float) - np.asarray(arms, dtype=float)
    return v / np.linalg.norm(v, axis=1)[:, None]


def test_the_issues_box_on_its_four_top_corners_gets_an_even_share():
    """A 2 kg box 0.8 x 0.6 x 0.3 m, wires at its top corners leaning out along the diagonals at
    30 deg from the vertical (their lines meet on the vertical through the centre): T = m g / (4 cos 30)."""
    m, (a, b, c) = 2.0, (0.4, 0.3, 0.15)
    arms = np.array([[a, -b, -c], [a, b, -c], [-a, b, -c], [-a, -b, -c]])
    out = arms * np.array([1.0, 1.0, 0.0])
    out /= np.linalg.norm(out, axis=1)[:, None]
    u = out * math.sin(math.radians(30)) - E3 * math.cos(math.radians(30))
    T = allocate(u, arms, -m * G * E3)
    np.testing.assert_allclose(T, m * G / (4 * math.cos(math.radians(30))), rtol=1e-12)


def test_a_triangular_plate_takes_the_tensions_its_force_balance_fixes():
    """Three wires whose lines meet at a point above the centre of mass: the moment is then zero for
    any tensions, and the three force equations fix them (any triangle, seeded)."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        corners = np.column_stack([rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.6, 0.6, 3), np.zeros(3)])
        corners -= corners.mean(axis=0)                  # the centroid is the centre of mass
        u = _through([0.0, 0.0, -2.5], corners)
        T = allocate(u, corners, -1.5 * G * E3)
        np.testing.assert_allclose(T, np.linalg.solve(u.T, -1.5 * G * E3), rtol=1e-9)
        assert np.all(T > 0)


def test_a_bar_with_three_wires_at_each_end_shares_evenly():
    """A 3 kg bar 2 m long, three wires at each end leaning out at 30 deg, 120 deg apart: six equal
    tensions m g / (6 cos 30); the allocation is orthogonal to the self-stresses (minimum norm)."""
    m = 3.0
    arms, u = [], []
    for end in (-1.0, 1.0):
        for k in range(3):
            az = 2 * math.pi * k / 3
            arms.append([end, 0.0, 0.0])
            u.append([math.sin(math.radians(30)) * math.cos(az), math.sin(math.radians(30)) * math.sin(az),
                      -math.cos(math.radians(30))])
    arms, u = np.array(arms), np.array(u)
    T = allocate(u, arms, -m * G * E3)
    np.testing.assert_allclose(T, m * G / (6 * math.cos(math.radians(30))), rtol=1e-12)
    A = wrench_matrix(u, arms)
    null = np.linalg.svd(A)[2][np.linalg.matrix_rank(A):]
    assert null.shape[0] >= 1
    np.testing.assert_allclose(null @ T, 0.0, atol=1e-9)


def test_a_wrench_within_the_wires_reach_is_allocated_exactly_and_with_the_least_norm():
    """Four generic wires span a four-dimensional set of wrenches (A is 6 x 4): a wrench made by
    some positive tensions T0 is allocated exactly, by the same T0 (A has full column rank, so
    the minimum-norm solution is the only one). Lines that meet in one point, as the box's above,
    cannot make any moment about it: that formation holds the load level with its geometry, not
    with unequal tensions."""
    rng = np.random.default_rng(8)
    arms = np.array([[0.4, -0.3, -0.15], [0.4, 0.3, -0.15], [-0.4, 0.3, -0.15], [-0.4, -0.3, -0.15]])
    for _ in range(5):
        u = rng.normal(size=(4, 3)) * [0.4, 0.4, 0.0] - E3
        u /= np.linalg.norm(u, axis=1)[:, None]
        T0 = rng.uniform(3.0, 8.0, 4)
        w = wrench_matrix(u, arms) @ T0
        np.testing.assert_allclose(allocate(u, arms, w[:3], w[3:]), T0, rtol=1e-10)
    u = _through([0.0, 0.0, -3.0], arms)
    with pytest.raises(WrenchError, match='cannot carry'):
        allocate(u, arms, -2.0 * G * E3, [0.4, 0.0, 0.0])


def test_lines_that_meet_beside_the_centre_of_mass_cannot_carry_the_load_and_the_key_is_named():
    """Three wires whose lines meet 0.3 m beside the centre: the weight has a moment about that point
    that no tension makes."""
    corners = np.array([[0.5, 0.0, 0.0], [-0.25, 0.43, 0.0], [-0.25, -0.43, 0.0]])
    u = _through([0.3, 0.0, -2.0], corners)
    with pytest.raises(WrenchError, match=r'^load\.attach: the 3 wires cannot carry the load: .* a moment of '):
        allocate(u, corners, -G * E3, key='load.attach')


def test_vertical_wires_all_on_one_side_would_push_and_the_wire_is_named():
    corners = np.array([[0.1, -0.2, 0.0], [0.3, 0.2, 0.0], [0.4, -0.1, 0.0], [0.2, 0.1, 0.0]])
    u = np.tile(-E3, (4, 1))
    with pytest.raises(WrenchError, match=r'^formation: no tensions of at least 0 N carry the load \(the minimum-norm ones ask wire \d to push\)'):
        allocate(u, corners, -2.0 * G * E3)


def test_where_the_minimum_norm_tensions_would_push_the_least_norm_pulling_ones_are_found():
    """Four vertical wires spread unevenly about the centre: the minimum-norm tensions ask one wire to
    push (-2.10 N), yet pulling tensions exist (4.845, 13.935, 0.42, 0.42 N carry it too). The
    allocation returns pulling tensions that carry the load exactly, with no larger a norm."""
    arms = np.array([[-0.315, 0.092, -0.15], [0.107, -0.041, -0.15], [-0.096, 0.22, -0.15], [0.18, 0.079, -0.15]])
    u = np.tile(-E3, (4, 1))
    A, w = wrench_matrix(u, arms), np.concatenate([-2.0 * G * E3, np.zeros(3)])
    assert (np.linalg.pinv(A) @ w).min() < -2.0
    other = np.array([4.845, 13.935, 0.42, 0.42])
    np.testing.assert_allclose(A @ other, w, atol=1e-2)
    T = allocate(u, arms, -2.0 * G * E3, min_tension=1e-9)
    assert T.min() >= 1e-9
    np.testing.assert_allclose(A @ T, w, atol=1e-8)
    assert np.linalg.norm(T) <= np.linalg.norm(other)

"""cpf_sim.state: the one layout of the flat state vector (pure)."""
import numpy as np
import pytest

from cpf_sim.state import BLOCKS, SimState, StateViews, layout


@pytest.mark.parametrize('n', [1, 3, 7])
def test_layout_is_the_documented_one_and_views_share_memory(n):
    lay = layout(n)
    assert lay.size == 18 * n + 6
    # the table of the module docstring
    assert (lay.p, lay.pl, lay.v, lay.vl, lay.R, lay.w) == (
        slice(0, 3 * n), slice(3 * n, 3 * n + 3), slice(3 * n + 3, 6 * n + 3), slice(6 * n + 3, 6 * n + 6),
        slice(6 * n + 6, 15 * n + 6), slice(15 * n + 6, 18 * n + 6))
    rng = np.random.default_rng(n)
    blocks = {name: rng.normal(size=lay.blocks[name][1]) for name, _, _, _ in BLOCKS}
    x = lay.pack(**blocks)
    s = SimState(x=x, yaw_sp=np.zeros(n), taut=np.ones(n, bool))
    X = StateViews(n, x)
    for name, _, _, _ in BLOCKS:
        np.testing.assert_array_equal(getattr(s, name), blocks[name])
        assert np.shares_memory(getattr(s, name), x) and np.shares_memory(getattr(X, name), x)
    np.testing.assert_array_equal(X.pos, np.vstack([blocks['p'], blocks['pl']]))
    np.testing.assert_array_equal(X.PVl[:, 0], np.stack([blocks['pl'], blocks['vl']]))
    np.testing.assert_array_equal(X.b3, blocks['R'][:, :, 2])
    s.v[0, 1] = 42.0                                   # a view: writes reach x
    assert x[lay.v][1] == 42.0


def _random_rotations(rng, n):
    """n seeded random rotations, and the cases of each largest component: identity, half turns
    about x, y and z, and near-ties between two components."""
    a = rng.normal(size=(n, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    x, y, z, w = a.T
    R = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                  2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                  2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1).reshape(n, 3, 3)
    half = [np.diag(d) for d in ((1.0, -1.0, -1.0), (-1.0, 1.0, -1.0), (-1.0, -1.0, 1.0), (1.0, 1.0, 1.0))]
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)                      # a quarter turn: w = z, a tie
    tie = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.concatenate([R, np.array(half + [tie])])


def test_quaternions_on_floats_equal_the_vectorised_ones_bit_for_bit():
    from cpf_sim.state import rotation_to_quaternion, rotation_to_quaternion_numpy
    R = _random_rotations(np.random.default_rng(20261224), 4000)
    fast, ref = rotation_to_quaternion(R), rotation_to_quaternion_numpy(R)
    assert fast.tobytes() == ref.tobytes()
    assert rotation_to_quaternion(R[7]).tobytes() == rotation_to_quaternion_numpy(R[7]).tobytes()
    k = np.argmax(np.abs(ref), axis=1)
    assert set(k.tolist()) == {0, 1, 2, 3}                           # every branch taken
    assert np.all(ref[:, 3] >= 0) and np.allclose(np.linalg.norm(ref, axis=1), 1.0, atol=1e-15)

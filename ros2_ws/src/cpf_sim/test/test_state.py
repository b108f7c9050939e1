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

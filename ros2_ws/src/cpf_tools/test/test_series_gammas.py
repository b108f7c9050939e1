"""cpf_tools.series.gamma_matrix on event-triggered broadcasts: the broadcast gammas and the status
gammas are merged, so a stretch in which the agents broadcast at different steps is bridged by the
statuses (every status period, the same steps for all), not interpolated over. Pure."""
import numpy as np

from cpf_tools.series import gamma_matrix, load_gamma


def _truth(step):
    return 0.01 * step + 0.2 * np.sin(step / 50.0)          # a gamma that is not a straight line [m]


def _data():
    steps = np.arange(0, 1501)
    # broadcasts: all three at steps 0..50, then each on steps of its own (never in common)
    bc = {i: np.concatenate([np.arange(0, 51), np.arange(51 + i, 1501, 7)]) for i in (1, 2, 3)}
    st = np.arange(0, 1501, 10)                                 # statuses every 10 steps, all agents
    src = lambda s: {'step': s, 't': s * 0.01, 'gamma': _truth(s)}
    return {'step': steps, 't': steps * 0.01, 'gamma': {i: src(bc[i]) for i in bc},
            'status': {i: src(st) for i in bc}}


def test_sparse_broadcasts_are_bridged_by_the_statuses():
    data = _data()
    steps, t, G = gamma_matrix(data)
    assert np.diff(steps).max() <= 10                          # never a gap longer than a status period
    np.testing.assert_array_equal(G, np.column_stack([_truth(steps)] * 3))
    assert np.abs(load_gamma(data) - _truth(data['step'])).max() < 0.01 ** 2 * 10   # linear between status steps


def test_broadcasts_alone_still_give_their_common_steps():
    data = _data()
    del data['status']
    steps, _, G = gamma_matrix(data)
    np.testing.assert_array_equal(G[:, 0], _truth(steps))

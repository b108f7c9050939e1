"""Communication graph: presets, matrices, lambda_2, validation (pure, no rclpy)."""
import math

import numpy as np
import pytest

from cpf_core.graph import CommGraph, GraphError, graph_from_spec, preset

LAMBDA2 = {
    'complete': lambda n: float(n),
    'line': lambda n: 2.0 * (1.0 - math.cos(math.pi / n)),
    'ring': lambda n: 2.0 * (1.0 - math.cos(2.0 * math.pi / n)),
    'star': lambda n: 1.0,
}


@pytest.mark.parametrize('name', sorted(LAMBDA2))
@pytest.mark.parametrize('n', [3, 4, 5, 6])
def test_presets_lambda2_and_matrices(name, n):
    ids = list(range(1, n + 1))
    g = preset(name, ids)
    assert g.is_connected
    assert g.algebraic_connectivity == pytest.approx(LAMBDA2[name](n), abs=1e-12)
    A, D, L = g.adjacency, g.degree, g.laplacian
    assert np.array_equal(A, A.T) and not np.diag(A).any()
    assert np.array_equal(D, np.diag(A.sum(axis=1)))
    assert np.array_equal(L, D - A)
    assert np.allclose(L @ np.ones(n), 0.0)
    n_edges = {'complete': n * (n - 1) // 2, 'line': n - 1, 'ring': n, 'star': n - 1}[name]
    assert len(g.edges) == n_edges == int(A.sum() / 2)


def test_neighbors_and_order():
    g = preset('line', [1, 2, 3, 4])
    assert g.neighbors(1) == (2,)
    assert g.neighbors(2) == (1, 3)
    assert preset('star', [1, 2, 3, 4]).neighbors(1) == (2, 3, 4)
    assert set(preset('ring', [1, 2, 3, 4]).neighbors(1)) == {2, 4}
    with pytest.raises(GraphError, match='unknown UAV id 9'):
        g.neighbors(9)


def test_small_presets():
    assert preset('ring', [1, 2]).edges == ((1, 2),)
    single = preset('complete', [1])
    assert single.is_connected and single.algebraic_connectivity == 0.0 and single.edges == ()


def test_spec_forms_agree(tmp_path):
    ids = [1, 2, 3]
    want = CommGraph(ids, [(1, 2), (2, 3)])
    f = tmp_path / 'g.yaml'
    f.write_text('ids: [1, 2, 3]\nedges: [[1, 2], [2, 3]]\n')
    for spec in ('line', {'ids': [1, 2, 3], 'edges': [[1, 2], [2, 3]]}, {'edges': [[2, 1], [3, 2]]},
                 'ids: [1, 2, 3]\nedges: [[1, 2], [2, 3]]\n', str(f)):
        assert graph_from_spec(spec, ids) == want
    assert graph_from_spec(str(f), ids).name == 'g.yaml'
    assert graph_from_spec('  Ring ', ids).name == 'ring'


BAD = [
    ({'ids': [1, 2, 3], 'edges': [[1, 2]]}, r'not connected: its components are \{1, 2\} and \{3\}'),
    ({'ids': [1, 2, 3, 4], 'edges': [[1, 2], [3, 4]]}, 'unknown UAV id 4'),
    ({'edges': [[1, 2], [2, 7]]}, r'edge \(2, 7\) names unknown UAV id 7 \(known ids: 1, 2, 3\)'),
    ({'edges': [[1, 2], [2, 3], [3, 3]]}, r'edge \(3, 3\) is a self-loop'),
    ({'edges': [[1, 2], [2, 3], [2, 1]]}, r'duplicate edge \(2, 1\)'),
    ({'edges': [[1, 2], [2, 3], [1, 2]]}, r'duplicate edge \(1, 2\)'),
    ({'edges': []}, 'graph is empty: it has no edges'),
    ({'edges': [[1, 2, 3]]}, 'must be a pair'),
    ({'edges': [['a', 2]]}, 'integer UAV id'),
    ({'ids': [1, 2], 'edges': [[1, 2]]}, 'leaves out UAV id'),
    ({'edges': [[1, 2]], 'weights': [1]}, 'unknown key'),
    ({'ids': [1, 2, 3]}, 'no "edges"'),
    ('', 'graph is empty'),
    ('ids: [1, 2, 3]\nedges: [[1, 2], [2, 3]\n', 'malformed graph YAML'),
    ('edges: {1: 2}', 'must be a list'),
    ('[1, 2, 3]', 'malformed graph YAML: expected a mapping'),
    ('tree', "unknown graph preset 'tree'"),
    (None, 'graph is empty'),
    (42, 'bad graph spec'),
]


@pytest.mark.parametrize('spec, match', BAD)
def test_bad_graphs_rejected_with_specific_message(spec, match):
    with pytest.raises(GraphError, match=match):
        graph_from_spec(spec, [1, 2, 3])


def test_constructor_rejections():
    with pytest.raises(GraphError, match='no vertices'):
        CommGraph([], [])
    with pytest.raises(GraphError, match='listed twice'):
        CommGraph([1, 1, 2], [(1, 2)])
    with pytest.raises(GraphError, match='unknown graph preset'):
        preset('tree', [1, 2, 3])
    with pytest.raises(GraphError, match='no UAV ids'):
        preset('line', [])


def test_missing_file_and_file_ban(tmp_path):
    with pytest.raises(GraphError, match='does not exist'):
        graph_from_spec(str(tmp_path / 'nope.yaml'), [1, 2, 3])
    f = tmp_path / 'g.yaml'
    f.write_text('edges: [[1, 2], [2, 3]]\n')
    # over the service, a string is YAML text, never a file on the server
    with pytest.raises(GraphError, match='looks like a file name'):
        graph_from_spec(str(f), [1, 2, 3], allow_files=False)


def test_disconnected_lambda2_would_be_zero():
    # a CommGraph is connected by construction, so lambda_2 > 0 for every accepted graph
    for name in LAMBDA2:
        assert preset(name, [1, 2, 3, 4, 5]).algebraic_connectivity > 0

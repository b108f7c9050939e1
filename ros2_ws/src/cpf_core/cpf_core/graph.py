"""Undirected communication graph of the team (paper Sec. V): validation, matrices, presets.

Pure module (numpy + yaml, no rclpy).

    g = preset('ring', [1, 2, 3, 4])
    g.laplacian, g.algebraic_connectivity, g.neighbors(2)
    graph_from_spec({'ids': [1, 2, 3], 'edges': [[1, 2], [2, 3]]}, ids=[1, 2, 3])

Every invalid graph raises :class:`GraphError` with a message that says exactly what is wrong;
those messages are what ``/cpf/set_comm_graph`` answers.
"""

from __future__ import annotations

import os
from typing import Iterable, Sequence

import numpy as np
import yaml

__all__ = ['GraphError', 'CommGraph', 'PRESETS', 'preset', 'graph_from_spec']

PRESETS = ('complete', 'line', 'ring', 'star')


class GraphError(ValueError):
    """An invalid communication graph; the message names the reason."""


def _as_id(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and float(value).is_integer():
            value = int(value)
        else:
            raise GraphError(f'{what} must be an integer UAV id, got {value!r}')
    value = int(value)
    if value < 1:
        raise GraphError(f'{what} must be a UAV id >= 1, got {value}')
    return value


class CommGraph:
    """A validated, connected, undirected simple graph on the UAV ids.

    ``ids`` are the vertices (order kept, used for the matrices' rows); ``edges`` pairs of ids.
    Raises GraphError if the graph is empty, has a self-loop, a duplicate edge, an edge naming an
    id that is not a vertex, or is not connected.
    """

    def __init__(self, ids: Iterable, edges: Iterable, name: str = ''):
        try:
            ids = list(ids)
        except TypeError:
            raise GraphError(f'ids must be a list of UAV ids, got {ids!r}') from None
        if not ids:
            raise GraphError('graph is empty: it has no vertices (UAV ids)')
        ids = [_as_id(v, f'ids[{k}]') for k, v in enumerate(ids)]
        seen = set()
        for v in ids:
            if v in seen:
                raise GraphError(f'UAV id {v} is listed twice in ids')
            seen.add(v)
        try:
            edges = list(edges)
        except TypeError:
            raise GraphError(f'edges must be a list of [i, j] pairs, got {edges!r}') from None
        clean = []
        pairs = set()
        known = ', '.join(str(v) for v in ids)
        for k, e in enumerate(edges):
            if isinstance(e, (str, bytes)) or not hasattr(e, '__len__') or len(e) != 2:
                raise GraphError(f'edge {k} must be a pair [i, j], got {e!r}')
            a = _as_id(e[0], f'edge {k} endpoint')
            b = _as_id(e[1], f'edge {k} endpoint')
            for v in (a, b):
                if v not in seen:
                    raise GraphError(f'edge ({a}, {b}) names unknown UAV id {v} (known ids: {known})')
            if a == b:
                raise GraphError(f'edge ({a}, {b}) is a self-loop')
            key = (min(a, b), max(a, b))
            if key in pairs:
                raise GraphError(f'duplicate edge ({a}, {b}): the graph is undirected, '
                                 f'({key[0]}, {key[1]}) is already an edge')
            pairs.add(key)
            clean.append(key)
        if len(ids) > 1 and not clean:
            raise GraphError(f'graph is empty: it has no edges between its {len(ids)} UAVs')
        self._ids = tuple(ids)
        self._edges = tuple(clean)
        self.name = str(name)
        self._index = {v: k for k, v in enumerate(self._ids)}
        n = len(ids)
        adj = np.zeros((n, n))
        for a, b in clean:
            adj[self._index[a], self._index[b]] = 1.0
            adj[self._index[b], self._index[a]] = 1.0
        self._adj = adj
        comps = self._components()
        if len(comps) > 1:
            parts = ' and '.join('{' + ', '.join(str(v) for v in c) + '}' for c in comps)
            raise GraphError(f'graph is not connected: its components are {parts}')
        for m in (self._adj,):
            m.setflags(write=False)

    # ------------------------------------------------------------------ structure
    def _components(self):
        n = len(self._ids)
        left = set(range(n))
        comps = []
        while left:
            start = min(left)
            stack, comp = [start], {start}
            while stack:
                k = stack.pop()
                for j in np.nonzero(self._adj[k])[0]:
                    if j not in comp:
                        comp.add(int(j))
                        stack.append(int(j))
            left -= comp
            comps.append(sorted(self._ids[k] for k in comp))
        return comps

    @property
    def ids(self) -> tuple:
        return self._ids

    @property
    def edges(self) -> tuple:
        """Edges as sorted (i, j) pairs with i < j, in the order given."""
        return self._edges

    @property
    def n(self) -> int:
        return len(self._ids)

    def index(self, uav_id: int) -> int:
        return self._index[uav_id]

    @property
    def adjacency(self) -> np.ndarray:
        return self._adj.copy()

    @property
    def degree(self) -> np.ndarray:
        return np.diag(self._adj.sum(axis=1))

    @property
    def laplacian(self) -> np.ndarray:
        return self.degree - self._adj

    @property
    def is_connected(self) -> bool:
        return len(self._components()) == 1

    @property
    def algebraic_connectivity(self) -> float:
        """lambda_2 of the Laplacian (0 for a single vertex)."""
        if self.n < 2:
            return 0.0
        lam = np.linalg.eigvalsh(self.laplacian)
        return float(max(lam[1], 0.0))

    def neighbors(self, uav_id: int) -> tuple:
        if uav_id not in self._index:
            raise GraphError(f'unknown UAV id {uav_id} (known ids: {", ".join(map(str, self._ids))})')
        row = self._adj[self._index[uav_id]]
        return tuple(self._ids[j] for j in np.nonzero(row)[0])

    def to_dict(self) -> dict:
        return {'ids': list(self._ids), 'edges': [list(e) for e in self._edges]}

    def same_as(self, other: 'CommGraph') -> bool:
        return (set(self._ids) == set(other.ids)
                and set(self._edges) == set(other.edges))

    def __eq__(self, other):
        return isinstance(other, CommGraph) and self.same_as(other)

    def __hash__(self):
        return hash((frozenset(self._ids), frozenset(self._edges)))

    def __repr__(self):
        return f'CommGraph(ids={list(self._ids)}, edges={[list(e) for e in self._edges]}, name={self.name!r})'


# ---------------------------------------------------------------------- presets
def preset(name: str, ids: Sequence) -> CommGraph:
    """complete | line (ids in order) | ring (line closed; = line for N < 3) | star (centre ids[0])."""
    ids = list(ids)
    if not ids:
        raise GraphError('graph is empty: no UAV ids to build a preset on')
    key = str(name).strip().lower()
    n = len(ids)
    if key == 'complete':
        edges = [(ids[a], ids[b]) for a in range(n) for b in range(a + 1, n)]
    elif key == 'line':
        edges = [(ids[a], ids[a + 1]) for a in range(n - 1)]
    elif key == 'ring':
        edges = [(ids[a], ids[a + 1]) for a in range(n - 1)]
        if n >= 3:
            edges.append((ids[-1], ids[0]))
    elif key == 'star':
        edges = [(ids[0], ids[a]) for a in range(1, n)]
    else:
        raise GraphError(f'unknown graph preset {name!r}: use one of {", ".join(PRESETS)}, '
                         'a {ids, edges} mapping or a YAML file')
    return CommGraph(ids, edges, name=key)


def _from_mapping(d: dict, ids: Sequence | None, name: str) -> CommGraph:
    unknown = set(d) - {'ids', 'edges', 'name'}
    if unknown:
        raise GraphError(f'unknown key(s) in graph spec: {", ".join(sorted(map(str, unknown)))} '
                         '(allowed: ids, edges, name)')
    if 'edges' not in d:
        raise GraphError('graph spec has no "edges" list')
    edges = d['edges']
    if edges is None:
        edges = []
    if not isinstance(edges, (list, tuple)):
        raise GraphError(f'graph "edges" must be a list of [i, j] pairs, got {edges!r}')
    gids = d.get('ids', None)
    if gids is None:
        if ids is None:
            raise GraphError('graph spec has no "ids" list and no team ids are known')
        gids = list(ids)
    elif not isinstance(gids, (list, tuple)):
        raise GraphError(f'graph "ids" must be a list of UAV ids, got {gids!r}')
    if ids is not None:
        team = [int(v) for v in ids]
        gl = [_as_id(v, 'graph ids entry') for v in gids]
        extra = [v for v in gl if v not in team]
        if extra:
            raise GraphError(f'graph names unknown UAV id {extra[0]} (known ids: {", ".join(map(str, team))})')
        missing = [v for v in team if v not in gl]
        if missing:
            raise GraphError(f'graph leaves out UAV id(s) {", ".join(map(str, missing))}: '
                             'every UAV of the team must be a vertex')
        gids = team if set(gl) == set(team) and len(gl) == len(team) else gl
    return CommGraph(gids, edges, name=str(d.get('name', name)))


def graph_from_spec(spec, ids: Sequence | None = None, name: str | None = None,
                    allow_files: bool = True) -> CommGraph:
    """Build a graph from a preset name, a {ids, edges} mapping, YAML text or a YAML file path.

    ``ids`` are the team's UAV ids: a preset is built on them, and an explicit graph must use
    exactly them (an id outside the team is rejected as unknown; a missing one as left out).
    ``allow_files=False`` treats every string as a preset name or YAML text (for the service).
    """
    if isinstance(spec, CommGraph):
        return _from_mapping(spec.to_dict(), ids, spec.name)
    if isinstance(spec, dict):
        return _from_mapping(spec, ids, name or 'custom')
    if isinstance(spec, (str, bytes)):
        text = spec.decode() if isinstance(spec, bytes) else spec
        stripped = text.strip()
        if not stripped:
            raise GraphError('graph is empty: the spec is an empty string')
        if stripped.lower() in PRESETS:
            if ids is None:
                raise GraphError(f'preset {stripped!r} needs the team ids')
            return preset(stripped, ids)
        src = name or 'yaml'
        if allow_files and '\n' not in stripped and (stripped.endswith(('.yaml', '.yml'))
                                                     or os.path.isfile(stripped)):
            if not os.path.isfile(stripped):
                raise GraphError(f'graph file {stripped!r} does not exist')
            try:
                with open(stripped, encoding='utf-8') as f:
                    text = f.read()
            except OSError as e:
                raise GraphError(f'cannot read graph file {stripped!r}: {e}') from None
            src = name or os.path.basename(stripped)
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as e:
            msg = str(e).replace('\n', ' ')
            raise GraphError(f'malformed graph YAML: {msg}') from None
        if isinstance(doc, str) and doc.strip().lower() in PRESETS:
            return graph_from_spec(doc, ids)
        if isinstance(doc, str) and not allow_files and doc.strip().endswith(('.yaml', '.yml')):
            raise GraphError(f'{doc!r} looks like a file name: send the YAML text of the graph, '
                             'not the name of a file')
        if isinstance(doc, str) and len(doc.split()) == 1:
            raise GraphError(f'unknown graph preset {doc!r}: use one of {", ".join(PRESETS)}, '
                             'a {ids, edges} mapping or a YAML file')
        if doc is None:
            raise GraphError('graph is empty: the YAML document is empty')
        if not isinstance(doc, dict):
            raise GraphError(f'malformed graph YAML: expected a mapping {{ids: [...], edges: [[i, j], ...]}} '
                             f'or a preset name, got {type(doc).__name__} {doc!r}')
        if 'graph' in doc and isinstance(doc['graph'], (dict, str)) and set(doc) == {'graph'}:
            return graph_from_spec(doc['graph'], ids, name=src)
        return _from_mapping(doc, ids, src)
    if spec is None:
        raise GraphError('graph is empty: no spec given')
    raise GraphError(f'bad graph spec {spec!r}: give a preset name, a {{ids, edges}} mapping, '
                     'YAML text or a YAML file')

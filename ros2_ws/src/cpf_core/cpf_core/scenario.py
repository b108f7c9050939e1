"""Scenario files: loading and validation (pure module, no rclpy).

A scenario YAML (``config/paper.yaml`` is the paper's Sec. VIII, installed as
``cpf_core/scenarios/paper.yaml``) describes the team, the load, the wires, the formation,
the load path, the speed profile, the gains, the initial graph and the simulation settings.

    scn = load_scenario()                       # built-in paper scenario
    scn = load_scenario('my.yaml', uav_count=6) # rescaled to 6 UAVs (symmetric formation)

Angles are in degrees only in keys ending in ``_deg``; the same key without ``_deg`` is read in
radians. Per-UAV values are a scalar (same for all) or a list of N. Everything invalid raises
:class:`ScenarioError` whose message names the key (e.g. ``uavs.mass[2]``) and the reason.
All sections are optional; what is left out takes the paper's value.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import yaml

from .comm import CommError, CommSettings, comm_from_dict
from .disturbance import DisturbanceError, disturbance_from_dict
from .graph import GraphError, graph_from_spec

__all__ = ['ScenarioError', 'UavParams', 'Scenario', 'load_scenario', 'scenario_from_dict',
           'builtin_scenario_path', 'check_initial_state', 'PATH_KINDS', 'MAX_UAVS']

PATH_KINDS = ('circle', 'line', 'lemniscate', 'spline')
MAX_UAVS = 64
# [m] initial gammas of a rescaled team (uav_count given, the file's gammas of another length):
# 0, s, 0, s, ... (README, "Larger teams and disturbances": the tension sharing of
# docs/tension_sharing.md keeps every wire taut after the start with this spread).
RESCALED_GAMMA_SPREAD = 0.25


class ScenarioError(ValueError):
    """Invalid scenario: the message names the offending key and the reason."""


@dataclass(frozen=True)
class UavParams:
    id: int
    mass: float                      # [kg]
    inertia: np.ndarray              # (3,) diagonal [kg m^2], body FRD
    drag: np.ndarray                 # (3,) diagonal of D [N s/m]
    max_tilt: float                  # [rad]
    max_thrust: float                # [N]
    att_natural_frequency: float     # [rad/s]
    att_damping_ratio: float


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float
    uavs: tuple                      # tuple[UavParams], ordered by id 1..N
    load_mass: float
    wire_lengths: np.ndarray         # (N,)
    mu: np.ndarray                   # (N,) [rad]
    l: np.ndarray                    # (N,) [rad]
    tilt: bool
    path: dict                       # {'kind': ..., params}, angles in rad
    profile: tuple                   # ((gamma_start, gamma_end, v_start, v_end), ...)
    gains: dict                      # kp, kd, k_psi, k_eta, k1, k2
    graph: Any                       # preset name (str) or {'ids': [...], 'edges': [[i, j], ...]}
    gamma0: np.ndarray               # (N,)
    uav_positions: np.ndarray | None  # (N, 3) or None
    load_position: np.ndarray | None  # (3,) or None
    rate: float
    gravity: float
    baumgarte_omega: float
    baumgarte_zeta: float
    lockstep_timeout: float
    startup_timeout: float
    comm: CommSettings = CommSettings()   # the ``comm:`` section (cpf_core.comm)
    disturbance: Any = None           # cpf_core.disturbance.Disturbance (the ``disturbance:`` section)
    uav_velocities: np.ndarray | None = None  # (N, 3) [m/s, ned] or None (at rest)
    load_velocity: np.ndarray | None = None   # (3,) [m/s, ned] or None (at rest)
    source: str = field(default='', compare=False)

    @property
    def n(self) -> int:
        return len(self.uavs)

    @property
    def ids(self) -> tuple:
        return tuple(u.id for u in self.uavs)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    @property
    def gamma_end(self) -> float:
        return float(self.profile[-1][1])


# ---------------------------------------------------------------------------- helpers
def builtin_scenario_path(name: str = 'paper') -> str:
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), 'scenarios', f'{name}.yaml')


def _err(key: str, msg: str) -> ScenarioError:
    return ScenarioError(f'{key}: {msg}' if key else msg)


def _number(v, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise _err(key, f'must be a number, got {type(v).__name__} {v!r}')
    x = float(v)
    if not math.isfinite(x):
        raise _err(key, f'must be finite, got {v!r}')
    return x


def _check(x: float, key: str, positive=False, nonneg=False, lo=None, hi=None, lo_open=True, hi_open=True):
    if positive and not x > 0:
        raise _err(key, f'must be > 0, got {x:g}')
    if nonneg and not x >= 0:
        raise _err(key, f'must be >= 0, got {x:g}')
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise _err(key, f'must be {">" if lo_open else ">="} {lo:g}, got {x:g}')
    if hi is not None and (x >= hi if hi_open else x > hi):
        raise _err(key, f'must be {"<" if hi_open else "<="} {hi:g}, got {x:g}')
    return x


def _num(d: dict, key: str, prefix: str, default, **chk) -> float:
    v = d.get(key, default)
    if v is None:
        raise _err(prefix + key, 'is required')
    return _check(_number(v, prefix + key), prefix + key, **chk)


def _vec(v, key: str, size: int = 3) -> np.ndarray:
    if isinstance(v, (str, bytes, dict)) or not isinstance(v, (list, tuple, np.ndarray)):
        raise _err(key, f'must be a list of {size} numbers, got {v!r}')
    if len(v) != size:
        raise _err(key, f'must have {size} elements, got {len(v)}')
    return np.array([_number(x, f'{key}[{k}]') for k, x in enumerate(v)])


def _mapping(d: dict, key: str, prefix: str, allowed: set) -> dict:
    v = d.get(key, None)
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _err(prefix + key, f'must be a mapping, got {type(v).__name__} {v!r}')
    _no_unknown(v, allowed, prefix + key + '.')
    return v


def _comm(section, n: int) -> CommSettings:
    try:
        return comm_from_dict(section, ids=tuple(range(1, n + 1)))
    except CommError as e:
        raise ScenarioError(str(e)) from None


def _disturbance(section, n: int):
    try:
        return disturbance_from_dict(section, n)
    except DisturbanceError as e:
        raise ScenarioError(str(e)) from None


def _no_unknown(d: dict, allowed: set, prefix: str):
    for k in d:
        if not isinstance(k, str):
            raise _err(prefix.rstrip('.'), f'keys must be strings, got {k!r}')
        if k not in allowed:
            raise _err(prefix + k, f'unknown key (allowed here: {", ".join(sorted(allowed))})')


def _angle(d: dict, base: str, prefix: str, default_rad):
    """Read base_deg (degrees) or base (radians); returns (value in rad, key used)."""
    kd, kr = base + '_deg', base
    if kd in d and kr in d:
        raise _err(prefix + base, f'give either {kd} (degrees) or {kr} (radians), not both')
    if kd in d:
        return math.radians(_number(d[kd], prefix + kd)), prefix + kd
    if kr in d:
        return _number(d[kr], prefix + kr), prefix + kr
    return default_rad, prefix + kd


def _per_uav(v, key: str, n: int, rescale: bool, fill, default):
    """Scalar or list of N. Returns (list of N floats-or-values, was_list_mismatch)."""
    if v is None:
        v = default
    if isinstance(v, (list, tuple, np.ndarray)) and not isinstance(v, (str, bytes)):
        if len(v) != n:
            if rescale:
                return fill(list(v)), True
            raise _err(key, f'must be a scalar or a list of {n} (one per UAV), got a list of {len(v)}')
        return list(v), False
    return [v] * n, False


def _per_uav_angle(d: dict, base: str, prefix: str, n: int, rescale: bool):
    """Per-UAV angle from base_deg (degrees) or base (radians).

    Returns (list of N radians or None if absent, key, mismatch) where mismatch means a list of
    another length under rescaling; then the list holds only the first value.
    """
    kd, kr = base + '_deg', base
    if kd in d and kr in d:
        raise _err(prefix + base, f'give either {kd} (degrees) or {kr} (radians), not both')
    if kr in d:
        key, v, scale = prefix + kr, d[kr], 1.0
    elif kd in d:
        key, v, scale = prefix + kd, d[kd], math.pi / 180.0
    else:
        return None, prefix + kd, False
    if isinstance(v, (list, tuple)):
        if len(v) == 0:
            raise _err(key, 'must not be an empty list')
        if len(v) != n:
            if rescale:
                return [_number(v[0], f'{key}[0]') * scale], key, True
            raise _err(key, f'must be a scalar or a list of {n} (one per UAV), got a list of {len(v)}')
        return [_number(x, f'{key}[{k}]') * scale for k, x in enumerate(v)], key, False
    return [_number(v, key) * scale] * n, key, False


# ---------------------------------------------------------------------------- schema
_TOP = {'name', 'duration', 'uavs', 'load', 'wires', 'formation', 'path', 'profile', 'gains',
        'graph', 'initial', 'sim', 'comm', 'disturbance'}
_UAVS = {'count', 'mass', 'inertia', 'drag', 'max_tilt_deg', 'max_tilt', 'max_thrust', 'attitude'}
_ATT = {'natural_frequency', 'damping_ratio'}
_LOAD = {'mass'}
_WIRES = {'length'}
_FORM = {'mu_deg', 'mu', 'l_deg', 'l', 'tilt'}
_PHASE = {'gamma_start', 'gamma_end', 'v_start', 'v_end'}
_GAINS = {'kp', 'kd', 'k_psi', 'k_eta', 'k1', 'k2'}
_INIT = {'gamma', 'uav_positions', 'load_position', 'uav_velocities', 'load_velocity'}
_SIM = {'rate', 'gravity', 'baumgarte_omega', 'baumgarte_zeta', 'lockstep_timeout', 'startup_timeout'}
_PATH = {
    'circle': {'kind', 'center', 'radius', 'start_angle_deg', 'start_angle', 'direction'},
    'line': {'kind', 'start', 'heading_deg', 'heading', 'length'},
    'lemniscate': {'kind', 'center', 'a', 'heading_deg', 'heading'},
    'spline': {'kind', 'waypoints'},
}

_PAPER_PROFILE = ((0.0, 20.943951, 0.5, 3.0), (20.943951, 41.887902, 3.0, 3.0),
                  (41.887902, 62.831853, 3.0, 0.0))


def _parse_path(p) -> dict:
    if p is None:
        p = {'kind': 'circle'}
    if not isinstance(p, dict):
        raise _err('path', f'must be a mapping with a "kind", got {type(p).__name__} {p!r}')
    kind = p.get('kind', None)
    if kind is None:
        raise _err('path.kind', f'is required (one of {", ".join(PATH_KINDS)})')
    if not isinstance(kind, str) or kind not in PATH_KINDS:
        raise _err('path.kind', f'unknown path kind {kind!r} (use one of {", ".join(PATH_KINDS)})')
    _no_unknown(p, _PATH[kind], 'path.')
    out: dict = {'kind': kind}
    if kind == 'circle':
        out['center'] = _vec(p.get('center', [0.0, 0.0, -10.0]), 'path.center').tolist()
        out['radius'] = _num(p, 'radius', 'path.', 10.0, positive=True)
        out['start_angle'], _ = _angle(p, 'start_angle', 'path.', 0.0)
        d = p.get('direction', 1)
        if isinstance(d, bool) or not isinstance(d, (int, float)) or d not in (1, -1):
            raise _err('path.direction', f'must be +1 or -1, got {d!r}')
        out['direction'] = int(d)
    elif kind == 'line':
        out['start'] = _vec(p.get('start', [0.0, 0.0, -10.0]), 'path.start').tolist()
        out['heading'], _ = _angle(p, 'heading', 'path.', 0.0)
        ln = p.get('length', None)
        if ln is None or (isinstance(ln, str) and ln.strip().lower() in ('inf', '.inf', 'infinity')):
            out['length'] = math.inf
        else:
            if isinstance(ln, bool) or not isinstance(ln, (int, float)):
                raise _err('path.length', f'must be a number or omitted (unbounded), got {ln!r}')
            x = float(ln)
            if math.isnan(x):
                raise _err('path.length', 'must not be NaN')
            if not x > 0:
                raise _err('path.length', f'must be > 0, got {x:g}')
            out['length'] = x
    elif kind == 'lemniscate':
        out['center'] = _vec(p.get('center', [0.0, 0.0, -10.0]), 'path.center').tolist()
        out['a'] = _num(p, 'a', 'path.', None, positive=True)
        out['heading'], _ = _angle(p, 'heading', 'path.', 0.0)
    elif kind == 'spline':
        wp = p.get('waypoints', None)
        if wp is None:
            raise _err('path.waypoints', 'is required for a spline')
        if not isinstance(wp, (list, tuple)):
            raise _err('path.waypoints', f'must be a list of [x, y, z] points, got {wp!r}')
        if len(wp) < 3:
            raise _err('path.waypoints', f'a spline needs at least 3 waypoints, got {len(wp)} '
                       '(use kind: line for a straight segment)')
        pts = [_vec(w, f'path.waypoints[{k}]').tolist() for k, w in enumerate(wp)]
        for k in range(1, len(pts)):
            if np.linalg.norm(np.subtract(pts[k], pts[k - 1])) < 1e-6:
                raise _err(f'path.waypoints[{k}]', 'repeats the previous waypoint')
        out['waypoints'] = pts
    return out


def _parse_profile(pr) -> tuple:
    if pr is None:
        return _PAPER_PROFILE
    if not isinstance(pr, (list, tuple)):
        raise _err('profile', f'must be a list of phases {{gamma_start, gamma_end, v_start, v_end}}, got {pr!r}')
    if not pr:
        raise _err('profile', 'must have at least one phase')
    phases = []
    for k, ph in enumerate(pr):
        key = f'profile[{k}]'
        if not isinstance(ph, dict):
            raise _err(key, f'must be a mapping {{gamma_start, gamma_end, v_start, v_end}}, got {ph!r}')
        _no_unknown(ph, _PHASE, key + '.')
        for name in _PHASE:
            if name not in ph:
                raise _err(f'{key}.{name}', 'is required')
        ga = _number(ph['gamma_start'], key + '.gamma_start')
        gb = _number(ph['gamma_end'], key + '.gamma_end')
        va = _check(_number(ph['v_start'], key + '.v_start'), key + '.v_start', nonneg=True)
        vb = _check(_number(ph['v_end'], key + '.v_end'), key + '.v_end', nonneg=True)
        if not gb > ga:
            raise _err(key, f'phases must be increasing: gamma_end ({gb:g}) must be > gamma_start ({ga:g})')
        if phases:
            pga, pgb, pva, pvb = phases[-1]
            if ga < pgb - 1e-9:
                raise _err(key, f'phases must be increasing: gamma_start ({ga:g}) is before the previous '
                           f'phase\'s gamma_end ({pgb:g})')
            if abs(va - pvb) > 1e-9:
                raise _err(key, f'v_start ({va:g}) must equal the previous phase\'s v_end ({pvb:g}): '
                           'the speed profile must be continuous')
        phases.append((ga, gb, va, vb))
    return tuple(phases)


def check_initial_state(scn: 'Scenario', positions, load, tol: float = 1e-3) -> None:
    """Raise ScenarioError if ||p_i - p_load|| differs from L_i by more than ``tol`` [m]."""
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    pl = np.asarray(load, dtype=float).reshape(3)
    if P.shape[0] != scn.n:
        raise _err('initial.uav_positions', f'must have {scn.n} positions, got {P.shape[0]}')
    for k in range(scn.n):
        d = float(np.linalg.norm(P[k] - pl))
        if abs(d - scn.wire_lengths[k]) > tol:
            raise _err(f'initial.uav_positions[{k}]',
                       f'UAV {k + 1} is {d:.4f} m from the load but its wire is {scn.wire_lengths[k]:.4f} m long '
                       f'(violation {abs(d - scn.wire_lengths[k]) * 1000:.1f} mm > {tol * 1000:.1f} mm)')


def _infer_count(d: dict) -> int:
    """Team size when uavs.count is absent: the length of the first per-UAV list, else 3."""
    probes = [('uavs', 'mass'), ('wires', 'length'), ('formation', 'mu_deg'), ('formation', 'mu'),
              ('formation', 'l_deg'), ('formation', 'l'), ('initial', 'gamma')]
    for sec, key in probes:
        v = d.get(sec, None)
        if isinstance(v, dict) and isinstance(v.get(key, None), (list, tuple)) and v[key]:
            return len(v[key])
    return 3


def scenario_from_dict(d, uav_count: int | None = None, source: str = '') -> Scenario:
    """Validate a parsed scenario mapping; see the module doc. ``uav_count`` (None/0: as given)."""
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise ScenarioError(f'scenario must be a mapping of sections, got {type(d).__name__}')
    _no_unknown(d, _TOP, '')
    if uav_count is not None and not isinstance(uav_count, bool) and isinstance(uav_count, (int, np.integer)) \
            and int(uav_count) == 0:
        uav_count = None
    if uav_count is not None:
        if isinstance(uav_count, bool) or not isinstance(uav_count, (int, np.integer)):
            raise _err('uav_count', f'must be an integer, got {uav_count!r}')
        if not 1 <= int(uav_count) <= MAX_UAVS:
            raise _err('uav_count', f'must be in 1..{MAX_UAVS}, got {uav_count}')
        uav_count = int(uav_count)

    name = d.get('name', 'scenario')
    if not isinstance(name, str) or not name.strip():
        raise _err('name', f'must be a non-empty string, got {name!r}')
    duration = _num(d, 'duration', '', 45.0, positive=True)

    uavs = _mapping(d, 'uavs', '', _UAVS)
    count_raw = uavs.get('count', None)
    if count_raw is not None:
        if isinstance(count_raw, bool) or not isinstance(count_raw, int):
            raise _err('uavs.count', f'must be an integer, got {count_raw!r}')
        if not 1 <= count_raw <= MAX_UAVS:
            raise _err('uavs.count', f'must be in 1..{MAX_UAVS}, got {count_raw}')
        file_n = count_raw
    else:
        file_n = _infer_count(d)
    n = uav_count if uav_count is not None else file_n
    rescale = uav_count is not None and uav_count != file_n
    first = (lambda lst: [lst[0]] * n if lst else None)

    def scalars(v, key, default, **chk):
        if isinstance(v, (list, tuple)) and len(v) == 0:
            raise _err(key, 'must not be an empty list')
        vals, _ = _per_uav(v, key, n, rescale, first, default)
        islist = isinstance(v, (list, tuple))
        return [_check(_number(x, f'{key}[{k}]' if islist else key), f'{key}[{k}]' if islist else key, **chk)
                for k, x in enumerate(vals)]

    def vectors(v, key, default, **chk):
        """A 3-vector shared by all, or a list of N 3-vectors."""
        if v is None:
            v = default
        if isinstance(v, (list, tuple)) and v and all(isinstance(x, (list, tuple)) for x in v):
            if len(v) != n:
                if not rescale:
                    raise _err(key, f'must be a 3-vector or a list of {n} 3-vectors (one per UAV), got {len(v)}')
                v = [v[0]] * n
            out = []
            for k, x in enumerate(v):
                vec = _vec(x, f'{key}[{k}]')
                for j in range(3):
                    _check(vec[j], f'{key}[{k}][{j}]', **chk)
                out.append(vec)
            return out
        vec = _vec(v, key)
        for j in range(3):
            _check(vec[j], f'{key}[{j}]', **chk)
        return [vec.copy() for _ in range(n)]

    masses = scalars(uavs.get('mass'), 'uavs.mass', 4.0, positive=True)
    inertias = vectors(uavs.get('inertia'), 'uavs.inertia', [0.08, 0.08, 0.14], positive=True)
    drags = vectors(uavs.get('drag'), 'uavs.drag', [0.3, 0.3, 0.3], nonneg=True)
    max_tilt, tkey = _angle(uavs, 'max_tilt', 'uavs.', math.radians(30.0))
    if not 0.0 < max_tilt < math.pi / 2:
        raise _err(tkey, f'must be in (0, 90) degrees, got {math.degrees(max_tilt):g} deg')
    max_thrust = _num(uavs, 'max_thrust', 'uavs.', 120.0, positive=True)
    att = _mapping(uavs, 'attitude', 'uavs.', _ATT)
    wn = _num(att, 'natural_frequency', 'uavs.attitude.', 25.0, positive=True)
    zeta = _num(att, 'damping_ratio', 'uavs.attitude.', 0.9, positive=True)

    load = _mapping(d, 'load', '', _LOAD)
    load_mass = _num(load, 'mass', 'load.', 1.0, positive=True)

    wires = _mapping(d, 'wires', '', _WIRES)
    lengths = scalars(wires.get('length'), 'wires.length', 3.0, positive=True)

    form = _mapping(d, 'formation', '', _FORM)
    sym_l = [2.0 * math.pi * k / n for k in range(n)]
    mu, mukey, mu_mism = _per_uav_angle(form, 'mu', 'formation.', n, rescale)
    l_list, lkey, l_mism = _per_uav_angle(form, 'l', 'formation.', n, rescale)
    if mu is None:
        mu = [math.radians(60.0)] * n
    if l_list is None:
        l_list = list(sym_l)
    if mu_mism or l_mism:
        # the file's formation does not fit N: symmetric formation on the first mu
        mu = [mu[0]] * n
        l_list = list(sym_l)
    if rescale and n == 1:
        mu = [math.pi / 2]      # a single UAV must hang straight above the load
    for k, m in enumerate(mu):
        if not 0.0 < m <= math.pi / 2 + 1e-12:
            raise _err(f'{mukey}[{k}]', f'elevation must be in (0, 90] degrees, got {math.degrees(m):g} deg '
                       '(the UAVs fly above the load)')
    tilt = form.get('tilt', True)
    if not isinstance(tilt, bool):
        raise _err('formation.tilt', f'must be true or false, got {tilt!r}')

    path = _parse_path(d.get('path', None))
    profile = _parse_profile(d.get('profile', None))

    gains_d = _mapping(d, 'gains', '', _GAINS)
    defaults = {'kp': 5.0, 'kd': 5.0, 'k_psi': 1.0, 'k_eta': 20.0, 'k1': 30.0, 'k2': 30.0}
    gains = {}
    for k, dv in defaults.items():
        if k in ('k1', 'k2'):
            gains[k] = _num(gains_d, k, 'gains.', dv, nonneg=True)
        else:
            gains[k] = _num(gains_d, k, 'gains.', dv, positive=True)

    ids = list(range(1, n + 1))
    graph = d.get('graph', 'complete')
    try:
        if isinstance(graph, str):
            gs = graph.strip()
            if gs.lower() in ('complete', 'line', 'ring', 'star'):
                graph_from_spec(gs.lower(), ids)
                graph = gs.lower()
            else:
                gpath = gs if os.path.isabs(gs) or not source else os.path.join(os.path.dirname(source), gs)
                if not (gs.endswith(('.yaml', '.yml')) or os.path.isfile(gpath)):
                    raise GraphError(f'unknown graph preset {gs!r}: use complete, line, ring, star, '
                                     'a {ids, edges} mapping or a YAML file')
                g = graph_from_spec(gpath, ids)
                graph = g.to_dict()
        elif isinstance(graph, dict):
            if rescale and 'ids' in graph and isinstance(graph['ids'], (list, tuple)) and len(graph['ids']) != n:
                raise GraphError(f'it lists {len(graph["ids"])} ids but the team has {n} UAVs '
                                 '(uav_count); use a preset')
            g = graph_from_spec(graph, ids)
            graph = g.to_dict()
        else:
            raise GraphError(f'must be a preset name or a {{ids, edges}} mapping, got {graph!r}')
    except GraphError as e:
        raise _err('graph', str(e)) from None

    init = _mapping(d, 'initial', '', _INIT)
    g0_raw = init.get('gamma', None)
    if g0_raw is None or (rescale and isinstance(g0_raw, (list, tuple)) and len(g0_raw) != n):
        # 0, s, 0, s, ... (s = RESCALED_GAMMA_SPREAD): enough for coordination to have work, and
        # small, because from four wires on the formation over-constrains the load: UAVs that
        # start at the slots of different gammas cannot all be one wire length from it
        gamma0 = [RESCALED_GAMMA_SPREAD * (k % 2) for k in range(n)]
    else:
        gamma0 = scalars(g0_raw, 'initial.gamma', 0.0)
    uav_pos = init.get('uav_positions', None)
    load_pos = init.get('load_position', None)
    if uav_pos is not None:
        if not isinstance(uav_pos, (list, tuple)):
            raise _err('initial.uav_positions', f'must be a list of {n} [x, y, z] positions, got {uav_pos!r}')
        if len(uav_pos) != n:
            if rescale:
                uav_pos, load_pos = None, None
            else:
                raise _err('initial.uav_positions', f'must have {n} positions (one per UAV), got {len(uav_pos)}')
        if uav_pos is not None:
            uav_pos = np.array([_vec(p, f'initial.uav_positions[{k}]') for k, p in enumerate(uav_pos)])
    if load_pos is not None:
        load_pos = _vec(load_pos, 'initial.load_position')
    uav_vel, load_vel = init.get('uav_velocities', None), init.get('load_velocity', None)
    if uav_vel is not None:
        if not isinstance(uav_vel, (list, tuple)) or len(uav_vel) != n:
            raise _err('initial.uav_velocities', f'must be a list of {n} [vx, vy, vz] velocities, got {uav_vel!r}')
        uav_vel = np.array([_vec(v, f'initial.uav_velocities[{k}]') for k, v in enumerate(uav_vel)])
    if load_vel is not None:
        load_vel = _vec(load_vel, 'initial.load_velocity')

    sim = _mapping(d, 'sim', '', _SIM)
    rate = _num(sim, 'rate', 'sim.', 100.0, positive=True)
    gravity = _num(sim, 'gravity', 'sim.', 9.81, positive=True)
    b_om = _num(sim, 'baumgarte_omega', 'sim.', 20.0, nonneg=True)
    b_ze = _num(sim, 'baumgarte_zeta', 'sim.', 1.0, nonneg=True)
    lto = _num(sim, 'lockstep_timeout', 'sim.', 2.0, positive=True)
    sto = _num(sim, 'startup_timeout', 'sim.', 60.0, positive=True)

    # distinct slots: two UAVs in the same place would collide
    slots = [(round(lengths[k] * math.cos(mu[k]), 9), round(mu[k], 9),
              round(math.remainder(l_list[k], 2 * math.pi), 9) if mu[k] < math.pi / 2 - 1e-12 else 0.0,
              round(lengths[k], 9)) for k in range(n)]
    for a in range(n):
        for b in range(a + 1, n):
            if slots[a] == slots[b]:
                raise _err('formation', f'UAV {a + 1} and UAV {b + 1} have the same formation slot '
                           '(mu, l, wire length): they would collide')

    uav_params = tuple(UavParams(id=k + 1, mass=masses[k], inertia=inertias[k], drag=drags[k],
                                 max_tilt=max_tilt, max_thrust=max_thrust,
                                 att_natural_frequency=wn, att_damping_ratio=zeta) for k in range(n))
    for u in uav_params:
        u.inertia.setflags(write=False)
        u.drag.setflags(write=False)

    def ro(a):
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        return a

    scn = Scenario(name=name.strip(), duration=duration, uavs=uav_params, load_mass=load_mass,
                   wire_lengths=ro(lengths), mu=ro(mu), l=ro(l_list), tilt=tilt, path=path,
                   profile=profile, gains=gains, graph=graph, gamma0=ro(gamma0),
                   uav_positions=None if uav_pos is None else ro(uav_pos),
                   load_position=None if load_pos is None else ro(load_pos),
                   rate=rate, gravity=gravity, baumgarte_omega=b_om, baumgarte_zeta=b_ze,
                   lockstep_timeout=lto, startup_timeout=sto, comm=_comm(d.get('comm'), n),
                   disturbance=_disturbance(d.get('disturbance'), n),
                   uav_velocities=None if uav_vel is None else ro(uav_vel),
                   load_velocity=None if load_vel is None else ro(load_vel), source=source)

    # geometric checks that need the path object
    try:
        from .paths import make_path
        pth = make_path(path)
    except ScenarioError:
        raise
    except ValueError as e:
        raise _err('path', str(e)) from None
    if math.isfinite(pth.length) and not pth.periodic:
        if scn.gamma_end > pth.length + 1e-6:
            raise _err('profile', f'the last phase ends at gamma = {scn.gamma_end:g} m, beyond the end of the '
                       f'{path["kind"]} path (length {pth.length:g} m)')
        if float(np.max(scn.gamma0)) > pth.length:
            raise _err('initial.gamma', f'starts beyond the end of the path (length {pth.length:g} m)')
    if uav_pos is not None and load_pos is None:
        raise _err('initial.load_position', 'is required when initial.uav_positions is given')
    return scn


def load_scenario(path: str | None = None, uav_count: int | None = None) -> Scenario:
    """Load and validate a scenario YAML file (None or '': the built-in paper scenario)."""
    if path is None or (isinstance(path, str) and not path.strip()):
        path = builtin_scenario_path('paper')
    path = os.path.expanduser(str(path).strip())
    if not os.path.isfile(path):
        alt = builtin_scenario_path(path) if os.sep not in path and not path.endswith('.yaml') else None
        if alt and os.path.isfile(alt):
            path = alt
        else:
            raise ScenarioError(f'scenario file {path!r} does not exist')
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise ScenarioError(f'{path}: malformed YAML: {e}') from None
    except OSError as e:
        raise ScenarioError(f'cannot read scenario file {path!r}: {e}') from None
    try:
        return scenario_from_dict(doc, uav_count=uav_count, source=os.path.abspath(path))
    except ScenarioError as e:
        raise ScenarioError(f'{os.path.basename(path)}: {e}') from None


def rescaled(scn: Scenario, **changes) -> Scenario:
    """dataclasses.replace for Scenario (convenience for tests)."""
    return replace(scn, **changes)

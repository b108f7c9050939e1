"""Scenario files: loading and validation (pure module, no rclpy).

A scenario YAML describes the team, the load, the wires, the formation, the load path, the speed
profile, the gains, the initial graph, the communication, the wind, the pushes and the simulation
settings. The built-in ``cpf_core/scenarios/paper.yaml`` (linked as ``config/paper.yaml``) is
the paper's Sec. VIII and THE base: it lists every key with the paper's value, and this module
holds no default of its own (only validation limits and the rules below).

    scn = load_scenario()                       # built-in paper scenario
    scn = load_scenario('my.yaml', uav_count=6) # my.yaml over paper.yaml, rescaled to 6 UAVs

Merging. A user's file is merged over paper.yaml key by key: mappings recursively (a nested key
overrides that key and keeps its siblings: ``comm: {loss: 0.3}`` keeps the paper's threshold),
lists and scalars replace the paper's whole (``profile:``, ``comm.links``, a per-UAV list). A key
left out, set to null or an empty section takes the paper's value. A key and its ``_deg`` twin
are one key (``formation: {mu: 1.0}`` replaces the paper's ``mu_deg``), and a ``path:`` of
another ``kind`` replaces the paper's path whole, its ``start`` (line) or ``center``
(lemniscate) being the paper's ``center`` unless given.

Team size. N is ``uav_count`` if given (not 0), else the file's ``uavs.count``, else the length
of the file's first per-UAV list (uavs.mass, wires.length, formation.mu/l, initial.gamma), else
the paper's count. Per-UAV values are a scalar (same for all) or a list of N. A list of another
length is an error in the user's file, unless ``uav_count`` rescales the team; a list of the
paper's that does not fit N (it has 3 entries) is rescaled the same way:

* a scalar per-UAV value (mass, inertia, drag, wire length) takes the list's first value;
* the formation becomes symmetric: every mu the first mu, l_k = 2 pi k / N (the file's own mu
  or l, if it fits, is kept; if the user's own list was cut by ``uav_count``, both are
  symmetric); a single UAV hangs straight above the load (mu = 90 deg);
* initial.gamma becomes 0, s, 0, s, ... with s = RESCALED_GAMMA_SPREAD;
* initial.uav_positions (and load_position) are dropped: the team starts in the formation's pose;
* a graph listing other ids is refused (use a preset).

Angles are in degrees only in keys ending in ``_deg``; the same key without ``_deg`` is read in
radians. Everything invalid raises :class:`ScenarioError` whose message names the key (e.g.
``uavs.mass[2]``) and the reason.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from .builtin import builtin_scenario_path, paper_document
from .comm import CommError, CommSettings, comm_from_dict
from .disturbance import DisturbanceError, disturbance_from_dict
from .load_control import LoadControlError, check_rigid, load_control_from_dict
from .sensors import SensorError, sensors_from_dict
from .wind import WindError, wind_from_dict
from .faults import FaultError, faults_from_list
from .graph import GraphError, graph_from_spec
from .phases import Ground, PhaseError, PhaseSettings, ground_from_dict, ground_problem, phases_from_dict
# ScenarioError, the value checks and the team (N, the per-UAV lists rescaled to N UAVs)
from .scenario_values import (MAX_UAVS, ScenarioError, _angle, _check, _err, _mapping, _no_unknown, _num,
                              _number, _parse_team, _parse_uav_count, _ro, _Team, _vec)

__all__ = ['ScenarioError', 'UavParams', 'Scenario', 'load_scenario', 'scenario_from_dict', 'paper_scenario',
           'builtin_scenario_path', 'check_initial_state', 'PATH_KINDS', 'MAX_UAVS']

PATH_KINDS = ('circle', 'line', 'lemniscate', 'spline')
# [m] initial gammas of a rescaled team (its initial.gamma list does not fit N): 0, s, 0, s, ...
# (docs/large_teams.md: the tension sharing of docs/tension_sharing.md keeps
# every wire taut after the start with this spread). A rule of rescaling, not a paper value.
RESCALED_GAMMA_SPREAD = 0.25


@dataclass(frozen=True)
class UavParams:
    id: int
    mass: float                      # [kg]
    inertia: np.ndarray              # (3,) diagonal [kg m^2], body FRD
    drag: np.ndarray                 # (3,) diagonal of D [N s/m]: the controller's, and the plant's in calm air
    drag_area: np.ndarray            # (3,) C_d A per world axis [m^2]: the quadratic drag in air (wind:)
    max_tilt: float                  # [rad]
    max_thrust: float                # [N]
    att_natural_frequency: float     # [rad/s]
    att_damping_ratio: float
    max_yaw_rate: float              # [rad/s] commanded yaw rates are clipped to it
    latency_steps: int               # [steps] state-to-command latency: a command for state k acts from k + d
    failsafe_timeout: float          # [s sim] the vehicle releases its hook once its command has been held this long; 0: never
    failsafe_climb: float            # [m] a released vehicle holds the point this far above where it released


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
    load_control: Any                # cpf_core.load_control.LoadControl: the law the agents fly
    sensors: Any                     # cpf_core.sensors.Sensors: what the agents measure of their own UAV and wire
    graph: Any                       # preset name (str) or {'ids': [...], 'edges': [[i, j], ...]}
    gamma0: np.ndarray               # (N,)
    uav_positions: np.ndarray | None  # (N, 3) or None (the formation's pose at gamma = 0)
    load_position: np.ndarray | None  # (3,) or None
    rate: float
    gravity: float
    air_density: float               # [kg/m^3] sim.air_density (the drag in wind:)
    baumgarte_omega: float
    baumgarte_zeta: float
    lockstep_timeout: float
    startup_timeout: float
    comm: CommSettings               # the ``comm:`` section (cpf_core.comm)
    disturbance: Any                 # cpf_core.disturbance.Disturbance (the ``disturbance:`` section: pushes [N])
    wind: Any                        # cpf_core.wind.WindField (the ``wind:`` section), or None: calm air, linear D v
    load_drag_area: np.ndarray       # (3,) C_d A of the load [m^2], in air: per world axis (a point mass), per body axis (rigid)
    load_body: Any                   # cpf_core.payload.RigidLoad (load.kind: rigid; docs/rigid_load.md), or None: a point mass
    load_heading_fixed: bool         # load.heading: fixed (True) or path (False): a rigid load's desired heading is load_heading, or the path's tangent plus it
    load_heading: float              # [rad] load.heading_angle: from north (fixed) or from the path's tangent (path)
    uav_velocities: np.ndarray | None  # (N, 3) [m/s, ned] or None (at rest)
    load_velocity: np.ndarray | None   # (3,) [m/s, ned] or None (at rest)
    transition_time: float           # [s] formation.transition_time: the survivors' move to re-planned slots
    faults: tuple                    # tuple[cpf_core.faults.Fault] of the ``faults:`` section, by time
    ground: Ground | None            # the ``ground:`` section (cpf_core.phases); None: no ground (the paper's)
    phases: PhaseSettings            # the ``phases:`` section (used with a ground only)
    source: str = field(default='', compare=False)   # the file's path ('': a mapping)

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
    def latency_steps(self) -> tuple:
        """Each UAV's state-to-command latency [steps] (uavs.latency_steps)."""
        return tuple(u.latency_steps for u in self.uavs)

    @property
    def gamma_end(self) -> float:
        return float(self.profile[-1][1])


# ---------------------------------------------------------------------------- the base and the merge
def _twin(key) -> str | None:
    """The other spelling of an angle key: mu <-> mu_deg."""
    if not isinstance(key, str):
        return None
    return key[:-4] if key.endswith('_deg') else key + '_deg'


def _merge(base, over):
    """``over`` merged over ``base``: mappings key by key (recursively), anything else replaces;
    None in ``over`` keeps the base. A key replaces its _deg twin in the base."""
    if over is None:
        return copy.deepcopy(base)
    if not (isinstance(base, dict) and isinstance(over, dict)):
        return copy.deepcopy(over)
    out = {k: copy.deepcopy(v) for k, v in base.items() if not (_twin(k) in over and k not in over)}
    for k, v in over.items():
        out[k] = _merge(base.get(k), v) if k in base else copy.deepcopy(v)
    return out


def _merge_path(base: dict, over):
    """A path of the base's kind (or without a kind) is merged; one of another kind replaces it,
    with its position (line start, lemniscate center) the base's center unless given."""
    if not isinstance(over, dict) or over.get('kind', base['kind']) == base['kind']:
        return _merge(base, over)
    out = copy.deepcopy(over)
    position = {'line': 'start', 'lemniscate': 'center'}.get(over.get('kind'))
    if position is not None and out.get(position) is None:
        out[position] = copy.deepcopy(base['center'])
    return out


def _merged_over_paper(d: dict) -> dict:
    paper = paper_document()
    out = _merge(paper, {k: v for k, v in d.items() if k != 'path'})
    out['path'] = _merge_path(paper['path'], d.get('path'))
    return out


# ---------------------------------------------------------------------------- schema
_TOP = {'name', 'duration', 'uavs', 'load', 'wires', 'formation', 'path', 'profile', 'gains',
        'graph', 'initial', 'sim', 'comm', 'wind', 'disturbance', 'faults', 'ground', 'phases', 'load_control',
        'sensors'}
_UAVS = {'count', 'mass', 'inertia', 'drag', 'drag_area', 'max_tilt_deg', 'max_tilt', 'max_thrust', 'max_yaw_rate_deg',
         'max_yaw_rate', 'attitude', 'latency_steps', 'failsafe_timeout', 'failsafe_climb'}
MAX_LATENCY_STEPS = 100         # [steps] 1 s at the paper's rate: far beyond any margin (docs/latency.md)
_ATT = {'natural_frequency', 'damping_ratio'}
_LOAD = {'mass', 'drag_area', 'drag_coefficient', 'kind', 'sides', 'inertia', 'attach', 'heading', 'heading_angle_deg', 'heading_angle'}
LOAD_HEADINGS = ('path', 'fixed')     # load.heading: a rigid load's desired heading (cpf_core.level_formation)
LOAD_KINDS = ('point', 'rigid')
_WIRES = {'length'}
_FORM = {'mu_deg', 'mu', 'l_deg', 'l', 'tilt', 'transition_time'}
_PHASE = ('gamma_start', 'gamma_end', 'v_start', 'v_end')
_GAINS = ('kp', 'kd', 'k_psi', 'k_eta', 'k1', 'k2')
_COORDINATION_GAINS = ('k1', 'k2')          # >= 0 (0: no coordination); the others > 0
_INIT = {'gamma', 'uav_positions', 'load_position', 'uav_velocities', 'load_velocity'}
_SIM = ('rate', 'gravity', 'air_density', 'baumgarte_omega', 'baumgarte_zeta', 'lockstep_timeout', 'startup_timeout')
_SIM_NONNEG = ('baumgarte_omega', 'baumgarte_zeta')
_PATH = {
    'circle': {'kind', 'center', 'radius', 'start_angle_deg', 'start_angle', 'direction'},
    'line': {'kind', 'start', 'heading_deg', 'heading', 'length'},
    'lemniscate': {'kind', 'center', 'a', 'heading_deg', 'heading'},
    'spline': {'kind', 'waypoints'},
}

# ---------------------------------------------------------------------------- one parser per section
def _parse_name(v) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _err('name', f'must be a non-empty string, got {v!r}')
    return v.strip()


def _parse_uavs(d: dict, team: _Team) -> tuple:
    uavs = _mapping(d, 'uavs', '', _UAVS)
    masses = team.scalars(uavs.get('mass'), 'uavs.mass', positive=True)
    inertias = team.vectors(uavs.get('inertia'), 'uavs.inertia', positive=True)
    drags = team.vectors(uavs.get('drag'), 'uavs.drag', nonneg=True)
    areas = team.vectors(_per_axis(uavs.get('drag_area')), 'uavs.drag_area', nonneg=True)
    max_tilt, tkey = _angle(uavs, 'max_tilt', 'uavs.')
    if not 0.0 < max_tilt < math.pi / 2:
        raise _err(tkey, f'must be in (0, 90) degrees, got {math.degrees(max_tilt):g} deg')
    max_thrust = _num(uavs, 'max_thrust', 'uavs.', positive=True)
    max_yaw_rate, ykey = _angle(uavs, 'max_yaw_rate', 'uavs.')
    if not max_yaw_rate > 0.0:
        raise _err(ykey, f'must be > 0, got {max_yaw_rate!r}')
    att = _mapping(uavs, 'attitude', 'uavs.', _ATT)
    wn = _num(att, 'natural_frequency', 'uavs.attitude.', positive=True)
    zeta = _num(att, 'damping_ratio', 'uavs.attitude.', positive=True)
    latency = [_latency(x, 'uavs.latency_steps') for x in team.scalars(uavs.get('latency_steps'),
                                                                        'uavs.latency_steps', nonneg=True)]
    failsafe = _num(uavs, 'failsafe_timeout', 'uavs.', nonneg=True)
    climb = _num(uavs, 'failsafe_climb', 'uavs.', nonneg=True)
    out = tuple(UavParams(id=k + 1, mass=masses[k], inertia=_ro(inertias[k]), drag=_ro(drags[k]),
                          drag_area=_ro(areas[k]),
                          max_tilt=max_tilt, max_thrust=max_thrust, att_natural_frequency=wn,
                          att_damping_ratio=zeta, max_yaw_rate=max_yaw_rate, latency_steps=latency[k],
                          failsafe_timeout=failsafe, failsafe_climb=climb)
                for k in range(team.n))
    return out


def _per_axis(v):
    """A C_d A given as one number: the same on every axis."""
    return [v] * 3 if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def _parse_load(m: dict, n: int) -> tuple:
    """(mass [kg], C_d A (3,) [m^2], the body: a cpf_core.payload.RigidLoad or None for the point
    mass) of the ``load:`` section (docs/rigid_load.md). The point mass's C_d A is load.drag_area,
    per world axis; a rigid load's is per body axis, load.drag_coefficient times the face of its
    box normal to each axis (RigidLoad.face_areas). Both keys are checked; each kind uses its own
    (as load.heading is a rigid load's), so that a copy of paper.yaml serves both."""
    load = _mapping(m, 'load', '', _LOAD)
    area = _vec(_per_axis(load.get('drag_area')), 'load.drag_area')
    for j in range(3):
        _check(area[j], f'load.drag_area[{j}]', nonneg=True)
    cd = _num(load, 'drag_coefficient', 'load.', nonneg=True)
    mass = _num(load, 'mass', 'load.', positive=True)
    kind = load.get('kind')
    if kind not in LOAD_KINDS:
        raise _err('load.kind', f'must be one of {", ".join(LOAD_KINDS)}, got {kind!r}')
    if kind == 'point':
        for k in ('sides', 'inertia', 'attach'):
            if load.get(k) is not None:
                raise _err(f'load.{k}', 'is a rigid load\'s (load.kind: rigid); the point mass has none')
        return mass, _ro(area), None
    body = _parse_body(load, mass, n)
    return mass, _ro(cd * body.face_areas()), body


def _parse_load_heading(load: dict) -> tuple:
    """(fixed, angle [rad]) of load.heading (path | fixed) and load.heading_angle: a rigid load's
    desired heading, held by cpf_core.level_formation (the point mass has no attitude)."""
    kind = load.get('heading')
    if kind not in LOAD_HEADINGS:
        raise _err('load.heading', f'must be one of {", ".join(LOAD_HEADINGS)}, got {kind!r}')
    return kind == 'fixed', _angle(load, 'heading_angle', 'load.')[0]


def _parse_body(load: dict, mass: float, n: int):
    """The RigidLoad of a ``load:`` section with kind rigid: sides (a box [m]), inertia (3
    principal moments or a 3 x 3 matrix [kg m^2]; default: the solid box's) and attach (one body
    point [m] per UAV, or top_corners for 4 UAVs)."""
    from .payload import RigidLoad, RigidLoadError, box_inertia
    sides = _vec(load.get('sides'), 'load.sides')
    att = load.get('attach')
    if att == 'top_corners':
        if n != 4:
            raise _err('load.attach', f'top_corners needs 4 UAVs, the team has {n}')
        a, b, c = 0.5 * sides
        att = [[a, -b, -c], [a, b, -c], [-a, b, -c], [-a, -b, -c]]
    if not isinstance(att, (list, tuple)) or len(att) != n:
        raise _err('load.attach', f'must be one point [x, y, z] (m, body frame) per UAV ({n}), or top_corners, '
                   f'got {att!r}')
    points = [_vec(p, f'load.attach[{i}]') for i, p in enumerate(att)]
    inertia = load.get('inertia')
    try:
        J = box_inertia(mass, sides) if inertia is None else np.asarray(inertia, dtype=float)
        return RigidLoad(mass, J, sides, np.array(points), key='load')
    except (RigidLoadError, ValueError, TypeError) as e:
        raise _err('', str(e) if isinstance(e, RigidLoadError) else f'load.inertia: {e}') from None


def _parse_wind(m: dict, duration: float, sim: dict):
    try:
        return wind_from_dict(m.get('wind'), duration, density=sim['air_density'], dt=1.0 / sim['rate'])
    except WindError as e:
        raise ScenarioError(str(e)) from None


def _parse_sensors(m: dict):
    try:
        return sensors_from_dict(m.get('sensors'))
    except SensorError as e:
        raise ScenarioError(str(e)) from None


def _parse_load_control(m: dict):
    try:
        return load_control_from_dict(m.get('load_control'))
    except LoadControlError as e:
        raise ScenarioError(str(e)) from None


def _latency(x: float, key: str) -> int:
    if x != int(x) or x > MAX_LATENCY_STEPS:
        raise _err(key, f'must be whole steps in 0..{MAX_LATENCY_STEPS}, got {x:g}')
    return int(x)


def _parse_formation(d: dict, team: _Team, lengths: list, body=None) -> tuple:
    """(mu, l, tilt) with distinct slots (on a rigid load ``body``, checked with its attachment
    points once its azimuths are known: scenario_from_dict)."""
    form = _mapping(d, 'formation', '', _FORM)
    n = team.n
    mu, mukey, mu_misfit = team.angles(form, 'mu', 'formation.')
    l_list, _, l_misfit = team.angles(form, 'l', 'formation.')
    symmetric = [2.0 * math.pi * k / n for k in range(n)]
    users_cut = (mu_misfit and 'formation.mu' in team.given) or (l_misfit and 'formation.l' in team.given)
    if mu_misfit or users_cut:
        mu = [mu[0]] * n
    if l_misfit or users_cut:
        l_list = symmetric
    if n == 1 and (team.rescale or mu_misfit):
        mu = [math.pi / 2]      # a single UAV must hang straight above the load
    for k, m in enumerate(mu):
        if not 0.0 < m <= math.pi / 2 + 1e-12:
            raise _err(f'{mukey}[{k}]', f'elevation must be in (0, 90] degrees, got {math.degrees(m):g} deg '
                       '(the UAVs fly above the load)')
    tilt = form.get('tilt')
    if not isinstance(tilt, bool):
        raise _err('formation.tilt', f'must be true or false, got {tilt!r}')
    if body is None:
        _distinct_slots(mu, l_list, lengths)
    return mu, l_list, tilt


def _distinct_slots(mu, l_list, lengths, attach=None) -> None:
    """Two UAVs in the same place would collide: refuse equal slots (mu, l, wire length, and the
    attachment point on a rigid load)."""
    n = len(mu)
    slots = [(round(lengths[k] * math.cos(mu[k]), 9), round(mu[k], 9),
              round(math.remainder(l_list[k], 2 * math.pi), 9) if mu[k] < math.pi / 2 - 1e-12 else 0.0,
              round(lengths[k], 9)) + (() if attach is None else tuple(round(float(c), 9) for c in attach[k]))
             for k in range(n)]
    for a in range(n):
        for b in range(a + 1, n):
            if slots[a] == slots[b]:
                raise _err('formation', f'UAV {a + 1} and UAV {b + 1} have the same formation slot '
                           f'(mu, l, wire length{"" if attach is None else ", attachment point"}): they would collide')


def _parse_path(p) -> dict:
    if not isinstance(p, dict):
        raise _err('path', f'must be a mapping with a "kind", got {type(p).__name__} {p!r}')
    kind = p.get('kind')
    if kind is None:
        raise _err('path.kind', f'is required (one of {", ".join(PATH_KINDS)})')
    if not isinstance(kind, str) or kind not in PATH_KINDS:
        raise _err('path.kind', f'unknown path kind {kind!r} (use one of {", ".join(PATH_KINDS)})')
    _no_unknown(p, _PATH[kind], 'path.')
    out: dict = {'kind': kind}
    if kind == 'circle':
        out['center'] = _vec(p.get('center'), 'path.center').tolist()
        out['radius'] = _num(p, 'radius', 'path.', positive=True)
        out['start_angle'], _ = _angle(p, 'start_angle', 'path.')
        d = p.get('direction')
        if isinstance(d, bool) or not isinstance(d, (int, float)) or d not in (1, -1):
            raise _err('path.direction', f'must be +1 or -1, got {d!r}')
        out['direction'] = int(d)
    elif kind == 'line':
        out['start'] = _vec(p.get('start'), 'path.start').tolist()
        out['heading'] = _heading(p)
        ln = p.get('length')
        if ln is None or (isinstance(ln, str) and ln.strip().lower() in ('inf', '.inf', 'infinity')):
            out['length'] = math.inf            # omitted: unbounded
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
        out['center'] = _vec(p.get('center'), 'path.center').tolist()
        out['a'] = _num(p, 'a', 'path.', positive=True)
        out['heading'] = _heading(p)
    else:
        wp = p.get('waypoints')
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


def _heading(p: dict) -> float:
    """[rad] of a line or a lemniscate; omitted: 0, north (the axis the angle is measured from)."""
    if 'heading' not in p and 'heading_deg' not in p:
        return 0.0
    return _angle(p, 'heading', 'path.')[0]


def _parse_profile(pr) -> tuple:
    if not isinstance(pr, (list, tuple)):
        raise _err('profile', f'must be a list of phases {{gamma_start, gamma_end, v_start, v_end}}, got {pr!r}')
    if not pr:
        raise _err('profile', 'must have at least one phase')
    phases = []
    for k, ph in enumerate(pr):
        key = f'profile[{k}]'
        if not isinstance(ph, dict):
            raise _err(key, f'must be a mapping {{gamma_start, gamma_end, v_start, v_end}}, got {ph!r}')
        _no_unknown(ph, set(_PHASE), key + '.')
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
            _, pgb, _, pvb = phases[-1]
            if ga < pgb - 1e-9:
                raise _err(key, f'phases must be increasing: gamma_start ({ga:g}) is before the previous '
                           f'phase\'s gamma_end ({pgb:g})')
            if abs(va - pvb) > 1e-9:
                raise _err(key, f'v_start ({va:g}) must equal the previous phase\'s v_end ({pvb:g}): '
                           'the speed profile must be continuous')
        phases.append((ga, gb, va, vb))
    return tuple(phases)


def _parse_gains(d: dict) -> dict:
    gains = _mapping(d, 'gains', '', set(_GAINS))
    return {k: _num(gains, k, 'gains.', nonneg=k in _COORDINATION_GAINS, positive=k not in _COORDINATION_GAINS)
            for k in _GAINS}


def _parse_graph(graph, team: _Team, source: str):
    """A preset name, or the {ids, edges} mapping of a mapping or a YAML file (relative to source)."""
    ids = list(range(1, team.n + 1))
    try:
        if isinstance(graph, str):
            gs = graph.strip()
            if gs.lower() in ('complete', 'line', 'ring', 'star'):
                graph_from_spec(gs.lower(), ids)
                return gs.lower()
            gpath = gs if os.path.isabs(gs) or not source else os.path.join(os.path.dirname(source), gs)
            if not (gs.endswith(('.yaml', '.yml')) or os.path.isfile(gpath)):
                raise GraphError(f'unknown graph preset {gs!r}: use complete, line, ring, star, '
                                 'a {ids, edges} mapping or a YAML file')
            return graph_from_spec(gpath, ids).to_dict()
        if isinstance(graph, dict):
            if team.rescale and isinstance(graph.get('ids'), (list, tuple)) and len(graph['ids']) != team.n:
                raise GraphError(f'it lists {len(graph["ids"])} ids but the team has {team.n} UAVs '
                                 '(uav_count); use a preset')
            return graph_from_spec(graph, ids).to_dict()
        raise GraphError(f'must be a preset name or a {{ids, edges}} mapping, got {graph!r}')
    except GraphError as e:
        raise _err('graph', str(e)) from None


def _parse_initial(d: dict, team: _Team) -> dict:
    init = _mapping(d, 'initial', '', _INIT)
    n = team.n
    out = {}
    g0 = init.get('gamma')
    if isinstance(g0, (list, tuple)) and team.misfit(g0, 'initial.gamma'):
        # 0, s, 0, s, ...: enough for coordination to have work, and small, because from four wires
        # on the formation over-constrains the load: UAVs that start at the slots of different
        # gammas cannot all be one wire length from it
        out['gamma0'] = [RESCALED_GAMMA_SPREAD * (k % 2) for k in range(n)]
    else:
        out['gamma0'] = team.scalars(g0, 'initial.gamma')
    uav_pos, load_pos = init.get('uav_positions'), init.get('load_position')
    if uav_pos is not None:
        if not isinstance(uav_pos, (list, tuple)):
            raise _err('initial.uav_positions', f'must be a list of {n} [x, y, z] positions, got {uav_pos!r}')
        if len(uav_pos) != n:
            if not team.rescale:
                raise _err('initial.uav_positions', f'must have {n} positions (one per UAV), got {len(uav_pos)}')
            uav_pos, load_pos = None, None          # rescaled: the formation's pose
        else:
            uav_pos = np.array([_vec(p, f'initial.uav_positions[{k}]') for k, p in enumerate(uav_pos)])
    if load_pos is not None:
        load_pos = _vec(load_pos, 'initial.load_position')
    if uav_pos is not None and load_pos is None:
        raise _err('initial.load_position', 'is required when initial.uav_positions is given')
    uav_vel, load_vel = init.get('uav_velocities'), init.get('load_velocity')
    if uav_vel is not None:
        if not isinstance(uav_vel, (list, tuple)) or len(uav_vel) != n:
            raise _err('initial.uav_velocities', f'must be a list of {n} [vx, vy, vz] velocities, got {uav_vel!r}')
        uav_vel = np.array([_vec(v, f'initial.uav_velocities[{k}]') for k, v in enumerate(uav_vel)])
    if load_vel is not None:
        load_vel = _vec(load_vel, 'initial.load_velocity')
    out.update(uav_positions=uav_pos, load_position=load_pos, uav_velocities=uav_vel, load_velocity=load_vel)
    return {k: v if v is None else _ro(v) for k, v in out.items()}


def _parse_sim(d: dict) -> dict:
    sim = _mapping(d, 'sim', '', set(_SIM))
    return {k: _num(sim, k, 'sim.', nonneg=k in _SIM_NONNEG, positive=k not in _SIM_NONNEG) for k in _SIM}


def _parse_comm(section, n: int) -> CommSettings:
    try:
        return comm_from_dict(section, ids=tuple(range(1, n + 1)))
    except CommError as e:
        raise ScenarioError(str(e)) from None


def _parse_faults(section, n: int) -> tuple:
    try:
        return faults_from_list(section, n)
    except FaultError as e:
        raise ScenarioError(str(e)) from None


def _parse_disturbance(section, n: int):
    try:
        return disturbance_from_dict(section, n)
    except DisturbanceError as e:
        raise ScenarioError(str(e)) from None


def _parse_ground(m: dict, lengths) -> tuple:
    try:
        ground = ground_from_dict(m.get('ground'))
        return ground, phases_from_dict(m.get('phases'), lengths if ground is not None else None)
    except PhaseError as e:
        raise ScenarioError(str(e)) from None


def _check_path_fits(path: dict, profile: tuple, gamma0) -> None:
    """The profile and the initial gammas stay on a bounded path."""
    from .paths import make_path
    try:
        pth = make_path(path)
    except ScenarioError:
        raise
    except ValueError as e:
        raise _err('path', str(e)) from None
    if math.isfinite(pth.length) and not pth.periodic:
        if profile[-1][1] > pth.length + 1e-6:
            raise _err('profile', f'the last phase ends at gamma = {profile[-1][1]:g} m, beyond the end of the '
                       f'{path["kind"]} path (length {pth.length:g} m)')
        if float(np.max(gamma0)) > pth.length:
            raise _err('initial.gamma', f'starts beyond the end of the path (length {pth.length:g} m)')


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


# ---------------------------------------------------------------------------- entry points
def scenario_from_dict(d, uav_count: int | None = None, source: str = '') -> Scenario:
    """Merge a parsed scenario mapping over paper.yaml and validate it; see the module doc.
    ``uav_count`` (None/0: as given) rescales the team; ``source``: the file (for a graph file)."""
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise ScenarioError(f'scenario must be a mapping of sections, got {type(d).__name__}')
    _no_unknown(d, _TOP, '')
    team = _parse_team(d, _parse_uav_count(uav_count))
    m = _merged_over_paper(d)
    uavs = _parse_uavs(m, team)
    lengths = team.scalars(_mapping(m, 'wires', '', _WIRES).get('length'), 'wires.length', positive=True)
    load_mass, load_area, body = _parse_load(m, team.n)
    heading_fixed, heading = _parse_load_heading(m['load'])
    mu, l_list, tilt = _parse_formation(m, team, lengths, body)
    path, profile = _parse_path(m['path']), _parse_profile(m['profile'])
    initial = _parse_initial(m, team)
    _check_path_fits(path, profile, initial['gamma0'])
    ground, phases = _parse_ground(m, lengths)
    duration, sim = _num(m, 'duration', '', positive=True), _parse_sim(m)
    load_control = _parse_load_control(m)
    if body is not None:
        l_list = _rigid_formation(body, l_list, team)
        try:
            check_rigid(load_control)
        except LoadControlError as e:
            raise ScenarioError(str(e)) from None
        _distinct_slots(mu, l_list, lengths, body.attach)
    scn = Scenario(name=_parse_name(m['name']), duration=duration, uavs=uavs, load_mass=load_mass,
                    load_drag_area=load_area, load_body=body, load_heading_fixed=heading_fixed, load_heading=heading,
                    wire_lengths=_ro(lengths), mu=_ro(mu), l=_ro(l_list), tilt=tilt, path=path,
                    profile=profile, gains=_parse_gains(m), load_control=load_control,
                    sensors=_parse_sensors(m), graph=_parse_graph(m['graph'], team, source),
                    **initial, **sim, comm=_parse_comm(m['comm'], team.n),
                    disturbance=_parse_disturbance(m['disturbance'], team.n), wind=_parse_wind(m, duration, sim),
                    transition_time=_num(_mapping(m, 'formation', '', _FORM), 'transition_time', 'formation.',
                                         positive=True),
                    faults=_parse_faults(m.get('faults'), team.n), ground=ground, phases=phases,
                    source=source)
    why = ground_problem(scn)
    if why:
        raise ScenarioError(why)
    return scn


def _rigid_formation(body, l_list, team: _Team) -> list:
    """The azimuths l of a rigid load's formation: the user's, else each wire's attachment
    point's (its wire leans out radially, so that wires at one elevation from points at one
    distance from the centre meet on the vertical through it: docs/rigid_load.md). What a rigid
    load cannot do yet is refused, the key named."""
    if 'formation.l' in team.given and not team.rescale:
        return l_list
    r = body.attach
    if np.any(np.hypot(r[:, 0], r[:, 1]) < 1e-9):
        raise _err('formation.l', 'is required with a rigid load attached on its vertical axis (no radial direction)')
    return [math.atan2(float(y), float(x)) for x, y in r[:, :2]]


def load_scenario(path: str | None = None, uav_count: int | None = None) -> Scenario:
    """Load a scenario YAML file merged over paper.yaml, and validate it (None or '': the built-in
    paper scenario; a bare name: a built-in scenario of that name)."""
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


def paper_scenario(uav_count: int | None = None) -> Scenario:
    """The built-in paper scenario (a new object each call): paper.yaml, the one source of default
    values (cpf_core.builtin reads the file)."""
    return load_scenario(None, uav_count=uav_count)

"""Conversions between the pure mission objects and cpf_msgs (needs the generated messages).

    msg = mission_to_msg(scenario_or_spec, revision=1)      # -> cpf_msgs/Mission
    spec = mission_from_msg(msg)                            # -> MissionSpec (pure)
    gmsg = graph_to_msg(comm_graph, revision=1)             # -> cpf_msgs/CommGraph
    graph = graph_from_msg(gmsg)                            # -> CommGraph (validated)

The agent builds its path with ``formation_paths(mission_from_msg(msg))``.
"""

from __future__ import annotations

import math

from cpf_msgs.msg import CommGraph as CommGraphMsg
from cpf_msgs.msg import FormationSlot, Mission, SpeedPhase
from geometry_msgs.msg import Point, Vector3

from ..comm import CommError, Link, Outage, make_settings
from ..graph import CommGraph, GraphError
from ..mission import MissionSpec, MissionSpecError
from ..phases import PHASE_KEYS, PhaseError, ground_from_dict, phases_from_dict

__all__ = ['mission_to_msg', 'mission_from_msg', 'graph_to_msg', 'graph_from_msg',
           'KIND_TO_MSG', 'MSG_TO_KIND']

KIND_TO_MSG = {'circle': Mission.PATH_CIRCLE, 'line': Mission.PATH_LINE,
               'lemniscate': Mission.PATH_LEMNISCATE, 'spline': Mission.PATH_SPLINE}
MSG_TO_KIND = {v: k for k, v in KIND_TO_MSG.items()}


def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _xyz(p) -> list:
    return [float(p.x), float(p.y), float(p.z)]


def mission_to_msg(src, revision: int = 0, stamp=None) -> Mission:
    """cpf_msgs/Mission from a Scenario or a MissionSpec."""
    spec = src if isinstance(src, MissionSpec) else MissionSpec.from_scenario(src, revision)
    m = Mission()
    m.header.frame_id = 'ned'
    if stamp is not None:
        m.header.stamp = stamp
    m.name = spec.name
    m.revision = int(revision)
    p = spec.path
    kind = p['kind']
    m.path_kind = KIND_TO_MSG[kind]
    m.path_direction = 1
    if kind == 'circle':
        m.path_origin = _point(p['center'])
        m.path_radius = float(p['radius'])
        m.path_heading = float(p['start_angle'])
        m.path_direction = int(p['direction'])
    elif kind == 'line':
        m.path_origin = _point(p['start'])
        m.path_heading = float(p['heading'])
        m.path_length = float(p.get('length', math.inf))
    elif kind == 'lemniscate':
        m.path_origin = _point(p['center'])
        m.path_radius = float(p['a'])
        m.path_heading = float(p['heading'])
    elif kind == 'spline':
        m.path_waypoints = [_point(w) for w in p['waypoints']]
    m.profile = [SpeedPhase(gamma_start=float(a), gamma_end=float(b), v_start=float(c), v_end=float(d))
                 for (a, b, c, d) in spec.profile]
    m.gamma_end = float(spec.gamma_end)
    m.formation = [FormationSlot(uav_id=int(spec.ids[k]), mu=float(spec.mu[k]), l=float(spec.l[k]),
                                 wire_length=float(spec.wire_lengths[k]), mass=float(spec.masses[k]),
                                 drag=Vector3(x=float(spec.drags[k][0]), y=float(spec.drags[k][1]),
                                              z=float(spec.drags[k][2])),
                                 gamma0=float(spec.gamma0[k]))
                   for k in range(spec.n)]
    m.tilt_enabled = bool(spec.tilt)
    m.load_mass = float(spec.load_mass)
    m.transition_time = float(spec.transition_time)
    m.lost = [int(i) for i in spec.lost]
    m.gravity = float(spec.gravity)
    m.ground = spec.ground is not None
    if m.ground:
        m.ground_height, m.ground_friction = float(spec.ground.height), float(spec.ground.friction)
        ph = spec.phases
        for k in PHASE_KEYS:
            setattr(m, 'phase_timeout' if k == 'timeout' else k, float(getattr(ph, k)))
        m.set_down = _point((ph.set_down[0], ph.set_down[1], spec.ground.z))
    g = spec.gains
    m.kp, m.kd, m.k_psi, m.k_eta, m.k1, m.k2 = (float(g['kp']), float(g['kd']), float(g['k_psi']),
                                                float(g['k_eta']), float(g['k1']), float(g['k2']))
    c = spec.comm
    m.comm_threshold, m.comm_heartbeat, m.comm_delay, m.comm_loss, m.comm_seed = (
        float(c.threshold), float(c.heartbeat), float(c.delay), float(c.loss), int(c.seed))
    m.comm_link_from = [int(a) for a, _, _ in c.links]
    m.comm_link_to = [int(b) for _, b, _ in c.links]
    m.comm_link_delay = [float(lk.delay) for _, _, lk in c.links]
    m.comm_link_loss = [float(lk.loss) for _, _, lk in c.links]
    m.comm_link_jitter = [float(lk.jitter) for _, _, lk in c.links]
    m.comm_link_burst = [float(lk.burst) for _, _, lk in c.links]
    m.comm_repeat, m.comm_repeat_interval = int(c.repeat), float(c.repeat_interval)
    m.comm_jitter, m.comm_burst = float(c.jitter), float(c.burst)
    m.comm_outage_uav = [int(o.uav or 0) for o in c.outages]
    m.comm_outage_from = [int(o.sender or 0) for o in c.outages]
    m.comm_outage_to = [int(o.receiver or 0) for o in c.outages]
    m.comm_outage_start = [float(o.start) for o in c.outages]
    m.comm_outage_end = [float(o.end) for o in c.outages]
    return m


def mission_from_msg(m: Mission) -> MissionSpec:
    """MissionSpec from a cpf_msgs/Mission; raises MissionSpecError if it cannot be flown."""
    kind = MSG_TO_KIND.get(int(m.path_kind))
    if kind is None:
        raise MissionSpecError(f'unknown path_kind {m.path_kind}')
    if kind == 'circle':
        path = {'kind': kind, 'center': _xyz(m.path_origin), 'radius': float(m.path_radius),
                'start_angle': float(m.path_heading), 'direction': int(m.path_direction)}
    elif kind == 'line':
        ln = float(m.path_length)
        path = {'kind': kind, 'start': _xyz(m.path_origin), 'heading': float(m.path_heading),
                'length': ln if ln > 0 else math.inf}
    elif kind == 'lemniscate':
        path = {'kind': kind, 'center': _xyz(m.path_origin), 'a': float(m.path_radius),
                'heading': float(m.path_heading)}
    else:
        path = {'kind': kind, 'waypoints': [_xyz(w) for w in m.path_waypoints]}
    slots = sorted(m.formation, key=lambda s: s.uav_id)
    n_links = len(m.comm_link_from)
    if not all(len(a) == n_links for a in (m.comm_link_to, m.comm_link_delay, m.comm_link_loss,
                                             m.comm_link_jitter, m.comm_link_burst)):
        raise MissionSpecError('the comm_link_* arrays differ in length')
    n_out = len(m.comm_outage_uav)
    if not all(len(a) == n_out for a in (m.comm_outage_from, m.comm_outage_to, m.comm_outage_start,
                                           m.comm_outage_end)):
        raise MissionSpecError('the comm_outage_* arrays differ in length')
    try:
        links = [(int(a), int(b), Link(delay=float(d), loss=float(p), jitter=float(j), burst=float(u)))
                 for a, b, d, p, j, u in zip(m.comm_link_from, m.comm_link_to, m.comm_link_delay,
                                             m.comm_link_loss, m.comm_link_jitter, m.comm_link_burst)]
        outages = [Outage(float(t1), float(t2), uav=int(u)) if int(u) > 0 else
                   Outage(float(t1), float(t2), sender=int(a), receiver=int(b))
                   for u, a, b, t1, t2 in zip(m.comm_outage_uav, m.comm_outage_from, m.comm_outage_to,
                                              m.comm_outage_start, m.comm_outage_end)]
        comm = make_settings(threshold=float(m.comm_threshold), heartbeat=float(m.comm_heartbeat),
                             repeat=int(m.comm_repeat), repeat_interval=float(m.comm_repeat_interval),
                             delay=float(m.comm_delay), jitter=float(m.comm_jitter), loss=float(m.comm_loss),
                             burst=float(m.comm_burst), seed=int(m.comm_seed), links=links, outages=outages)
    except CommError as e:
        raise MissionSpecError(f'bad communication settings: {e}') from None
    return MissionSpec.create(
        name=m.name, path=path,
        profile=tuple((p.gamma_start, p.gamma_end, p.v_start, p.v_end) for p in m.profile),
        gamma_end=float(m.gamma_end), ids=tuple(int(s.uav_id) for s in slots),
        mu=[s.mu for s in slots], l=[s.l for s in slots], wire_lengths=[s.wire_length for s in slots],
        masses=[s.mass for s in slots], drags=[[s.drag.x, s.drag.y, s.drag.z] for s in slots],
        gamma0=[s.gamma0 for s in slots], tilt=bool(m.tilt_enabled), gravity=float(m.gravity),
        gains={'kp': m.kp, 'kd': m.kd, 'k_psi': m.k_psi, 'k_eta': m.k_eta, 'k1': m.k1, 'k2': m.k2},
        comm=comm, load_mass=float(m.load_mass), transition_time=float(m.transition_time),
        lost=tuple(int(i) for i in m.lost), revision=int(m.revision), **_ground_from_msg(m))


def _ground_from_msg(m: Mission) -> dict:
    """The ground and phase settings of a Mission ({} for a mission in the air); raises
    MissionSpecError for values the scenario would refuse."""
    if not m.ground:
        return {}
    try:
        ground = ground_from_dict({'height': float(m.ground_height), 'friction': float(m.ground_friction)})
        d = {k: float(getattr(m, 'phase_timeout' if k == 'timeout' else k)) for k in PHASE_KEYS}
        d['set_down'] = [float(m.set_down.x), float(m.set_down.y)]
        phases = phases_from_dict(d, [s.wire_length for s in m.formation])
    except PhaseError as e:
        raise MissionSpecError(f'bad ground settings: {e}') from None
    return {'ground': ground, 'phases': phases}


def graph_to_msg(g: CommGraph, revision: int = 0, stamp=None) -> CommGraphMsg:
    msg = CommGraphMsg()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.revision = int(revision)
    msg.name = g.name
    msg.ids = [int(i) for i in g.ids]
    msg.edges_from = [int(a) for a, _ in g.edges]
    msg.edges_to = [int(b) for _, b in g.edges]
    msg.algebraic_connectivity = float(g.algebraic_connectivity)
    return msg


def graph_from_msg(msg: CommGraphMsg) -> CommGraph:
    """CommGraph from a cpf_msgs/CommGraph (raises GraphError if invalid)."""
    if len(msg.edges_from) != len(msg.edges_to):
        raise GraphError(f'edges_from and edges_to differ in length ({len(msg.edges_from)} vs '
                         f'{len(msg.edges_to)})')
    return CommGraph(list(msg.ids), list(zip(msg.edges_from, msg.edges_to)), name=msg.name)

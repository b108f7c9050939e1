"""Conversions between the pure mission objects and cpf_msgs (needs the generated messages).

    msg = mission_to_msg(scenario_or_spec, revision=1)      # -> cpf_msgs/Mission
    spec = mission_from_msg(msg)                            # -> MissionSpec (pure)
    gmsg = graph_to_msg(comm_graph, revision=1)             # -> cpf_msgs/CommGraph
    graph = graph_from_msg(gmsg)                            # -> CommGraph (validated)

The agent builds its path with ``formation_paths(mission_from_msg(msg))``; mission_from_msg is
``cpf_core.mission_msg.spec_from_mission`` (pure, duck-typed: it reads a rosbags message too).
"""

from __future__ import annotations

import math

from cpf_msgs.msg import CommGraph as CommGraphMsg
from cpf_msgs.msg import FormationSlot, Mission, SpeedPhase
from geometry_msgs.msg import Point, Vector3

from ..graph import CommGraph, GraphError
from ..mission import MissionSpec
from ..mission_msg import PATH_KINDS, PHASE_FIELDS, spec_from_mission

__all__ = ['mission_to_msg', 'mission_from_msg', 'graph_to_msg', 'graph_from_msg',
           'KIND_TO_MSG', 'MSG_TO_KIND']

MSG_TO_KIND = PATH_KINDS                                   # Mission.PATH_* -> kind
KIND_TO_MSG = {v: k for k, v in MSG_TO_KIND.items()}
# MissionSpec from a cpf_msgs/Mission (raises MissionSpecError if it cannot be flown): the pure,
# duck-typed reader of cpf_core.mission_msg, which also reads the messages rosbags decodes
mission_from_msg = spec_from_mission


def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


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
                                 gamma0=float(spec.gamma0[k]),
                                 attach=Point() if spec.attach is None else _point(spec.attach[k]))
                   for k in range(spec.n)]
    m.tilt_enabled = bool(spec.tilt)
    m.load_heading_fixed, m.load_heading = bool(spec.load_heading_fixed), float(spec.load_heading)
    m.load_rest_height = float(spec.load_rest_height)
    m.load_mass = float(spec.load_mass)
    m.transition_time = float(spec.transition_time)
    m.lost = [int(i) for i in spec.lost]
    m.gravity = float(spec.gravity)
    m.ground = spec.ground is not None
    if m.ground:
        m.ground_height, m.ground_friction = float(spec.ground.height), float(spec.ground.friction)
        ph = spec.phases
        for k, field in PHASE_FIELDS.items():
            setattr(m, field, float(getattr(ph, k)))
        m.set_down = _point((ph.set_down[0], ph.set_down[1], spec.ground.z))
    sn = spec.sensors
    if sn is not None:
        m.sensor_seed = int(sn.seed)
        from cpf_core.sensors import FIELDS
        for k in FIELDS:
            setattr(m, 'sensor_' + k, float(getattr(sn, k)))
    lc = spec.load_control
    if lc is not None:
        from cpf_core.load_control import LAWS
        m.law = LAWS.index(lc.law)
        m.load_kp, m.load_kd, m.load_ki = float(lc.kp), float(lc.kd), float(lc.ki)
        m.load_filter, m.load_max_bias, m.load_min_tension = float(lc.filter), float(lc.max_bias), float(lc.min_tension)
        m.load_delay, m.load_rise, m.load_dob = float(lc.delay), float(lc.rise), float(lc.dob)
        m.load_share = float(lc.share)
        m.load_pair_kp, m.load_pair_delay, m.load_pair_ki = float(lc.pair_kp), float(lc.pair_delay), float(lc.pair_ki)
        m.load_swing_limit = float(lc.swing_limit)
        m.load_tension_yield = math.nan if lc.tension_yield is None else float(lc.tension_yield)   # None: NaN
        m.load_shift_kp, m.load_shift_kd = float(lc.shift_kp), float(lc.shift_kd)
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

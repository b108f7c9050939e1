"""A Mission message read into the pure mission objects, duck-typed on its attributes (pure module).

    spec = spec_from_mission(msg)         # -> MissionSpec (raises MissionSpecError if it cannot be flown)
    path = path_from_mission(msg)         # -> the cpf_core.paths.make_path dict of its load path

``msg`` is anything with the attribute names of cpf_msgs/Mission: the rclpy message an agent
receives (cpf_core.ros.convert.mission_from_msg is this function), the message rosbags decodes
from a bag (cpf_tools.bagmetrics), or a plain object with the same names. Neither rclpy nor
cpf_msgs is imported here; the writing direction (MissionSpec -> message) needs the message
classes and stays in cpf_core.ros.convert.
"""

from __future__ import annotations

import math

from .comm import CommError, Link, Outage, make_settings
from .mission import MissionSpec, MissionSpecError
from .phases import PHASE_KEYS, PhaseError, ground_from_dict, phases_from_dict

__all__ = ['PATH_KINDS', 'PHASE_FIELDS', 'path_from_mission', 'spec_from_mission']

# Mission.PATH_* -> the kind of cpf_core.paths (tests/test_mission_msg.py ties it to Mission.msg)
PATH_KINDS = {0: 'circle', 1: 'line', 2: 'lemniscate', 3: 'spline'}
# each phase setting (cpf_core.phases.PHASE_KEYS) -> its field of the Mission message
PHASE_FIELDS = {k: 'phase_timeout' if k == 'timeout' else k for k in PHASE_KEYS}


def _xyz(p) -> list:
    return [float(p.x), float(p.y), float(p.z)]


def path_from_mission(m) -> dict:
    """The make_path dict of the load path a Mission gives (path_kind, path_origin, path_radius,
    path_heading, path_length, path_direction, path_waypoints); a line of length <= 0 is
    unbounded. Raises MissionSpecError for an unknown path_kind."""
    kind = PATH_KINDS.get(int(m.path_kind))
    if kind is None:
        raise MissionSpecError(f'unknown path_kind {m.path_kind}')
    if kind == 'circle':
        return {'kind': kind, 'center': _xyz(m.path_origin), 'radius': float(m.path_radius),
                'start_angle': float(m.path_heading), 'direction': int(m.path_direction)}
    if kind == 'line':
        ln = float(m.path_length)
        return {'kind': kind, 'start': _xyz(m.path_origin), 'heading': float(m.path_heading),
                'length': ln if ln > 0 else math.inf}
    if kind == 'lemniscate':
        return {'kind': kind, 'center': _xyz(m.path_origin), 'a': float(m.path_radius),
                'heading': float(m.path_heading)}
    return {'kind': kind, 'waypoints': [_xyz(w) for w in m.path_waypoints]}


def spec_from_mission(m) -> MissionSpec:
    """MissionSpec from a Mission message (rclpy's or rosbags'); raises MissionSpecError if it
    cannot be flown."""
    path = path_from_mission(m)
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
        load_control=_load_control_from_mission(m), sensors=_sensors_from_mission(m),
        lost=tuple(int(i) for i in m.lost), revision=int(m.revision), attach=_attach_from_slots(slots),
        load_heading_fixed=bool(getattr(m, 'load_heading_fixed', False)),
        load_heading=float(getattr(m, 'load_heading', 0.0)),
        load_rest_height=float(getattr(m, 'load_rest_height', 0.0)),
        **_ground_from_mission(m))


def _attach_from_slots(slots):
    """(N, 3) [m] the slots' attachment points on a rigid load, or None: all at the centre (a point
    mass, or a Mission older than the field)."""
    pts = [[float(a.x), float(a.y), float(a.z)] for a in (getattr(s, 'attach', None) for s in slots) if a is not None]
    if len(pts) != len(slots) or not any(any(c != 0.0 for c in p) for p in pts):
        return None
    return pts


def _sensors_from_mission(m):
    """The agents' sensing of a Mission (cpf_core.sensors.Sensors; an older Mission: perfect)."""
    from .sensors import FIELDS, sensors_from_dict
    return sensors_from_dict({'seed': int(getattr(m, 'sensor_seed', 1)),
                              **{k: float(getattr(m, 'sensor_' + k, 0.0)) for k in FIELDS}})


def _load_control_from_mission(m):
    """The law of a Mission (cpf_core.load_control.LoadControl); None, the paper's, for one without
    the law's fields (load_filter 0). LoadControlError (a ValueError) for a bad law or gain."""
    from .load_control import LAWS, LoadControlError, load_control_from_dict
    law = int(getattr(m, 'law', 0))
    if not 0 <= law < len(LAWS):
        raise LoadControlError(f'law: {law} is not one of 0..{len(LAWS) - 1} ({", ".join(LAWS)})')
    if not getattr(m, 'load_filter', 0.0):
        if law != 0:
            raise LoadControlError(f'law: {LAWS[law]} without its gains (load_filter 0)')
        return None
    return load_control_from_dict({'law': LAWS[law], 'kp': m.load_kp, 'kd': m.load_kd, 'ki': m.load_ki,
                                   'filter': m.load_filter, 'max_bias': m.load_max_bias,
                                   'min_tension': m.load_min_tension, 'delay': m.load_delay, 'rise': m.load_rise,
                                   'dob': m.load_dob, 'share': float(getattr(m, 'load_share', 0.0)),
                                   'pair_kp': float(getattr(m, 'load_pair_kp', 0.0)),
                                   'pair_delay': float(getattr(m, 'load_pair_delay', 0.0)),
                                   'pair_ki': float(getattr(m, 'load_pair_ki', 0.0)),
                                   'swing_limit': float(getattr(m, 'load_swing_limit', 0.0)),
                                   'tension_yield': _tension_yield(m),
                                   'shift_kp': float(getattr(m, 'load_shift_kp', 0.0)),
                                   'shift_kd': float(getattr(m, 'load_shift_kd', 0.0))})


def _tension_yield(m):
    """A Mission's load_tension_yield; None (the tension sharing's own) for an older Mission without
    it, or NaN, which mission_to_msg writes for None (an infinity is handed on, and refused)."""
    k = getattr(m, 'load_tension_yield', None)
    return None if k is None or math.isnan(float(k)) else float(k)


def _ground_from_mission(m) -> dict:
    """The ground and phase settings of a Mission ({} for a mission in the air); raises
    MissionSpecError for values the scenario would refuse."""
    if not m.ground:
        return {}
    try:
        ground = ground_from_dict({'height': float(m.ground_height), 'friction': float(m.ground_friction)})
        d = {k: float(getattr(m, field)) for k, field in PHASE_FIELDS.items()}
        d['set_down'] = [float(m.set_down.x), float(m.set_down.y)]
        phases = phases_from_dict(d, [s.wire_length for s in m.formation])
    except PhaseError as e:
        raise MissionSpecError(f'bad ground settings: {e}') from None
    return {'ground': ground, 'phases': phases}

"""Time series and metrics of a recorded run, from the bag alone.

The bag is read with ``rosbags.highlevel.AnyReader``; message types come from the definitions
embedded in the bag, so neither cpf_msgs nor rclpy is needed (numpy, rosbags and the pure
``cpf_core.profile``).

    bagmetrics BAG [--settle S] [--trim S] [--settle-after S] [--json FILE]
    (or: ros2 run cpf_tools bagmetrics BAG)

As a module::

    from cpf_tools import bagmetrics
    data = bagmetrics.load_bag('runs/paper/bag')
    m = bagmetrics.compute_metrics(data)           # scalars + m['series'] (numpy arrays)
    bagmetrics.to_jsonable(m)                      # without the series, NaN -> None
    m.get('fault')                                 # a run that lost a vehicle: fault_metrics(data)
    m.get('ground')                                # a mission from the ground and back: ground_metrics(data)
    bagmetrics.ground_acceptance_table(m)          # its targets (GROUND_TARGETS) and TRANSPORT's issue-6 bounds
    bagmetrics.phase_timeline(data)                # [(t_start, phase, reason)] from the agents' statuses
    bagmetrics.phase_check(data)                   # ... and whether every agent agrees (who does not)
    bagmetrics.slice_window(data, t0, t1)          # a window as a run of its own (time from t0, counters too)
    bagmetrics.losses(data)                        # [{'uav', 't', 'kind'}] hooks released

``load_bag`` returns a dict of numpy arrays; K state samples (one per physics step, repeated
steps dropped), N UAVs (ids ordered as in the state):

- ``t`` (K,) sim time [s] from /cpf/state header stamps; ``step`` (K,); ``dt``; ``ids`` (N,)
- ``uav_pos``, ``uav_vel``, ``cable_force``, ``commanded_force`` (K, N, 3) [ned];
  ``tension``, ``residual``, ``thrust`` (K, N); ``taut``, ``command_stale``, ``command_saturated`` (K, N) bool
- ``load_pos``, ``load_vel``, ``load_acc`` (K, 3); ``max_residual``, ``slack_transitions``,
  ``rejected_commands``, ``saturated_commands``, ``stale_commands`` (K,); ``recv_ns`` (K,) bag time
- losing a vehicle: ``fault`` (K, N) uint8 (UavState.FAULT_*: 0 none, 1 release, 2 agent_dies,
  3 failsafe), ``released`` (K, N) bool (its hook has released: the wire holds nothing),
  ``released_at`` (K, N) [s sim] (-1 while attached), ``attached`` (K, N) bool (= not released);
  ``rejected_faults`` (K,) [count]; ``finished`` (K,) bool (the sim's last state of the run).
  A bag recorded before these fields existed reads as: no fault, attached, -1, 0, False.
- ground contact (scenario ground:): ``uav_on_ground`` (K, N) bool, ``uav_normal_force`` (K, N) [N],
  ``uav_contact_events`` (K, N) [count]; ``load_on_ground``, ``load_sliding`` (K,) bool,
  ``load_normal_force`` (K,) [N], ``load_friction`` (K, 3) [N, ned], ``load_contact_events`` (K,);
  ``contact_events`` (K,) [count] every body's, the sim's total. An older bag: False / 0.
- ``gamma``: {id: {'step', 't', 'gamma', 'gamma_dot'}} from /uav<i>/gamma, by step
- ``status``: {id: {'step', 't', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps',
  'ignored_gammas', 'state' (AgentStatus.STATE_*, 3 = left the team), 'transition' (0..1, 1 when
  no move to a re-planned formation is in progress), ..., 'phase' (int, AgentStatus.PHASE_*),
  'phase_time' [s in the phase], 'phase_reason' (a list of str, one per status), 'lost' (a list:
  the ids lost, as in the agent's last status)}} from /uav<i>/status (an older bag: TRANSPORT, 0, '')
- ``mission``: None or {'name', 'revision', 'phases' [(g_a, g_b, v_a, v_b)], 'gamma_end', 'path',
  'formation', 'transition_time' [s] (0 in an older bag), 'lost', 'ground' (bool), 'ground_height'
  [m], 'ground_friction', the phase settings (MISSION_PHASE_KEYS, [s], [m], [m/s]), 'set_down'
  (x, y, z) [m, ned], ...} (the last /cpf/mission; an older bag: no ground, zeros);
  ``load_path(data['mission'])`` rebuilds its load path p_L(s) (cpf_core.paths)
- ``graphs``: [{'t', 't_recv', 'revision', 'name', 'ids', 'edges', 'algebraic_connectivity'}],
  one per distinct revision of /cpf/comm_graph (``t`` header stamp, ``t_recv`` the sim time at
  which the recorder received it)
- ``topics``: {topic: (msgtype, count)}
"""
import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from cpf_core.profile import SpeedProfile
from cpf_core.faults import FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_NONE, FAULT_RELEASE  # UavState.FAULT_*
from cpf_core.phases import (DONE as PHASE_DONE, HOLD as PHASE_HOLD, LAND as PHASE_LAND,  # AgentStatus.PHASE_*
                             LIFT as PHASE_LIFT, LOWER as PHASE_LOWER, PHASE_NAMES, PRETENSION as PHASE_PRETENSION,
                             RELEASE as PHASE_RELEASE, TAKEOFF as PHASE_TAKEOFF, TRANSPORT as PHASE_TRANSPORT)

# After a loss (issue 21): no attached wire above this times its designed N - 1 share during the
# re-planned move (fault_metrics' tension_peak_ratio); README, "Losing a vehicle in flight"
FAULT_TENSION_BOUND = 1.6

# Acceptance bounds of a run, judged from the bag alone (README.md, "The paper's scenario").
ACCEPTANCE = {
    'coordination_error_max': ('<', 0.01, 'coordination error max|γi−γj| after t_settle [m]'),
    'path_error_max': ('<', 0.05, 'path-following error max‖p_i−p_d,i‖ after t_settle [m]'),
    'load_speed_cruise_min': ('>', 2.95, 'load speed in cruise, min [m/s]'),
    'load_speed_cruise_max': ('<', 3.05, 'load speed in cruise, max [m/s]'),
    'tension_spread_cruise_max': ('<', 0.02, 'tension spread (max−min)/mean in cruise'),
    'tension_spread_accel_max': ('<', 0.05, 'tension spread in acceleration/deceleration, after t_settle'),
    'wire_residual_max': ('<', 1e-6, 'wire-constraint residual, whole run [m]'),
}

# the phase settings of the Mission message (data['mission'][key], units in Mission.msg)
MISSION_PHASE_KEYS = ('pad_radius', 'pickup_slack', 'takeoff_time', 'pretension_time', 'lift_time', 'lower_time',
                      'release_time', 'land_time', 'rest_speed', 'touch_depth', 'lift_check', 'phase_timeout')

_UAV_TOPIC = re.compile(r'^/uav([0-9]+)/(gamma|status|cmd)$')


class BagError(RuntimeError):
    """The bag is missing, unreadable or lacks what is needed."""


# ------------------------------------------------------------------ speed profile phases
def phase_index(phases, gamma):
    """Index of the phase containing each gamma; -1 before the first, len(phases) after the last
    (the stop phase), -2 in a gap between two phases."""
    g = np.asarray(gamma, dtype=float)
    idx = np.full(g.shape, -2, dtype=int)
    if not phases:
        return idx
    idx[g < phases[0][0]] = -1
    idx[g > phases[-1][1]] = len(phases)
    for k, (ga, gb, _, _) in enumerate(phases):
        idx[(g >= ga) & (g <= gb) & (idx == -2)] = k
    return idx


# ------------------------------------------------------------------ reading
def _stamp(h):
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


def _v3(v):
    return (v.x, v.y, v.z)


def load_bag(path, read_commands=False):
    """Read a rosbag2 (any storage rosbags supports) into numpy time series (see module doc)."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:  # pragma: no cover
        raise BagError(f'rosbags is not installed ({exc}); pip install rosbags') from None
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml)')
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as exc:  # noqa: BLE001 (rosbags raises several kinds)
        raise BagError(f'{path}: cannot open the bag: {exc}') from None
    try:
        return _read(reader, read_commands)
    finally:
        reader.close()


def _read(reader, read_commands):
    topics = {}
    for c in reader.connections:
        mt, n = topics.get(c.topic, (c.msgtype, 0))
        topics[c.topic] = (mt, n + c.msgcount)
    wanted = []
    for c in reader.connections:
        m = _UAV_TOPIC.match(c.topic)
        if c.topic in ('/cpf/state', '/cpf/mission', '/cpf/comm_graph') or (
                m and (m.group(2) != 'cmd' or read_commands)):
            wanted.append(c)
    if not any(c.topic == '/cpf/state' for c in wanted):
        raise BagError('the bag has no /cpf/state; recorded topics: ' + (', '.join(sorted(topics)) or 'none'))

    states = {}      # step -> row
    gam = {}         # id -> {step: (t, gamma, gamma_dot)}
    stat = {}        # id -> {step: (...)}
    cmds = {}        # id -> {step: (t, fx, fy, fz, yaw_rate)}
    missions = []
    graphs = {}      # revision -> dict
    graph_recv = {}  # revision -> receive ns
    for conn, t_ns, raw in reader.messages(connections=wanted):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # noqa: BLE001
            raise BagError(f'{conn.topic}: cannot decode a {conn.msgtype} message: {exc}') from None
        topic = conn.topic
        if topic == '/cpf/state':
            if msg.step in states:
                continue  # start-up republishes step 0
            u = msg.uavs
            states[msg.step] = (
                _stamp(msg.header), t_ns, msg.dt, msg.mode,
                [x.id for x in u],
                [(x.pose.position.x, x.pose.position.y, x.pose.position.z) for x in u],
                [_v3(x.velocity) for x in u],
                [_v3(x.cable_force) for x in u],
                [_v3(x.commanded_force) for x in u],
                [x.tension for x in u], [x.taut for x in u], [x.constraint_residual for x in u],
                [x.thrust for x in u], [x.command_stale for x in u], [x.command_saturated for x in u],
                (msg.load.position.x, msg.load.position.y, msg.load.position.z),
                _v3(msg.load.velocity), _v3(msg.load.acceleration),
                msg.max_constraint_residual, msg.slack_transitions, msg.rejected_commands,
                msg.saturated_commands, msg.stale_commands, msg.late_commands, msg.paced_steps,
                [x.command_latency for x in u], [x.command_age for x in u], msg.model_breaks,
                # losing a vehicle (absent from older bags)
                [getattr(x, 'fault', 0) for x in u], [getattr(x, 'released', False) for x in u],
                [getattr(x, 'released_at', -1.0) for x in u], getattr(msg, 'rejected_faults', 0),
                getattr(msg, 'finished', False),
                # ground contact (absent from older bags)
                [getattr(x, 'on_ground', False) for x in u], [getattr(x, 'normal_force', 0.0) for x in u],
                [getattr(x, 'contact_events', 0) for x in u], getattr(msg.load, 'on_ground', False),
                getattr(msg.load, 'sliding', False), getattr(msg.load, 'normal_force', 0.0),
                _v3(msg.load.friction_force) if hasattr(msg.load, 'friction_force') else (0.0, 0.0, 0.0),
                getattr(msg.load, 'contact_events', 0), getattr(msg, 'contact_events', 0))
            continue
        if topic == '/cpf/mission':
            missions.append(msg)
            continue
        if topic == '/cpf/comm_graph':
            if msg.revision not in graphs:
                graphs[msg.revision] = {
                    't': _stamp(msg.header), 'revision': int(msg.revision), 'name': msg.name,
                    'ids': [int(i) for i in msg.ids],
                    'edges': [(int(a), int(b)) for a, b in zip(msg.edges_from, msg.edges_to)],
                    'algebraic_connectivity': float(msg.algebraic_connectivity)}
                graph_recv[msg.revision] = t_ns
            continue
        uid, kind = int(_UAV_TOPIC.match(topic).group(1)), _UAV_TOPIC.match(topic).group(2)
        if kind == 'gamma':
            gam.setdefault(uid, {}).setdefault(int(msg.step), (_stamp(msg.header), msg.gamma, msg.gamma_dot))
        elif kind == 'status':
            stat.setdefault(uid, {})[int(msg.step)] = (
                _stamp(msg.header), msg.path_error, msg.yaw_error, msg.eta, msg.v_tilde,
                msg.stale_steps, msg.ignored_gammas, msg.state, msg.gamma,
                getattr(msg, 'gammas_sent', 0), getattr(msg, 'gammas_received', 0), getattr(msg, 'gammas_dropped', 0),
                msg.states_skipped, msg.compute_time, getattr(msg, 'transition', 1.0),
                getattr(msg, 'phase', PHASE_TRANSPORT), getattr(msg, 'phase_time', 0.0),
                [int(i) for i in getattr(msg, 'lost', ())], str(getattr(msg, 'phase_reason', '')))
        else:
            cmds.setdefault(uid, {}).setdefault(int(msg.step), (
                _stamp(msg.header), msg.force.x, msg.force.y, msg.force.z, msg.yaw_rate))

    if not states:
        raise BagError('/cpf/state holds no message')
    steps = np.array(sorted(states), dtype=np.int64)
    rows = [states[k] for k in steps]
    n = len(rows[0][4])
    rows = [r for r in rows if len(r[4]) == n]  # a changing UAV count is not supported: keep the first
    steps = np.array([k for k in steps if len(states[k][4]) == n], dtype=np.int64)

    def col(i, dtype=float):
        return np.array([r[i] for r in rows], dtype=dtype)

    data = {
        'step': steps, 't': col(0), 'recv_ns': col(1, np.int64), 'dt': float(rows[-1][2]),
        'mode': int(rows[-1][3]), 'ids': np.array(rows[0][4], dtype=int), 'n_uavs': n,
        'uav_pos': col(5).reshape(-1, n, 3), 'uav_vel': col(6).reshape(-1, n, 3),
        'cable_force': col(7).reshape(-1, n, 3), 'commanded_force': col(8).reshape(-1, n, 3),
        'tension': col(9).reshape(-1, n), 'taut': col(10, bool).reshape(-1, n),
        'residual': col(11).reshape(-1, n), 'thrust': col(12).reshape(-1, n),
        'command_stale': col(13, bool).reshape(-1, n), 'command_saturated': col(14, bool).reshape(-1, n),
        'load_pos': col(15).reshape(-1, 3), 'load_vel': col(16).reshape(-1, 3), 'load_acc': col(17).reshape(-1, 3),
        'max_residual': col(18), 'slack_transitions': col(19, np.int64), 'rejected_commands': col(20, np.int64),
        'saturated_commands': col(21, np.int64), 'stale_commands': col(22, np.int64),
        'late_commands': col(23, np.int64), 'paced_steps': col(24, np.int64),
        'command_latency': col(25, np.int64).reshape(-1, n), 'command_age': col(26, np.int64).reshape(-1, n),
        'model_breaks': col(27, np.int64),
        'fault': col(28, np.uint8).reshape(-1, n), 'released': col(29, bool).reshape(-1, n),
        'released_at': col(30).reshape(-1, n), 'rejected_faults': col(31, np.int64),
        'finished': col(32, bool),
        'uav_on_ground': col(33, bool).reshape(-1, n), 'uav_normal_force': col(34).reshape(-1, n),
        'uav_contact_events': col(35, np.int64).reshape(-1, n), 'load_on_ground': col(36, bool),
        'load_sliding': col(37, bool), 'load_normal_force': col(38), 'load_friction': col(39).reshape(-1, 3),
        'load_contact_events': col(40, np.int64), 'contact_events': col(41, np.int64),
        'topics': topics,
    }
    data['attached'] = ~data['released']

    def series(d, names):
        ks = sorted(d)
        out = {'step': np.array(ks, dtype=np.int64)}
        for j, name in enumerate(names):
            out[name] = np.array([d[k][j] for k in ks], dtype=float)
        return out

    data['gamma'] = {i: series(d, ['t', 'gamma', 'gamma_dot']) for i, d in sorted(gam.items())}
    data['status'] = {i: series(d, ['t', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps',
                                    'ignored_gammas', 'state', 'gamma', 'gammas_sent', 'gammas_received',
                                    'gammas_dropped', 'states_skipped', 'compute_time', 'transition',
                                    'phase', 'phase_time'])
                      for i, d in sorted(stat.items())}
    for i, d in stat.items():  # the ids lost, as the agent's last status gives them
        data['status'][i]['lost'] = list(d[max(d)][-2]) if d else []
        data['status'][i]['phase'] = data['status'][i]['phase'].astype(int)
        data['status'][i]['phase_reason'] = [d[k][-1] for k in sorted(d)]
    if read_commands:
        data['cmd'] = {i: series(d, ['t', 'fx', 'fy', 'fz', 'yaw_rate']) for i, d in sorted(cmds.items())}

    data['mission'] = _mission(missions[-1]) if missions else None
    # sim time at which each graph was received: interpolate the bag times of the states
    glist = []
    for rev in sorted(graphs):
        g = dict(graphs[rev])
        g['t_recv'] = float(np.interp(graph_recv[rev], data['recv_ns'], data['t'])) \
            if len(data['t']) > 1 and np.all(np.diff(data['recv_ns']) >= 0) else g['t']
        glist.append(g)
    data['graphs'] = glist
    return data


def _mission(m):
    return {
        'name': m.name, 'revision': int(m.revision), 'path_kind': int(m.path_kind),
        'path': {'origin': (m.path_origin.x, m.path_origin.y, m.path_origin.z), 'radius': m.path_radius,
                 'heading': m.path_heading, 'length': m.path_length, 'direction': int(m.path_direction),
                 'waypoints': [(p.x, p.y, p.z) for p in m.path_waypoints]},
        'phases': [(p.gamma_start, p.gamma_end, p.v_start, p.v_end) for p in m.profile],
        'gamma_end': m.gamma_end,
        'formation': [{'uav_id': int(f.uav_id), 'mu': f.mu, 'l': f.l, 'wire_length': f.wire_length,
                       'mass': f.mass, 'gamma0': f.gamma0, 'drag': _v3(f.drag)} for f in m.formation],
        'gains': {k: getattr(m, k) for k in ('kp', 'kd', 'k_psi', 'k_eta', 'k1', 'k2')},
        'gravity': m.gravity, 'tilt_enabled': bool(m.tilt_enabled),
        'load_mass': float(getattr(m, 'load_mass', 0.0)),
        'transition_time': float(getattr(m, 'transition_time', 0.0)),
        'lost': [int(i) for i in getattr(m, 'lost', ())],
        # from the ground and back (absent from older bags: no ground)
        'ground': bool(getattr(m, 'ground', False)),
        'ground_height': float(getattr(m, 'ground_height', 0.0)),
        'ground_friction': float(getattr(m, 'ground_friction', 0.0)),
        **{k: float(getattr(m, k, 0.0)) for k in MISSION_PHASE_KEYS},
        'set_down': _v3(m.set_down) if hasattr(m, 'set_down') else (0.0, 0.0, 0.0),
    }


_PATH_KINDS = {0: 'circle', 1: 'line', 2: 'lemniscate', 3: 'spline'}   # Mission.PATH_*


def load_path_spec(mission):
    """The cpf_core.paths.make_path dict of a mission dict's load path (the mapping of
    cpf_core.ros.convert.mission_from_msg); None for an unknown kind."""
    kind = _PATH_KINDS.get(int(mission['path_kind']))
    p = mission['path']
    o = [float(v) for v in p['origin']]
    if kind == 'circle':
        return {'kind': kind, 'center': o, 'radius': float(p['radius']), 'start_angle': float(p['heading']),
                'direction': int(p['direction'])}
    if kind == 'line':
        ln = float(p['length'])
        return {'kind': kind, 'start': o, 'heading': float(p['heading']), 'length': ln if ln > 0 else math.inf}
    if kind == 'lemniscate':
        return {'kind': kind, 'center': o, 'a': float(p['radius']), 'heading': float(p['heading'])}
    if kind == 'spline':
        return {'kind': kind, 'waypoints': [[float(v) for v in w] for w in p['waypoints']]}
    return None


def load_path(mission):
    """The mission's load path p_L(s) (a cpf_core.paths.Path), or None without a mission."""
    if not mission:
        return None
    spec = load_path_spec(mission)
    if spec is None:
        return None
    from cpf_core.paths import make_path
    return make_path(spec)


# ------------------------------------------------------------------ losing a vehicle
FAULT_KINDS = {FAULT_RELEASE: 'release', FAULT_AGENT_DIES: 'agent_dies', FAULT_FAILSAFE: 'failsafe'}
STATE_RUNNING, STATE_FINISHED, STATE_LEFT_TEAM = 1, 2, 3                    # AgentStatus.STATE_*


def has_faults(data):
    """True when a UAV of the bag had a fault or a released hook: the team changed during the run
    (otherwise every metric is computed exactly as for a bag without the fault fields)."""
    f, r = data.get('fault'), data.get('released')
    return bool((f is not None and np.any(f != FAULT_NONE)) or (r is not None and np.any(r)))


def has_losses(data):
    """True when a UAV's hook released during the run (a loss)."""
    r = data.get('released')
    return bool(r is not None and np.any(r))


def team_exits(data):
    """{id: (step, t)}: the first state at which UAV id was out of the team, for the UAVs that left
    it: its hook released (``released``) or its agent was made to stop answering
    (FAULT_AGENT_DIES: from then on it neither answers nor broadcasts; its hook releases later,
    by the failsafe). t [s] is that state's time. An agent's gamma and status count from no
    earlier state than this one on."""
    out = {}
    if not has_faults(data):
        return out
    gone = data['released'] | (data['fault'] == FAULT_AGENT_DIES)
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(gone[:, j])
        if k.size:
            out[int(i)] = (int(data['step'][k[0]]), float(data['t'][k[0]]))
    return out


def losses(data):
    """The UAVs lost (hooks released) in the order lost: [{'uav', 't' [s sim] (its released_at, to
    the nanosecond as a header stamp), 'kind' ('release': on request, 'failsafe': the vehicle's
    failsafe after its commands stopped; UavState.fault at the first state that shows it
    released)}]."""
    out = []
    if not has_losses(data):
        return out
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(data['released'][:, j])
        if not k.size:
            continue
        k0 = int(k[0])
        at = float(data['released_at'][k0, j])
        t = round(at, 9) if at >= 0 else float(data['t'][k0])
        out.append({'uav': int(i), 't': t, 'kind': FAULT_KINDS.get(int(data['fault'][k0, j]), 'unknown')})
    return sorted(out, key=lambda x: (x['t'], x['uav']))


def fault_onsets(data):
    """[{'uav', 't' [s sim], 'kind' ('release' | 'agent_dies' | 'failsafe')}]: the first
    state at which each UAV's UavState.fault was not FAULT_NONE, with that code, in time order."""
    out = []
    if not has_faults(data):
        return out
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(data['fault'][:, j] != FAULT_NONE)
        if k.size:
            k0 = int(k[0])
            out.append({'uav': int(i), 't': float(data['t'][k0]),
                        'kind': FAULT_KINDS.get(int(data['fault'][k0, j]), 'unknown')})
    return sorted(out, key=lambda x: (x['t'], x['uav']))


def in_team(data, uav_id, steps):
    """Boolean mask over steps (of its gammas or statuses): True where agent uav_id was still in
    the team (every step of a run without faults)."""
    steps = np.asarray(steps)
    ex = team_exits(data).get(int(uav_id))
    return np.ones(steps.shape, bool) if ex is None else steps < ex[0]


def _team_gamma_matrix(data, sources):
    """gamma_matrix for a run whose team changed: NaN where an agent is out of the team. A step
    counts when every agent in the team at that step has a gamma at it."""
    exits = team_exits(data)
    best = None
    for src in sources:
        ids = sorted(src)
        allsteps = np.unique(np.concatenate([np.asarray(src[i]['step'], dtype=np.int64) for i in ids]))
        G = np.full((len(allsteps), len(ids)), np.nan)
        have = np.zeros(G.shape, bool)
        member = np.ones(G.shape, bool)
        for j, i in enumerate(ids):
            st = np.asarray(src[i]['step'])
            if st.size:
                pos = np.minimum(np.searchsorted(st, allsteps), st.size - 1)
                hit = st[pos] == allsteps
                G[hit, j] = src[i]['gamma'][pos[hit]]
                have[:, j] = hit
            if int(i) in exits:
                member[:, j] = allsteps < exits[int(i)][0]
        G[~member] = np.nan
        ok = member.any(axis=1) & np.all(have | ~member, axis=1)
        longest = max(int(np.count_nonzero(have[:, j] & member[:, j])) for j in range(len(ids)))
        cand = (int(ok.sum()), src, ids, allsteps, G, ok, longest)
        if best is None or cand[0] > best[0]:
            best = cand
    n_ok, g, ids, allsteps, G, ok, longest = best
    if n_ok >= 0.5 * longest:
        steps = allsteps[ok]
        return steps, np.interp(steps, data['step'], data['t']), G[ok]
    # sparse and hardly overlapping: interpolate in time onto the samples of the survivor with the
    # most of them, each agent only before it left the team
    stay = [i for i in ids if int(i) not in exits] or ids
    ref = g[max(stay, key=lambda i: len(g[i]['step']))]
    t = ref['t']
    cols = []
    for i in ids:
        c = np.interp(t, g[i]['t'], g[i]['gamma']) if len(g[i]['t']) else np.full(len(t), np.nan)
        if int(i) in exits:
            c = np.where(t < exits[int(i)][1], c, np.nan)
        cols.append(c)
    return ref['step'], t, np.column_stack(cols)


# ------------------------------------------------------------------ derived series
def gamma_matrix(data):
    """(steps, t, G) with G (M, N) the agents' gammas at the steps every agent published.
    Falls back to interpolation in time onto the first agent's samples when the agents' steps
    hardly overlap (realtime mode). In a run whose team changed (has_faults), G is NaN where an
    agent is out of the team (team_exits) and a step counts when every agent still in the team
    published at it."""
    def common_steps(src):
        ids = sorted(src)
        c = src[ids[0]]['step']
        for i in ids[1:]:
            c = np.intersect1d(c, src[i]['step'])
        return c
    # the gammas as broadcast, or the agents' own gamma in their statuses (the same steps for
    # every agent): whichever has more steps in common. With event-triggered broadcasting the
    # gammas are sparse, and a broadcast gamma is not the agent's gamma in between.
    sources = [s for s in (data.get('gamma') or {}, data.get('status') or {}) if s]
    if not sources:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 0))
    if has_faults(data):
        return _team_gamma_matrix(data, sources)
    common, g = max(((common_steps(s), s) for s in sources), key=lambda cs: len(cs[0]))
    ids = sorted(g)
    longest = max(len(g[i]['step']) for i in ids)
    if len(common) >= 0.5 * longest:
        cols = [g[i]['gamma'][np.searchsorted(g[i]['step'], common)] for i in ids]
        ref = g[ids[0]]
        t = ref['t'][np.searchsorted(ref['step'], common)]
        return common, t, np.column_stack(cols)
    ref = g[ids[0]]
    t = ref['t']
    cols = [np.interp(t, g[i]['t'], g[i]['gamma']) for i in ids]
    return ref['step'], t, np.column_stack(cols)


def coordination_error(data):
    """(t, e): e = max_ij |gamma_i - gamma_j| = max_i gamma_i - min_i gamma_i, over the agents in
    the team at each step."""
    _, t, G = gamma_matrix(data)
    if G.size == 0:
        return t, np.zeros(0)
    if np.isnan(G).any():
        return t, np.nanmax(G, axis=1) - np.nanmin(G, axis=1)
    return t, G.max(axis=1) - G.min(axis=1)


def load_gamma(data):
    """The load's gamma at each state sample, approximated by the mean gamma of the agents in the
    team (by step)."""
    steps, _, G = gamma_matrix(data)
    if G.size == 0:
        return np.full(len(data['t']), np.nan)
    mean = np.nanmean(G, axis=1) if np.isnan(G).any() else G.mean(axis=1)
    return np.interp(data['step'], steps, mean)


def attached_tension(data):
    """(K, N) tensions [N] of the attached wires, NaN where a hook has released."""
    att = data.get('attached')
    if att is None or att.all():
        return data['tension']
    return np.where(att, data['tension'], np.nan)


def load_path_error(data):
    """(K,) ||p_load - p_L(gamma_load)|| [m]: the load's distance from the mission's load path at
    the load gamma (load_gamma: the mean gamma of the agents in the team); NaN without a mission."""
    path = load_path(data.get('mission'))
    k = len(data['t'])
    if path is None:
        return np.full(k, np.nan)
    lg = load_gamma(data)
    ref = np.full((k, 3), np.nan)
    for j, g in enumerate(lg):
        if np.isfinite(g):
            ref[j] = path.jet_list(float(g))[0]
    return np.linalg.norm(data['load_pos'] - ref, axis=1)


def tension_spread(data):
    """(max_i T_i - min_i T_i) / mean_i T_i per state sample over the attached wires (NaN where the
    mean is 0). A released wire's tension is 0: it does not count."""
    att = data.get('attached')
    if att is not None and not att.all():
        T = attached_tension(data)
        with np.errstate(invalid='ignore', divide='ignore'):
            mean = np.nanmean(T, axis=1)
            return np.where(mean > 0, (np.nanmax(T, axis=1) - np.nanmin(T, axis=1)) / mean, np.nan)
    T = data['tension']
    mean = T.mean(axis=1)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(mean > 0, (T.max(axis=1) - T.min(axis=1)) / mean, np.nan)


def _segments(mask):
    """(start, stop) index pairs of the runs of True in mask (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def phase_masks(data, trim=1.0):
    """Boolean masks over the state samples: 'cruise' (phase with v_start == v_end > 0, trimmed by
    ``trim`` seconds at both ends of each stretch) and 'accel' (phases with v_start != v_end),
    classified by the load gamma ~ mean agent gamma."""
    t = data['t']
    mission = data.get('mission')
    k = len(t)
    if not mission or not mission['phases']:
        return {'cruise': np.zeros(k, bool), 'accel': np.zeros(k, bool), 'phase': np.full(k, -2)}
    phases = mission['phases']
    idx = phase_index(phases, load_gamma(data))
    cruise_ids = [j for j, p in enumerate(phases) if p[2] == p[3] and p[2] > 0]
    accel_ids = [j for j, p in enumerate(phases) if p[2] != p[3]]
    raw_cruise = np.isin(idx, cruise_ids)
    cruise = np.zeros(k, bool)
    for a, b in _segments(raw_cruise):
        cruise[a:b] = (t[a:b] >= t[a] + trim) & (t[a:b] <= t[b - 1] - trim)
    return {'cruise': cruise, 'accel': np.isin(idx, accel_ids), 'phase': idx}


# ------------------------------------------------------------------ metrics
def _max(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else float('nan')


def _min(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else float('nan')


def _mean(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float('nan')


# the metrics that depend on wall-clock time (all others are equal for two lockstep runs)
WALL_CLOCK_KEYS = ('real_time_factor', 'wall_duration', 'agent_compute_time_max')

def compute_metrics(data, t_settle=5.0, trim=1.0, settle_after=10.0):
    """Scalar metrics of a run (keys below) plus 'series' (numpy arrays for the figures).

    coordination_error_max (after t_settle) / _all / _final; path_error_max (after t_settle, max
    over UAVs) / _all, path_error_max_per_uav; load_speed_cruise_min/max/mean, cruise_window;
    tension_spread_cruise_max, tension_spread_accel_max (after t_settle), tension_spread_accel_max_all,
    tension_mean_cruise; wire_residual_max; slack_transitions, slack_transitions_after_2s,
    taut_changes; stale_commands, rejected_commands, saturated_commands; late_commands,
    paced_steps, model_breaks, command_latency (per UAV), command_age_max, agent_states_skipped,
    agent_compute_time_max; agent_stale_steps, agent_ignored_gammas; graph_swaps,
    graphs; load_speed_profile_error_max (after t_settle); real_time_factor, wall_duration and
    agent_compute_time_max (WALL_CLOCK_KEYS: the only keys that depend on wall-clock time).

    A run that lost a vehicle (a hook released, has_losses) also has 'fault': fault_metrics(data,
    settle_after) (its keys there). In a run whose team changed, the metrics above count only
    what is still in the team: the coordination error, the path error and the command age only
    the agents before they left it (team_exits), the tensions, their spread and the taut
    changes/fraction only the attached wires. A run without faults gives exactly the metrics it
    gave before the fault fields existed.
    """
    t = data['t']
    m = {'t_settle': float(t_settle), 'trim': float(trim), 'n_uavs': int(data['n_uavs']),
         'ids': [int(i) for i in data['ids']], 'steps': int(len(t)),
         't_start': float(t[0]), 't_end': float(t[-1]), 'dt': data['dt'], 'mode': data['mode']}
    m['mission'] = data['mission']['name'] if data.get('mission') else None

    # coordination
    tc, ec = coordination_error(data)
    after = tc >= t_settle
    m['coordination_error_max'] = _max(ec[after])
    m['coordination_error_max_all'] = _max(ec)
    m['coordination_error_final'] = float(ec[-1]) if ec.size else float('nan')

    # path following
    per = {}
    per_all = {}
    for i, s in (data.get('status') or {}).items():
        team = in_team(data, i, s['step'])
        per[int(i)] = _max(s['path_error'][(s['t'] >= t_settle) & team])
        per_all[int(i)] = _max(s['path_error'][team])
    m['path_error_max_per_uav'] = per
    m['path_error_max'] = _max(list(per.values())) if per else float('nan')
    m['path_error_max_all'] = _max(list(per_all.values())) if per_all else float('nan')

    # load speed and tensions by phase
    speed = np.linalg.norm(data['load_vel'], axis=1)
    masks = phase_masks(data, trim)
    cruise, accel = masks['cruise'], masks['accel']
    m['load_speed_cruise_min'] = _min(speed[cruise])
    m['load_speed_cruise_max'] = _max(speed[cruise])
    m['load_speed_cruise_mean'] = _mean(speed[cruise])
    m['cruise_samples'] = int(cruise.sum())
    m['cruise_window'] = [float(t[cruise][0]), float(t[cruise][-1])] if cruise.any() else None
    spread = tension_spread(data)
    m['tension_spread_cruise_max'] = _max(spread[cruise])
    m['tension_spread_accel_max'] = _max(spread[accel & (t >= t_settle)])
    m['tension_spread_accel_max_all'] = _max(spread[accel])
    m['accel_samples'] = int((accel & (t >= t_settle)).sum())
    tension = attached_tension(data)
    if tension is data['tension']:
        m['tension_mean_cruise'] = _mean(tension[cruise].mean(axis=1)) if cruise.any() else float('nan')
    else:
        m['tension_mean_cruise'] = _mean(np.nanmean(tension[cruise], axis=1)) if cruise.any() else float('nan')
    m['tension_max'] = _max(tension)
    if cruise.any():
        t0c, t1c = float(t[cruise][0]), float(t[cruise][-1])
        m['gamma_messages_per_s_cruise'] = {
            int(i): (float(np.count_nonzero((g['t'] >= t0c) & (g['t'] <= t1c))) / (t1c - t0c)
                     if t1c > t0c else float('nan')) for i, g in (data.get('gamma') or {}).items()}
    else:
        m['gamma_messages_per_s_cruise'] = {}
    lg = load_gamma(data)
    if data.get('mission') and data['mission']['phases']:
        v_ref = SpeedProfile(data['mission']['phases']).eval_array(lg)[0]
        m['load_speed_profile_error_max'] = _max(np.abs(speed - v_ref)[t >= t_settle])
    else:
        v_ref = np.full(len(t), np.nan)
        m['load_speed_profile_error_max'] = float('nan')
    m['load_speed_max'] = _max(speed)
    m['gamma_final'] = _mean(lg[-1:])
    m['gamma_end'] = data['mission']['gamma_end'] if data.get('mission') else None

    # wires and counters
    m['wire_residual_max'] = max(_max(data['max_residual']), _max(data['residual']))
    m['slack_transitions'] = int(data['slack_transitions'][-1])
    att = data.get('attached')
    if att is None or att.all():
        m['taut_changes'] = int(np.abs(np.diff(data['taut'].astype(int), axis=0)).sum())
        m['taut_fraction'] = float(data['taut'].mean())
    else:  # attached wires only: a release is no taut -> slack change
        both = att[1:] & att[:-1]
        m['taut_changes'] = int((np.abs(np.diff(data['taut'].astype(int), axis=0)) * both).sum())
        m['taut_fraction'] = float(data['taut'][att].mean())
    before = data['slack_transitions'][t < 2.0]
    m['slack_transitions_after_2s'] = m['slack_transitions'] - (int(before[-1]) if len(before) else 0)
    for key in ('stale_commands', 'rejected_commands', 'saturated_commands', 'late_commands', 'paced_steps',
                'model_breaks'):
        m[key] = int(data[key][-1])
    m['command_latency'] = {int(i): int(x) for i, x in zip(data['ids'], data['command_latency'][-1])}
    if len(t) > 1 and has_faults(data):   # the UAVs in the team (a lost one's command ages for good)
        team = np.column_stack([in_team(data, i, data['step']) for i in data['ids']])
        m['command_age_max'] = int(np.where(team, data['command_age'], 0)[1:].max())
    else:
        m['command_age_max'] = int(data['command_age'][1:].max()) if len(t) > 1 else 0
    st = data.get('status') or {}
    m['agent_stale_steps'] = {int(i): int(s['stale_steps'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_ignored_gammas'] = {int(i): int(s['ignored_gammas'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_gammas_dropped'] = {int(i): int(s['gammas_dropped'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_states_skipped'] = {int(i): int(s['states_skipped'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_compute_time_max'] = {int(i): float(np.max(s['compute_time'])) for i, s in st.items()
                                   if len(s['step'])}
    m['agent_gammas_received'] = {int(i): int(s['gammas_received'][-1]) for i, s in st.items() if len(s['step'])}
    # gamma messages per second per agent, over the run and in cruise (from the bag's /uav<i>/gamma)
    span = float(t[-1] - t[0])
    gam = data.get('gamma') or {}
    m['gamma_messages_per_s'] = {int(i): (len(g['step']) / span if span > 0 else float('nan'))
                                 for i, g in gam.items()}

    # graphs
    graphs = data.get('graphs') or []
    # (data['graphs'] also has t_recv; it comes from wall-clock receive times, so it is left out
    # here: in lockstep two runs give identical metrics)
    m['graphs'] = [{'t': g['t'], 'revision': g['revision'], 'name': g['name'],
                    'edges': [list(e) for e in g['edges']]} for g in graphs]
    m['graph_swaps'] = max(0, len(graphs) - 1)

    # timing
    wall = (data['recv_ns'][-1] - data['recv_ns'][0]) * 1e-9
    m['wall_duration'] = float(wall)
    m['real_time_factor'] = float((t[-1] - t[0]) / wall) if wall > 0 else float('nan')

    m['series'] = {'t_coord': tc, 'coordination_error': ec, 't': t, 'load_speed': speed,
                   'load_speed_profile': v_ref, 'load_gamma': lg, 'tension_spread': spread,
                   'cruise': cruise, 'accel': accel, 'phase': masks['phase']}
    if has_losses(data):
        m['fault'] = fault_metrics(data, settle_after=settle_after, t_settle=t_settle, trim=trim,
                                   _base=(tc, ec, lg, spread, masks))
    if has_ground(data):
        m['ground'] = ground_metrics(data, t_settle=t_settle, trim=trim)
    return m


def fault_metrics(data, settle_after=10.0, t_settle=5.0, trim=1.0, _base=None):
    """Metrics of losing a vehicle, from the bag alone; None for a run without a loss (no hook
    released). Times [s sim]; t_first / t_last: the first / last loss; T: the mission's
    transition_time [s]; 'after': from t_last + settle_after on (the survivors have settled).

    losses [{'uav', 't' [s], 'kind' ('release' | 'failsafe')}] (the function losses); loss_steps
    [step] the first state showing each released; lost [ids] in the order lost; faults [{'uav',
    't' [s], 'kind'}] when each UAV's fault
    code first became non-zero (an agent_dies precedes its failsafe release; fault_onsets);
    survivors [count] UAVs attached at the end; survivor_ids;
    agents_lost {survivor id: [ids]} the lost ids as each survivor's last status gives them;
    settle_after [s]; transition_time T [s]; transition_windows [[t_loss, t_loss + T]] per loss;
    transition_observed [[t0, t1]] the stretches in which a survivor's status reported a move in
    progress (transition < 1); released_tension_max [N] the largest tension of a released wire
    after its release (0: it holds nothing); attached_wires_final [count];
    load_path_error_before [m] max ||p_load - p_L(gamma_load)|| over [t_settle, t_first);
    load_path_error_peak [m] its max from t_first on; load_path_error_after [m] its max after;
    load_path_error_final [m]; slack_transitions_after_loss [count] the sim's counter from the
    last state before t_first to the end; slack_transitions_after_2s [count] (as compute_metrics);
    tension_spread_cruise_before / _after [1] max (max-min)/mean over the attached wires in the
    cruise phase (phase_masks) before t_first / after; tension_spread_accel_after [1];
    tension_peak_transition [N] max attached tension over [t_first, t_last + T + 2 s];
    tension_share_before [N] mean attached tension in cruise (after t_settle) before t_first;
    tension_share_after [N] the designed share of the N - 1 (evenly spread: all equal): the mean
    attached tension in cruise after; tension_peak_ratio [1] tension_peak_transition /
    tension_share_after; coordination_error_before [m] max over [t_settle, t_first);
    coordination_error_peak [m] from t_first on; coordination_error_after [m] (agents in the team);
    path_error_after [m] max over the survivors' statuses after; load_speed_after_min / _max [m/s]
    in cruise after; gamma_final [m] the survivors' mean gamma at the end; gamma_end [m] the
    mission's; completed (bool) the run's last state is the sim's last (finished), every survivor's
    last status is RUNNING or FINISHED and no survivor's command is stale at the end;
    rejected_faults [count] fault requests the sim refused; 'series' {'t', 'load_path_error' [m],
    'attached' (K,) count of attached wires, 'in_team' (K, N) bool}.
    A window with no sample gives NaN.
    """
    if not has_losses(data):
        return None
    t = data['t']
    if _base is None:
        tc, ec = coordination_error(data)
        lg = load_gamma(data)
        spread = tension_spread(data)
        masks = phase_masks(data, trim)
    else:
        tc, ec, lg, spread, masks = _base
    mission = data.get('mission') or {}
    lo = losses(data)
    t_first, t_last = lo[0]['t'], lo[-1]['t']
    tt = float(mission.get('transition_time', 0.0) or 0.0)
    t_after = t_last + settle_after
    rel_step = {int(i): int(data['step'][np.argmax(data['released'][:, j])])
                for j, i in enumerate(data['ids']) if data['released'][:, j].any()}
    f = {'losses': lo, 'loss_steps': [rel_step[x['uav']] for x in lo], 'lost': [x['uav'] for x in lo],
         'faults': fault_onsets(data)}
    att = data['attached']
    ids = [int(i) for i in data['ids']]
    surv = [i for j, i in enumerate(ids) if att[-1, j]]
    f['survivors'] = len(surv)
    f['survivor_ids'] = surv
    st = data.get('status') or {}
    f['agents_lost'] = {i: list(st[i]['lost']) for i in surv if i in st}
    f['settle_after'] = float(settle_after)
    f['transition_time'] = tt
    f['transition_windows'] = [[x['t'], x['t'] + tt] for x in lo]
    obs = np.zeros(len(t), bool)
    for i in surv:
        s = st.get(i)
        if s is not None and len(s['step']):
            k = np.searchsorted(s['step'], data['step'], side='right') - 1   # its last status so far
            obs |= (k >= 0) & (s['transition'][np.maximum(k, 0)] < 1.0)
    f['transition_observed'] = [[float(t[a]), float(t[b - 1])] for a, b in _segments(obs)]
    rel = np.where(~att, data['tension'], np.nan)
    f['released_tension_max'] = _max(rel) if (~att).any() else float('nan')
    f['attached_wires_final'] = int(att[-1].sum())

    lpe = load_path_error(data)
    before = (t >= t_settle) & (t < t_first)
    f['load_path_error_before'] = _max(lpe[before])
    f['load_path_error_peak'] = _max(lpe[t >= t_first])
    f['load_path_error_after'] = _max(lpe[t >= t_after])
    f['load_path_error_final'] = float(lpe[-1])

    sl = data['slack_transitions']
    pre = sl[t < t_first]
    f['slack_transitions_after_loss'] = int(sl[-1]) - (int(pre[-1]) if len(pre) else 0)
    pre2 = sl[t < 2.0]
    f['slack_transitions_after_2s'] = int(sl[-1]) - (int(pre2[-1]) if len(pre2) else 0)

    cruise, accel = masks['cruise'], masks['accel']
    after = t >= t_after
    f['tension_spread_cruise_before'] = _max(spread[cruise & before])
    f['tension_spread_cruise_after'] = _max(spread[cruise & after])
    f['tension_spread_accel_after'] = _max(spread[accel & after])
    T = attached_tension(data)
    with np.errstate(invalid='ignore'):
        tmean = np.nanmean(T, axis=1) if T.size else np.zeros(0)
    f['tension_peak_transition'] = _max(T[(t >= t_first) & (t <= t_last + tt + 2.0)])
    f['tension_share_before'] = _mean(tmean[cruise & before])
    f['tension_share_after'] = _mean(tmean[cruise & after])
    share = f['tension_share_after']
    f['tension_peak_ratio'] = (f['tension_peak_transition'] / share
                               if share == share and share > 0 else float('nan'))

    f['coordination_error_before'] = _max(ec[(tc >= t_settle) & (tc < t_first)])
    f['coordination_error_peak'] = _max(ec[tc >= t_first])
    f['coordination_error_after'] = _max(ec[tc >= t_after])
    f['path_error_after'] = _max([_max(st[i]['path_error'][st[i]['t'] >= t_after]) for i in surv if i in st]) \
        if surv else float('nan')
    speed = np.linalg.norm(data['load_vel'], axis=1)
    f['load_speed_after_min'] = _min(speed[cruise & after])
    f['load_speed_after_max'] = _max(speed[cruise & after])

    f['gamma_final'] = _mean(lg[-1:])
    f['gamma_end'] = mission.get('gamma_end')
    finished = bool(data['finished'][-1]) if 'finished' in data else False
    states_ok = all(i in st and len(st[i]['state']) and int(st[i]['state'][-1]) in (STATE_RUNNING, STATE_FINISHED)
                    for i in surv)
    stale = any(bool(data['command_stale'][-1, j]) for j, i in enumerate(ids) if i in surv)
    f['completed'] = bool(finished and states_ok and not stale and len(surv) > 0)
    f['rejected_faults'] = int(data['rejected_faults'][-1]) if 'rejected_faults' in data else 0
    team = np.column_stack([in_team(data, i, data['step']) for i in ids])
    f['series'] = {'t': t, 'load_path_error': lpe, 'attached': att.sum(axis=1), 'in_team': team}
    return f


# ------------------------------------------------------------------ from the ground and back
# The targets of a mission from the ground and back (issue 22; README, "From the ground and back"),
# judged from the bag: (key of ground_metrics, op, bound, description). ground_acceptance_table
# adds the issue-6 bounds (ACCEPTANCE) of TRANSPORT, judged on its window alone ('transport.<key>').
GROUND_TARGETS = (
    ('snatch_ratio', '<=', 1.3, 'snatch: peak wire tension PRETENSION..LIFT / its designed share at hover'),
    ('liftoff_drag', '<', 0.05, 'horizontal drag of the load from PRETENSION start to lift-off [m]'),
    ('lift_swing_max_deg', '<', 5.0, 'swing of the load from the vertical of the UAVs\' centroid in LIFT [deg]'),
    ('touchdown_speed', '<', 0.3, 'vertical speed of the load at touchdown in LOWER or RELEASE [m/s]'),
    ('set_down_error', '<', 0.2, 'horizontal distance of the load from the set-down point after RELEASE [m]'),
    ('uav_landing_speed_max', '<', 0.5, 'vertical speed of the UAVs at touchdown in LAND, max [m/s]'),
    ('max_constraint_residual', '<', 1e-6, 'wire-constraint residual, whole run [m]'),
    ('agents_agree', '==', True, 'every agent reported the same phases with the same start times'),
    ('final_phase', '==', 'DONE', 'the mission ended landed (DONE), not in HOLD'),
)
_T_EPS = 1e-6        # [s] two phase start times are the same within this (a nanosecond stamp minus a float)


def has_ground(data):
    """True for a mission from the ground and back (Mission.ground); False for the paper's mission
    in the air, an older bag, a bag without a mission, and a window cut by slice_window."""
    mi = data.get('mission')
    return bool(mi and mi.get('ground')) and data.get('window') is None


def phase_name(phase):
    """'LIFT' for PHASE_LIFT; 'phase 0' for a code that is not a phase."""
    return PHASE_NAMES.get(int(phase), f'phase {int(phase)}')


def agent_timelines(data):
    """{uav id: [(t_start [s sim], phase, reason)]}: the phases each agent's statuses report, in step
    order, t_start = header.stamp - phase_time (rounded to the nanosecond, as a stamp is); a new
    entry where the phase or its start changes; reason: the phase's phase_reason ('' but in HOLD).
    Statuses with no phase (0: waiting for the mission) are skipped."""
    out = {}
    for i, s in sorted((data.get('status') or {}).items()):
        ph = s.get('phase')
        if ph is None:
            continue
        reasons = s.get('phase_reason') or [''] * len(ph)
        tl = []
        for k in range(len(ph)):
            p = int(ph[k])
            if p not in PHASE_NAMES:
                continue
            t0 = round(float(s['t'][k]) - float(s['phase_time'][k]), 9)
            if tl and tl[-1][1] == p and abs(tl[-1][0] - t0) <= _T_EPS:
                if not tl[-1][2] and reasons[k]:
                    tl[-1] = (tl[-1][0], p, str(reasons[k]))
                continue
            tl.append((t0, p, str(reasons[k])))
        out[int(i)] = tl
    return out


def _same_timeline(a, b):
    return len(a) == len(b) and all(x[1] == y[1] and abs(x[0] - y[0]) <= _T_EPS for x, y in zip(a, b))


def phase_check(data):
    """{'timeline': the team's [(t_start, phase, reason)], 'agree': bool, 'disagreeing': [uav ids],
    'detail': ''}: the team's timeline is the one most agents report (ties: the lowest id's); an
    agent disagrees if its sequence of phases or any start time differs (by more than 1 us), and
    ``detail`` says how, for the first one. An agent that left the team (a loss) is compared on
    the statuses it published: a prefix of the team's timeline agrees. Without a ground:
    [(t0, TRANSPORT, '')], agree True."""
    t0 = float(data['t'][0]) if len(data.get('t', ())) else 0.0
    if not has_ground(data):
        return {'timeline': [(t0, PHASE_TRANSPORT, '')], 'agree': True, 'disagreeing': [], 'detail': ''}
    tls = {i: tl for i, tl in agent_timelines(data).items() if tl}
    if not tls:
        return {'timeline': [], 'agree': False, 'disagreeing': [], 'detail': 'no agent status reports a phase'}
    ids = sorted(tls)
    votes = {i: sum(_same_timeline(tls[i], tls[j]) for j in ids) for i in ids}
    ref = max(ids, key=lambda i: (votes[i], -i))
    team = tls[ref]
    bad, detail = [], ''
    for i in ids:
        tl = tls[i]
        if _same_timeline(tl, team):
            continue
        if i in team_exits(data) and len(tl) <= len(team) and _same_timeline(tl[:-1], team[:len(tl) - 1]) \
                and tl[-1][1] == team[len(tl) - 1][1]:
            continue
        bad.append(i)
        if not detail:
            k = next((k for k, (x, y) in enumerate(zip(tl, team)) if x[1] != y[1] or abs(x[0] - y[0]) > _T_EPS),
                     min(len(tl), len(team)))
            mine = f'{phase_name(tl[k][1])} from {tl[k][0]:.3f} s' if k < len(tl) else 'nothing more'
            theirs = f'{phase_name(team[k][1])} from {team[k][0]:.3f} s' if k < len(team) else 'nothing more'
            detail = f'UAV {i} reports {mine} where UAV {ref} reports {theirs} (phase #{k + 1})'
    return {'timeline': [(float(a), int(p), r) for a, p, r in team], 'agree': not bad, 'disagreeing': bad,
            'detail': detail}


def phase_timeline(data):
    """The team's phases [(t_start [s sim], phase (PHASE_*), reason ('' but in HOLD))] from the
    agents' statuses (t_start = stamp - phase_time); phase_check says whether every agent agrees.
    A bag without a ground: [(t0, TRANSPORT, '')]."""
    return phase_check(data)['timeline']


def phase_series(data, timeline=None):
    """(K,) int: the team's phase at each state sample (0 before the first phase starts)."""
    tl = phase_timeline(data) if timeline is None else timeline
    t = data['t']
    out = np.zeros(len(t), dtype=int)
    for t0, p, _ in tl:
        out[t >= t0 - 1e-9] = p
    return out


def phase_windows(timeline, t_end):
    """{phase: (t_start, t_next)}: each phase's first stretch, from its start to the next phase's
    start (the end of the run, t_end, for the last: then inclusive)."""
    out = {}
    for k, (t0, p, _) in enumerate(timeline):
        if p not in out:
            out[p] = (t0, timeline[k + 1][0] if k + 1 < len(timeline) else float(t_end))
    return out


# the cumulative counters of a state and of a status: slice_window counts them from the window's start
_STATE_COUNTERS = ('slack_transitions', 'rejected_commands', 'saturated_commands', 'stale_commands', 'late_commands',
                   'paced_steps', 'model_breaks', 'rejected_faults', 'contact_events', 'uav_contact_events',
                   'load_contact_events')
_STATUS_COUNTERS = ('stale_steps', 'ignored_gammas', 'gammas_sent', 'gammas_received', 'gammas_dropped',
                    'states_skipped')
_NOT_PER_STATE = ('ids',)


def slice_window(data, t0, t1=None):
    """The data of the states with t0 <= t < t1 (t1 None or inf: to the end), as load_bag gives a
    bag, with the time rebased to 0 at t0, so that compute_metrics and acceptance_table judge the
    window as a run of its own (t_settle counted from t0, the cruise and acceleration phases
    classified by the agents' gammas as they are in the window):

    - every per-state series (first dimension K) is cut to the window; the steps are kept (the
      agents' statuses and gammas are matched to the states by step); ``t`` -= t0,
      ``released_at`` -= t0 where >= 0;
    - the cumulative counters (slack_transitions, the command counters, model_breaks, contact
      events, ...) count from the window's start: the value at the last state before it is
      subtracted, so an event at the window's first state counts;
    - every agent's gamma, status and command series is cut to the same times (statuses:
      phase_reason too; their counters stale_steps, ignored_gammas, gammas_*, states_skipped count
      from the window's start as well), ``t`` rebased;
    - graphs: the one in force at t0 (its t clipped to 0) and those that came after, before t1;
    - ``window`` = (t0, t1) [s sim, of the bag]: a slice has no ground metrics of its own.
    """
    t = np.asarray(data['t'], dtype=float)
    t1 = math.inf if t1 is None else float(t1)
    t0 = float(t0)
    k = len(t)
    keep = (t >= t0 - 1e-9) & (t < t1 - 1e-9) if math.isfinite(t1) else (t >= t0 - 1e-9)
    idx = np.flatnonzero(keep)
    before = int(idx[0]) - 1 if idx.size else -1
    out = {}
    for key, v in data.items():
        if isinstance(v, np.ndarray) and key not in _NOT_PER_STATE and v.ndim >= 1 and v.shape[0] == k:
            w = v[keep].copy()
            if key in _STATE_COUNTERS and before >= 0:
                w = w - v[before]
            out[key] = w
        else:
            out[key] = v
    out['t'] = t[keep] - t0
    if 'released_at' in out:
        ra = out['released_at']
        out['released_at'] = np.where(ra >= 0, ra - t0, ra)

    def agents(series):
        res = {}
        for i, s in series.items():
            st = np.asarray(s['t'], dtype=float)
            m = (st >= t0 - 1e-9) & ((st < t1 - 1e-9) if math.isfinite(t1) else True)
            first = int(np.argmax(m)) - 1 if m.any() else -1
            d = {}
            for name, v in s.items():
                if isinstance(v, np.ndarray) and v.shape[:1] == st.shape:
                    w = v[m].copy()
                    if name in _STATUS_COUNTERS and first >= 0:
                        w = w - v[first]
                    d[name] = w
                elif name == 'phase_reason':
                    d[name] = [r for r, x in zip(v, m) if x]
                else:
                    d[name] = v
            d['t'] = st[m] - t0
            res[i] = d
        return res

    for key in ('gamma', 'status', 'cmd'):
        if key in data and data[key] is not None:
            out[key] = agents(data[key])
    gl = sorted(data.get('graphs') or [], key=lambda g: g['revision'])
    old = [g for g in gl if g.get('t_recv', g['t']) < t0]
    new = [g for g in gl if t0 <= g.get('t_recv', g['t']) < t1]
    out['graphs'] = [dict(g, t=max(0.0, g['t'] - t0), t_recv=max(0.0, g.get('t_recv', g['t']) - t0))
                     for g in old[-1:] + new]
    out['window'] = (t0, t1)
    return out


def swing_angle(data):
    """(K,) [deg] the angle between the vertical (down, ned +z) and the vector from the centroid
    of the UAVs whose hooks hold (attached) to the load: the load's swing under the formation."""
    P = data['uav_pos']
    att = data.get('attached')
    if att is None or att.all():
        c = P.mean(axis=1)
    else:
        w = att.astype(float)[:, :, None]
        c = (P * w).sum(axis=1) / np.maximum(w.sum(axis=1), 1.0)
    d = data['load_pos'] - c
    h = np.hypot(d[:, 0], d[:, 1])
    return np.degrees(np.arctan2(h, d[:, 2]))


def hover_shares(data):
    """{uav id: [N]} each wire's designed share of the load at hover: m_l * tension_per_kg of its
    slot in the formation's first pose (cpf_core.formation, the formation paths rebuilt from the
    bag's mission, evaluated at the slot's gamma0: what PRETENSION ramps each agent's designed
    tension to, cpf_core.phases.pickup_poses). NaN for every wire when the mission gives no load
    mass or no formation."""
    mi = data.get('mission') or {}
    ids = [int(i) for i in data['ids']]
    nan = {i: float('nan') for i in ids}
    slots = sorted(mi.get('formation') or [], key=lambda f: f['uav_id'])
    mass = float(mi.get('load_mass', 0.0) or 0.0)
    path = load_path_spec(mi) if mi else None
    if not slots or mass <= 0 or path is None or not mi.get('phases'):
        return nan
    from cpf_core.formation import formation_paths
    spec = {'path': path, 'profile': tuple(tuple(p) for p in mi['phases']), 'gravity': float(mi['gravity']),
            'tilt': bool(mi['tilt_enabled']), 'mu': [f['mu'] for f in slots], 'l': [f['l'] for f in slots],
            'wire_lengths': [f['wire_length'] for f in slots]}
    try:
        fps = formation_paths(spec)
    except ValueError:
        return nan
    out = dict(nan)
    for f, fp in zip(slots, fps):
        tpk = fp.eval(float(f['gamma0'])).tension_per_kg
        if tpk is not None and int(f['uav_id']) in out:
            out[int(f['uav_id'])] = mass * float(tpk)
    return out


def _touchdown_speed(on, events, vz, phase, which):
    """(index of the first state in the phases ``which`` that is on the ground or whose step had a
    contact event of the body (``events``: its contact_events counter; a touchdown and a lift-off
    can both fall inside one 10 ms step, and the state after it shows the body off the ground at
    rest), |v_z| [m/s] in the state before it) or (None, nan)."""
    inside = np.isin(phase, which)
    hit = np.asarray(on, dtype=bool).copy()
    if events is not None and len(events) > 1:
        hit[1:] |= np.diff(np.asarray(events, dtype=np.int64)) > 0
    cand = np.flatnonzero(inside & hit & ~np.asarray(on, dtype=bool)[np.maximum(np.arange(len(hit)) - 1, 0)])
    if not cand.size:
        return None, float('nan')
    j = int(cand[0])
    return j, (abs(float(vz[j - 1])) if j > 0 else float('nan'))


def ground_metrics(data, t_settle=5.0, trim=1.0):
    """Metrics of a mission from the ground and back, from the bag alone; None for a mission
    without a ground (has_ground). Times [s sim] of the bag; a phase's window runs from its start
    to the next phase's start (exclusive; the last one to the end of the run); the phase of a state
    is the team's (phase_series). A metric with no sample (the phase never came) is NaN.

    phases [(t_start [s], phase (PHASE_*), reason)]: the team's timeline (phase_timeline);
    phase_names [names] the same in words; phase_durations {name: [s]} of each phase (the last
    one to the end of the run); agents_agree (bool) every agent reports the same phases with the
    same start times; disagreeing_agents [ids]; disagreement '' or how the first one differs;
    final_phase name of the last phase ('DONE': landed); hold_reason '' or why the team holds;
    hover_share {id: [N]} each wire's designed share of the load at hover (hover_shares);
    snatch_peak {id: [N]} its peak tension from PRETENSION's start to LIFT's end;
    snatch_ratio [1] max over wires of snatch_peak / hover_share (target <= 1.3);
    liftoff_time [s] the first state in LIFT with the load off the ground after which it stays
    off until LOWER; left_ground_time [s] the first state after the load's last state on the
    ground before LOWER, whatever its phase, and left_ground_phase its phase's name (not 'LIFT':
    the load left the ground earlier, e.g. in PRETENSION's tension ramp); liftoff_drag [m] the largest horizontal displacement of the load from where it
    was at PRETENSION's start, up to and with lift-off (target < 0.05);
    lift_swing_max_deg [deg] max in LIFT of the angle between the vertical (down) and the vector
    from the attached UAVs' centroid to the load (swing_angle; target < 5);
    touchdown_time [s] the load's first touchdown in LOWER or RELEASE (LOWER may end with the load
    just above the ground): the first state on the ground, or after a step with a contact event of
    the load (_touchdown_speed); touchdown_speed [m/s] the load's |v_z| in the state before it
    (target < 0.3); set_down [x, y, z] [m, ned] the mission's
    set-down point; set_down_error [m] the load's horizontal distance from it at the end of
    RELEASE (its last state), or at the end of the run when RELEASE did not end (target < 0.2);
    uav_touchdown_time {id: [s]} each UAV's first touchdown in LAND (as the load's);
    uav_landing_speed {id: [m/s]} its |v_z| in the state before (NaN: it did not touch down in
    LAND); uav_landing_speed_max [m/s] their max (NaN if one did not land; target < 0.5);
    transport_window [t0, t1] [s] TRANSPORT's start and the next phase's start (the end of the
    run if none); transport: compute_metrics(slice_window(data, t0, t1), t_settle, trim): the
    metrics of TRANSPORT alone, time counted from its start (judged by ACCEPTANCE, the issue-6
    bounds, as an airborne run); None without TRANSPORT;
    slack_transitions {phase name: [count]} taut <-> slack transitions in each phase;
    contact_events [count] touchdowns and lift-offs of every body, whole run;
    load_contact_events [count]; max_constraint_residual [m] max wire residual, whole run;
    model_breaks [count] steps at which the physics left its model;
    'series' {'t', 'phase' (K,) int, 'swing_deg' (K,)}.
    """
    if not has_ground(data):
        return None
    t = data['t']
    k = len(t)
    mi = data['mission']
    chk = phase_check(data)
    tl = chk['timeline']
    ph = phase_series(data, tl)
    t_end = float(t[-1]) if k else 0.0
    win = phase_windows(tl, t_end)
    g = {'phases': tl, 'phase_names': [phase_name(p) for _, p, _ in tl]}
    dur = {}
    for n, (t0, p, _) in enumerate(tl):
        t1 = tl[n + 1][0] if n + 1 < len(tl) else t_end
        dur[phase_name(p)] = dur.get(phase_name(p), 0.0) + (t1 - t0)
    g['phase_durations'] = dur
    g['agents_agree'] = bool(chk['agree'])
    g['disagreeing_agents'] = list(chk['disagreeing'])
    g['disagreement'] = chk['detail']
    g['final_phase'] = phase_name(tl[-1][1]) if tl else 'none'
    g['hold_reason'] = next((r for _, p, r in tl if p == PHASE_HOLD), '')
    ids = [int(i) for i in data['ids']]

    # the snatch
    share = hover_shares(data)
    g['hover_share'] = share
    snatch = (ph == PHASE_PRETENSION) | (ph == PHASE_LIFT)
    T = data['tension']
    g['snatch_peak'] = {i: _max(T[snatch, j]) for j, i in enumerate(ids)}
    ratios = [g['snatch_peak'][i] / share[i] for i in ids if share[i] == share[i] and share[i] > 0]
    g['snatch_ratio'] = _max(ratios) if len(ratios) == len(ids) else float('nan')

    # lift-off
    on = data.get('load_on_ground', np.zeros(k, bool))
    lp = data['load_pos']
    g['liftoff_time'] = float('nan')
    g['liftoff_drag'] = float('nan')
    g['left_ground_time'], g['left_ground_phase'] = float('nan'), ''
    lower = np.flatnonzero(ph == PHASE_LOWER)
    was_on = np.flatnonzero(on[:int(lower[0]) if lower.size else k])
    if was_on.size and was_on[-1] + 1 < (int(lower[0]) if lower.size else k):
        j = int(was_on[-1]) + 1
        g['left_ground_time'], g['left_ground_phase'] = float(t[j]), phase_name(ph[j])
    lift = np.flatnonzero(ph == PHASE_LIFT)
    if lift.size:
        stop = int(np.flatnonzero(ph == PHASE_LOWER)[0]) if (ph == PHASE_LOWER).any() else k
        seg_on = np.flatnonzero(on[lift[0]:stop])
        j = int(lift[0]) + (int(seg_on[-1]) + 1 if seg_on.size else 0)
        if j < k and ph[j] == PHASE_LIFT and not on[j]:
            g['liftoff_time'] = float(t[j])
            pre = np.flatnonzero(ph == PHASE_PRETENSION)
            a = int(pre[0]) if pre.size else int(lift[0])
            d = np.hypot(lp[a:j + 1, 0] - lp[a, 0], lp[a:j + 1, 1] - lp[a, 1])
            g['liftoff_drag'] = _max(d)
    swing = swing_angle(data)
    g['lift_swing_max_deg'] = _max(swing[ph == PHASE_LIFT])

    # set-down
    j, v = _touchdown_speed(on, data.get('load_contact_events'), data['load_vel'][:, 2], ph,
                            (PHASE_LOWER, PHASE_RELEASE))
    g['touchdown_time'] = float(t[j]) if j is not None else float('nan')
    g['touchdown_speed'] = v
    sd = tuple(float(x) for x in mi.get('set_down', (0.0, 0.0, 0.0)))
    g['set_down'] = list(sd)
    rel = np.flatnonzero(ph == PHASE_RELEASE)
    end = int(rel[-1]) if rel.size and (rel[-1] + 1 < k) else k - 1
    g['set_down_error'] = float(math.hypot(lp[end, 0] - sd[0], lp[end, 1] - sd[1])) if k else float('nan')

    # landing
    uon = data.get('uav_on_ground', np.zeros((k, len(ids)), bool))
    g['uav_touchdown_time'], g['uav_landing_speed'] = {}, {}
    for n, i in enumerate(ids):
        ev = data['uav_contact_events'][:, n] if 'uav_contact_events' in data else None
        j, v = _touchdown_speed(uon[:, n], ev, data['uav_vel'][:, n, 2], ph, (PHASE_LAND,))
        g['uav_touchdown_time'][i] = float(t[j]) if j is not None else float('nan')
        g['uav_landing_speed'][i] = v
    speeds = list(g['uav_landing_speed'].values())
    g['uav_landing_speed_max'] = float(max(speeds)) if speeds and all(x == x for x in speeds) else float('nan')

    # TRANSPORT, as a run of its own
    if PHASE_TRANSPORT in win:
        t0, t1 = win[PHASE_TRANSPORT]
        last = tl[-1][1] == PHASE_TRANSPORT
        g['transport_window'] = [float(t0), float(t1)]
        part = slice_window(data, t0, None if last else t1)
        g['transport'] = compute_metrics(part, t_settle=t_settle, trim=trim) if len(part['t']) else None
    else:
        g['transport_window'] = None
        g['transport'] = None

    # counters
    sl = data['slack_transitions']
    per = {}
    for n, (t0, p, _) in enumerate(tl):
        m = np.flatnonzero(ph == p)
        if not m.size:
            continue
        base = int(sl[m[0] - 1]) if m[0] > 0 else 0
        per[phase_name(p)] = int(sl[m[-1]]) - base
    g['slack_transitions'] = per
    g['contact_events'] = int(data['contact_events'][-1]) if 'contact_events' in data and k else 0
    g['load_contact_events'] = int(data['load_contact_events'][-1]) if 'load_contact_events' in data and k else 0
    g['max_constraint_residual'] = max(_max(data['max_residual']), _max(data['residual']))
    g['model_breaks'] = int(data['model_breaks'][-1]) if k else 0
    g['series'] = {'t': t, 'phase': ph, 'swing_deg': swing}
    return g


def ground_acceptance_table(metrics, transport=True):
    """[(key, value, op, bound, ok, description)] for every GROUND_TARGETS row (NaN/None fails) and,
    with transport, every issue-6 bound of TRANSPORT (key 'transport.<key>', acceptance_table of
    metrics['transport']). metrics: ground_metrics(data) or compute_metrics(data) (its 'ground');
    [] for a mission without a ground."""
    g = metrics if 'snatch_ratio' in metrics else metrics.get('ground')
    if not g:
        return []
    out = []
    for key, op, bound, desc in GROUND_TARGETS:
        v = g.get(key)
        if op == '==':
            ok = v == bound
        else:
            v = float('nan') if v is None else float(v)
            ok = bool(v < bound) if op == '<' else bool(v <= bound) if op == '<=' else \
                bool(v > bound) if op == '>' else bool(v >= bound)
        out.append((key, v, op, bound, bool(ok), desc))
    if transport:
        tm = g.get('transport')
        if tm:
            out += [(f'transport.{k}', v, op, b, ok, f'TRANSPORT: {d}') for k, v, op, b, ok, d in acceptance_table(tm)]
        else:
            out += [(f'transport.{k}', float('nan'), op, b, False, f'TRANSPORT: {d} (no TRANSPORT)')
                    for k, (op, b, d) in ACCEPTANCE.items()]
    return out


def acceptance_table(metrics):
    """[(key, value, op, bound, ok, description)] for every issue-6 bound (NaN/None fails)."""
    out = []
    for key, (op, bound, desc) in ACCEPTANCE.items():
        v = metrics.get(key, float('nan'))
        v = float('nan') if v is None else float(v)
        ok = bool(v < bound) if op == '<' else bool(v > bound)
        out.append((key, v, op, bound, ok, desc))
    return out


def check_acceptance(metrics):
    """The failed issue-6 bounds as [(key, value, op, bound, description)]; empty when all pass."""
    return [(k, v, op, b, d) for k, v, op, b, ok, d in acceptance_table(metrics) if not ok]


def to_jsonable(obj):
    """Metrics without the numpy series; NaN/inf become None; numpy scalars become Python."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items() if k != 'series'}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def main(argv=None):
    ap = argparse.ArgumentParser(prog='bagmetrics', description='Metrics of a recorded run, from the bag alone.')
    ap.add_argument('bag', help='rosbag2 directory')
    ap.add_argument('--settle', type=float, default=5.0, metavar='S', help='t_settle [s] (default 5)')
    ap.add_argument('--trim', type=float, default=1.0, metavar='S', help='cruise trim at both ends [s] (default 1)')
    ap.add_argument('--settle-after', type=float, default=10.0, metavar='S',
                    help='after a loss: the fault metrics "after" count from the last loss + S [s] (default 10)')
    ap.add_argument('--json', metavar='FILE', help='also write the metrics to FILE')
    a = ap.parse_args(argv)
    try:
        data = load_bag(a.bag)
    except BagError as exc:
        print(f'[bagmetrics] ERROR: {exc}', file=sys.stderr)
        return 2
    m = to_jsonable(compute_metrics(data, a.settle, a.trim, a.settle_after))
    text = json.dumps(m, indent=2, ensure_ascii=False)
    print(text)
    if a.json:
        Path(a.json).write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Time series and metrics of a recorded run, from the bag alone.

The bag is read with ``rosbags.highlevel.AnyReader``; message types come from the definitions
embedded in the bag, so neither cpf_msgs nor rclpy is needed (numpy, rosbags and the pure
``cpf_core.profile``).

    bagmetrics BAG [--settle S] [--trim S] [--json FILE]      (or: ros2 run cpf_tools bagmetrics BAG)

As a module::

    from cpf_tools import bagmetrics
    data = bagmetrics.load_bag('runs/paper/bag')
    m = bagmetrics.compute_metrics(data)           # scalars + m['series'] (numpy arrays)
    bagmetrics.to_jsonable(m)                      # without the series, NaN -> None

``load_bag`` returns a dict of numpy arrays; K state samples (one per physics step, repeated
steps dropped), N UAVs (ids ordered as in the state):

- ``t`` (K,) sim time [s] from /cpf/state header stamps; ``step`` (K,); ``dt``; ``ids`` (N,)
- ``uav_pos``, ``uav_vel``, ``cable_force``, ``commanded_force`` (K, N, 3) [ned];
  ``tension``, ``residual``, ``thrust`` (K, N); ``taut``, ``command_stale``, ``command_saturated`` (K, N) bool
- ``load_pos``, ``load_vel``, ``load_acc`` (K, 3); ``max_residual``, ``slack_transitions``,
  ``rejected_commands``, ``saturated_commands``, ``stale_commands`` (K,); ``recv_ns`` (K,) bag time
- ``gamma``: {id: {'step', 't', 'gamma', 'gamma_dot'}} from /uav<i>/gamma, by step
- ``status``: {id: {'step', 't', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps',
  'ignored_gammas', 'state'}} from /uav<i>/status
- ``mission``: None or {'name', 'revision', 'phases' [(g_a, g_b, v_a, v_b)], 'gamma_end', 'path',
  'formation', ...} (the last /cpf/mission)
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
                [x.command_latency for x in u], [x.command_age for x in u], msg.model_breaks)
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
                msg.states_skipped, msg.compute_time)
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
        'topics': topics,
    }

    def series(d, names):
        ks = sorted(d)
        out = {'step': np.array(ks, dtype=np.int64)}
        for j, name in enumerate(names):
            out[name] = np.array([d[k][j] for k in ks], dtype=float)
        return out

    data['gamma'] = {i: series(d, ['t', 'gamma', 'gamma_dot']) for i, d in sorted(gam.items())}
    data['status'] = {i: series(d, ['t', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps',
                                    'ignored_gammas', 'state', 'gamma', 'gammas_sent', 'gammas_received',
                                    'gammas_dropped', 'states_skipped', 'compute_time'])
                      for i, d in sorted(stat.items())}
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
                       'mass': f.mass, 'gamma0': f.gamma0} for f in m.formation],
        'gains': {k: getattr(m, k) for k in ('kp', 'kd', 'k_psi', 'k_eta', 'k1', 'k2')},
        'gravity': m.gravity, 'tilt_enabled': bool(m.tilt_enabled),
    }


# ------------------------------------------------------------------ derived series
def gamma_matrix(data):
    """(steps, t, G) with G (M, N) the agents' gammas at the steps every agent published.
    Falls back to interpolation in time onto the first agent's samples when the agents' steps
    hardly overlap (realtime mode)."""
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
    """(t, e): e = max_ij |gamma_i - gamma_j| = max_i gamma_i - min_i gamma_i."""
    _, t, G = gamma_matrix(data)
    if G.size == 0:
        return t, np.zeros(0)
    return t, G.max(axis=1) - G.min(axis=1)


def load_gamma(data):
    """The load's gamma at each state sample, approximated by the mean agent gamma (by step)."""
    steps, _, G = gamma_matrix(data)
    if G.size == 0:
        return np.full(len(data['t']), np.nan)
    return np.interp(data['step'], steps, G.mean(axis=1))


def tension_spread(data):
    """(max_i T_i - min_i T_i) / mean_i T_i per state sample (NaN where the mean is 0)."""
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

def compute_metrics(data, t_settle=5.0, trim=1.0):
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
        per[int(i)] = _max(s['path_error'][s['t'] >= t_settle])
        per_all[int(i)] = _max(s['path_error'])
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
    m['tension_mean_cruise'] = _mean(data['tension'][cruise].mean(axis=1)) if cruise.any() else float('nan')
    m['tension_max'] = _max(data['tension'])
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
    m['taut_changes'] = int(np.abs(np.diff(data['taut'].astype(int), axis=0)).sum())
    m['taut_fraction'] = float(data['taut'].mean())
    before = data['slack_transitions'][t < 2.0]
    m['slack_transitions_after_2s'] = m['slack_transitions'] - (int(before[-1]) if len(before) else 0)
    for key in ('stale_commands', 'rejected_commands', 'saturated_commands', 'late_commands', 'paced_steps',
                'model_breaks'):
        m[key] = int(data[key][-1])
    m['command_latency'] = {int(i): int(x) for i, x in zip(data['ids'], data['command_latency'][-1])}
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
    return m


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
    ap.add_argument('--json', metavar='FILE', help='also write the metrics to FILE')
    a = ap.parse_args(argv)
    try:
        data = load_bag(a.bag)
    except BagError as exc:
        print(f'[bagmetrics] ERROR: {exc}', file=sys.stderr)
        return 2
    m = to_jsonable(compute_metrics(data, a.settle, a.trim))
    text = json.dumps(m, indent=2, ensure_ascii=False)
    print(text)
    if a.json:
        Path(a.json).write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())

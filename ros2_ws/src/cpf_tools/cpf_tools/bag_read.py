"""Reading a recorded run: a rosbag2 into the data dict of cpf_tools.bagmetrics (its module doc
lists the keys).

The bag is read with ``rosbags.highlevel.AnyReader``; the message types come from the
definitions embedded in the bag, so neither cpf_msgs nor rclpy is needed. Every field is read
by name: a message of a bag recorded before a field existed reads that field's default
(_STATE_FIELDS, _status).
"""
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from cpf_core.mission import MissionSpecError
from cpf_core.mission_msg import PHASE_FIELDS, path_from_mission
from cpf_core.phases import TRANSPORT as PHASE_TRANSPORT  # AgentStatus.PHASE_*

# the phase settings of the Mission message (data['mission'][key], units in Mission.msg)
MISSION_PHASE_KEYS = tuple(PHASE_FIELDS.values())

_UAV_TOPIC = re.compile(r'^/uav([0-9]+)/(gamma|status|cmd)$')


class BagError(RuntimeError):
    """The bag is missing, unreadable or lacks what is needed."""


def _stamp(h):
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


def _v3(v):
    return (v.x, v.y, v.z)


def _q4(q):
    return (q.x, q.y, q.z, q.w)


_F, _I, _B = float, np.int64, bool
# The per-state series of the data dict, in its order: key -> (dtype, shape of one state's value
# ('n': one per UAV), read). A per-UAV series reads each UavState, the others the SystemState;
# the fields of losing a vehicle and of ground contact read their defaults in an older bag.
_STATE_FIELDS = {
    'uav_pos': (_F, ('n', 3), lambda x: _v3(x.pose.position)),
    'uav_vel': (_F, ('n', 3), lambda x: _v3(x.velocity)),
    'cable_force': (_F, ('n', 3), lambda x: _v3(x.cable_force)),
    'commanded_force': (_F, ('n', 3), lambda x: _v3(x.commanded_force)),
    'tension': (_F, ('n',), lambda x: x.tension),
    'taut': (_B, ('n',), lambda x: x.taut),
    'residual': (_F, ('n',), lambda x: x.constraint_residual),
    'thrust': (_F, ('n',), lambda x: x.thrust),
    'command_stale': (_B, ('n',), lambda x: x.command_stale),
    'command_saturated': (_B, ('n',), lambda x: x.command_saturated),
    'load_pos': (_F, (3,), lambda s: _v3(s.load.position)),
    'load_vel': (_F, (3,), lambda s: _v3(s.load.velocity)),
    'load_acc': (_F, (3,), lambda s: _v3(s.load.acceleration)),
    'max_residual': (_F, (), lambda s: s.max_constraint_residual),
    'slack_transitions': (_I, (), lambda s: s.slack_transitions),
    'rejected_commands': (_I, (), lambda s: s.rejected_commands),
    'saturated_commands': (_I, (), lambda s: s.saturated_commands),
    'stale_commands': (_I, (), lambda s: s.stale_commands),
    'late_commands': (_I, (), lambda s: s.late_commands),
    'paced_steps': (_I, (), lambda s: s.paced_steps),
    'command_latency': (_I, ('n',), lambda x: x.command_latency),
    'command_age': (_I, ('n',), lambda x: x.command_age),
    'model_breaks': (_I, (), lambda s: s.model_breaks),
    # losing a vehicle
    'fault': (np.uint8, ('n',), lambda x: getattr(x, 'fault', 0)),
    'released': (_B, ('n',), lambda x: getattr(x, 'released', False)),
    'released_at': (_F, ('n',), lambda x: getattr(x, 'released_at', -1.0)),
    'rejected_faults': (_I, (), lambda s: getattr(s, 'rejected_faults', 0)),
    'finished': (_B, (), lambda s: getattr(s, 'finished', False)),
    # ground contact
    'uav_on_ground': (_B, ('n',), lambda x: getattr(x, 'on_ground', False)),
    'uav_normal_force': (_F, ('n',), lambda x: getattr(x, 'normal_force', 0.0)),
    'uav_contact_events': (_I, ('n',), lambda x: getattr(x, 'contact_events', 0)),
    'load_on_ground': (_B, (), lambda s: getattr(s.load, 'on_ground', False)),
    'load_sliding': (_B, (), lambda s: getattr(s.load, 'sliding', False)),
    'load_normal_force': (_F, (), lambda s: getattr(s.load, 'normal_force', 0.0)),
    'load_friction': (_F, (3,), lambda s: _v3(s.load.friction_force) if hasattr(s.load, 'friction_force')
                      else (0.0, 0.0, 0.0)),
    'load_contact_events': (_I, (), lambda s: getattr(s.load, 'contact_events', 0)),
    'contact_events': (_I, (), lambda s: getattr(s, 'contact_events', 0)),
    # outside forces: the pushes (disturbance:) and the air (wind:)
    'uav_push': (_F, ('n', 3), lambda x: _v3(x.external_force)),
    'uav_wind': (_F, ('n', 3), lambda x: _v3(x.wind) if hasattr(x, 'wind') else (0.0, 0.0, 0.0)),
    'uav_drag': (_F, ('n', 3), lambda x: _v3(x.drag_force) if hasattr(x, 'drag_force') else (0.0, 0.0, 0.0)),
    'load_push': (_F, (3,), lambda s: _v3(s.load.external_force)),
    'load_wind': (_F, (3,), lambda s: _v3(s.load.wind) if hasattr(s.load, 'wind') else (0.0, 0.0, 0.0)),
    'load_drag': (_F, (3,), lambda s: _v3(s.load.drag_force) if hasattr(s.load, 'drag_force') else (0.0, 0.0, 0.0)),
    'load_quat': (_F, (4,), lambda s: _q4(s.load.orientation) if hasattr(s.load, 'orientation') else (0.0, 0.0, 0.0, 1.0)),
    'load_rate': (_F, (3,), lambda s: _v3(s.load.angular_velocity) if hasattr(s.load, 'angular_velocity') else (0.0, 0.0, 0.0)),
}
# the numeric series of an agent's statuses, in the data dict's order (then 'lost', 'phase_reason')
_STATUS_SERIES = ('t', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps', 'ignored_gammas', 'state',
                  'gamma', 'gammas_sent', 'gammas_received', 'gammas_dropped', 'states_skipped', 'compute_time',
                  'transition', 'phase', 'phase_time')
_GAMMA_SERIES = ('t', 'gamma', 'gamma_dot')
_CMD_SERIES = ('t', 'fx', 'fy', 'fz', 'yaw_rate')


def _state(msg, t_ns):
    """One /cpf/state message as {key: its value in this state}."""
    u = msg.uavs
    row = {'t': _stamp(msg.header), 'recv_ns': t_ns, 'dt': msg.dt, 'mode': msg.mode, 'ids': [x.id for x in u]}
    for key, (_, shape, read) in _STATE_FIELDS.items():
        row[key] = [read(x) for x in u] if shape[:1] == ('n',) else read(msg)
    return row


def _status(msg):
    """One /uav<i>/status message by name (an older bag: no counters of gammas, no move, TRANSPORT)."""
    return {'t': _stamp(msg.header), 'path_error': msg.path_error, 'yaw_error': msg.yaw_error, 'eta': msg.eta,
            'v_tilde': msg.v_tilde, 'stale_steps': msg.stale_steps, 'ignored_gammas': msg.ignored_gammas,
            'state': msg.state, 'gamma': msg.gamma, 'gammas_sent': getattr(msg, 'gammas_sent', 0),
            'gammas_received': getattr(msg, 'gammas_received', 0),
            'gammas_dropped': getattr(msg, 'gammas_dropped', 0), 'states_skipped': msg.states_skipped,
            'compute_time': msg.compute_time, 'transition': getattr(msg, 'transition', 1.0),
            'phase': getattr(msg, 'phase', PHASE_TRANSPORT), 'phase_time': getattr(msg, 'phase_time', 0.0),
            'lost': [int(i) for i in getattr(msg, 'lost', ())],
            'phase_reason': str(getattr(msg, 'phase_reason', ''))}


def load_bag(path, read_commands=False):
    """Read a rosbag2 (any storage rosbags supports) into numpy time series (see
    cpf_tools.bagmetrics)."""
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

    states = {}      # step -> _state
    gam = {}         # id -> {step: {'t', 'gamma', 'gamma_dot'}}
    stat = {}        # id -> {step: _status}
    cmds = {}        # id -> {step: {'t', 'fx', 'fy', 'fz', 'yaw_rate'}}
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
            if msg.step not in states:   # start-up republishes step 0
                states[msg.step] = _state(msg, t_ns)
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
        m = _UAV_TOPIC.match(topic)
        uid, kind = int(m.group(1)), m.group(2)
        if kind == 'gamma':
            gam.setdefault(uid, {}).setdefault(int(msg.step), {
                't': _stamp(msg.header), 'gamma': msg.gamma, 'gamma_dot': msg.gamma_dot})
        elif kind == 'status':
            stat.setdefault(uid, {})[int(msg.step)] = _status(msg)
        else:
            cmds.setdefault(uid, {}).setdefault(int(msg.step), {
                't': _stamp(msg.header), 'fx': msg.force.x, 'fy': msg.force.y, 'fz': msg.force.z,
                'yaw_rate': msg.yaw_rate})

    if not states:
        raise BagError('/cpf/state holds no message')
    n = len(states[min(states)]['ids'])
    # a changing UAV count is not supported: keep the states with the first one's
    steps = np.array([k for k in sorted(states) if len(states[k]['ids']) == n], dtype=np.int64)
    rows = [states[k] for k in steps]

    def col(key, dtype, shape=()):
        a = np.array([r[key] for r in rows], dtype=dtype)
        return a.reshape((-1,) + tuple(n if d == 'n' else d for d in shape)) if shape else a

    data = {'step': steps, 't': col('t', float), 'recv_ns': col('recv_ns', np.int64), 'dt': float(rows[-1]['dt']),
            'mode': int(rows[-1]['mode']), 'ids': np.array(rows[0]['ids'], dtype=int), 'n_uavs': n}
    for key, (dtype, shape, _) in _STATE_FIELDS.items():
        data[key] = col(key, dtype, shape)
    data['topics'] = topics
    data['attached'] = ~data['released']

    def series(d, names):
        ks = sorted(d)
        out = {'step': np.array(ks, dtype=np.int64)}
        for name in names:
            out[name] = np.array([d[k][name] for k in ks], dtype=float)
        return out

    data['gamma'] = {i: series(d, _GAMMA_SERIES) for i, d in sorted(gam.items())}
    data['status'] = {i: series(d, _STATUS_SERIES) for i, d in sorted(stat.items())}
    for i, d in stat.items():  # the ids lost, as the agent's last status gives them
        data['status'][i]['lost'] = list(d[max(d)]['lost']) if d else []
        data['status'][i]['phase'] = data['status'][i]['phase'].astype(int)
        data['status'][i]['phase_reason'] = [d[k]['phase_reason'] for k in sorted(d)]
    if read_commands:
        data['cmd'] = {i: series(d, _CMD_SERIES) for i, d in sorted(cmds.items())}

    data['mission'] = mission_dict(missions[-1]) if missions else None
    # sim time at which each graph was received: interpolate the bag times of the states
    glist = []
    for rev in sorted(graphs):
        g = dict(graphs[rev])
        g['t_recv'] = float(np.interp(graph_recv[rev], data['recv_ns'], data['t'])) \
            if len(data['t']) > 1 and np.all(np.diff(data['recv_ns']) >= 0) else g['t']
        glist.append(g)
    data['graphs'] = glist
    return data


def mission_dict(m):
    """The mission dict of a Mission message (an older bag: no ground, zeros)."""
    return {
        'name': m.name, 'revision': int(m.revision), 'path_kind': int(m.path_kind),
        'path': {'origin': _v3(m.path_origin), 'radius': m.path_radius, 'heading': m.path_heading,
                 'length': m.path_length, 'direction': int(m.path_direction),
                 'waypoints': [_v3(p) for p in m.path_waypoints]},
        'phases': [(p.gamma_start, p.gamma_end, p.v_start, p.v_end) for p in m.profile],
        'gamma_end': m.gamma_end,
        'formation': [{'uav_id': int(f.uav_id), 'mu': f.mu, 'l': f.l, 'wire_length': f.wire_length,
                       'mass': f.mass, 'gamma0': f.gamma0, 'drag': _v3(f.drag),
                       'attach': _v3(f.attach) if hasattr(f, 'attach') else (0.0, 0.0, 0.0)} for f in m.formation],
        'gains': {k: getattr(m, k) for k in ('kp', 'kd', 'k_psi', 'k_eta', 'k1', 'k2')},
        'gravity': m.gravity, 'tilt_enabled': bool(m.tilt_enabled),
        'load_heading_fixed': bool(getattr(m, 'load_heading_fixed', False)),     # a rigid load's (older bags: the path's)
        'load_heading': float(getattr(m, 'load_heading', 0.0)),
        'load_rest_height': float(getattr(m, 'load_rest_height', 0.0)),   # [m] a rigid load's (older bags: 0)
        'load_mass': float(getattr(m, 'load_mass', 0.0)),
        'transition_time': float(getattr(m, 'transition_time', 0.0)),
        'lost': [int(i) for i in getattr(m, 'lost', ())],
        'law': int(getattr(m, 'law', 0)),       # Mission.LAW_* (0, the paper's, in an older bag)
        # from the ground and back (absent from older bags: no ground)
        'ground': bool(getattr(m, 'ground', False)),
        'ground_height': float(getattr(m, 'ground_height', 0.0)),
        'ground_friction': float(getattr(m, 'ground_friction', 0.0)),
        **{k: float(getattr(m, k, 0.0)) for k in MISSION_PHASE_KEYS},
        'set_down': _v3(m.set_down) if hasattr(m, 'set_down') else (0.0, 0.0, 0.0),
    }


class _PathFields:
    """The load path's fields of a Mission message (path_kind, path_<name>) read back from a mission
    dict: data['mission']['path'][name] is the message's path_<name>, a point as (x, y, z)."""

    def __init__(self, mission):
        self.path_kind = mission['path_kind']
        self._path = mission['path']

    def __getattr__(self, name):
        if not name.startswith('path_'):
            raise AttributeError(name)
        v = self._path[name[len('path_'):]]
        if name == 'path_origin':
            return SimpleNamespace(x=v[0], y=v[1], z=v[2])
        if name == 'path_waypoints':
            return [SimpleNamespace(x=w[0], y=w[1], z=w[2]) for w in v]
        return v


def load_path_spec(mission):
    """The cpf_core.paths.make_path dict of a mission dict's load path, mapped by
    cpf_core.mission_msg.path_from_mission as an agent maps its Mission message; None for an
    unknown kind."""
    try:
        return path_from_mission(_PathFields(mission))
    except MissionSpecError:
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

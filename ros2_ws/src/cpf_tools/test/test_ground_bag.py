"""cpf_tools.bagmetrics.load_bag on a bag of a mission from the ground and back (issue 22), written
here with rosbags: the fields the ground feature added (contacts, normal and friction forces, the
phases of the agents' statuses, the mission's ground and phase settings), the defaults of an old
bag written with the message definitions of before them, and plot's main on both (the phases
figure and the ground sections for the ground bag only). The metrics on a synthetic run:
test_ground_metrics.py."""
import glob
import json
import os

import numpy as np

from cpf_tools import bagmetrics

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..', '..', '..'))


# ------------------------------------------------------------------ load_bag: the new fields
# the lines the ground feature added to the message definitions (a bag recorded before it has none)
_NEW = ('bool on_ground', 'bool sliding', 'float64 normal_force', 'geometry_msgs/Vector3 friction_force',
        'uint32 contact_events', 'float64 phase_time', 'string phase_reason', 'uint8 phase ', 'bool ground ',
        'float64 ground_height', 'float64 ground_friction', 'float64 pad_radius', 'float64 pickup_slack',
        'float64 takeoff_time', 'float64 pretension_time', 'float64 lift_time', 'float64 lower_time',
        'float64 release_time', 'float64 land_time', 'float64 rest_speed', 'float64 touch_depth',
        'float64 lift_check', 'float64 phase_timeout', 'geometry_msgs/Point set_down')


def _typestore(old):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from cpf_tools import record
    ts = get_typestore(Stores.ROS2_JAZZY)
    files = sorted(glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_msgs', 'msg', '*.msg')))
    assert files
    if not old:
        record.register_msg_files(ts, 'cpf_msgs', files)
        return ts
    types = {}
    for f in files:
        with open(f, encoding='utf-8') as fh:
            text = ''.join(ln for ln in fh if not ln.strip().startswith(_NEW) and not ln.startswith('uint8 PHASE_'))
        types.update(get_types_from_msg(text, f'cpf_msgs/msg/{os.path.splitext(os.path.basename(f))[0]}'))
    ts.register(types)
    return ts


def _build(ts, typename, **kw):
    from rosbags.typesys.store import Nodetype
    _np = {'float64': np.float64, 'uint32': np.uint32, 'uint8': np.uint8, 'int8': np.int8, 'bool': np.bool_,
           'uint64': np.uint64}

    def default(node):
        kind, spec = node
        if kind == Nodetype.BASE:
            return '' if spec[0] == 'string' else False if spec[0] == 'bool' else \
                0.0 if spec[0].startswith('float') else 0
        if kind == Nodetype.NAME:
            return _build(ts, spec)
        if kind == Nodetype.SEQUENCE:
            return np.zeros(0, _np[spec[0][1][0]]) if spec[0][0] == Nodetype.BASE and spec[0][1][0] in _np else []
        return [default(spec[0]) for _ in range(spec[1])]

    def value(node, v):
        kind, spec = node
        if kind in (Nodetype.SEQUENCE, Nodetype.ARRAY) and spec[0][0] == Nodetype.BASE and spec[0][1][0] in _np:
            return np.asarray(v, dtype=_np[spec[0][1][0]])
        return v
    _, fields = ts.fielddefs[typename]
    vals = {name: value(node, kw.pop(name)) if name in kw else default(node) for name, node in fields}
    assert not kw, (typename, sorted(kw))
    return ts.types[typename](**vals)


def write_bag(path, old=False, steps=30):
    """A short bag: 3 UAVs, UAV 2 on the ground, the load on the ground sliding with a friction force;
    every agent's status in LIFT (phase_time 0.5 + t) or, on UAV 3 from step 20, HOLD with a reason;
    a mission with the ground and phase settings. old: the message definitions of before them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = _typestore(old)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    c_state = w.add_connection('/cpf/state', 'cpf_msgs/msg/SystemState', typestore=ts)
    c_mission = w.add_connection('/cpf/mission', 'cpf_msgs/msg/Mission', typestore=ts)
    c_status = {i: w.add_connection(f'/uav{i}/status', 'cpf_msgs/msg/AgentStatus', typestore=ts) for i in (1, 2, 3)}

    def ser(msg):
        return ts.serialize_cdr(msg, msg.__msgtype__)

    def header(k):
        ns = k * 10_000_000
        return _build(ts, 'std_msgs/msg/Header', stamp=_build(ts, 'builtin_interfaces/msg/Time', sec=ns // 10**9,
                                                                nanosec=ns % 10**9), frame_id='ned')

    def v3(x, y, z, kind='Vector3'):
        return _build(ts, f'geometry_msgs/msg/{kind}', x=x, y=y, z=z)
    base = 1_700_000_000 * 10**9
    ph = [_build(ts, 'cpf_msgs/msg/SpeedPhase', gamma_start=0.0, gamma_end=20.0, v_start=0.0, v_end=3.0)]
    slots = [_build(ts, 'cpf_msgs/msg/FormationSlot', uav_id=i, mu=1.0, l=2.0 * i, wire_length=3.0, mass=4.0,
                    drag=v3(0.3, 0.3, 0.4), gamma0=0.0) for i in (1, 2, 3)]
    extra = {} if old else dict(ground=True, ground_height=1.5, ground_friction=0.5, pad_radius=2.0, pickup_slack=0.3,
                                takeoff_time=6.0, pretension_time=6.0, lift_time=14.0, lower_time=14.0,
                                release_time=4.0, land_time=8.0, rest_speed=0.05, touch_depth=0.05, lift_check=0.5,
                                phase_timeout=15.0, set_down=v3(10.0, 0.5, -1.5, 'Point'))
    w.write(c_mission, base - 10, ser(_build(ts, 'cpf_msgs/msg/Mission', header=header(0), name='pickup', revision=1,
                                             path_kind=0, path_origin=v3(0.0, 0.0, -10.0, 'Point'), path_radius=10.0,
                                             path_direction=1, profile=ph, gamma_end=20.0, formation=slots,
                                             load_mass=1.0, gravity=9.81, **extra)))
    for k in range(steps):
        fx = [{} if old else dict(on_ground=i == 2, normal_force=39.24 if i == 2 else 0.0, contact_events=k // 10)
              for i in (1, 2, 3)]
        uavs = [_build(ts, 'cpf_msgs/msg/UavState', id=i, tension=1.0, taut=True, **fx[i - 1],
                       pose=_build(ts, 'geometry_msgs/msg/Pose', position=v3(float(i), 0.0, -3.0, 'Point'),
                                   orientation=_build(ts, 'geometry_msgs/msg/Quaternion', w=1.0)))
                for i in (1, 2, 3)]
        lx = {} if old else dict(on_ground=True, sliding=k >= 5, normal_force=9.81 - 0.1 * k,
                                 friction_force=v3(-0.5 if k >= 5 else 0.0, 0.0, 0.0), contact_events=1)
        load = _build(ts, 'cpf_msgs/msg/LoadState', position=v3(0.01 * k, 0.0, -1.5, 'Point'), **lx)
        sx = {} if old else dict(contact_events=1 + 3 * (k // 10))
        w.write(c_state, base + k * 5_000_000, ser(_build(ts, 'cpf_msgs/msg/SystemState', header=header(k), step=k,
                                                          dt=0.01, uavs=uavs, load=load, **sx)))
        for i in (1, 2, 3):
            hx = {} if old else (dict(phase=9, phase_time=0.01 * (k - 20), phase_reason='LIFT stopped: heavy')
                                 if i == 3 and k >= 20 else dict(phase=3, phase_time=0.5 + 0.01 * k))
            w.write(c_status[i], base + k * 5_000_000 + 1, ser(_build(
                ts, 'cpf_msgs/msg/AgentStatus', header=header(k), uav_id=i, step=k, state=1, **hx)))
    w.close()


def test_load_bag_reads_the_ground_fields(tmp_path):
    p = tmp_path / 'bag'
    write_bag(p)
    d = bagmetrics.load_bag(p)
    k = len(d['t'])
    assert k == 30
    assert d['uav_on_ground'].dtype == bool and d['uav_on_ground'].shape == (k, 3)
    assert (d['uav_on_ground'] == [False, True, False]).all()
    assert np.allclose(d['uav_normal_force'][:, 1], 39.24) and not d['uav_normal_force'][:, [0, 2]].any()
    assert d['uav_contact_events'].shape == (k, 3) and d['uav_contact_events'][-1].tolist() == [2, 2, 2]
    assert d['load_on_ground'].shape == (k,) and d['load_on_ground'].all()
    assert d['load_sliding'].tolist() == [x >= 5 for x in range(k)]
    assert np.allclose(d['load_normal_force'], 9.81 - 0.1 * np.arange(k))
    assert d['load_friction'].shape == (k, 3) and np.allclose(d['load_friction'][5:, 0], -0.5)
    assert (d['load_contact_events'] == 1).all() and d['contact_events'][-1] == 7
    mi = d['mission']
    assert mi['ground'] is True and mi['ground_height'] == 1.5 and mi['ground_friction'] == 0.5
    assert mi['set_down'] == (10.0, 0.5, -1.5)
    assert {k2: mi[k2] for k2 in ('takeoff_time', 'lift_time', 'phase_timeout', 'rest_speed')} == \
        {'takeoff_time': 6.0, 'lift_time': 14.0, 'phase_timeout': 15.0, 'rest_speed': 0.05}
    assert all(set(bagmetrics.MISSION_PHASE_KEYS) <= set(mi) for _ in (0,))
    assert mi['formation'][0]['drag'] == (0.3, 0.3, 0.4)
    s = d['status'][3]
    assert s['phase'].dtype.kind == 'i' and s['phase'][:20].tolist() == [3] * 20 and (s['phase'][20:] == 9).all()
    assert s['phase_reason'][:20] == [''] * 20 and s['phase_reason'][25] == 'LIFT stopped: heavy'
    assert np.allclose(d['status'][1]['phase_time'], 0.5 + 0.01 * np.arange(k))
    # the timeline: LIFT from -0.5 s for every agent; UAV 3 holds at 0.2 s: it disagrees with the others
    chk = bagmetrics.phase_check(d)
    assert chk['timeline'] == [(-0.5, 3, '')] and chk['disagreeing'] == [3]
    assert bagmetrics.agent_timelines(d)[3] == [(-0.5, 3, ''), (0.2, 9, 'LIFT stopped: heavy')]
    assert bagmetrics.ground_metrics(d) is not None


def test_an_old_bag_reads_with_the_defaults(tmp_path):
    p = tmp_path / 'old'
    write_bag(p, old=True)
    d = bagmetrics.load_bag(p)
    k = len(d['t'])
    assert not d['uav_on_ground'].any() and d['uav_on_ground'].shape == (k, 3)
    assert not d['uav_normal_force'].any() and not d['uav_contact_events'].any()
    assert not d['load_on_ground'].any() and not d['load_sliding'].any() and not d['load_normal_force'].any()
    assert d['load_friction'].shape == (k, 3) and not d['load_friction'].any()
    assert not d['load_contact_events'].any() and not d['contact_events'].any()
    assert d['mission']['ground'] is False and d['mission']['set_down'] == (0.0, 0.0, 0.0)
    assert all(d['mission'][x] == 0.0 for x in bagmetrics.MISSION_PHASE_KEYS)
    for s in d['status'].values():
        assert (s['phase'] == bagmetrics.PHASE_TRANSPORT).all() and not s['phase_time'].any()
        assert s['phase_reason'] == [''] * k
    assert bagmetrics.ground_metrics(d) is None and 'ground' not in bagmetrics.compute_metrics(d)
    assert bagmetrics.phase_timeline(d) == [(0.0, bagmetrics.PHASE_TRANSPORT, '')]


# ------------------------------------------------------------------ plot on a ground bag and an old one
def test_plot_main_writes_the_phases_figure_for_a_ground_bag_only(tmp_path):
    from cpf_tools import plot
    p = tmp_path / 'bag'
    write_bag(p)
    assert plot.main([str(p), '--out', str(tmp_path / 'fig'), '--dpi', '30', '--snapshots', '2']) == 0
    assert (tmp_path / 'fig' / 'phases.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert '## From the ground and back' in (tmp_path / 'fig' / 'summary.md').read_text()
    assert 'ground' in json.loads((tmp_path / 'fig' / 'metrics.json').read_text())
    q = tmp_path / 'old'
    write_bag(q, old=True)
    assert plot.main([str(q), '--out', str(tmp_path / 'fig_old'), '--dpi', '30', '--snapshots', '2']) == 0
    assert not (tmp_path / 'fig_old' / 'phases.png').exists()
    assert 'From the ground' not in (tmp_path / 'fig_old' / 'summary.md').read_text()
    assert 'ground' not in json.loads((tmp_path / 'fig_old' / 'metrics.json').read_text())

"""cpf_tools.bagmetrics and cpf_tools.plot (its console script and scripts/plot.py) on a synthetic
bag written with rosbags: known gammas, tensions, speeds and errors give known metrics (no rclpy
needed, only rosbags, numpy and matplotlib)."""
import glob
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

from cpf_testutil import ROOT, tool
from cpf_tools import bagmetrics
from cpf_tools import record  # its typestore helpers need no rclpy

DT = 0.02             # [s] physics step of the synthetic run
DT_NS = 20_000_000
WALL_NS = 5_000_000   # the recorder sees a state every 5 ms: real-time factor 4
K = 2000              # steps: t = 0 .. 40 s
V_MEAN = 1.5          # mean gamma = 1.5 t exactly (offsets sum to zero)
OFFSETS = [-0.5, 0.0, 0.5]
TAU = 1.0             # coordination error = 1.0 exp(-t / TAU)
PHASES = [(0.0, 20.0, 0.5, 3.0), (20.0, 40.0, 3.0, 3.0), (40.0, 60.0, 3.0, 0.0)]
T0 = 3.79             # [N] base tension
PE_C = [0.001, 0.002, 0.003]   # path error = 0.5 exp(-t) + c_i
T_SWAP = 10.0

# classification by the mean gamma 1.5 t: cruise is t in [13.34, 26.66] on the 0.02 s grid,
# trimmed by 1 s: [14.34, 25.66]
CRUISE_FIRST, CRUISE_LAST = 13.34, 26.66
TRIM_A, TRIM_B = CRUISE_FIRST + 1.0, CRUISE_LAST - 1.0


def _default(ts, node):
    kind, spec = node
    if kind == Nodetype.BASE:
        name = spec[0]
        if name == 'string':
            return ''
        if name == 'bool':
            return False
        return 0.0 if name.startswith('float') else 0
    if kind == Nodetype.NAME:
        return build(ts, spec)
    if kind == Nodetype.SEQUENCE:
        return []
    sub, n = spec  # ARRAY
    return [_default(ts, sub) for _ in range(n)]


_NP = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'float32': np.float32, 'float64': np.float64,
       **{f'{s}int{b}': getattr(np, f'{s}int{b}') for s in ('', 'u') for b in (8, 16, 32, 64)}}


def _value(node, v):
    """rosbags wants numpy arrays for sequences/arrays of numbers."""
    kind, spec = node
    if kind in (Nodetype.SEQUENCE, Nodetype.ARRAY) and spec[0][0] == Nodetype.BASE and spec[0][1][0] in _NP:
        return np.asarray(v, dtype=_NP[spec[0][1][0]])
    return v


def build(ts, typename, **kw):
    """A rosbags message of typename with defaults for every field not given."""
    _, fields = ts.fielddefs[typename]
    vals = {name: _value(node, kw.pop(name) if name in kw else _default(ts, node)) for name, node in fields}
    assert not kw, f'unknown fields for {typename}: {sorted(kw)}'
    return ts.types[typename](**vals)


def _typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    files = sorted(glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_msgs', 'msg', '*.msg')))
    assert files
    record.register_msg_files(ts, 'cpf_msgs', files)
    return ts


def _t(k):
    return k * DT


def _speed(t, cruise_edge):
    if cruise_edge:
        return 5.0  # must be trimmed away
    return 3.0 + 0.02 * math.sin(2 * math.pi * t / 4.0)  # extremes at t = 1 + 4n (max), 3 + 4n (min)


def _tension_amp(t, gamma_mean):
    """a such that T = T0 (1, 1 + a, 1 - a): spread 2a."""
    in_cruise = 20.0 <= gamma_mean <= 40.0
    if in_cruise:
        return 0.1 if not (TRIM_A - 1e-9 <= t <= TRIM_B + 1e-9) else 0.005
    return 0.2 if t < 5.0 else 0.015


def write_synthetic_bag(path):
    ts = _typestore()
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    c_state = w.add_connection('/cpf/state', 'cpf_msgs/msg/SystemState', typestore=ts)
    c_mission = w.add_connection('/cpf/mission', 'cpf_msgs/msg/Mission', typestore=ts)
    c_graph = w.add_connection('/cpf/comm_graph', 'cpf_msgs/msg/CommGraph', typestore=ts)
    c_gamma = {i: w.add_connection(f'/uav{i}/gamma', 'cpf_msgs/msg/PathParameter', typestore=ts) for i in (1, 2, 3)}
    c_status = {i: w.add_connection(f'/uav{i}/status', 'cpf_msgs/msg/AgentStatus', typestore=ts) for i in (1, 2, 3)}
    c_cmd = w.add_connection('/uav1/cmd', 'cpf_msgs/msg/ForceCommand', typestore=ts)

    def ser(msg):
        return ts.serialize_cdr(msg, msg.__msgtype__)

    def header(k):
        ns = k * DT_NS
        return build(ts, 'std_msgs/msg/Header', stamp=build(ts, 'builtin_interfaces/msg/Time', sec=ns // 10**9,
                                                              nanosec=ns % 10**9), frame_id='ned')
    base = 1_700_000_000 * 10**9
    phases = [build(ts, 'cpf_msgs/msg/SpeedPhase', gamma_start=a, gamma_end=b, v_start=va, v_end=vb)
              for a, b, va, vb in PHASES]
    mission = build(ts, 'cpf_msgs/msg/Mission', header=header(0), name='synthetic', revision=1, path_kind=0,
                    path_origin=build(ts, 'geometry_msgs/msg/Point', x=0.0, y=0.0, z=-10.0), path_radius=10.0,
                    path_direction=1, profile=phases, gamma_end=60.0, gravity=9.81)
    w.write(c_mission, base - 10, ser(mission))

    def graph(k, rev, name, edges):
        return build(ts, 'cpf_msgs/msg/CommGraph', header=header(k), revision=rev, name=name, ids=[1, 2, 3],
                     edges_from=[a for a, _ in edges], edges_to=[b for _, b in edges], algebraic_connectivity=1.0)
    w.write(c_graph, base - 5, ser(graph(0, 1, 'complete', [(1, 2), (1, 3), (2, 3)])))

    for k in [0, 0, 0] + list(range(1, K + 1)):  # start-up republishes step 0
        t = _t(k)
        recv = base + k * WALL_NS
        gm = V_MEAN * t
        a = _tension_amp(t, gm)
        edge = 20.0 <= gm <= 40.0 and not (TRIM_A - 1e-9 <= t <= TRIM_B + 1e-9)
        sp = _speed(t, edge)
        ang = t / 10.0
        uavs = []
        for j, i in enumerate((1, 2, 3)):
            tension = T0 * (1.0, 1.0 + a, 1.0 - a)[j]
            taut = not (i == 2 and 100 <= k < 110)
            uavs.append(build(ts, 'cpf_msgs/msg/UavState', id=i, tension=tension, taut=taut, constraint_residual=1e-10,
                              pose=build(ts, 'geometry_msgs/msg/Pose',
                                         position=build(ts, 'geometry_msgs/msg/Point', x=10 * math.cos(ang) + j,
                                                        y=10 * math.sin(ang), z=-12.0),
                                         orientation=build(ts, 'geometry_msgs/msg/Quaternion', w=1.0))))
        load = build(ts, 'cpf_msgs/msg/LoadState',
                     position=build(ts, 'geometry_msgs/msg/Point', x=10 * math.cos(ang), y=10 * math.sin(ang), z=-10.0),
                     velocity=build(ts, 'geometry_msgs/msg/Vector3', x=-sp * math.sin(ang), y=sp * math.cos(ang), z=0.0))
        state = build(ts, 'cpf_msgs/msg/SystemState', header=header(k), step=k, dt=DT, uavs=uavs, load=load,
                      slack_transitions=2 if k >= 110 else (1 if k >= 100 else 0),
                      rejected_commands=1 if k >= 500 else 0, stale_commands=4 if k >= 700 else 0,
                      max_constraint_residual=3e-9 if k == 1000 else 1e-9)
        w.write(c_state, recv, ser(state))
        for j, i in enumerate((1, 2, 3)):
            g = gm + OFFSETS[j] * math.exp(-t / TAU)  # spread max - min = exp(-t / TAU)
            w.write(c_gamma[i], recv + 1, ser(build(ts, 'cpf_msgs/msg/PathParameter', header=header(k), uav_id=i,
                                                    step=k, gamma=g, gamma_dot=V_MEAN)))
            pe = 0.5 * math.exp(-t) + PE_C[j]
            w.write(c_status[i], recv + 2, ser(build(ts, 'cpf_msgs/msg/AgentStatus', header=header(k), uav_id=i,
                                                     step=k, state=1, path_error=pe, stale_steps=j,
                                                     ignored_gammas=2 * j)))
        w.write(c_cmd, recv + 3, ser(build(ts, 'cpf_msgs/msg/ForceCommand', header=header(k), uav_id=1, step=k)))
        if abs(t - T_SWAP) < 1e-9:
            w.write(c_graph, recv + 4, ser(graph(k, 2, 'line', [(1, 2), (2, 3)])))
    w.close()


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    p = tmp_path_factory.mktemp('synthetic') / 'bag'
    write_synthetic_bag(p)
    return p


@pytest.fixture(scope='module')
def data(bag):
    return bagmetrics.load_bag(bag)


@pytest.fixture(scope='module')
def metrics(data):
    return bagmetrics.compute_metrics(data)


# ------------------------------------------------------------------ profile
def _quintic(tau):
    """The blend of eq. (57), sum_{k>=3} b_k^5(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5."""
    return 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5


def test_reference_speed_is_the_missions_profile_at_the_load_gamma(metrics):
    """The load speed is judged against v_L(gamma) of the mission in the bag (PHASES: 0.5 -> 3 m/s
    over 0..20 m, cruise, 3 -> 0 m/s over 40..60 m), at the load's gamma = mean agent gamma."""
    s = metrics['series']
    g = s['load_gamma']
    assert g == pytest.approx(V_MEAN * s['t'], abs=1e-9)
    expect = np.where(g <= 20.0, 0.5 + 2.5 * _quintic(np.clip(g / 20.0, 0.0, 1.0)),
                      np.where(g <= 40.0, 3.0, 3.0 - 3.0 * _quintic(np.clip((g - 40.0) / 20.0, 0.0, 1.0))))
    assert s['load_speed_profile'] == pytest.approx(expect, abs=1e-12)
    after = s['t'] >= metrics['t_settle']
    assert metrics['load_speed_profile_error_max'] == pytest.approx(
        np.max(np.abs(s['load_speed'] - expect)[after]), abs=1e-12)


@pytest.mark.parametrize('gamma,expect', [(-1.0, -1), (0.0, 0), (19.9, 0), (25.0, 1), (59.0, 2), (61.0, 3)])
def test_phase_index(gamma, expect):
    assert bagmetrics.phase_index(PHASES, [gamma])[0] == expect


# ------------------------------------------------------------------ reading
def test_load_bag_shapes_and_dedup(bag, data):
    assert data['n_uavs'] == 3 and list(data['ids']) == [1, 2, 3]
    assert len(data['t']) == K + 1                      # the repeated step 0 is dropped
    assert list(data['step'][:3]) == [0, 1, 2]
    assert data['t'][-1] == pytest.approx(40.0)
    assert data['dt'] == pytest.approx(DT)
    assert data['uav_pos'].shape == (K + 1, 3, 3) and data['tension'].shape == (K + 1, 3)
    assert data['load_pos'][0] == pytest.approx([10.0, 0.0, -10.0])
    assert sorted(data['gamma']) == [1, 2, 3] and sorted(data['status']) == [1, 2, 3]
    assert data['gamma'][3]['gamma'][0] == pytest.approx(0.5)
    assert data['mission']['phases'] == [pytest.approx(p) for p in PHASES]
    assert data['topics']['/uav1/cmd'] == ('cpf_msgs/msg/ForceCommand', K + 3)  # as recorded, repeats too
    assert 'cmd' not in data
    assert bagmetrics.load_bag(bag, read_commands=True)['cmd'][1]['step'][-1] == K


def test_graph_changes(data, metrics):
    g = data['graphs']
    assert [x['name'] for x in g] == ['complete', 'line']
    assert g[1]['edges'] == [(1, 2), (2, 3)]
    assert g[1]['t'] == pytest.approx(T_SWAP)
    assert g[1]['t_recv'] == pytest.approx(T_SWAP, abs=DT)
    assert metrics['graph_swaps'] == 1
    assert metrics['graphs'][1] == {'t': pytest.approx(T_SWAP), 'revision': 2, 'name': 'line', 'edges': [[1, 2], [2, 3]]}


@pytest.mark.parametrize('make,match', [
    (lambda tmp: tmp / 'missing', 'no such bag'),
    (lambda tmp: (tmp / 'empty').mkdir() or tmp / 'empty', 'no metadata.yaml'),
])
def test_bad_bags(tmp_path, make, match):
    with pytest.raises(bagmetrics.BagError, match=match):
        bagmetrics.load_bag(make(tmp_path))


def test_bag_without_state(tmp_path):
    ts = _typestore()
    p = tmp_path / 'nostate'
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/uav1/gamma', 'cpf_msgs/msg/PathParameter', typestore=ts)
        w.write(c, 1, ts.serialize_cdr(build(ts, 'cpf_msgs/msg/PathParameter', step=1), 'cpf_msgs/msg/PathParameter'))
    with pytest.raises(bagmetrics.BagError, match=r'no /cpf/state.*/uav1/gamma'):
        bagmetrics.load_bag(p)


# ------------------------------------------------------------------ metrics against analytic values
def test_coordination_error(metrics):
    s = metrics['series']
    t, e = s['t_coord'], s['coordination_error']
    assert e == pytest.approx(np.exp(-t / TAU), rel=1e-9, abs=1e-12)
    assert metrics['coordination_error_max'] == pytest.approx(math.exp(-5.0 / TAU), rel=1e-9)  # first sample at t = 5
    assert metrics['coordination_error_max_all'] == pytest.approx(1.0)
    assert metrics['coordination_error_final'] == pytest.approx(math.exp(-40.0 / TAU), rel=1e-6)


def test_path_error(metrics):
    per = metrics['path_error_max_per_uav']
    for i, c in zip((1, 2, 3), PE_C):
        assert per[i] == pytest.approx(0.5 * math.exp(-5.0) + c, rel=1e-12)
    assert metrics['path_error_max'] == pytest.approx(0.5 * math.exp(-5.0) + PE_C[2], rel=1e-12)
    assert metrics['path_error_max_all'] == pytest.approx(0.5 + PE_C[2])


def test_cruise_speed_trimmed(metrics):
    assert metrics['cruise_window'] == pytest.approx([TRIM_A, TRIM_B], abs=1e-9)
    assert metrics['load_speed_cruise_max'] == pytest.approx(3.02, abs=1e-12)   # the 5 m/s edges are trimmed
    assert metrics['load_speed_cruise_min'] == pytest.approx(2.98, abs=1e-12)
    w = 2 * math.pi / 4.0
    mean = 3.0 + 0.02 * (math.cos(w * TRIM_A) - math.cos(w * TRIM_B)) / (w * (TRIM_B - TRIM_A))
    assert metrics['load_speed_cruise_mean'] == pytest.approx(mean, abs=2e-5)


def test_tension_spread_and_mean(metrics):
    assert metrics['tension_spread_cruise_max'] == pytest.approx(0.01, rel=1e-9)
    assert metrics['tension_spread_accel_max'] == pytest.approx(0.03, rel=1e-9)
    assert metrics['tension_spread_accel_max_all'] == pytest.approx(0.4, rel=1e-9)
    assert metrics['tension_mean_cruise'] == pytest.approx(T0, rel=1e-12)


def test_residual_slack_and_counters(metrics):
    assert metrics['wire_residual_max'] == pytest.approx(3e-9)
    assert metrics['slack_transitions'] == 2
    assert metrics['taut_changes'] == 2
    assert (metrics['stale_commands'], metrics['rejected_commands'], metrics['saturated_commands']) == (4, 1, 0)
    assert metrics['agent_stale_steps'] == {1: 0, 2: 1, 3: 2}
    assert metrics['agent_ignored_gammas'] == {1: 0, 2: 2, 3: 4}
    assert metrics['real_time_factor'] == pytest.approx(DT_NS / WALL_NS, rel=1e-9)


def test_acceptance_check(metrics):
    # synthetic: coordination exp(-5) = 6.7e-3 < 0.01, path error 6.4e-3, cruise speed 2.98..3.02,
    # spreads 1 % and 3 %, residual 3e-9: all pass
    assert bagmetrics.check_acceptance(metrics) == []
    assert all(ok for *_, ok, _ in bagmetrics.acceptance_table(metrics))
    bad = dict(metrics, tension_spread_cruise_max=0.021, path_error_max=float('nan'), load_speed_cruise_min=None)
    failed = bagmetrics.check_acceptance(bad)
    assert sorted(f[0] for f in failed) == ['load_speed_cruise_min', 'path_error_max', 'tension_spread_cruise_max']
    assert ('tension_spread_cruise_max', 0.021, '<', 0.02) in [f[:4] for f in failed]


def test_jsonable_and_cli(bag, metrics, tmp_path):
    j = bagmetrics.to_jsonable(metrics)
    assert 'series' not in j
    text = json.dumps(j, allow_nan=False)
    assert json.loads(text)['graph_swaps'] == 1
    out = tmp_path / 'm.json'
    r = subprocess.run([tool('bagmetrics'), str(bag), '--json', str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())['tension_spread_cruise_max'] == pytest.approx(0.01)
    r = subprocess.run([tool('bagmetrics'), str(tmp_path / 'nope')],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'no such bag' in r.stderr


def test_plot_writes_figures_and_summary(bag):
    """scripts/plot.py BAG, the command README gives: it enters the environment and runs cpf_tools.plot."""
    out = bag.parent / 'figures'  # the default: BAG/../figures
    r = subprocess.run([sys.executable, os.path.join(ROOT, 'scripts', 'plot.py'), str(bag),
                        '--dpi', '40', '--snapshots', '3'], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert '[plot] wrote' in r.stderr
    for name in ['coordination_error', 'path_error', 'tension', 'load_speed', 'gamma', 'formation_3d', 'formation_top']:
        png = out / f'{name}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
    m = json.loads((out / 'metrics.json').read_text())
    assert m['coordination_error_max'] == pytest.approx(math.exp(-5.0))
    summary = (out / 'summary.md').read_text()
    assert '| metric | value | bound | ok |' in summary and '**no**' not in summary
    assert 'line (rev 2' in summary


def test_plot_errors_and_help(tmp_path):
    r = subprocess.run([tool('plot'), str(tmp_path / 'run' / 'bag')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'no such bag' in r.stderr
    r = subprocess.run([tool('plot'), '--help'], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and 'BAG/../figures' in r.stdout

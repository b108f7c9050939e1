"""cpf_tools.bagmetrics and cpf_tools.plot (its console script and scripts/plot.py) on a synthetic
bag written with rosbags: known gammas, tensions, speeds and errors give known metrics (no rclpy
needed, only rosbags, numpy and matplotlib).

Losing a vehicle: the same synthetic run with UAV 3's hook released at T_REL (its wire holds
nothing, its agent stops), an old bag (written with the message definitions before the fault
fields), and the metrics of a run without faults against those bagmetrics gave before the fault
fields existed (ros2_ws/src/cpf_tools/test/bagmetrics_golden). A real fault run is in
ros2_ws/src/cpf_tools/test/test_fault_metrics.py (system)."""
import glob
import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Nodetype

from cpf_testutil import ROOT, tool
from cpf_tools import bagmetrics
from cpf_tools import record  # its typestore helpers need no rclpy
from cpf_tools import targets

pytestmark = pytest.mark.system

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
K_REL = 600           # the release variant: UAV 3's hook releases at step 600, t = 12 s
T_REL = K_REL * DT
GOLDEN = os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_tools', 'test', 'bagmetrics_golden', 'synthetic_nofault.json')
# the fields the fault feature added (a bag recorded before it has none of them)
NEW_FIELDS = re.compile(r'^\s*(uint8 fault|bool released|float64 released_at|uint32 rejected_faults|'
                        r'uint32\[\] lost|float64 transition|float64 transition_time)\s')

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


def _typestore(old=False):
    """The Jazzy typestore with cpf_msgs; old: without the fault fields (a bag from before them)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    files = sorted(glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_msgs', 'msg', '*.msg')))
    assert files
    if not old:
        record.register_msg_files(ts, 'cpf_msgs', files)
        return ts
    types = {}
    for f in files:
        with open(f, encoding='utf-8') as fh:
            text = ''.join(line for line in fh if not NEW_FIELDS.match(line))
        types.update(get_types_from_msg(text, f'cpf_msgs/msg/{os.path.splitext(os.path.basename(f))[0]}'))
    ts.register(types)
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


def write_synthetic_bag(path, release=False, old=False):
    """release: UAV 3's hook releases at K_REL (tension 0, not taut, fault release; its agent
    publishes one last status, STATE_LEFT_TEAM, with a path error of 99 m, then nothing; its command
    ages); the others' statuses report the loss. old: written with the message definitions of before
    the fault fields."""
    ts = _typestore(old)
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
    extra = {'transition_time': 4.0} if release else {}
    mission = build(ts, 'cpf_msgs/msg/Mission', header=header(0), name='synthetic', revision=1, path_kind=0,
                    path_origin=build(ts, 'geometry_msgs/msg/Point', x=0.0, y=0.0, z=-10.0), path_radius=10.0,
                    path_direction=1, profile=phases, gamma_end=60.0, gravity=9.81, **extra)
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
        gone = release and k >= K_REL
        for j, i in enumerate((1, 2, 3)):
            tension = T0 * (1.0, 1.0 + a, 1.0 - a)[j]
            taut = not (i == 2 and 100 <= k < 110)
            fx = {}
            if release and i == 3:
                fx = dict(fault=1 if gone else 0, released=gone, released_at=T_REL if gone else -1.0,
                          command_age=k - K_REL if gone else 0)
                if gone:
                    tension, taut = 0.0, False
            uavs.append(build(ts, 'cpf_msgs/msg/UavState', id=i, tension=tension, taut=taut, constraint_residual=1e-10,
                              **fx,
                              pose=build(ts, 'geometry_msgs/msg/Pose',
                                         position=build(ts, 'geometry_msgs/msg/Point', x=10 * math.cos(ang) + j,
                                                        y=10 * math.sin(ang), z=-12.0),
                                         orientation=build(ts, 'geometry_msgs/msg/Quaternion', w=1.0))))
        load = build(ts, 'cpf_msgs/msg/LoadState',
                     position=build(ts, 'geometry_msgs/msg/Point', x=10 * math.cos(ang), y=10 * math.sin(ang), z=-10.0),
                     velocity=build(ts, 'geometry_msgs/msg/Vector3', x=-sp * math.sin(ang), y=sp * math.cos(ang), z=0.0))
        fx = dict(finished=k == K, rejected_faults=1 if k >= 700 else 0) if release else {}
        state = build(ts, 'cpf_msgs/msg/SystemState', header=header(k), step=k, dt=DT, uavs=uavs, load=load, **fx,
                      slack_transitions=2 if k >= 110 else (1 if k >= 100 else 0),
                      rejected_commands=1 if k >= 500 else 0, stale_commands=4 if k >= 700 else 0,
                      max_constraint_residual=3e-9 if k == 1000 else 1e-9)
        w.write(c_state, recv, ser(state))
        for j, i in enumerate((1, 2, 3)):
            g = gm + OFFSETS[j] * math.exp(-t / TAU)  # spread max - min = exp(-t / TAU)
            pe = 0.5 * math.exp(-t) + PE_C[j]
            fx = {}
            if release:
                fx = dict(lost=[3] if gone else [], transition=min(1.0, (t - T_REL) / 4.0) if gone else 1.0,
                          gamma=g)
                if i == 3 and k > K_REL:
                    continue                         # it left the team: it publishes nothing more
                if i == 3 and gone:                  # its last status
                    fx = dict(lost=[], transition=1.0)
                    w.write(c_status[i], recv + 2, ser(build(ts, 'cpf_msgs/msg/AgentStatus', header=header(k),
                                                             uav_id=i, step=k, state=3, path_error=99.0, gamma=g,
                                                             stale_steps=j, ignored_gammas=2 * j, **fx)))
                    continue
            w.write(c_gamma[i], recv + 1, ser(build(ts, 'cpf_msgs/msg/PathParameter', header=header(k), uav_id=i,
                                                    step=k, gamma=g, gamma_dot=V_MEAN)))
            w.write(c_status[i], recv + 2, ser(build(ts, 'cpf_msgs/msg/AgentStatus', header=header(k), uav_id=i,
                                                     step=k, state=1, path_error=pe, stale_steps=j,
                                                     ignored_gammas=2 * j, **fx)))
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
    # synthetic: coordination exp(-5) = 6.7e-3, path error 6.4e-3, cruise speed 2.98..3.02, spreads
    # 1 % and 3 %, residual 3e-9: the paper's bounds all hold
    assert targets.check(metrics, targets.PAPER) == []
    assert bagmetrics.check_acceptance(metrics) == []
    assert all(ok for *_, ok, _ in bagmetrics.acceptance_table(metrics))
    assert [r[0] for r in bagmetrics.acceptance_table(metrics)] == [t.key for t in targets.PAPER]
    spread = targets.SPREAD_CRUISE.bound
    bad = dict(metrics, tension_spread_cruise_max=spread, path_error_max=float('nan'), load_speed_cruise_min=None)
    failed = bagmetrics.check_acceptance(bad)
    assert sorted(f[0] for f in failed) == ['load_speed_cruise_min', 'path_error_max', 'tension_spread_cruise_max']
    assert ('tension_spread_cruise_max', spread, '<', spread) in [f[:4] for f in failed]
    lines = targets.check(bad, targets.PAPER)
    assert [x.split(' ')[0] for x in lines] == ['path_error_max', 'load_speed_cruise_min', 'tension_spread_cruise_max']
    assert lines[0].startswith('path_error_max = nan (target: < ') and lines[1].startswith('load_speed_cruise_min = nan')
    # the legacy view of the same table
    assert bagmetrics.ACCEPTANCE == {t.key: (t.op, t.bound, t.description) for t in targets.PAPER}


# every name other code takes from cpf_tools.bagmetrics (grep ros2_ws/src tests analysis bench scripts)
NAMES_IN_USE = (
    'ACCEPTANCE', 'BagError', 'FAULT_RELEASE', 'FAULT_TENSION_BOUND', 'GROUND_TARGETS', 'MISSION_PHASE_KEYS',
    'PHASE_LIFT', 'PHASE_LOWER', 'PHASE_PRETENSION', 'PHASE_TRANSPORT', 'STATE_LEFT_TEAM', 'WALL_CLOCK_KEYS',
    '_segments', 'acceptance_table', 'agent_timelines', 'attached_tension', 'check_acceptance', 'compute_metrics',
    'fault_metrics', 'gamma_matrix', 'ground_acceptance_table', 'ground_metrics', 'has_faults', 'has_ground',
    'hover_shares', 'load_bag', 'load_path', 'load_path_error', 'load_path_spec', 'losses', 'main',
    'phase_check', 'phase_index', 'phase_name', 'phase_series', 'phase_timeline', 'slice_window', 'swing_angle',
    'team_exits', 'to_jsonable')


def test_the_facade_keeps_every_name_in_use():
    assert [n for n in NAMES_IN_USE if not hasattr(bagmetrics, n)] == []
    assert [n for n in bagmetrics.__all__ if not hasattr(bagmetrics, n)] == []
    assert set(NAMES_IN_USE) <= set(bagmetrics.__all__)
    assert bagmetrics.FAULT_TENSION_BOUND is targets.FAULT_TENSION_BOUND and bagmetrics.GROUND_TARGETS is targets.GROUND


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
    assert not (out / 'fault.png').exists()          # only a run that lost a vehicle has one
    m = json.loads((out / 'metrics.json').read_text())
    assert m['coordination_error_max'] == pytest.approx(math.exp(-5.0))
    assert 'fault' not in m
    summary = (out / 'summary.md').read_text()
    assert 'Losing a vehicle' not in summary
    assert '| metric | value | bound | ok |' in summary and '**no**' not in summary
    assert 'line (rev 2' in summary


def test_plot_errors_and_help(tmp_path):
    r = subprocess.run([tool('plot'), str(tmp_path / 'run' / 'bag')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'no such bag' in r.stderr
    r = subprocess.run([tool('plot'), '--help'], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and 'BAG/../figures' in r.stdout


# ------------------------------------------------------------------ no fault: the metrics of before
def _same_tree(got, want, where='metrics'):
    """Equal nested JSON values: keys, ints, bools, None exactly; floats to 1e-12 relative."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(want), (where, sorted(got), sorted(want))
        for k in want:
            _same_tree(got[k], want[k], f'{where}.{k}')
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for k, (g, w) in enumerate(zip(got, want)):
            _same_tree(g, w, f'{where}[{k}]')
    elif isinstance(want, float) and not isinstance(got, bool):
        assert isinstance(got, (int, float)) and got == pytest.approx(want, rel=1e-12, abs=1e-300), where
    else:
        assert type(got) is type(want) and got == want, (where, got, want)


def test_a_run_without_faults_gives_the_metrics_of_before(metrics):
    """Every key and value of compute_metrics, and every series, as bagmetrics gave them before the
    fault fields existed (the golden was written by that version on this synthetic bag)."""
    with open(GOLDEN, encoding='utf-8') as f:
        golden = json.load(f)
    assert 'fault' not in metrics
    _same_tree(json.loads(json.dumps(bagmetrics.to_jsonable(metrics))), golden['metrics'])
    assert sorted(metrics['series']) == sorted(golden['series'])
    for k, want in golden['series'].items():
        a = np.asarray(metrics['series'][k])
        got = {'dtype': a.dtype.str, 'shape': list(a.shape), 'nan': int(np.isnan(a.astype(float)).sum())}
        assert got == {x: want[x] for x in ('dtype', 'shape', 'nan')}, k
        assert float(np.nansum(a.astype(float))) == pytest.approx(want['sum'], rel=1e-12, abs=1e-12), k


def test_an_old_bag_reads_with_the_defaults_and_gives_the_same_metrics(tmp_path, data, metrics):
    """A bag recorded before the fault fields: no fault, attached, released_at -1, no rejected
    fault, statuses with no loss and no move, transition_time 0; every metric as for the new bag."""
    p = tmp_path / 'old'
    write_synthetic_bag(p, old=True)
    old = bagmetrics.load_bag(p)
    k, n = len(old['t']), old['n_uavs']
    assert old['fault'].dtype == np.uint8 and old['fault'].shape == (k, n) and not old['fault'].any()
    assert old['released'].dtype == bool and not old['released'].any() and old['attached'].all()
    assert (old['released_at'] == -1.0).all()     # the new bag's default would be 0.0: these are the reader's
    assert old['rejected_faults'].shape == (k,) and not old['rejected_faults'].any() and not old['finished'].any()
    for s in old['status'].values():
        assert s['lost'] == [] and (s['transition'] == 1.0).all()
    assert old['mission']['transition_time'] == 0.0 and old['mission']['lost'] == []
    assert not bagmetrics.has_faults(old) and bagmetrics.fault_metrics(old) is None
    m = bagmetrics.compute_metrics(old)
    assert bagmetrics.to_jsonable(m) == bagmetrics.to_jsonable(metrics)
    for key, v in metrics['series'].items():
        assert np.array_equal(m['series'][key], v, equal_nan=True), key


@pytest.mark.parametrize('kind,path,s,expect', [
    (0, {'origin': (1.0, 2.0, -10.0), 'radius': 10.0, 'heading': 0.0, 'direction': 1}, 10.0 * math.pi / 2,
     (1.0, 12.0, -10.0)),
    (1, {'origin': (1.0, 2.0, -10.0), 'heading': math.pi / 2, 'length': 0.0}, 5.0, (1.0, 7.0, -10.0)),
    (2, {'origin': (0.0, 0.0, -10.0), 'radius': 20.0, 'heading': 0.0}, 0.0, None),
    (3, {'waypoints': [(0.0, 0.0, -10.0), (10.0, 0.0, -10.0), (20.0, 5.0, -10.0)]}, 0.0, (0.0, 0.0, -10.0)),
])
def test_load_path_from_the_mission_dict(kind, path, s, expect):
    """The mission dict's path (Mission.PATH_*) maps to cpf_core.paths.make_path as
    cpf_core.ros.convert.mission_from_msg maps the message."""
    full = {'origin': (0.0, 0.0, 0.0), 'radius': 0.0, 'heading': 0.0, 'length': 0.0, 'direction': 1,
            'waypoints': [], **path}
    p = bagmetrics.load_path({'path_kind': kind, 'path': full})
    assert p.kind == ('circle', 'line', 'lemniscate', 'spline')[kind]
    if kind == 1:
        assert p.length == math.inf               # 0 in the message: unbounded
    pos = p.jet_list(s)[0]
    if expect is not None:
        assert pos == pytest.approx(expect, abs=1e-9)
    assert bagmetrics.load_path(None) is None


# ------------------------------------------------------------------ losing a vehicle (synthetic)
@pytest.fixture(scope='module')
def rel_bag(tmp_path_factory):
    p = tmp_path_factory.mktemp('synthetic_release') / 'bag'
    write_synthetic_bag(p, release=True)
    return p


@pytest.fixture(scope='module')
def rel_data(rel_bag):
    return bagmetrics.load_bag(rel_bag)


@pytest.fixture(scope='module')
def rel_metrics(rel_data):
    return bagmetrics.compute_metrics(rel_data)


def test_release_is_read_and_listed(rel_data, rel_metrics):
    d, f = rel_data, rel_metrics['fault']
    rel = d['t'] >= T_REL
    assert (d['fault'][rel, 2] == 1).all() and not d['fault'][~rel].any() and not d['fault'][:, :2].any()
    assert (d['released'][:, 2] == rel).all() and (d['released_at'][rel, 2] == T_REL).all()
    assert (d['released_at'][~rel, 2] == -1.0).all() and not d['attached'][rel, 2].any()
    assert d['status'][1]['lost'] == [3] and d['status'][3]['lost'] == []
    assert d['status'][3]['state'][-1] == bagmetrics.STATE_LEFT_TEAM and d['status'][3]['step'][-1] == K_REL
    assert d['mission']['transition_time'] == 4.0
    assert bagmetrics.team_exits(d) == {3: (K_REL, T_REL)}
    assert f['losses'] == [{'uav': 3, 't': T_REL, 'kind': 'release'}]
    assert f['faults'] == f['losses'] and f['lost'] == [3] and f['loss_steps'] == [K_REL]
    assert f['survivors'] == 2 and f['survivor_ids'] == [1, 2] and f['agents_lost'] == {1: [3], 2: [3]}
    assert f['released_tension_max'] == 0.0 and f['attached_wires_final'] == 2
    assert (f['series']['attached'] == np.where(rel, 2, 3)).all()
    assert f['transition_time'] == 4.0 and f['transition_windows'] == [[T_REL, T_REL + 4.0]]
    assert f['transition_observed'] == [[T_REL, pytest.approx(T_REL + 4.0 - DT)]]
    assert f['slack_transitions_after_loss'] == 0 and f['slack_transitions_after_2s'] == 2
    assert f['rejected_faults'] == 1
    assert f['gamma_final'] == pytest.approx(60.0, abs=1e-12) and f['gamma_end'] == 60.0
    assert f['completed'] is True


def test_release_leaves_the_team_out_of_the_existing_metrics(rel_data, rel_metrics):
    """UAV 3's frozen gamma, its last status (99 m) and its ageing command count no more; its
    released wire (tension 0) is no part of the spread, the means or the taut changes."""
    m, d = rel_metrics, rel_data
    s = m['series']
    tc, e = s['t_coord'], s['coordination_error']
    assert tc[-1] == pytest.approx(40.0)                              # not cut at the loss
    assert e == pytest.approx(np.where(tc >= T_REL, 0.5, 1.0) * np.exp(-tc / TAU), rel=1e-9, abs=1e-12)
    assert m['coordination_error_final'] == pytest.approx(0.5 * math.exp(-40.0), rel=1e-6)
    assert m['path_error_max_per_uav'][3] == pytest.approx(0.5 * math.exp(-5.0) + PE_C[2], rel=1e-12)
    assert m['path_error_max_all'] == pytest.approx(0.5 + PE_C[2])
    assert m['command_age_max'] == 0 and d['command_age'][-1, 2] == K - K_REL
    t = d['t']
    a = np.array([_tension_amp(x, V_MEAN * x) for x in t])
    expect = np.where(t >= T_REL - 1e-9, a / (1.0 + a / 2.0), 2.0 * a)    # wires 1 and 2: T0 (1, 1 + a)
    assert s['tension_spread'] == pytest.approx(expect, rel=1e-9)
    assert m['tension_spread_cruise_max'] == pytest.approx(0.005 / 1.0025, rel=1e-9)
    assert m['tension_spread_accel_max'] == pytest.approx(0.03, rel=1e-9)
    assert m['tension_mean_cruise'] == pytest.approx(T0 * 1.0025, rel=1e-12)
    assert m['taut_changes'] == 2                                   # the release is no slack change
    assert m['taut_fraction'] == pytest.approx(1.0 - 10.0 / (2 * (K + 1) + K_REL), rel=1e-12)
    assert s['load_gamma'] == pytest.approx(V_MEAN * t - np.where(t >= T_REL, 0.25 * np.exp(-t), 0.0), abs=1e-9)


def test_fault_metrics_of_the_release(rel_data, rel_metrics):
    f = rel_metrics['fault']
    t = rel_data['t']
    # load path error: the load runs at t/10 rad round the mission's circle, p_L(gamma) at gamma/10
    lg = V_MEAN * t - np.where(t >= T_REL, 0.25 * np.exp(-t), 0.0)
    lpe = 20.0 * np.abs(np.sin((lg - t) / 20.0))
    assert f['series']['load_path_error'] == pytest.approx(lpe, abs=1e-9)
    assert bagmetrics.load_path_error(rel_data) == pytest.approx(lpe, abs=1e-9)
    before = (t >= 5.0) & (t < T_REL)
    assert f['load_path_error_before'] == pytest.approx(lpe[before].max(), abs=1e-9)
    assert f['load_path_error_peak'] == pytest.approx(lpe[t >= T_REL].max(), abs=1e-9)
    assert f['load_path_error_after'] == pytest.approx(lpe[t >= T_REL + 10.0].max(), abs=1e-9)
    assert f['coordination_error_before'] == pytest.approx(math.exp(-5.0), rel=1e-9)
    assert f['coordination_error_peak'] == pytest.approx(0.5 * math.exp(-T_REL), rel=1e-9)
    assert f['coordination_error_after'] == pytest.approx(0.5 * math.exp(-T_REL - 10.0), rel=1e-9)
    assert f['path_error_after'] == pytest.approx(0.5 * math.exp(-T_REL - 10.0) + PE_C[1], rel=1e-9)
    # cruise from 22 s on (trimmed end 25.66 s): wires 1 and 2 at T0 (1, 1.005)
    assert f['tension_spread_cruise_after'] == pytest.approx(0.005 / 1.0025, rel=1e-9)
    assert f['tension_share_after'] == pytest.approx(T0 * 1.0025, rel=1e-12)
    # [12, 18] s holds the untrimmed cruise edge 13.34 .. 14.34 s: T0 (1, 1.1)
    assert f['tension_peak_transition'] == pytest.approx(T0 * 1.1, rel=1e-12)
    assert f['tension_peak_ratio'] == pytest.approx(1.1 / 1.0025, rel=1e-12)
    assert f['load_speed_after_min'] == pytest.approx(2.98, abs=1e-3)
    j = bagmetrics.to_jsonable(rel_metrics)
    assert 'series' not in j['fault'] and json.loads(json.dumps(j, allow_nan=False))['fault']['survivors'] == 2
    assert bagmetrics.fault_metrics(rel_data)['losses'] == f['losses']


def test_plot_draws_the_fault_figure_after_a_loss(rel_bag, tmp_path):
    from cpf_tools import plot
    out = tmp_path / 'fig'
    assert plot.main([str(rel_bag), '--out', str(out), '--dpi', '40', '--snapshots', '2']) == 0
    png = (out / 'fault.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n' and len(png) > 1000
    m = json.loads((out / 'metrics.json').read_text())
    assert m['fault']['losses'] == [{'uav': 3, 't': T_REL, 'kind': 'release'}]
    summary = (out / 'summary.md').read_text()
    assert '## Losing a vehicle' in summary and 'UAV 3 at t = 12 s (release)' in summary
    assert '| survivors | 2 |' in summary

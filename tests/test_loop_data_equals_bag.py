"""The in-process loop's data (cpf_tools.loop_data.run) is the data of a lockstep bag of the
multi-process system (scripts/launch.sh ... --record, cpf_tools.bagmetrics.load_bag), field by
field, and so are their metrics (bagmetrics.compute_metrics): what lets tests/test_targets_*.py check
every whole-mission target on the loop.

Ten short runs: the default scenario (6 s); 3 steps of state-to-command latency (6 s,
`--latency 3`); a delayed, jittered, lossy, bursty radio with an outage (6 s: the statuses'
gamma counters; the link drops gammas of every agent, and a lockstep launch over it is
reproducible, since it is the loop's run); config/fault_complete4.yaml with the faults given on
the command line in place of its own (an agent that dies at 2 s, then its failsafe release, and a
hook released at 4 s: the re-plans, the silent dead agent, the LEFT status, and the monitor's
warning of each loss at once); and 15 s of config/pickup.yaml (TAKEOFF from the pads, PRETENSION, the wires
going taut at 9.7 s, and LIFT, whose load leaves the ground at 12.0 s); and 6 s of config/wind.yaml (a
5 m/s wind with seeded Dryden turbulence: the wind and the drag at every body, the same in the bag
as in the loop); and 6 s of config/load_tilt.yaml (the tilt law of issue 30 under a steady push:
every agent's Mission carries the law, and its tilted formation is the same in the nodes); and 6 s
of config/load_shift.yaml (the tilt law with its shift: the Mission carries the shift's gains, and
every UAV's shifted reference is the same in the nodes); and 6 s
of config/box.yaml (a rigid box on four UAVs, issue 32: the attachment points cross in the
Mission's slots, and the sim's rigid body is the same in the nodes); and 15 s of
config/pickup_box.yaml (the box on the ground: its corners' contacts, the phases of a box, and its
lift-off at 12.0 s). A rigid load's loss is checked
in-process (tests/test_targets_box.py): its re-plan is the agents' pure code, which the nodes run as
the loop does, and a loss in the nodes is the faults case's.
Equal means equal: the same keys, dtypes and shapes, and the same values bit for bit (NaN == NaN),
but for what only wall time gives (loop_data's doc): recv_ns, compute_time, a graph's t_recv, the
wall-clock metrics (bagmetrics.WALL_CLOCK_KEYS) and the topics' message counts (a bag holds the
republished start-up messages too; the loop's counts are what the bag holds once per step or tag).

Each case is launched and recorded once (the ``bags`` fixture). The default bag is also the short
paper run as a user records it: launch.sh exits 0 with 'mission complete', every step and the
final state are in the bag, and every topic decodes in a process without ROS or cpf_msgs.
"""
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from cpf_tools import bagmetrics, loop_data
from launchutil import Launch

pytestmark = pytest.mark.system
# the radio of a lockstep run that was not reproducible (it differed from step 2 on when a delayed
# lost gamma left the choice to DDS timing): delay, jitter, loss, Gilbert-Elliott bursts, an outage of UAV 2
RADIO = {'delay': 0.05, 'jitter': 0.15, 'loss': 0.3, 'burst': 0.2, 'seed': 7, 'outages': '2:4:6'}
FAULTS = '2:agent_dies:2,4:release:4'
# name -> (launch.sh arguments, loop_data.run keyword arguments)
CASES = {
    'default': ([], {'duration': 6.0}),
    'radio': ([a for k, v in RADIO.items() for a in (f'--comm-{"outage" if k == "outages" else k}', f'{v}')],
              {'duration': 6.0, 'comm': RADIO}),
    # the scenario's fault (at 20 s) replaced by those given on the command line
    'faults': (['--config', 'config/fault_complete4.yaml', *[a for f in FAULTS.split(',') for a in ('--fault', f)]],
               {'duration': 6.0, 'n': 4, 'scenario': 'config/fault_complete4.yaml', 'faults': FAULTS}),
    'pickup': (['--config', 'config/pickup.yaml'], {'duration': 15.0, 'scenario': 'config/pickup.yaml'}),
    'latency': (['--latency', '3'], {'duration': 6.0, 'scenario': 'uavs:\n  latency_steps: 3\n'}),
    'wind': (['--config', 'config/wind.yaml'], {'duration': 6.0, 'scenario': 'config/wind.yaml'}),
    'tilt': (['--config', 'config/load_tilt.yaml'], {'duration': 6.0, 'scenario': 'config/load_tilt.yaml'}),
    'shift': (['--config', 'config/load_shift.yaml'], {'duration': 6.0, 'scenario': 'config/load_shift.yaml'}),
    'box': (['--config', 'config/box.yaml'], {'duration': 6.0, 'scenario': 'config/box.yaml'}),
    # a box from the ground (issue 32): through TAKEOFF, PRETENSION and the lift-off (12.04 s) into LIFT
    'pickup_box': (['--config', 'config/pickup_box.yaml'], {'duration': 15.0, 'scenario': 'config/pickup_box.yaml'}),
}
WALL = ('recv_ns', 'compute_time', 't_recv', 'topics')      # compared on their own (below)


def diff(a, b, path=''):
    """Where two values differ ([paths]): dicts by key, lists by item, arrays by dtype, shape and
    value (NaN == NaN), floats bit for bit (NaN == NaN); WALL keys are left out."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f'{path}: keys {sorted(map(str, a.keys() ^ b.keys()))} in one only']
        return [d for k in a if k not in WALL for d in diff(a[k], b[k], f'{path}.{k}')]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return [f'{path}: {type(a).__name__} vs {type(b).__name__}']
        if a.dtype != b.dtype or a.shape != b.shape:
            return [f'{path}: {a.dtype}{a.shape} vs {b.dtype}{b.shape}']
        if not np.array_equal(a, b, equal_nan=a.dtype.kind == 'f'):
            i = tuple(int(x) for x in np.argwhere(~((a == b) | ((a != a) & (b != b))))[0])
            return [f'{path}: differs first at {i}: {a[i].item()!r} vs {b[i].item()!r}']
        return []
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f'{path}: {len(a)} vs {len(b)} items']
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in diff(x, y, f'{path}[{k}]')]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    return [] if type(a) is type(b) and a == b else [f'{path}: {a!r} vs {b!r}']


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """name -> (bag directory, its data): each case launched and recorded once for the module."""
    made = {}

    def get(name):
        if name not in made:
            args, kw = CASES[name]
            tmp = tmp_path_factory.mktemp(name)
            bag = tmp / 'bag'
            run = Launch(tmp, ['--duration', f'{kw["duration"]:g}', '--record', str(bag), *args])
            try:
                assert run.wait(600) == 0, run.output()[-3000:]
            finally:
                run.close()
            assert 'mission complete' in run.output()
            made[name] = bag, bagmetrics.load_bag(str(bag), read_commands=True), run.output()
        return made[name]
    return get


@pytest.mark.parametrize('name', sorted(CASES))
def test_the_loops_data_and_metrics_are_the_lockstep_bags(bags, tmp_path, name):
    _, bag, out = bags(name)
    kw = dict(CASES[name][1])
    if kw.get('scenario', '').startswith('uavs:'):      # the sim's latency_steps, as a scenario gives it
        (tmp_path / 'latency.yaml').write_text(kw['scenario'])
        kw['scenario'] = str(tmp_path / 'latency.yaml')
    if 'faults' in kw:
        from cpf_core.faults import faults_from_text
        kw['faults'] = faults_from_text(kw['faults'], kw['n'])
    loop = loop_data.run(read_commands=True, **kw)
    assert bag['step'].tolist() == list(range(int(round(kw['duration'] * 100)) + 1))
    assert diff(bag, loop) == []
    if name == 'tilt':          # every agent flew the tilt law: the bag's Mission says so (its states are the loop's)
        assert bag['mission']['law'] == loop['mission']['law'] == 1
    if name == 'wind':          # the air is in both: 5 m/s with turbulence at the load, drag on every body
        assert 3.0 < np.linalg.norm(bag['load_wind'], axis=1).mean() < 8.0
        assert np.linalg.norm(bag['uav_drag'], axis=2).min() > 0.5 and np.linalg.norm(bag['load_drag'], axis=1).min() > 0.3
    # the wall-clock fields: the loop's sim time stands for the receive time; graphs as recorded
    assert loop['recv_ns'].tolist() == [10_000_000 * k for k in loop['step']]
    assert np.all(np.diff(bag['recv_ns']) >= 0)
    assert all(np.isnan(s['compute_time']).all() for s in loop['status'].values())
    assert all(s['compute_time'].shape == s['step'].shape for s in bag['status'].values())
    assert [g['t_recv'] for g in loop['graphs']] == [0.0]
    assert len(bag['graphs']) == 1 and 0.0 <= bag['graphs'][0]['t_recv'] <= 0.01
    # every topic the loop gives is the bag's, of the same type, recorded at least as often
    # (a bag also holds the republished step 0, tag 0 and start-up statuses); the bag's own
    # besides are the clock and the markers
    for topic, (msgtype, count) in loop['topics'].items():
        assert bag['topics'][topic][0] == msgtype, topic
        assert bag['topics'][topic][1] >= count, (topic, bag['topics'][topic], count)
    assert set(bag['topics']) - set(loop['topics']) <= {'/clock', '/cpf/markers'}
    # and what the targets are checked on: every metric
    mb, ml = bagmetrics.compute_metrics(bag), bagmetrics.compute_metrics(loop)
    for key in bagmetrics.WALL_CLOCK_KEYS:
        mb.pop(key), ml.pop(key)
    assert diff(mb, ml) == []
    assert ml.get('fault') is not None if name == 'faults' else 'fault' not in ml
    assert ml.get('ground') is not None if name.startswith('pickup') else 'ground' not in ml
    if name.startswith('pickup'):   # what the run covers: the phases to LIFT, the load off the ground
        assert [p for _, p, _ in ml['ground']['phases']][-1] == bagmetrics.PHASE_LIFT
        assert loop['load_on_ground'][0] and not loop['load_on_ground'][-1] and loop['taut'][-1].all()
        assert loop['uav_on_ground'][0].all() and not loop['uav_on_ground'][-1].any()   # from the pads, and off
        m_l = 2.0 if name == 'pickup_box' else 1.0       # [kg] the box's, the paper's load's
        assert loop['load_normal_force'][0] == pytest.approx(m_l * 9.81, rel=1e-12)      # m_l g, the wires slack
        # gamma is held on the ground and in the lift: the agents broadcast heartbeats only (0.5 s)
        assert all(len(g['step']) <= kw['duration'] / 0.5 + 2 for g in loop['gamma'].values()), \
            {i: len(g['step']) for i, g in loop['gamma'].items()}
    if name == 'pickup_box':   # the box lay flat on its four bottom corners, which left the ground together
        assert loop['load_contact_events'][0] == 0 and loop['load_contact_events'][-1] == 4
        assert np.allclose(loop['load_quat'][0][:2], 0.0, atol=1e-15) and np.allclose(loop['load_pos'][0][2], -0.15)
    if name == 'radio':
        assert all(n > 0 for n in ml['agent_gammas_dropped'].values()) and len(ml['agent_gammas_dropped']) == 3
    if name == 'faults':   # the monitor warned of each loss at once, at its sim time
        assert [x['t'] for x in ml['fault']['losses']] == [2.5, 4.0], ml['fault']['losses']
        assert re.search(r'\[monitor\] WARNING at t = 2\.50 s: LOST: UAV 2 ', out), out[-3000:]
        assert re.search(r'\[monitor\] WARNING at t = 4\.00 s: LOST: UAV 4 ', out), out[-3000:]
    if name == 'faults':   # the dead agent is silent from 2 s on; UAV 4 says once that it left
        st = loop['status']
        assert st[2]['step'][-1] < 200 and st[4]['state'][-1] == bagmetrics.STATE_LEFT_TEAM
        assert st[4]['step'][-1] == 400 and np.isnan(st[4]['path_error'][-1])


def test_diff_finds_every_kind_of_difference():
    a = {'x': np.array([1.0, np.nan]), 'k': np.array([1, 2]), 's': {1: {'t': 0.5, 'l': [1, 2]}}, 'recv_ns': 1}
    assert diff(a, {**a, 'recv_ns': 2}) == []                                # a WALL key
    assert diff(a, {**a, 'x': np.array([np.nextafter(1.0, 2.0), np.nan])}) == [
        '.x: differs first at (0,): 1.0 vs 1.0000000000000002']
    assert diff(a, {**a, 'x': np.array([1.0, 0.0])}) == ['.x: differs first at (1,): nan vs 0.0']
    assert diff(a, {**a, 'k': np.array([1.0, 2.0])}) == ['.k: int64(2,) vs float64(2,)']
    assert diff(a, {**a, 's': {1: {'t': 0.5, 'l': [1, 3]}}}) == ['.s.1.l[1]: 2 vs 3']
    assert diff(a, {**a, 'y': 1}) == [": keys ['y'] in one only"]
    assert diff(a, {**a, 's': {1: {'t': 0.5, 'l': (1, 2.0)}}}) == ['.s.1.l[1]: 2 vs 2.0']


# ------------------------------------------------------------------ the default bag as a user records it (was test_e2e.py)
def test_a_short_paper_run_completes_and_is_recorded(bags):
    _, data, _ = bags('default')
    duration = CASES['default'][1]['duration']
    assert data['t'][-1] == pytest.approx(duration, abs=0.011)
    assert data['step'].tolist() == list(range(int(duration * 100) + 1))
    assert len(data['ids']) == 3 and bool(data['finished'][-1])


def test_bag_decodes_without_msg_files(bags):
    """Every recorded topic decodes in a process that has neither ROS nor cpf_msgs."""
    bag, _, _ = bags('default')
    duration = CASES['default'][1]['duration']
    code = (
        'import sys\n'
        'from pathlib import Path\n'
        'from rosbags.highlevel import AnyReader\n'
        'n = {}\n'
        'with AnyReader([Path(sys.argv[1])]) as r:\n'
        '    for c, t, raw in r.messages():\n'
        '        r.deserialize(raw, c.msgtype)\n'
        '        n[c.topic] = n.get(c.topic, 0) + 1\n'
        'print(sorted(n.items()))\n'
        'import importlib.util\n'
        'assert importlib.util.find_spec("cpf_msgs") is None\n'
    )
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH', 'CMAKE_PREFIX_PATH')}
    # without the workspace overlay, cpf_msgs cannot be imported: the types come from the bag
    r = subprocess.run([sys.executable, '-c', code, str(bag)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    topics = dict(eval(r.stdout.strip()))  # noqa: S307 - our own printout
    for t in ['/clock', '/cpf/state', '/cpf/mission', '/cpf/comm_graph'] + \
             [f'/uav{i}/{k}' for i in (1, 2, 3) for k in ('cmd', 'gamma', 'status')]:
        assert topics.get(t, 0) > 0, t
    assert topics['/cpf/state'] >= int(duration * 100)
    for i in (1, 2, 3):     # nothing of the agents is lost either (the recorder matches them first)
        assert topics[f'/uav{i}/cmd'] >= int(duration * 100), i
        assert topics[f'/uav{i}/gamma'] >= int(duration * 2), i     # event-triggered: at least every heartbeat (0.5 s)
        assert int(duration * 10) <= topics[f'/uav{i}/status'] <= int(duration * 10) + 5, i   # every 0.1 s

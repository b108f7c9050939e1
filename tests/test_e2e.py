"""The paper's Sec. VIII scenario end to end, measured from recorded bags (issue 6).

Each run is the real multi-process system started by scripts/launch.sh (sim, mission, 3 agents,
recorder), in lockstep. The metrics come from the bag alone (cpf_tools.bagmetrics reads it with
rosbags, given only the bag).
"""
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from cpf_tools import bagmetrics

pytestmark = [pytest.mark.system, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DURATION = 45.0  # [s] the paper mission: accelerate, cruise, decelerate
RUN_TIMEOUT = 900.0  # [s wall] far above a normal run; a deadline, not a timing assertion


def _launch(tmp, name, extra=(), during=None):
    """Run launch.sh to the end of the mission; `during(proc)` runs while it goes. Returns the bag."""
    bag = os.path.join(tmp, f'{name}_bag')
    logdir = os.path.join(tmp, f'{name}_logs')
    args = ['bash', 'scripts/launch.sh', '--record', bag, '--log-dir', logdir,
            '--duration', str(DURATION), *extra]
    out = open(os.path.join(tmp, f'{name}_launch.log'), 'w')
    p = subprocess.Popen(args, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                         stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        if during is not None:
            during(p)
        p.wait(RUN_TIMEOUT)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
        out.close()
    log = open(out.name).read()
    assert p.returncode == 0, f'launch.sh exited {p.returncode}:\n{log[-3000:]}'
    assert 'mission complete' in log
    return bag, log


@pytest.fixture(scope='module')
def paper_runs(tmp_path_factory):
    tmp = str(tmp_path_factory.mktemp('e2e'))
    runs = {}
    for name in ('run_a', 'run_b'):
        bag, log = _launch(tmp, name)
        data = bagmetrics.load_bag(bag)
        runs[name] = (bag, data, bagmetrics.compute_metrics(data), log)
    return runs


def test_paper_acceptance(paper_runs):
    bag, data, m, log = paper_runs['run_a']
    # the run covered the mission: accelerate, cruise, decelerate
    assert data['t'][-1] == pytest.approx(DURATION, abs=0.011)
    assert len(data['ids']) == 3
    failed = bagmetrics.check_acceptance(m)
    report = json.dumps(bagmetrics.to_jsonable(m), indent=1)[:4000]
    assert not failed, f'acceptance failed: {failed}\n{report}'
    # the figures the issue names, explicitly
    assert m['coordination_error_max'] < 0.01
    assert m['path_error_max'] < 0.05
    assert 2.95 < m['load_speed_cruise_min'] <= m['load_speed_cruise_max'] < 3.05
    assert m['tension_spread_cruise_max'] < 0.02
    assert m['tension_spread_accel_max'] < 0.05
    assert m['wire_residual_max'] < 1e-6
    # mean cruise tension against the analytic m_l |g e3 - a| / (3 sin 60 deg) = 3.79 N
    g, v, R = 9.81, 3.0, 10.0
    analytic = 1.0 * np.hypot(g, v * v / R) / (3 * np.sin(np.radians(60)))
    assert m['tension_mean_cruise'] == pytest.approx(analytic, rel=0.01)
    # coordination actually had work to do: the agents started 0.5 m apart (the mission says so),
    # and the first recorded error is orders of magnitude above the settled one. (The very first
    # gammas may predate the recorder's discovery of an agent on a loaded machine.)
    g0 = [slot['gamma0'] for slot in data['mission']['formation']]
    assert max(g0) - min(g0) == pytest.approx(1.0)
    assert m['series']['coordination_error'][0] > 100 * m['coordination_error_max']


def test_lockstep_runs_are_deterministic(paper_runs):
    _, da, ma, _ = paper_runs['run_a']
    _, db, mb, _ = paper_runs['run_b']
    # Every metric but the wall-clock ones (real-time factor, wall duration) and those over the
    # whole run including start-up (*_all), which a recorder that discovered an agent late on a
    # loaded machine would see from a later first step. Everything judged after t_settle must agree.
    def physics(m):
        return {k: v for k, v in bagmetrics.to_jsonable(m).items()
                if k not in bagmetrics.WALL_CLOCK_KEYS and not k.endswith('_all')}
    ja, jb = physics(ma), physics(mb)
    assert ja == jb
    # and not only the summary: the whole state trajectory, field by field after decoding, on the
    # steps both bags hold (a recorder that discovers the sim late can miss the first states)
    common, ia, ib = np.intersect1d(da['step'], db['step'], return_indices=True)
    assert len(common) >= 0.95 * DURATION * 100 and common[-1] == int(DURATION * 100)
    for key in ('uav_pos', 'tension', 'load_pos', 'load_vel'):
        assert np.array_equal(da[key][ia], db[key][ib]), key


def test_bag_decodes_without_msg_files(paper_runs):
    """Every recorded topic decodes in a process that has neither ROS nor cpf_msgs."""
    bag = paper_runs['run_a'][0]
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
    r = subprocess.run([sys.executable, '-c', code, bag], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    topics = dict(eval(r.stdout.strip()))  # noqa: S307 - our own printout
    for t in ['/clock', '/cpf/state', '/cpf/mission', '/cpf/comm_graph'] + \
             [f'/uav{i}/{k}' for i in (1, 2, 3) for k in ('cmd', 'gamma', 'status')]:
        assert topics.get(t, 0) > 0, t
    assert topics['/cpf/state'] >= int(DURATION * 100)
    for i in (1, 2, 3):     # nothing of the agents is lost either (the recorder matches them first)
        assert topics[f'/uav{i}/cmd'] >= int(DURATION * 100), i
        assert topics[f'/uav{i}/gamma'] >= int(DURATION * 2), i     # event-triggered: at least every heartbeat (0.5 s)
        assert int(DURATION * 10) <= topics[f'/uav{i}/status'] <= int(DURATION * 10) + 5, i   # every 0.1 s


def _swap_at(t_swap, preset):
    def during(proc):
        r = subprocess.run(['bash', 'scripts/set_graph.sh', preset, '--at-time', str(t_swap),
                            '--timeout', '300'],
                           cwd=ROOT, capture_output=True, text=True, timeout=RUN_TIMEOUT)
        during.result = r
    return during


def test_graph_swap_during_run(tmp_path):
    during = _swap_at(10.0, 'line')
    bag, log = _launch(str(tmp_path), 'swap', during=during)
    r = during.result
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'accepted' in r.stdout
    data = bagmetrics.load_bag(bag)
    graphs = data['graphs']
    assert [g['name'] for g in graphs][:1] == ['complete']
    assert len(graphs) >= 2, graphs
    line = graphs[-1]
    assert sorted(map(sorted, line['edges'])) == [[1, 2], [2, 3]]
    # t_recv is the newest sim time the recorder had seen when the swap arrived: it may trail a step
    assert 9.9 <= line['t_recv'] < 12.0
    m = bagmetrics.compute_metrics(data)
    assert m['coordination_error_max'] < 0.01
    assert m['path_error_max'] < 0.05

"""scripts/record.sh: records live topics (reliable, transient_local late-joined, best effort, a topic
that appears late) into a rosbag2/MCAP bag that a ROS-free process decodes from the bag alone,
with the QoS offered and the RIHS01 type hashes that rclpy reports."""
import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

import rclpy

from cpf_testutil import ROOT, wait_until

pytestmark = pytest.mark.system

PUBLISHER = textwrap.dedent('''
    import os, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from cpf_msgs.msg import Mission, PathParameter, SpeedPhase, SystemState, UavState
    rclpy.init()
    n = rclpy.create_node('cpf_test_record_pub')
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    p_state = n.create_publisher(SystemState, '/cpf/state', 10)
    p_mission = n.create_publisher(Mission, '/cpf/mission', latched)
    p_g1 = n.create_publisher(PathParameter, '/uav1/gamma', best_effort)
    p_other = n.create_publisher(PathParameter, '/not/recorded', 10)
    # published once, before any recorder exists: only transient_local gets it to the recorder
    p_mission.publish(Mission(name='record-test', revision=7, gamma_end=62.5,
                              profile=[SpeedPhase(gamma_start=0.0, gamma_end=20.0, v_start=0.5, v_end=3.0)]))
    print('published mission', flush=True)
    p_g2 = None
    k = 0
    t0 = time.monotonic()
    while rclpy.ok() and time.monotonic() - t0 < 120.0:
        s = SystemState(step=k, dt=0.01)
        s.header.stamp.sec, s.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
        s.header.frame_id = 'ned'
        s.uavs = [UavState(id=i + 1, tension=3.776 + i) for i in range(3)]
        p_state.publish(s)
        p_g1.publish(PathParameter(uav_id=1, step=k, gamma=0.01 * k, gamma_dot=1.0))
        p_other.publish(PathParameter(uav_id=9, step=k))
        if p_g2 is None and os.path.exists(sys.argv[1]):
            # an agent that appears late, with an id the recorder does not listen to beforehand
            p_g2 = n.create_publisher(PathParameter, '/uav7/gamma', 10)
            print('uav7 up', flush=True)
        if p_g2 is not None:
            p_g2.publish(PathParameter(uav_id=7, step=k, gamma=0.02 * k))
        k += 1
        time.sleep(0.02)
''')

# Runs without the workspace overlay: no cpf_msgs anywhere on the path, only rosbags.
CHECKER = textwrap.dedent('''
    import json, sys
    from pathlib import Path
    try:
        import cpf_msgs  # noqa: F401
        sys.exit('cpf_msgs is importable: the check would not be bag-only')
    except ImportError:
        pass
    from rosbags.highlevel import AnyReader
    out = {'topics': {}}
    with AnyReader([Path(sys.argv[1])]) as r:
        for c in r.connections:
            out['topics'][c.topic] = {'type': c.msgtype, 'count': c.msgcount, 'hash': c.digest,
                                      'fmt': c.msgdef.format.name, 'decoded': 0}
        for c, t, raw in r.messages():
            m = r.deserialize(raw, c.msgtype)
            d = out['topics'][c.topic]
            d['decoded'] += 1
            if c.topic == '/cpf/mission':
                d['name'], d['revision'], d['v_end'] = m.name, m.revision, m.profile[0].v_end
            elif c.topic == '/cpf/state':
                d.setdefault('steps', []).append(int(m.step))
                d['tensions'] = [u.tension for u in m.uavs]
            elif 'gamma' in c.topic:
                d.setdefault('steps', []).append(int(m.step))
                d['uav_id'] = m.uav_id
    print(json.dumps(out))
''')


def _type_hashes():
    """RIHS01 hashes as rclpy reports them for our own publishers of each type."""
    from rclpy.qos import QoSProfile
    from cpf_msgs.msg import Mission, PathParameter, SystemState
    rclpy.init()
    try:
        node = rclpy.create_node('cpf_test_type_hash')
        out = {}
        for cls, name in [(SystemState, 'SystemState'), (Mission, 'Mission'), (PathParameter, 'PathParameter')]:
            topic = f'/cpf_test_hash/{name.lower()}_{os.getpid()}'
            node.create_publisher(cls, topic, QoSProfile(depth=1))
            info = node.get_publishers_info_by_topic(topic)
            assert info, topic
            out[f'cpf_msgs/msg/{name}'] = str(info[0].topic_type_hash)
        node.destroy_node()
        return out
    finally:
        rclpy.try_shutdown()


def _bag_free_env():
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'CMAKE_PREFIX_PATH')}
    env['PYTHONNOUSERSITE'] = '1'
    return env


def _log(p):
    with open(p.log_path, encoding='utf-8', errors='replace') as f:
        return f.read()


def test_record_and_read_back_without_cpf_msgs(procs, tmp_path):
    bag = tmp_path / 'bag'
    trigger = tmp_path / 'start-uav7'
    pub = procs.start([sys.executable, '-c', PUBLISHER, str(trigger)], 'publisher')
    assert wait_until(lambda: 'published mission' in _log(pub), 30.0), _log(pub)
    rec = procs.start(['bash', os.path.join(ROOT, 'scripts', 'record.sh'), str(bag), '--uavs', '3'], 'record',
                      env={'CPF_RECORDER': 'python'})
    def recording(topics):
        log = _log(rec)
        return all(f'recording {t}' in log for t in topics)
    assert wait_until(lambda: recording(['/cpf/state', '/cpf/mission', '/uav1/gamma']), 60.0), _log(rec) + _log(pub)
    trigger.touch()  # now an agent appears, late: the recorder must discover it
    assert wait_until(lambda: recording(['/uav7/gamma']), 60.0), _log(rec) + _log(pub)
    assert wait_until(lambda: _log(rec).count(' msgs: ') >= 2, 30.0), _log(rec)
    assert rec.poll() is None, _log(rec)
    procs.stop(rec, sig=signal.SIGINT, timeout=15.0)
    assert rec.returncode == 0, _log(rec)
    log = _log(rec)
    assert 'closed' in log and '/not/recorded' not in log
    procs.stop(pub)

    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['version'] == 9
    assert all(f.endswith('.mcap') for f in meta['relative_file_paths'])
    tm = {x['topic_metadata']['name']: x for x in meta['topics_with_message_count']}
    assert set(tm) == {'/cpf/state', '/cpf/mission', '/uav1/gamma', '/uav7/gamma'}
    qos = {t: x['topic_metadata']['offered_qos_profiles'] for t, x in tm.items()}
    assert qos['/cpf/mission'][0]['durability'] == 'transient_local'
    assert qos['/uav1/gamma'][0]['reliability'] == 'best_effort'
    assert qos['/cpf/state'][0]['reliability'] == 'reliable'
    assert qos['/cpf/state'][0]['durability'] == 'volatile'

    r = subprocess.run([sys.executable, '-c', CHECKER, str(bag)], capture_output=True, text=True,
                       env=_bag_free_env(), cwd=str(tmp_path), timeout=120)
    assert r.returncode == 0, r.stderr + r.stdout
    got = json.loads(r.stdout.strip().splitlines()[-1])['topics']
    assert set(got) == set(tm)
    for topic, d in got.items():
        assert d['decoded'] == d['count'] == tm[topic]['message_count'], topic   # every message decodes
        assert d['fmt'] == 'MSG', topic                                          # ros2msg definitions embedded
        assert d['hash'] == tm[topic]['topic_metadata']['type_description_hash'], topic
    # plausible contents: the latched mission arrived once although published before the recorder
    assert got['/cpf/mission']['count'] == 1
    assert (got['/cpf/mission']['name'], got['/cpf/mission']['revision'], got['/cpf/mission']['v_end']) == \
        ('record-test', 7, 3.0)
    st = got['/cpf/state']
    assert st['count'] >= 20
    assert st['steps'] == sorted(st['steps']) and len(set(st['steps'])) == len(st['steps'])
    assert st['tensions'] == pytest.approx([3.776, 4.776, 5.776])
    # same publisher and rate: the best-effort gamma count is close to the state count; the late
    # agent starts after the recorder had state messages
    assert got['/uav1/gamma']['count'] >= 0.8 * st['count']
    g7 = got['/uav7/gamma']
    assert g7['count'] >= 1 and g7['uav_id'] == 7
    assert g7['steps'] == sorted(g7['steps']) and g7['steps'][0] > st['steps'][0]

    hashes = _type_hashes()
    for topic, d in got.items():
        assert d['hash'] == hashes[d['type']], topic
        assert d['hash'].startswith('RIHS01_')


@pytest.mark.parametrize('args,match', [
    ([], 'missing the output directory'),
    (['{tmp}/b', '--duration', 'abc'], 'positive number'),
    (['{tmp}/b', '--topics', 'relative'], "absolute names"),
    (['{tmp}/b', '--bogus'], 'unknown option'),
    (['{tmp}'], 'exists already'),
])
def test_record_sh_rejects_bad_arguments(tmp_path, args, match):
    args = [a.format(tmp=tmp_path) for a in args]
    r = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'record.sh')] + args, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert match in r.stderr


def test_record_duration_closes_an_empty_bag(tmp_path):
    """--duration stops it by itself; with nothing published the bag is still a valid rosbag2."""
    bag = tmp_path / 'empty'
    r = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'record.sh'), str(bag), '--topics', '/cpf/nothing',
                        '--duration', '1.5'], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, CPF_RECORDER='python'))
    assert r.returncode == 0, r.stderr
    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 0 and meta['storage_identifier'] == 'mcap'


def test_record_help():
    r = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'record.sh'), '--help'], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0 and 'record.sh DIR' in r.stdout and '--duration' in r.stdout


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_record_stops_cleanly_on_signal(procs, tmp_path, sig):
    bag = tmp_path / 'sig'
    rec = procs.start(['bash', os.path.join(ROOT, 'scripts', 'record.sh'), str(bag), '--topics', '/cpf/nothing'],
                      'record', env={'CPF_RECORDER': 'python'})
    assert wait_until(lambda: '[record] ready' in _log(rec), 60.0), _log(rec)
    procs.stop(rec, sig=sig, timeout=15.0)
    assert rec.returncode == 0, _log(rec)
    assert 'closed' in _log(rec)
    assert (bag / 'metadata.yaml').exists()

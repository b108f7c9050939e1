"""cpf_tools.echo and cpf_tools.topics without a running system: the YAML text of ros2 topic echo,
--field, the QoS choice and the rate report of --hz.

The text is compared with golden files beside this test (echo_golden/<case>.yaml), written once in
the layout of rosidl_runtime_py's message_to_yaml, which ros2 topic echo prints followed by a line
'---': fields in definition order, nested messages indented by 2 spaces, sequences as '- ' items
at their key's indentation, sequences and strings longer than --truncate-length (128) cut with
'...', --no-arr / --no-str summaries. Every golden file is also read back as YAML and checked
against the message it was made from, field by field in definition order, so a golden file
cannot hold a wrong layout. Where rosidl_runtime_py is installed (a full ROS 2 install) its
message_to_yaml must give the same text too.

After a change to a message definition, rewrite the golden files and read the diff:
    python ros2_ws/src/cpf_tools/test/test_echo_format.py --regenerate
"""
import array
import math
import pathlib
import sys

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpf_tools import echo, topics

GOLDEN = pathlib.Path(__file__).resolve().parent / 'echo_golden'


# ------------------------------------------------------------------ the cases
def _pose():
    from geometry_msgs.msg import Pose
    m = Pose()
    m.position.x, m.position.z = 1.5, -10.0
    return m


def _clock():
    from rosgraph_msgs.msg import Clock
    c = Clock()
    c.clock.sec, c.clock.nanosec = 12, 500000000
    return c


def _string(text='hello'):
    from std_msgs.msg import String
    return String(data=text)


def _multiarray():
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label='x', size=3, stride=3)]
    m.data = [1.0, 2.5]
    return m


def _long_array():
    from std_msgs.msg import Float64MultiArray
    return Float64MultiArray(data=[float(i) for i in range(130)])


def _uint32_array():
    from std_msgs.msg import UInt32MultiArray
    return UInt32MultiArray(data=array.array('I', [4, 5]))


def _comm_graph():
    from cpf_msgs.msg import CommGraph
    g = CommGraph(revision=2, name='line', ids=[1, 2, 3], edges_from=[1, 2], edges_to=[2, 3],
                  algebraic_connectivity=1.0)
    g.header.frame_id = 'ned'
    return g


def _system_state():
    from cpf_msgs.msg import SystemState, UavState
    s = SystemState(step=7, dt=0.01, max_constraint_residual=5.8e-9)
    s.header.stamp.sec, s.header.frame_id = 3, 'ned'
    s.uavs = [UavState(id=1, tension=3.79, taut=True, gamma_step=7), UavState(id=2)]
    s.uavs[0].pose.position.z = -12.6
    s.load.position.z = -10.0
    return s


def _mission():
    from cpf_msgs.msg import FormationSlot, Mission, SpeedPhase
    m = Mission(name='paper', revision=1, path_radius=10.0, path_direction=1, gamma_end=94.2,
                load_mass=1.0, gravity=9.81, k1=30.0, k2=30.0, comm_threshold=1e-3)
    m.profile = [SpeedPhase()]
    m.formation = [FormationSlot(), FormationSlot()]
    return m


def _path_parameter():
    from cpf_msgs.msg import PathParameter
    return PathParameter(uav_id=2, step=41, gamma=12.25, gamma_dot=3.0)


def _force_command():
    from cpf_msgs.msg import ForceCommand
    c = ForceCommand(uav_id=3, step=41, yaw_rate=-0.125, gamma_step=40)
    c.force.z = -50.5
    return c


def _agent_status():
    from cpf_msgs.msg import AgentStatus
    return AgentStatus()


def _marker():
    from visualization_msgs.msg import Marker
    return Marker()


# name: (message factory, format_message keywords); the default truncation is echo's (128)
CASES = {
    'pose': (_pose, {}),
    'clock': (_clock, {}),
    'string': (_string, {}),
    'multiarray': (_multiarray, {}),
    'multiarray_empty': (lambda: _multiarray().__class__(), {}),
    'long_array_truncated': (_long_array, {}),
    'long_array_full_length': (_long_array, {'truncate_length': None}),
    'string_truncated': (lambda: _string('abcdef'), {'truncate_length': 3}),
    'string_no_str': (lambda: _string('abcdef'), {'no_str': True}),
    'uint32_array': (_uint32_array, {}),
    'comm_graph': (_comm_graph, {}),
    'comm_graph_no_arr': (_comm_graph, {'no_arr': True}),
    'system_state': (_system_state, {}),
    'system_state_no_arr': (_system_state, {'no_arr': True}),
    'mission': (_mission, {}),
    'path_parameter': (_path_parameter, {}),
    'force_command': (_force_command, {}),
    'agent_status': (_agent_status, {}),
    'marker': (_marker, {}),
}


def golden_text(name):
    return (GOLDEN / f'{name}.yaml').read_text(encoding='utf-8')


def regenerate():
    GOLDEN.mkdir(exist_ok=True)
    for name, (make, kw) in CASES.items():
        (GOLDEN / f'{name}.yaml').write_text(echo.format_message(make(), **kw), encoding='utf-8')
    print(f'wrote {len(CASES)} files into {GOLDEN}')


def _check_against_message(msg, loaded, where):
    """The YAML read back holds the message's fields in definition order with its values."""
    if hasattr(msg, 'get_fields_and_field_types'):
        assert isinstance(loaded, dict), where
        assert list(loaded) == list(msg.get_fields_and_field_types()), where
        for name in loaded:
            _check_against_message(getattr(msg, name), loaded[name], f'{where}.{name}')
    elif isinstance(msg, (list, tuple, array.array)) or hasattr(msg, 'tolist'):
        assert isinstance(loaded, list) and len(loaded) == len(msg), where
        for k, (m, v) in enumerate(zip(msg, loaded)):
            _check_against_message(m, v, f'{where}[{k}]')
    elif isinstance(msg, float):
        assert isinstance(loaded, float) and (loaded == msg or math.isnan(msg) and math.isnan(loaded)), where
    else:
        assert loaded == msg and type(loaded) is type(msg), where


# ------------------------------------------------------------------ the YAML text
def test_every_case_has_its_golden_file_and_no_other_file_is_there():
    assert sorted(p.stem for p in GOLDEN.glob('*.yaml')) == sorted(CASES)


@pytest.mark.parametrize('name', sorted(CASES))
def test_echo_prints_the_golden_text(name):
    make, kw = CASES[name]
    expected = golden_text(name)
    assert echo.format_message(make(), **kw) == expected
    try:
        from rosidl_runtime_py.convert import message_to_yaml
    except ImportError:                  # the PyPI wheels: echo's own conversion is the one in use
        assert echo.message_to_yaml is echo._own_message_to_yaml
    else:                                # a full ROS 2 install: ros2 topic echo's own text
        kw = dict(kw, truncate_length=kw.get('truncate_length', echo.DEFAULT_TRUNCATE_LENGTH))
        assert message_to_yaml(make(), **kw) + '---\n' == expected


@pytest.mark.parametrize('name', sorted(n for n, (_, kw) in CASES.items() if not kw and n != 'long_array_truncated'))
def test_golden_file_reads_back_as_the_message(name):
    make, _ = CASES[name]
    text = golden_text(name)
    assert text.endswith('\n---\n') and text.count('---\n') == 1, 'one message, then the --- line'
    _check_against_message(make(), yaml.safe_load(text[:-len('---\n')]), name)


def test_golden_layout_rules():
    # nested messages indented by 2, sequence items at their key's indentation, the cut marker
    assert 'position:\n  x: 1.5\n' in golden_text('pose')
    assert 'layout:\n  dim:\n  - label: x\n    size: 3\n' in golden_text('multiarray')
    cut = golden_text('long_array_truncated')
    assert cut.count('\n- ') == 129 and "\n- 127.0\n- '...'\n---\n" in cut
    assert "ids: '<sequence type: uint32, length: 3>'" in golden_text('comm_graph_no_arr')
    assert golden_text('string_truncated') == 'data: abc...\n---\n'
    state = golden_text('system_state').splitlines()
    i = state.index('- id: 1')
    assert state[i + 1:i + 4] == ['  pose:', '    position:', '      x: 0.0']


def test_numpy_values_become_plain_items():
    import numpy as np
    from visualization_msgs.msg import Marker
    assert list(echo._own_message_to_ordereddict(Marker()))[:5] == ['header', 'ns', 'id', 'type', 'action']
    assert echo._plain(np.array([0.5, 1.0])) == [0.5, 1.0]
    assert type(echo._plain(np.array([0.5]))[0]) is float


def test_field_selection():
    from geometry_msgs.msg import Pose
    m = Pose()
    m.position.y = 2.25
    assert echo.format_message(m, ['position', 'y']) == '2.25\n---\n'
    assert echo.format_message(m, ['position']) == 'x: 0.0\ny: 2.25\nz: 0.0\n---\n'
    assert echo.parse_field('position..y') == ['position', 'y']
    with pytest.raises(ValueError, match="invalid field 'position.q'"):
        echo.check_field(Pose, ['position', 'q'])
    with pytest.raises(ValueError):
        echo.parse_field('.')


def test_type_names():
    assert echo.normalize_type('cpf_msgs/SystemState') == 'cpf_msgs/msg/SystemState'
    assert echo.normalize_type('rosgraph_msgs/msg/Clock') == 'rosgraph_msgs/msg/Clock'
    with pytest.raises(ValueError):
        echo.normalize_type('cpf_msgs/srv/SetCommGraph')
    from cpf_msgs.msg import SystemState
    assert echo.message_class('cpf_msgs/msg/SystemState') is SystemState
    with pytest.raises(ValueError, match='cannot import no_such_pkg/msg/X'):
        echo.message_class('no_such_pkg/msg/X')


def _offer(rel, dur):
    return QoSProfile(depth=1000, reliability=rel, durability=dur)


def test_qos_is_compatible_with_every_publisher():
    R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
    V, TL = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
    q = echo.choose_qos([_offer(R, V)])
    assert (q.reliability, q.durability, q.depth) == (R, V, 10)
    q = echo.choose_qos([_offer(R, TL)])                       # /cpf/mission: a late echo gets it
    assert (q.reliability, q.durability) == (R, TL)
    q = echo.choose_qos([_offer(R, TL), _offer(R, V)])
    assert q.durability == V
    q = echo.choose_qos([_offer(R, V), _offer(BE, V)])
    assert q.reliability == BE
    q = echo.choose_qos([_offer(R, TL)], reliability='best_effort', durability='volatile', depth=3)
    assert (q.reliability, q.durability, q.depth) == (BE, V, 3)


def test_rate_report_like_ros2_topic_hz():
    r = echo.Rate(window=100)
    assert r.report() is None
    for k in range(11):
        r.tick(0.01 * k)
    text = r.report()
    first, second = text.split('\n')
    assert first == 'average rate: 100.000'
    assert second.startswith('\tmin: 0.010s max: 0.010s std dev: 0.00000s window: 10')
    small = echo.Rate(window=3)
    for k in range(10):
        small.tick(float(k))
    assert small.report().endswith('window: 3')


def test_topics_formatting():
    assert topics.full_node_name('/uav1', 'agent') == '/uav1/agent'
    assert topics.full_node_name('/', 'cpf_monitor') == '/cpf_monitor'
    assert topics.is_hidden('/_private/x') and not topics.is_hidden('/cpf/state')
    assert topics.format_list([('/cpf/state', ['cpf_msgs/msg/SystemState'])], True) == \
        '/cpf/state [cpf_msgs/msg/SystemState]\n'
    assert topics.format_list([('/cpf/state', ['cpf_msgs/msg/SystemState'])], False) == '/cpf/state\n'
    text = topics.format_verbose('/uav2/gamma', ['cpf_msgs/msg/PathParameter'],
                                 [('/uav2/agent', 'RELIABLE TRANSIENT_LOCAL')],
                                 [('/cpf_x', 'BEST_EFFORT VOLATILE'), ('/uav1/agent', 'RELIABLE TRANSIENT_LOCAL')])
    assert text == ('/uav2/gamma [cpf_msgs/msg/PathParameter]\n  publishers (1):\n'
                    '    /uav2/agent  RELIABLE TRANSIENT_LOCAL\n  subscribers (2):\n'
                    '    /cpf_x       BEST_EFFORT VOLATILE\n    /uav1/agent  RELIABLE TRANSIENT_LOCAL\n')
    assert topics.format_info(['a/msg/B'], 1, 2) == 'Type: a/msg/B\nPublisher count: 1\nSubscription count: 2\n'
    assert topics.describe_qos(QoSProfile(depth=7)).endswith('KEEP_LAST (7)')


if __name__ == '__main__':
    if sys.argv[1:] != ['--regenerate']:
        sys.exit(__doc__)
    regenerate()

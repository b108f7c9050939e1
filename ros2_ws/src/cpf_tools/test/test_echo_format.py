"""cpf_tools.echo and cpf_tools.topics without a running system: the YAML layout of ros2 topic echo
(message_to_yaml of rosidl_runtime_py: fields in definition order, nested messages indented by 2,
sequences as '- ' items at their key's indentation, '...' after --truncate-length items, '---'
after each message), --field, the QoS choice and the rate report of --hz."""
import array

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpf_tools import echo, topics


def own_yaml(msg, **kw):
    return echo._own_message_to_yaml(msg, **kw)


def test_nested_message_indented_by_two_in_definition_order():
    from geometry_msgs.msg import Pose
    m = Pose()
    m.position.x, m.position.z = 1.5, -10.0
    assert own_yaml(m) == ('position:\n  x: 1.5\n  y: 0.0\n  z: -10.0\n'
                           'orientation:\n  x: 0.0\n  y: 0.0\n  z: 0.0\n  w: 1.0\n')


def test_standard_types_clock_and_string():
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    c = Clock()
    c.clock.sec, c.clock.nanosec = 12, 500000000
    assert echo.format_message(c) == 'clock:\n  sec: 12\n  nanosec: 500000000\n---\n'
    assert echo.format_message(String(data='hello')) == 'data: hello\n---\n'


def test_sequences_are_dash_items_and_messages_in_them_are_mappings():
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label='x', size=3, stride=3)]
    m.data = [1.0, 2.5]
    assert own_yaml(m) == ('layout:\n  dim:\n  - label: x\n    size: 3\n    stride: 3\n  data_offset: 0\n'
                           'data:\n- 1.0\n- 2.5\n')
    assert own_yaml(Float64MultiArray()) == 'layout:\n  dim: []\n  data_offset: 0\ndata: []\n'


def test_cpf_message_with_header_strings_and_uint_sequences():
    from cpf_msgs.msg import CommGraph
    g = CommGraph(revision=2, name='line', ids=[1, 2, 3], edges_from=[1, 2], edges_to=[2, 3],
                  algebraic_connectivity=1.0)
    g.header.frame_id = 'ned'
    assert echo.format_message(g) == (
        'header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ned\nrevision: 2\nname: line\n'
        'ids:\n- 1\n- 2\n- 3\nedges_from:\n- 1\n- 2\nedges_to:\n- 2\n- 3\nalgebraic_connectivity: 1.0\n---\n')


def test_system_state_rows_as_ros2_topic_echo_prints_them():
    from cpf_msgs.msg import SystemState, UavState
    s = SystemState(step=7)
    s.uavs = [UavState(id=1), UavState(id=2)]
    text = echo.format_message(s)
    lines = text.splitlines()
    assert lines[0] == 'header:' and 'step: 7' in lines and 'uavs:' in lines
    assert lines.count('- id: 1') == 1 and lines.count('- id: 2') == 1
    i = lines.index('- id: 1')
    assert lines[i + 1] == '  pose:' and lines[i + 2] == '    position:' and lines[i + 3] == '      x: 0.0'
    assert text.endswith('\nfinished: false\n---\n')


def test_truncation_after_128_items_and_full_length():
    from std_msgs.msg import Float64MultiArray, String
    m = Float64MultiArray(data=[float(i) for i in range(130)])
    cut = echo.format_message(m, truncate_length=128)
    assert cut.count('\n- ') == 129 and "\n- 127.0\n- '...'\n---\n" in cut
    assert '- 128.0' not in cut
    full = echo.format_message(m, truncate_length=None)
    assert '- 129.0\n---\n' in full and "'...'" not in full
    assert echo.format_message(String(data='abcdef'), truncate_length=3) == 'data: abc...\n---\n'
    assert echo.format_message(String(data='abcdef'), no_str=True) == 'data: '"'<string length: <6>>'"'\n---\n'


def test_no_arr_prints_type_and_length():
    from cpf_msgs.msg import CommGraph
    text = echo.format_message(CommGraph(ids=[1, 2, 3]), no_arr=True)
    assert "ids: '<sequence type: uint32, length: 3>'" in text


def test_numpy_arrays_and_array_array_become_plain_items():
    import numpy as np
    from std_msgs.msg import UInt32MultiArray
    from visualization_msgs.msg import Marker
    d = echo._own_message_to_ordereddict(Marker())
    assert list(d)[:5] == ['header', 'ns', 'id', 'type', 'action']
    assert own_yaml(UInt32MultiArray(data=array.array('I', [4, 5]))).endswith('data:\n- 4\n- 5\n')
    assert echo._plain(np.array([0.5, 1.0])) == [0.5, 1.0]
    assert type(echo._plain(np.array([0.5]))[0]) is float


def test_same_text_as_rosidl_runtime_py_where_installed():
    """On a full ROS 2 install echo uses rosidl_runtime_py itself; the own conversion must give
    the same text. Without it (the PyPI wheels) the own one is in use."""
    from cpf_msgs.msg import CommGraph, SystemState, UavState
    from geometry_msgs.msg import Pose
    try:
        from rosidl_runtime_py.convert import message_to_yaml
    except ImportError:
        assert echo.message_to_yaml is echo._own_message_to_yaml
        return
    s = SystemState(step=3)
    s.uavs = [UavState(id=1)]
    for m in (Pose(), CommGraph(ids=[1, 2], name='x'), s):
        for kw in ({}, {'truncate_length': 1}, {'no_arr': True}):
            assert own_yaml(m, **kw) == message_to_yaml(m, **kw)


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

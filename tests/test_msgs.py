"""cpf_msgs: every type round-trips, resolves by its type-name string across processes, and the
service works between two processes."""
import importlib
import textwrap

import pytest

import rclpy
from rclpy.serialization import deserialize_message, serialize_message

from cpf_testutil import wait_until

pytestmark = pytest.mark.system

MSG_TYPES = ['SystemState', 'UavState', 'LoadState', 'ForceCommand', 'PathParameter',
             'AgentStatus', 'Mission', 'CommGraph', 'SpeedPhase', 'FormationSlot']


def _sample(name):
    m = importlib.import_module('cpf_msgs.msg')
    msg = getattr(m, name)()
    # fill every field with a distinguishable value
    for field, typ in msg.get_fields_and_field_types().items():
        cur = getattr(msg, field)
        if typ in ('double', 'float'):
            setattr(msg, field, 1.25 + len(field))
        elif typ.startswith(('uint', 'int')) and not typ.startswith('sequence'):
            setattr(msg, field, len(field) % 7 + 1)
        elif typ == 'boolean':
            setattr(msg, field, True)
        elif typ == 'string':
            setattr(msg, field, f'value-of-{field}')
        elif typ == 'sequence<uint32>':
            setattr(msg, field, [1, 2, 3])
        elif typ == 'sequence<double>':
            setattr(msg, field, [0.5, -1.5])
        elif typ == 'sequence<boolean>':
            setattr(msg, field, [True, False])
        elif typ == 'cpf_msgs/UavState' or typ.startswith('sequence<cpf_msgs/'):
            inner = typ[len('sequence<'):-1] if typ.startswith('sequence') else typ
            setattr(msg, field, [_sample(inner.split('/')[1]), _sample(inner.split('/')[1])])
        elif typ.startswith('cpf_msgs/'):
            setattr(msg, field, _sample(typ.split('/')[1]))
        elif typ == 'std_msgs/Header':
            cur.frame_id = 'ned'
            cur.stamp.sec = 12
            cur.stamp.nanosec = 340000000
        elif typ == 'geometry_msgs/Pose':
            cur.position.x, cur.position.y, cur.position.z = 1.0, -2.0, -10.0
            cur.orientation.w = 0.5
            cur.orientation.x = 0.5
        elif typ in ('geometry_msgs/Vector3', 'geometry_msgs/Point'):
            cur.x, cur.y, cur.z = 0.1, 0.2, 0.3
        elif typ == 'geometry_msgs/Quaternion':
            cur.x, cur.y, cur.z, cur.w = 0.5, -0.5, 0.5, 0.5
        elif typ == 'sequence<geometry_msgs/Point>':
            from geometry_msgs.msg import Point
            setattr(msg, field, [Point(x=1.0, y=2.0, z=-3.0)])
        else:
            raise AssertionError(f'test does not know how to fill {name}.{field}: {typ}')
    return msg


@pytest.mark.parametrize('name', MSG_TYPES)
def test_round_trip(name):
    msg = _sample(name)
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg
    # and a default message differs from the filled one, so the comparison is meaningful
    assert type(msg)() != msg


def test_streamed_messages_start_with_header():
    from cpf_msgs import msg as m
    for name in ['SystemState', 'ForceCommand', 'PathParameter', 'AgentStatus', 'Mission', 'CommGraph']:
        fields = list(getattr(m, name).get_fields_and_field_types().items())
        assert fields[0] == ('header', 'std_msgs/Header'), name


def test_constants_upper_case():
    from cpf_msgs.msg import AgentStatus, Mission, SystemState
    assert (Mission.PATH_CIRCLE, Mission.PATH_LINE, Mission.PATH_LEMNISCATE, Mission.PATH_SPLINE) == (0, 1, 2, 3)
    assert SystemState.MODE_LOCKSTEP != SystemState.MODE_REALTIME
    assert AgentStatus.STATE_RUNNING == 1


def test_srv_round_trip():
    from cpf_msgs.srv import SetCommGraph
    req = SetCommGraph.Request(preset='line', edges_from=[1, 2], edges_to=[2, 3])
    assert deserialize_message(serialize_message(req), SetCommGraph.Request) == req
    res = SetCommGraph.Response(accepted=False, reason='graph is not connected: {3} unreachable')
    res.graph.ids = [1, 2, 3]
    assert deserialize_message(serialize_message(res), SetCommGraph.Response) == res


PUBLISHER = textwrap.dedent('''
    import rclpy, time
    from cpf_msgs.msg import SystemState, UavState
    rclpy.init()
    n = rclpy.create_node('cpf_test_pub')
    pub = n.create_publisher(SystemState, '/cpf/test_state', 10)
    k = 0
    deadline = time.monotonic() + 30
    while rclpy.ok() and time.monotonic() < deadline:
        m = SystemState(step=k)
        m.header.frame_id = 'ned'
        m.uavs = [UavState(id=i + 1, tension=3.776) for i in range(3)]
        pub.publish(m)
        k += 1
        time.sleep(0.05)
''')


def test_cross_process_by_type_name(procs):
    """A subscriber that knows only the type string, as `ros2 topic echo` resolves it."""
    from rclpy.node import Node
    procs.python(PUBLISHER, 'publisher')
    rclpy.init()
    try:
        node = Node('cpf_test_echo')
        # resolve the type from the graph, then import it by name
        def discovered():
            rclpy.spin_once(node, timeout_sec=0.05)
            return dict(node.get_topic_names_and_types()).get('/cpf/test_state')
        types = wait_until(discovered, 20.0, step=0.0)
        assert types == ['cpf_msgs/msg/SystemState']
        pkg, _, name = types[0].split('/')
        cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
        got = []
        node.create_subscription(cls, '/cpf/test_state', got.append, 10)
        def received():
            rclpy.spin_once(node, timeout_sec=0.05)
            return len(got) >= 3
        assert wait_until(received, 20.0, step=0.0)
        assert [u.id for u in got[-1].uavs] == [1, 2, 3]
        assert got[-1].uavs[0].tension == pytest.approx(3.776)
        assert got[-1].step > got[0].step
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


SERVER = textwrap.dedent('''
    import rclpy
    from cpf_msgs.srv import SetCommGraph
    rclpy.init()
    n = rclpy.create_node('cpf_test_server')
    def cb(req, res):
        res.accepted = req.preset == 'ring'
        res.reason = 'accepted' if res.accepted else 'unknown preset ' + repr(req.preset)
        res.graph.ids = [1, 2, 3]
        return res
    n.create_service(SetCommGraph, '/cpf/test_set_comm_graph', cb)
    try:
        rclpy.spin(n)
    except KeyboardInterrupt:
        pass
''')


def test_service_between_processes(procs):
    from cpf_msgs.srv import SetCommGraph
    procs.python(SERVER, 'server')
    rclpy.init()
    try:
        node = rclpy.create_node('cpf_test_client')
        cli = node.create_client(SetCommGraph, '/cpf/test_set_comm_graph')
        assert cli.wait_for_service(timeout_sec=20.0)
        for preset, ok in [('ring', True), ('bogus', False)]:
            # A reply is lost if the server answers before it has discovered this client's reply
            # reader (ros2/rmw_fastrtps#842; a fresh-clone CI run of 89adb89 waited 10 s for one).
            # This server has no state, so the request is simply sent again, up to 6 times.
            for _ in range(6):
                fut = cli.call_async(SetCommGraph.Request(preset=preset))
                rclpy.spin_until_future_complete(node, fut, timeout_sec=5.0)
                if fut.done():
                    break
                cli.remove_pending_request(fut)
            assert fut.done(), f'no reply to {preset!r} in 6 requests of 5 s'
            res = fut.result()
            assert res.accepted is ok
            assert list(res.graph.ids) == [1, 2, 3]
        assert 'bogus' in res.reason
        node.destroy_node()
    finally:
        rclpy.try_shutdown()

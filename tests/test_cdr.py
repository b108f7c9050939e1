"""cpf_core.cdr against rclpy's own serialisation: byte for byte, field by field."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from rclpy.serialization import deserialize_message, serialize_message

from cpf_core import cdr
from cpf_msgs.msg import ForceCommand, PathParameter, SystemState, UavState
from rosgraph_msgs.msg import Clock

_KIND = {'uint32': 'u32', 'int32': 'i32', 'uint64': 'u64', 'double': 'f64', 'uint8': 'u8',
         'boolean': 'bool', 'string': 'string'}


def _flatten(msg_cls, prefix=''):
    """[(name, kind)] of a message class from its rosidl introspection, nested types expanded."""
    import importlib
    out = []
    for name, typ in msg_cls.get_fields_and_field_types().items():
        if typ in _KIND:
            out.append((prefix + name, _KIND[typ]))
        elif typ.startswith('sequence<'):
            out.append((prefix + name, 'seq:' + typ[9:-1]))
        else:
            pkg, sub = typ.split('/')
            mod = importlib.import_module(f'{pkg}.msg')
            out += _flatten(getattr(mod, sub), f'{prefix}{name}.')
    return out


def _schema_names(schema):
    return [(n, 'seq:cpf_msgs/UavState' if isinstance(k, tuple) else k) for n, k in schema]


@pytest.mark.parametrize('cls, schema', [(SystemState, cdr.SYSTEM_STATE), (UavState, cdr.UAV_STATE),
                                         (ForceCommand, cdr.FORCE_COMMAND),
                                         (PathParameter, cdr.PATH_PARAMETER), (Clock, cdr.CLOCK)])
def test_schema_mirrors_the_message_definition(cls, schema):
    assert _schema_names(schema) == _flatten(cls)


def _same_bytes(ours: bytes, theirs: bytes, schema, frame: str, count: int = 0):
    """Equal length and equal bytes everywhere but in the alignment padding, whose content CDR
    leaves unspecified (Fast CDR leaves whatever its buffer held; cdr writes zeros)."""
    entries, size = cdr.layout(schema, len(frame.encode()), count)
    assert len(ours) == len(theirs) == 4 + size
    used = np.zeros(len(ours), dtype=bool)
    used[:4] = True
    for _, kind, off in entries:
        width = 4 + len(frame.encode()) + 1 if kind == 'string' else cdr._PRIM[kind][0]
        used[4 + off:4 + off + width] = True
    a, b = np.frombuffer(ours, np.uint8), np.frombuffer(theirs, np.uint8)
    np.testing.assert_array_equal(a[used], b[used])
    assert not a[~used].any(), 'cdr writes zero padding'


def _random_state(rng, n, frame='ned'):
    """(kwargs for SystemStateCodec.encode, the same state as an rclpy SystemState)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True) if n else 1
    kw = dict(stamp_ns=int(rng.integers(0, 2 ** 40)), step=int(rng.integers(0, 2 ** 62)),
              dt=float(rng.uniform(1e-4, 1)), mode=int(rng.integers(0, 2)),
              ids=np.arange(1, n + 1), p=rng.normal(size=(n, 3)) * 50, q=q, v=rng.normal(size=(n, 3)),
              w=rng.normal(size=(n, 3)), cable_force=rng.normal(size=(n, 3)), tension=rng.uniform(0, 9, n),
              residual=rng.uniform(0, 1e-6, n), thrust=rng.uniform(0, 40, n),
              commanded_force=rng.normal(size=(n, 3)), taut=rng.random(n) < 0.5,
              stale=rng.random(n) < 0.5, saturated=rng.random(n) < 0.5, load_p=rng.normal(size=3),
              load_v=rng.normal(size=3), load_a=rng.normal(size=3),
              counters=tuple(int(c) for c in rng.integers(0, 2 ** 32, 9)), max_residual=float(rng.random()),
              external_force=rng.normal(size=(n, 3)), load_external_force=rng.normal(size=3),
              gamma_step=rng.integers(0, 2 ** 62, n).astype(np.uint64),
              latency=rng.integers(0, 2 ** 32, n).astype(np.uint32), age=rng.integers(0, 2 ** 32, n).astype(np.uint32),
              fault=rng.integers(0, 4, n).astype(np.uint8), released=rng.random(n) < 0.5,
              released_at=rng.uniform(-1, 100, n), finished=bool(rng.random() < 0.5),
              on_ground=rng.random(n) < 0.5, normal_force=rng.uniform(0, 50, n),
              contact_events=rng.integers(0, 2 ** 32, n).astype(np.uint32), load_on_ground=bool(rng.random() < 0.5),
              load_sliding=bool(rng.random() < 0.5), load_normal_force=float(rng.uniform(0, 10)),
              load_friction_force=rng.normal(size=3), load_contact_events=int(rng.integers(0, 2 ** 32)),
              wind=rng.normal(size=(n, 3)), drag_force=rng.normal(size=(n, 3)), load_wind=rng.normal(size=3),
              load_drag_force=rng.normal(size=3), load_q=rng.normal(size=4), load_w=rng.normal(size=3),
              frame_id=frame)
    m = SystemState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(kw['stamp_ns'], 1_000_000_000)
    m.header.frame_id = frame
    m.step, m.dt, m.mode = kw['step'], kw['dt'], kw['mode']
    for i in range(n):
        u = UavState(id=i + 1)
        pos, ori = u.pose.position, u.pose.orientation
        pos.x, pos.y, pos.z = kw['p'][i]
        ori.x, ori.y, ori.z, ori.w = kw['q'][i]
        for name, key in (('velocity', 'v'), ('angular_velocity', 'w'), ('cable_force', 'cable_force'),
                          ('commanded_force', 'commanded_force'), ('external_force', 'external_force'),
                          ('wind', 'wind'), ('drag_force', 'drag_force')):
            vec = getattr(u, name)
            vec.x, vec.y, vec.z = kw[key][i]
        u.tension, u.constraint_residual, u.thrust = (float(kw[k][i]) for k in ('tension', 'residual', 'thrust'))
        u.taut, u.command_stale, u.command_saturated = (bool(kw[k][i]) for k in ('taut', 'stale', 'saturated'))
        u.gamma_step = int(kw['gamma_step'][i])
        u.command_latency, u.command_age = int(kw['latency'][i]), int(kw['age'][i])
        u.fault, u.released, u.released_at = int(kw['fault'][i]), bool(kw['released'][i]), float(kw['released_at'][i])
        u.on_ground, u.normal_force = bool(kw['on_ground'][i]), float(kw['normal_force'][i])
        u.contact_events = int(kw['contact_events'][i])
        m.uavs.append(u)
    for name, key in (('position', 'load_p'), ('velocity', 'load_v'), ('acceleration', 'load_a'),
                      ('external_force', 'load_external_force'), ('wind', 'load_wind'),
                      ('drag_force', 'load_drag_force')):
        vec = getattr(m.load, name)
        vec.x, vec.y, vec.z = kw[key]
    o = m.load.orientation
    o.x, o.y, o.z, o.w = kw['load_q']
    w = m.load.angular_velocity
    w.x, w.y, w.z = kw['load_w']
    m.load.on_ground, m.load.sliding = kw['load_on_ground'], kw['load_sliding']
    m.load.normal_force, m.load.contact_events = kw['load_normal_force'], kw['load_contact_events']
    f = m.load.friction_force
    f.x, f.y, f.z = kw['load_friction_force']
    (m.slack_transitions, m.rejected_commands, m.saturated_commands, m.stale_commands, m.late_commands,
     m.paced_steps, m.model_breaks, m.rejected_faults, m.contact_events) = kw['counters']
    m.max_constraint_residual = kw['max_residual']
    m.finished = kw['finished']
    return kw, m


@pytest.mark.parametrize('n', [0, 1, 2, 3, 5, 12, 24])
@pytest.mark.parametrize('frame', ['ned', '', 'map', 'a_longer_frame'])
def test_system_state_encode_is_rclpy_serialisation(n, frame):
    rng = np.random.default_rng(1000 + n + len(frame))
    kw, m = _random_state(rng, n, frame)
    raw = cdr.SystemStateCodec().encode(**kw)
    _same_bytes(raw, serialize_message(m), cdr.SYSTEM_STATE, frame, n)
    back = deserialize_message(raw, SystemState)
    assert back == m


@pytest.mark.parametrize('n', [0, 1, 3, 7, 24])
@pytest.mark.parametrize('frame', ['ned', '', 'odom12'])
def test_system_state_decode_matches_rclpy(n, frame):
    rng = np.random.default_rng(2000 + n)
    kw, m = _random_state(rng, n, frame)
    codec = cdr.SystemStateCodec()
    s = codec.decode(serialize_message(m))
    assert (s.stamp_ns, s.frame_id, s.step, s.dt, s.mode, s.n) == (
        kw['stamp_ns'], frame, kw['step'], kw['dt'], kw['mode'], n)
    for key in ('ids', 'p', 'q', 'v', 'w', 'cable_force', 'tension', 'residual', 'thrust',
                'commanded_force', 'taut', 'stale', 'saturated', 'load_p', 'load_v', 'load_a',
                'external_force', 'load_external_force', 'gamma_step', 'latency', 'age', 'fault', 'released',
                'released_at', 'on_ground', 'normal_force', 'contact_events', 'load_on_ground', 'load_sliding',
                'load_normal_force', 'load_friction_force', 'load_contact_events', 'wind', 'drag_force',
                'load_wind', 'load_drag_force', 'load_q', 'load_w'):
        np.testing.assert_array_equal(getattr(s, key), np.asarray(kw[key]).reshape(np.shape(getattr(s, key))),
                                      err_msg=key)
    assert s.counters == kw['counters'] and s.max_residual == kw['max_residual']
    assert s.finished == kw['finished']
    assert codec.peek(serialize_message(m)) == (kw['stamp_ns'], kw['step'])
    if n:
        assert s.index_of(n) == n - 1 and s.index_of(n + 1) == -1


def test_a_state_is_decoded_once_for_every_copy_of_its_bytes():
    """The composed agents' nodes each receive their own copy of a state: equal bytes share the
    newest decode; other bytes are decoded anew."""
    rng = np.random.default_rng(4)
    raws = [serialize_message(_random_state(rng, 3)[1]) for _ in range(2)]
    codec = cdr.SystemStateCodec()
    first = codec.decode(raws[0])
    copy = bytes(bytearray(raws[0]))
    assert copy is not raws[0] and cdr.SystemStateCodec().decode(copy) is first
    other = codec.decode(raws[1])
    assert other is not first and other.step == deserialize_message(raws[1], SystemState).step
    again = codec.decode(copy)                     # no longer the newest: decoded anew, the same values
    assert again is not first and again.step == first.step and np.array_equal(again.p, first.p)


def test_a_point_mass_state_carries_the_identity_attitude():
    """LoadState.orientation of a state encoded without a load attitude (a point mass): the
    identity, as rclpy's default Quaternion; angular_velocity 0."""
    kw, _ = _random_state(np.random.default_rng(5), 3, 'ned')
    del kw['load_q'], kw['load_w']
    back = deserialize_message(cdr.SystemStateCodec().encode(**kw), SystemState)
    o, w = back.load.orientation, back.load.angular_velocity
    assert (o.x, o.y, o.z, o.w, w.x, w.y, w.z) == (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def test_system_state_decode_rejects_bad_bytes():
    codec = cdr.SystemStateCodec()
    _, m = _random_state(np.random.default_rng(3), 3)
    raw = serialize_message(m)
    with pytest.raises(cdr.CdrError, match='truncated|expected'):
        codec.decode(raw[:-40])
    with pytest.raises(cdr.CdrError, match='encapsulation'):
        codec.decode(b'\x00\x00\x00\x00' + raw[4:])
    with pytest.raises(cdr.CdrError, match='too short'):
        codec.decode(raw[:10])
    with pytest.raises(cdr.CdrError, match='frame_id'):
        codec.decode(raw[:12] + struct.pack('<I', 10 ** 6) + raw[16:])
    huge = bytearray(raw)
    count_at = codec._layout(3, 0).count_at
    struct.pack_into('<I', huge, count_at, 2 ** 31)
    with pytest.raises(cdr.CdrError, match='cannot hold'):
        codec.decode(bytes(huge))


@pytest.mark.parametrize('frame', ['', 'n', 'ned', 'abcd', 'abcdefg', 'abcdefgh', 'a' * 13])
def test_small_messages_match_rclpy(frame):
    rng = np.random.default_rng(len(frame))
    f = rng.normal(size=3)
    cmd = ForceCommand(uav_id=7, step=2 ** 40 + 3, yaw_rate=-0.25, gamma_step=2 ** 40 + 4)
    cmd.header.stamp.sec, cmd.header.stamp.nanosec, cmd.header.frame_id = 12, 345, frame
    cmd.force.x, cmd.force.y, cmd.force.z = f
    vals = (12, 345, 7, 2 ** 40 + 3, *f, -0.25, 2 ** 40 + 4)
    raw = cdr.FORCE_COMMAND_CODEC.encode(vals, frame)
    _same_bytes(raw, serialize_message(cmd), cdr.FORCE_COMMAND, frame)
    assert deserialize_message(raw, ForceCommand) == cmd
    assert cdr.FORCE_COMMAND_CODEC.decode(serialize_message(cmd)) == (frame, vals)
    g = PathParameter(uav_id=2, step=99, gamma=1.5, gamma_dot=-2.0, load_bias_x=0.25, load_bias_y=-0.5,
                      load_bias_z=1e-3)
    g.header.stamp.sec, g.header.frame_id = 3, frame
    gvals = (3, 0, 2, 99, 1.5, -2.0, 0.25, -0.5, 1e-3)
    graw = cdr.PATH_PARAMETER_CODEC.encode(gvals, frame)
    _same_bytes(graw, serialize_message(g), cdr.PATH_PARAMETER, frame)
    assert deserialize_message(graw, PathParameter) == g
    assert cdr.PATH_PARAMETER_CODEC.decode(serialize_message(g)) == (frame, gvals)


def test_small_message_rejects_truncated():
    raw = cdr.FORCE_COMMAND_CODEC.encode((1, 2, 3, 4, 0.0, 0.0, 0.0, 0.0, 4))
    with pytest.raises(cdr.CdrError, match='ForceCommand: .* expected at least'):
        cdr.FORCE_COMMAND_CODEC.decode(raw[:-8])


@pytest.mark.parametrize('ns', [0, 1, 999_999_999, 1_000_000_000, 123 * 10 ** 9 + 456])
def test_clock(ns):
    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(ns, 1_000_000_000)
    assert cdr.encode_clock(ns) == serialize_message(c)

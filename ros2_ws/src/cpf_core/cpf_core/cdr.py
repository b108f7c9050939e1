"""Fast CDR encoding and decoding of the streamed messages, without building rclpy message objects.

Why: rclpy turns a nested message into one Python object per sub-message (one per UAV, pose,
vector, ... of a ``cpf_msgs/SystemState``), and every agent reads the whole state every step, so
building, serialising and deserialising those objects bounded the lockstep speed
(docs/architecture.md, "The per-step messages as bytes"; the measured costs are in
bench/profile_notes.md, 2026-12-13).

This module writes and reads the bytes that the RMW would produce: plain CDR (XCDR1) with the
4-byte encapsulation header, primitives aligned to their size relative to the end of that
header. ``rclpy.Publisher.publish(bytes)`` sends such bytes as they are, and a subscription
created with ``raw=True`` hands them over undecoded. The bytes are the standard serialisation of
the standard types: every ordinary subscriber (``ros2 topic echo``, rosbag2, a typed rclpy
subscription) sees normal messages. tests/test_cdr.py checks this module against
``rclpy.serialization`` byte for byte and field by field.

Pure Python + numpy (no rclpy), so that the nodes stay thin wrappers.

Layouts are computed from a schema that mirrors the .msg files (a test keeps them in step) and
cached per (frame_id length, sequence length, byte order): a SystemState of N UAVs is decoded
with one numpy gather per primitive type, whatever N.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

# primitive -> (size and alignment [bytes], struct code)
_PRIM = {'bool': (1, '?'), 'u8': (1, 'B'), 'i32': (4, 'i'), 'u32': (4, 'I'), 'u64': (8, 'Q'),
         'f64': (8, 'd')}
ENCAPSULATION_LE = b'\x00\x01\x00\x00'     # CDR_LE
_ENCAPSULATIONS = {b'\x00\x01': '<'}   # CDR_LE (what every RMW on x86/ARM writes); CDR_BE is refused


class CdrError(ValueError):
    """The bytes are not a serialised message of the expected type (the text says why)."""


def _vec(prefix: str, axes: str = 'xyz') -> list:
    return [(f'{prefix}.{a}', 'f64') for a in axes]


HEADER = [('header.stamp.sec', 'i32'), ('header.stamp.nanosec', 'u32'), ('header.frame_id', 'string')]

# cpf_msgs/UavState, field order of UavState.msg
UAV_STATE = ([('id', 'u32')] + _vec('pose.position') + _vec('pose.orientation', 'xyzw')
             + _vec('velocity') + _vec('angular_velocity') + _vec('cable_force')
             + [('tension', 'f64'), ('taut', 'bool'), ('constraint_residual', 'f64'), ('thrust', 'f64')]
             + _vec('commanded_force') + [('command_stale', 'bool'), ('command_saturated', 'bool')]
             + _vec('external_force') + [('gamma_step', 'u64'), ('command_latency', 'u32'),
                                         ('command_age', 'u32'), ('fault', 'u8'), ('released', 'bool'),
                                         ('released_at', 'f64'), ('on_ground', 'bool'),
                                         ('normal_force', 'f64'), ('contact_events', 'u32')]
             + _vec('wind') + _vec('drag_force'))

# cpf_msgs/SystemState (the sequence of UavState is expanded to the count given to the layout)
SYSTEM_STATE = (HEADER + [('step', 'u64'), ('dt', 'f64'), ('mode', 'u8'), ('uavs', ('seq', UAV_STATE))]
                + _vec('load.position') + _vec('load.velocity') + _vec('load.acceleration')
                + _vec('load.external_force')
                + [('load.on_ground', 'bool'), ('load.sliding', 'bool'), ('load.normal_force', 'f64')]
                + _vec('load.friction_force') + [('load.contact_events', 'u32')]
                + _vec('load.wind') + _vec('load.drag_force')
                + _vec('load.orientation', 'xyzw') + _vec('load.angular_velocity')
                + [('slack_transitions', 'u32'), ('rejected_commands', 'u32'),
                   ('saturated_commands', 'u32'), ('stale_commands', 'u32'), ('late_commands', 'u32'),
                   ('paced_steps', 'u32'), ('model_breaks', 'u32'), ('rejected_faults', 'u32'),
                   ('contact_events', 'u32'), ('max_constraint_residual', 'f64'),
                   ('finished', 'bool')])

FORCE_COMMAND = (HEADER + [('uav_id', 'u32'), ('step', 'u64')] + _vec('force')
                 + [('yaw_rate', 'f64'), ('gamma_step', 'u64')])
PATH_PARAMETER = HEADER + [('uav_id', 'u32'), ('step', 'u64'), ('gamma', 'f64'), ('gamma_dot', 'f64'),
                           ('load_bias_x', 'f64'), ('load_bias_y', 'f64'), ('load_bias_z', 'f64')]
CLOCK = [('clock.sec', 'i32'), ('clock.nanosec', 'u32')]


def layout(schema, frame_id_len: int = 0, count: int = 0):
    """[(name, primitive, payload offset)] and the payload size of one message.

    frame_id_len: bytes of header.frame_id without the NUL; count: length of the (one) sequence.
    A 'string' entry stands for its uint32 length (offset) followed by the characters; a
    sequence for its uint32 count ('<name>.size') followed by its elements ('<name>[i].<field>').
    """
    out = []
    pos = 0

    def walk(fields, prefix):
        nonlocal pos
        for name, kind in fields:
            if kind == 'string':
                pos += (-pos) % 4
                out.append((prefix + name, 'string', pos))
                pos += 4 + frame_id_len + 1
            elif isinstance(kind, tuple):
                pos += (-pos) % 4
                out.append((prefix + name + '.size', 'u32', pos))
                pos += 4
                for i in range(count):
                    walk(kind[1], f'{prefix}{name}[{i}].')
            else:
                size = _PRIM[kind][0]
                pos += (-pos) % size
                out.append((prefix + name, kind, pos))
                pos += size
    walk(schema, '')
    return out, pos


def _split(raw) -> tuple[str, int, bytes]:
    """(byte order, frame_id length, frame_id) of a message that starts with std_msgs/Header."""
    if len(raw) < 16:
        raise CdrError(f'{len(raw)} bytes: too short for a message with a header')
    e = _ENCAPSULATIONS.get(bytes(raw[0:2]))
    if e is None:
        raise CdrError(f'unsupported CDR encapsulation {bytes(raw[0:4]).hex()}')
    (slen,) = struct.unpack_from(e + 'I', raw, 12)
    if slen < 1 or 16 + slen > len(raw) or raw[15 + slen] != 0:
        raise CdrError('malformed header.frame_id')
    return e, slen - 1, bytes(raw[16:15 + slen])


class MessageCodec:
    """struct-based codec of a message with a header and no sequence (ForceCommand, PathParameter).

    decode(raw) -> (frame_id, values): the values in schema order, the frame_id excluded.
    encode(values, frame_id) -> bytes, the inverse."""

    def __init__(self, schema, name: str):
        self.schema = schema
        self.name = name
        self.names = [n for n, k in schema if k != 'string']
        self._structs = {}

    def _struct(self, e: str, flen: int) -> struct.Struct:
        key = (e, flen)
        s = self._structs.get(key)
        if s is None:
            entries, size = layout(self.schema, flen)
            fmt, pos = [e, '4x'], 0
            for _, kind, off in entries:
                if off > pos:
                    fmt.append(f'{off - pos}x')
                if kind == 'string':
                    fmt.append(f'I{flen + 1}s')
                    pos = off + 4 + flen + 1
                else:
                    fmt.append(_PRIM[kind][1])
                    pos = off + _PRIM[kind][0]
            s = self._structs[key] = struct.Struct(''.join(fmt))
        return s

    def decode(self, raw) -> tuple[str, tuple]:
        e, flen, frame = _split(raw)
        s = self._struct(e, flen)
        if len(raw) < s.size:
            raise CdrError(f'{self.name}: {len(raw)} bytes, expected at least {s.size}')
        v = s.unpack_from(raw)
        # v = sec, nanosec, strlen, frame bytes, rest...
        return frame.decode('utf-8', 'replace'), (v[0], v[1]) + v[4:]

    def encode(self, values, frame_id: str = 'ned') -> bytes:
        f = frame_id.encode()
        s = self._struct('<', len(f))
        return ENCAPSULATION_LE + s.pack(values[0], values[1], len(f) + 1, f + b'\0', *values[2:])[4:]


FORCE_COMMAND_CODEC = MessageCodec(FORCE_COMMAND, 'ForceCommand')
PATH_PARAMETER_CODEC = MessageCodec(PATH_PARAMETER, 'PathParameter')
_CLOCK = struct.Struct('<4siI')


def encode_clock(ns: int) -> bytes:
    """rosgraph_msgs/Clock for a time of ns nanoseconds."""
    return _CLOCK.pack(ENCAPSULATION_LE, ns // 1_000_000_000, ns % 1_000_000_000)


def stamp_ns(sec: int, nanosec: int) -> int:
    return int(sec) * 1_000_000_000 + int(nanosec)


# ---------------------------------------------------------------------------- SystemState
# per-UAV columns of StateArrays, in the order of UAV_F64_FIELDS
UAV_F64_FIELDS = [n for n, k in UAV_STATE if k == 'f64']          # 33 doubles
UAV_BOOL_FIELDS = [n for n, k in UAV_STATE if k == 'bool']        # taut, command_stale, command_saturated, released, on_ground
LOAD_FIELDS = [n for n, k in SYSTEM_STATE if n.startswith('load.') and k == 'f64']
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])   # LoadState.orientation of a point mass
MODE_LOCKSTEP, MODE_REALTIME = 0, 1        # SystemState.MODE_*
COUNTER_FIELDS = ['slack_transitions', 'rejected_commands', 'saturated_commands', 'stale_commands',
                  'late_commands', 'paced_steps', 'model_breaks', 'rejected_faults', 'contact_events']


@dataclass
class StateArrays:
    """A cpf_msgs/SystemState as arrays (units and frames as in SystemState.msg / UavState.msg)."""
    stamp_ns: int                 # header.stamp [ns of sim time]
    frame_id: str
    step: int
    dt: float                     # [s]
    mode: int                     # SystemState.MODE_*
    ids: np.ndarray               # (N,) uint32
    p: np.ndarray                 # (N, 3) position [m, ned]
    q: np.ndarray                 # (N, 4) orientation body(FRD) -> ned, x y z w
    v: np.ndarray                 # (N, 3) [m/s, ned]
    w: np.ndarray                 # (N, 3) body rates [rad/s, FRD]
    cable_force: np.ndarray       # (N, 3) [N, ned]
    tension: np.ndarray           # (N,) [N]
    residual: np.ndarray          # (N,) [m]
    thrust: np.ndarray            # (N,) [N]
    commanded_force: np.ndarray   # (N, 3) [N, ned]
    taut: np.ndarray              # (N,) bool
    stale: np.ndarray             # (N,) bool
    saturated: np.ndarray         # (N,) bool
    load_p: np.ndarray            # (3,) [m, ned]
    load_v: np.ndarray            # (3,) [m/s, ned]
    load_a: np.ndarray            # (3,) [m/s^2, ned]
    counters: tuple               # slack_transitions, rejected, saturated, stale, late, paced, model_breaks, rejected_faults, contact_events [count]
    max_residual: float           # [m]
    external_force: np.ndarray = None       # (N, 3) push on each UAV [N, ned] (scenario disturbance:)
    load_external_force: np.ndarray = None  # (3,) push on the load [N, ned]
    gamma_step: np.ndarray = None           # (N,) uint64: newest gamma tag of each UAV
    latency: np.ndarray = None              # (N,) uint32 command_latency [steps]
    age: np.ndarray = None                  # (N,) uint32 command_age [steps]
    fault: np.ndarray = None                # (N,) uint8 UavState.FAULT_*
    released: np.ndarray = None             # (N,) bool: the hook has released
    released_at: np.ndarray = None          # (N,) [s sim] when; -1 while attached
    finished: bool = False                  # the last state of the run
    on_ground: np.ndarray = None            # (N,) bool: the UAV rests on the ground
    normal_force: np.ndarray = None         # (N,) [N] the ground's normal force on each UAV
    contact_events: np.ndarray = None       # (N,) uint32 touchdowns and lift-offs of each UAV
    load_on_ground: bool = False            # the load rests on the ground
    load_sliding: bool = False              # ... and slides
    load_normal_force: float = 0.0          # [N]
    load_friction_force: np.ndarray = None  # (3,) [N, ned]
    load_contact_events: int = 0            # touchdowns and lift-offs of the load
    wind: np.ndarray = None                 # (N, 3) the air's velocity at each UAV [m/s, ned] (scenario wind:)
    drag_force: np.ndarray = None           # (N, 3) the air's force on each UAV [N, ned]
    load_wind: np.ndarray = None            # (3,) the air's velocity at the load [m/s, ned]
    load_drag_force: np.ndarray = None      # (3,) the air's force on the load [N, ned]
    load_q: np.ndarray = None               # (4,) a rigid load's attitude body(FRD) -> ned, x y z w (identity: a point mass)
    load_w: np.ndarray = None               # (3,) its body rates [rad/s, FRD]

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def stamp(self) -> float:
        """header.stamp [s]."""
        return self.stamp_ns * 1e-9

    @property
    def realtime(self) -> bool:
        """mode == SystemState.MODE_REALTIME (1); else lockstep (0)."""
        return self.mode == MODE_REALTIME

    def index_of(self, uav_id: int) -> int:
        """Row of UAV uav_id, or -1."""
        hit = np.nonzero(self.ids == uav_id)[0]
        return int(hit[0]) if len(hit) else -1


class _StateLayout:
    def __init__(self, flen: int, n: int, e: str):
        entries, self.size = layout(SYSTEM_STATE, flen, n)
        off = {name: o for name, _, o in entries}
        self.e, self.n, self.flen = e, n, flen
        self.f64 = np.array([[off[f'uavs[{i}].{f}'] // 8 for f in UAV_F64_FIELDS] for i in range(n)],
                            dtype=np.intp).reshape(n, len(UAV_F64_FIELDS))
        self.bools = np.array([[off[f'uavs[{i}].{f}'] + 4 for f in UAV_BOOL_FIELDS] for i in range(n)],
                              dtype=np.intp).reshape(n, len(UAV_BOOL_FIELDS))
        self.ids = np.array([off[f'uavs[{i}].id'] // 4 for i in range(n)], dtype=np.intp)
        self.load = np.array([off[f] // 8 for f in LOAD_FIELDS], dtype=np.intp)
        self.counters = np.array([off[f] // 4 for f in COUNTER_FIELDS], dtype=np.intp)
        self.step = off['step'] // 8
        self.dt = off['dt'] // 8
        self.mode = off['mode'] + 4
        self.max_res = off['max_constraint_residual'] // 8
        self.finished = off['finished'] + 4
        self.gamma_step = np.array([off[f'uavs[{i}].gamma_step'] // 8 for i in range(n)], dtype=np.intp)
        self.latency = np.array([off[f'uavs[{i}].command_latency'] // 4 for i in range(n)], dtype=np.intp)
        self.age = np.array([off[f'uavs[{i}].command_age'] // 4 for i in range(n)], dtype=np.intp)
        self.fault = np.array([off[f'uavs[{i}].fault'] + 4 for i in range(n)], dtype=np.intp)
        self.uav_events = np.array([off[f'uavs[{i}].contact_events'] // 4 for i in range(n)], dtype=np.intp)
        self.load_flags = np.array([off['load.on_ground'] + 4, off['load.sliding'] + 4], dtype=np.intp)
        self.load_events = off['load.contact_events'] // 4
        self.count_at = off['uavs.size'] + 4
        for name, kind, o in entries:      # the layout's premise: every primitive is aligned
            assert kind == 'string' or o % _PRIM[kind][0] == 0, name
        # the words of the padded buffer (payload + padding to a multiple of 8)
        self.words = (self.size + 7) // 8
        self._template = None

    def template(self, frame: bytes, ids) -> np.ndarray:
        if self._template is None or self._template_key != (frame, tuple(ids)):
            buf = np.zeros(4 + 8 * self.words, dtype=np.uint8)
            buf[:4] = np.frombuffer(ENCAPSULATION_LE, np.uint8)
            struct.pack_into('<I', buf, 12, len(frame) + 1)
            buf[16:16 + len(frame)] = np.frombuffer(frame, np.uint8)
            struct.pack_into('<I', buf, self.count_at, self.n)
            buf[4:].view('<u4')[self.ids] = np.asarray(ids, dtype=np.uint32)
            self._template, self._template_key = buf, (frame, tuple(ids))
        return self._template


class SystemStateCodec:
    """cpf_msgs/SystemState <-> bytes, with layouts cached per (frame_id length, N, byte order)."""

    # (bytes, StateArrays) of the newest decode in this process, shared by every codec: the
    # in-process loop hands one state's bytes object to every agent, which then decodes it once
    # (a node's messages are new objects each, which this never matches)
    _newest = (None, None)

    def __init__(self):
        self._layouts = {}

    def _layout(self, flen: int, n: int, e: str = '<') -> _StateLayout:
        key = (flen, n, e)
        lay = self._layouts.get(key)
        if lay is None:
            if len(self._layouts) > 64:
                self._layouts.clear()
            lay = self._layouts[key] = _StateLayout(flen, n, e)
        return lay

    def encode(self, *, stamp_ns: int, step: int, dt: float, mode: int, ids, p, q, v, w, cable_force,
               tension, residual, thrust, commanded_force, taut, stale, saturated, load_p, load_v,
               load_a, counters, max_residual: float, external_force=None, load_external_force=None,
               gamma_step=None, latency=None, age=None, fault=None, released=None, released_at=None,
               finished: bool = False, frame_id: str = 'ned', on_ground=None, normal_force=None,
               contact_events=None, load_on_ground: bool = False, load_sliding: bool = False,
               load_normal_force: float = 0.0, load_friction_force=None, load_contact_events: int = 0,
               wind=None, drag_force=None, load_wind=None, load_drag_force=None, load_q=None,
               load_w=None) -> bytes:
        """The serialised SystemState (little endian); arrays as in StateArrays, counters clipped to
        uint32 (missing trailing ones: 0); the pushes, the wind and the drag default to zero, gamma_step,
        latency, age and fault to 0, released to false and released_at to -1, the ground contact
        fields to false and 0."""
        n = len(ids)
        frame = frame_id.encode()
        lay = self._layout(len(frame), n)
        buf = lay.template(frame, ids).copy()
        struct.pack_into('<iI', buf, 4, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        body = buf[4:]
        f64 = body.view('<f8')
        if n:
            ext = np.zeros((n, 3)) if external_force is None else external_force
            rel_at = np.full(n, -1.0) if released_at is None else released_at
            z3 = np.zeros((n, 3))
            f64[lay.f64] = np.column_stack((p, q, v, w, cable_force, tension, residual, thrust, commanded_force,
                                            ext, rel_at, np.zeros(n) if normal_force is None else normal_force,
                                            z3 if wind is None else wind, z3 if drag_force is None else drag_force))
            no = np.zeros(n, dtype=bool)
            buf[lay.bools] = np.column_stack((taut, stale, saturated, no if released is None else released,
                                              no if on_ground is None else on_ground))
            if fault is not None:
                buf[lay.fault] = fault
            if gamma_step is not None:
                body.view('<u8')[lay.gamma_step] = gamma_step
            u4 = body.view('<u4')
            if latency is not None:
                u4[lay.latency] = latency
            if age is not None:
                u4[lay.age] = np.minimum(age, 0xFFFFFFFF)
            if contact_events is not None:
                u4[lay.uav_events] = np.minimum(contact_events, 0xFFFFFFFF)
        f64[lay.load] = np.concatenate((load_p, load_v, load_a,
                                        np.zeros(3) if load_external_force is None else load_external_force,
                                        (float(load_normal_force),),
                                        np.zeros(3) if load_friction_force is None else load_friction_force,
                                        np.zeros(3) if load_wind is None else load_wind,
                                        np.zeros(3) if load_drag_force is None else load_drag_force,
                                        _IDENTITY if load_q is None else load_q,
                                        np.zeros(3) if load_w is None else load_w))
        buf[lay.load_flags] = (bool(load_on_ground), bool(load_sliding))
        body.view('<u4')[lay.load_events] = min(int(load_contact_events), 0xFFFFFFFF)
        buf[lay.finished] = bool(finished)
        f64[lay.dt] = dt
        f64[lay.max_res] = max_residual
        body.view('<u8')[lay.step] = step
        buf[lay.mode] = mode
        counts = [min(int(c), 0xFFFFFFFF) for c in counters]
        body.view('<u4')[lay.counters] = counts + [0] * (len(COUNTER_FIELDS) - len(counts))
        return buf[:4 + lay.size].tobytes()

    def decode(self, raw) -> StateArrays:
        """StateArrays of a serialised SystemState; CdrError if the bytes cannot be one. The same
        bytes as the newest decode's give that decode's StateArrays (``_newest``): the same object
        (the single-process loop hands every agent one), or equal bytes in another object (the
        composed agents' nodes each receive their own copy of a state): a decode is a function of
        the bytes, bytes cannot change, and no reader writes into a decoded state."""
        newest_raw, newest = SystemStateCodec._newest
        if raw is newest_raw or (type(raw) is bytes and raw == newest_raw):
            return newest
        out = self._decode(raw)
        if type(raw) is bytes:
            SystemStateCodec._newest = (raw, out)
        return out

    def _decode(self, raw) -> StateArrays:
        e, flen, frame = _split(raw)
        pre = self._layout(flen, 0, e)
        if len(raw) < pre.count_at + 4:
            raise CdrError(f'SystemState: {len(raw)} bytes, truncated before the UAV count')
        (n,) = struct.unpack_from(e + 'I', raw, pre.count_at)
        if 4 + pre.size + n * 150 > len(raw) + 8:       # cheap bound (a UavState is >= 220 bytes)
            raise CdrError(f'SystemState: {len(raw)} bytes cannot hold {n} UAVs')
        lay = self._layout(flen, n, e)
        if len(raw) < 4 + lay.size:
            raise CdrError(f'SystemState: {len(raw)} bytes, expected {4 + lay.size} for {n} UAVs')
        words = (len(raw) - 4) // 8
        f64 = np.frombuffer(raw, dtype=e + 'f8', count=words, offset=4)
        u4 = np.frombuffer(raw, dtype=e + 'u4', count=(len(raw) - 4) // 4, offset=4)
        u1 = np.frombuffer(raw, dtype=np.uint8)
        cols = f64[lay.f64]
        flags = u1[lay.bools] != 0
        sec, nsec = struct.unpack_from(e + 'iI', raw, 4)
        (step,) = struct.unpack_from(e + 'Q', raw, 4 + 8 * lay.step)
        load = f64[lay.load]
        return StateArrays(
            stamp_ns=sec * 1_000_000_000 + nsec, frame_id=frame.decode('utf-8', 'replace'), step=step,
            dt=float(f64[lay.dt]), mode=int(u1[lay.mode]), ids=u4[lay.ids].astype(np.uint32),
            p=cols[:, 0:3], q=cols[:, 3:7], v=cols[:, 7:10], w=cols[:, 10:13], cable_force=cols[:, 13:16],
            tension=cols[:, 16], residual=cols[:, 17], thrust=cols[:, 18], commanded_force=cols[:, 19:22],
            taut=flags[:, 0], stale=flags[:, 1], saturated=flags[:, 2],
            load_p=load[0:3], load_v=load[3:6], load_a=load[6:9],
            counters=tuple(int(c) for c in u4[lay.counters]), max_residual=float(f64[lay.max_res]),
            external_force=cols[:, 22:25], load_external_force=load[9:12],
            gamma_step=np.frombuffer(raw, dtype=e + 'u8', count=words, offset=4)[lay.gamma_step].astype(np.uint64),
            latency=u4[lay.latency].astype(np.uint32), age=u4[lay.age].astype(np.uint32),
            fault=u1[lay.fault].copy(), released=flags[:, 3], released_at=cols[:, 25],
            finished=bool(u1[lay.finished]), on_ground=flags[:, 4], normal_force=cols[:, 26],
            contact_events=u4[lay.uav_events].astype(np.uint32), load_on_ground=bool(u1[lay.load_flags[0]]),
            load_sliding=bool(u1[lay.load_flags[1]]), load_normal_force=float(load[12]),
            load_friction_force=load[13:16], load_contact_events=int(u4[lay.load_events]),
            wind=cols[:, 27:30], drag_force=cols[:, 30:33], load_wind=load[16:19], load_drag_force=load[19:22],
            load_q=load[22:26], load_w=load[26:29])

    def peek(self, raw) -> tuple[int, int]:
        """(stamp_ns, step) only, for observers that sample the stream."""
        e, flen, _ = _split(raw)
        lay = self._layout(flen, 0, e)
        sec, nsec = struct.unpack_from(e + 'iI', raw, 4)
        (step,) = struct.unpack_from(e + 'Q', raw, 4 + 8 * lay.step)
        return sec * 1_000_000_000 + nsec, step

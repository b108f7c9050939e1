#!/usr/bin/env python3
"""Micro-costs of rclpy messaging that bound the lockstep step (for profile_notes.md).

    python bench/ros_costs.py [--round-trips 400] [--sizes 3,12,24]

1. In one process, no peers: building a cpf_msgs/SystemState for N UAVs in Python as the sim
   does (UavState/Pose/Vector3 objects), serialize_message and deserialize_message of it, and of
   one UavState (what a per-UAV state topic would carry); CDR size.
2. Round trip between two processes (this one and an echo child): publish a message, the echo
   node republishes it, time until it is back; for the executor (EventsExecutor or
   SingleThreadedExecutor, both sides, spin_once loops as the nodes use), the QoS (reliable or
   best effort, keep_last 10) and the message (PathParameter, SystemState N=3, N=24).
3. The CPU that one received message costs a subscriber process (raw PathParameter at 1 kHz,
   EventsExecutor, time.process_time of the receiving process per message), and what
   Publisher.publish costs the sender: every message a node takes or sends per step is paid at
   this price.
Part 1 also times cpf_core.cdr, the byte codec the nodes use instead of message objects.
Prints tables, writes bench/results/ros_costs.json. Asserts nothing.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import _common

import rclpy
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

from cpf_core import cdr
from cpf_core.ros.spin import make_executor, spin
from cpf_msgs.msg import LoadState, PathParameter, SystemState, UavState


def qos(reliable):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def build_state(n, k=0):
    """A SystemState as cpf_sim.sim_node.SimNode.state_msg builds it (same object structure)."""
    def v3(v):
        return Vector3(x=v[0], y=v[1], z=v[2])
    uavs = []
    for i in range(n):
        p = [1.0 + i, 2.0, -10.0]
        uavs.append(UavState(
            id=i + 1, pose=Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
            velocity=v3([0.1, 0.2, 0.3]), angular_velocity=v3([0.0, 0.0, 0.1]), cable_force=v3([1.0, 2.0, 3.0]),
            tension=3.7, taut=True, constraint_residual=1e-10, thrust=40.0,
            commanded_force=v3([0.0, 0.0, -40.0]), command_stale=False, command_saturated=False))
    return SystemState(header=Header(frame_id='ned'), step=k, dt=0.01, mode=0, uavs=uavs,
                       load=LoadState(position=Point(x=0.0, y=0.0, z=-7.0), velocity=v3([0.0, 0.0, 0.0]),
                                      acceleration=v3([0.0, 0.0, 0.0])))


def cdr_state_kwargs(n):
    """The arguments of cpf_core.cdr.SystemStateCodec.encode for N UAVs (as the sim passes them)."""
    import numpy as np
    z = np.zeros((n, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return dict(stamp_ns=123_450_000_000, step=12345, dt=0.01, mode=0, ids=np.arange(1, n + 1),
                p=z + 1.0, q=q, v=z + 0.1, w=z, cable_force=z + 2.0, tension=np.full(n, 3.7),
                residual=np.full(n, 1e-10), thrust=np.full(n, 40.0), commanded_force=z - 40.0,
                taut=np.ones(n, bool), stale=np.zeros(n, bool), saturated=np.zeros(n, bool),
                load_p=np.zeros(3), load_v=np.zeros(3), load_a=np.zeros(3), counters=(0, 0, 0, 0),
                max_residual=1e-10)


def timeit(fn, reps):
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best.append((time.perf_counter() - t0) / reps)
    return min(best) * 1e6, statistics.median(best) * 1e6


def part1(sizes):
    rows = []
    for n in sizes:
        reps = max(20, 2000 // n)
        b = timeit(lambda: build_state(n), reps)
        m = build_state(n)
        raw = serialize_message(m)
        s = timeit(lambda: serialize_message(m), reps)
        d = timeit(lambda: deserialize_message(raw, SystemState), reps)
        kw = cdr_state_kwargs(n)
        codec = cdr.SystemStateCodec()
        raw_c = codec.encode(**kw)
        assert deserialize_message(raw_c, SystemState).step == kw['step']
        rows.append({'n': n, 'bytes': len(raw), 'build_us': b[0], 'serialize_us': s[0], 'deserialize_us': d[0],
                     'all_agents_deserialize_ms': n * d[0] / 1e3,
                     'cdr_encode_us': timeit(lambda: codec.encode(**kw), reps)[0],
                     'cdr_decode_us': timeit(lambda: codec.decode(raw_c), reps)[0]})
    # the same numbers as one flat float64[] (std_msgs/Float64MultiArray): 25 doubles per UAV
    from std_msgs.msg import Float64MultiArray
    flat = []
    for n in sizes:
        reps = max(50, 4000 // n)
        vals = [0.1 * k for k in range(25 * n + 9)]
        fm = Float64MultiArray(data=vals)
        rawf = serialize_message(fm)
        flat.append({'n': n, 'bytes': len(rawf), 'build_us': timeit(lambda: Float64MultiArray(data=vals), reps)[0],
                     'serialize_us': timeit(lambda: serialize_message(fm), reps)[0],
                     'deserialize_us': timeit(lambda: deserialize_message(rawf, Float64MultiArray), reps)[0]})
    for r, fr in zip(rows, flat):
        r['flat'] = fr
    u = build_state(1).uavs[0]
    raw = serialize_message(u)
    us = {'bytes': len(raw), 'serialize_us': timeit(lambda: serialize_message(u), 2000)[0],
          'deserialize_us': timeit(lambda: deserialize_message(raw, UavState), 2000)[0]}
    pp = PathParameter(uav_id=1, step=1, gamma=1.0, gamma_dot=0.5)
    rawp = serialize_message(pp)
    ps = {'bytes': len(rawp), 'serialize_us': timeit(lambda: serialize_message(pp), 2000)[0],
          'deserialize_us': timeit(lambda: deserialize_message(rawp, PathParameter), 2000)[0]}
    return rows, us, ps


def subscriber_child(name, msg_cls, topic, callback, until=lambda: False):
    """The body of a subscriber child process: one raw subscription (reliable, keep_last 10) on
    an EventsExecutor; prints 'ready', then spins until until() or the parent stops it."""
    rclpy.init()
    node = rclpy.create_node(name)
    node.create_subscription(msg_cls, topic, callback, qos(True), raw=True)
    ex = make_executor('events')
    ex.add_node(node)
    print('ready', flush=True)
    try:
        spin(ex, until=until, timeout=0.1)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 (the parent stops it; exit quietly)
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def sink_main():
    """A subscriber that only counts: raw SystemState on /cpf_bench/fan."""
    subscriber_child('cpf_bench_sink', SystemState, '/cpf_bench/fan', lambda m: None)


def counter_main(count: int):
    """Subscriber child of receive_cost(): raw PathParameter on /cpf_bench/rx, decoded with
    cpf_core.cdr as an agent does; prints its CPU time per message once `count` arrived."""
    got = []
    t = {}

    def cb(raw):
        cdr.PATH_PARAMETER_CODEC.decode(raw)
        if not got:
            t['cpu0'] = time.process_time()
        got.append(1)
    deadline = time.monotonic() + 120
    subscriber_child('cpf_bench_rx', PathParameter, '/cpf_bench/rx', cb,
                     until=lambda: len(got) >= count or time.monotonic() > deadline)
    n = len(got) - 1
    cpu = time.process_time() - t['cpu0'] if got else 0.0
    print(f'cpu_us_per_msg {1e6 * cpu / max(n, 1):.1f} {n}', flush=True)


def receive_cost(count=5000, period=0.001):
    """CPU per received message in a subscriber process, and Publisher.publish time in this one."""
    child = subprocess.Popen([sys.executable, __file__, '--counter', str(count)], stdout=subprocess.PIPE, text=True)
    node = rclpy.create_node('cpf_bench_tx')
    pub = node.create_publisher(PathParameter, '/cpf_bench/rx', qos(True))
    try:
        assert child.stdout.readline().strip() == 'ready'
        t0 = time.monotonic()
        while pub.get_subscription_count() < 1 and time.monotonic() - t0 < 30:
            time.sleep(0.05)
        time.sleep(0.5)
        raw = cdr.PATH_PARAMETER_CODEC.encode((1, 0, 1, 0, 0.0, 0.0))
        pubs = []
        for k in range(count + 50):
            t = time.perf_counter()
            pub.publish(raw)
            pubs.append(time.perf_counter() - t)
            time.sleep(period)
        line = child.communicate(timeout=60)[0].split()
        pubs.sort()
        return {'messages': int(line[2]), 'rx_cpu_us_per_msg': float(line[1]), 'rate_hz': 1.0 / period,
                'publish_median_us': 1e6 * pubs[len(pubs) // 2], 'publish_p90_us': 1e6 * pubs[int(0.9 * len(pubs))]}
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        node.destroy_node()


def publish_fanout(counts=(0, 1, 4), n=3, reps=300):
    """Time of Publisher.publish(SystemState N) [us] against the number of subscriber processes."""
    out = []
    node = rclpy.create_node('cpf_bench_fan')
    pub = node.create_publisher(SystemState, '/cpf_bench/fan', qos(True))
    msg = build_state(n)
    children = []
    try:
        for k in counts:
            while len(children) < k:
                c = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--sink'], stdout=subprocess.PIPE,
                                     text=True, start_new_session=True)
                c.stdout.readline()
                children.append(c)
            deadline = time.monotonic() + 20
            while pub.get_subscription_count() < k and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)
            ts = []
            for _ in range(reps):
                t0 = time.perf_counter()
                pub.publish(msg)
                ts.append(time.perf_counter() - t0)
                time.sleep(0.002)
            ts.sort()
            out.append({'subscribers': k, 'n': n, 'median_us': ts[len(ts) // 2] * 1e6,
                        'p90_us': ts[int(0.9 * (len(ts) - 1))] * 1e6})
    finally:
        for c in children:
            c.terminate()
        for c in children:
            try:
                c.wait(timeout=5)
            except subprocess.TimeoutExpired:
                c.kill()
        node.destroy_node()
    return out


def echo_main(kind, reliable, msgname):
    rclpy.init()
    node = rclpy.create_node('cpf_bench_echo')
    mtype = SystemState if msgname.startswith('state') else PathParameter
    pub = node.create_publisher(mtype, '/cpf_bench/pong', qos(reliable))
    node.create_subscription(mtype, '/cpf_bench/ping', lambda m: pub.publish(m), qos(reliable))
    ex = make_executor(kind)
    ex.add_node(node)
    print('ready', flush=True)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except Exception:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def round_trips(kind, reliable, msgname, count):
    """Median/p90 round trip [ms] with an echo child process."""
    child = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--echo', kind,
                              '--reliable', str(int(reliable)), '--msg', msgname],
                             stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        child.stdout.readline()
        node = rclpy.create_node('cpf_bench_ping')
        mtype = SystemState if msgname.startswith('state') else PathParameter
        msg = build_state(int(msgname[5:])) if msgname.startswith('state') else PathParameter(uav_id=1, gamma=1.0)
        got = []
        node.create_subscription(mtype, '/cpf_bench/pong', lambda m: got.append(time.perf_counter()), qos(reliable))
        pub = node.create_publisher(mtype, '/cpf_bench/ping', qos(reliable))
        ex = make_executor(kind)
        ex.add_node(node)
        deadline = time.monotonic() + 20
        while (pub.get_subscription_count() == 0 or node.count_publishers('/cpf_bench/pong') == 0) \
                and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        rtts, lost = [], 0
        for k in range(count + 20):
            n0 = len(got)
            t0 = time.perf_counter()
            pub.publish(msg)
            t_end = time.monotonic() + 1.0
            while len(got) == n0 and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
            if len(got) == n0:
                lost += 1
                continue
            if k >= 20:                       # warm-up
                rtts.append((got[-1] - t0) * 1e3)
        ex.remove_node(node)
        node.destroy_node()
    finally:
        child.terminate()
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()
    rtts.sort()
    return {'executor': kind, 'reliable': reliable, 'msg': msgname, 'n': len(rtts), 'lost': lost,
            'median_ms': rtts[len(rtts) // 2] if rtts else None,
            'p90_ms': rtts[int(0.9 * (len(rtts) - 1))] if rtts else None}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--round-trips', type=int, default=400)
    ap.add_argument('--sizes', default='3,12,24')
    ap.add_argument('--echo', help=argparse.SUPPRESS)
    ap.add_argument('--sink', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--counter', type=int, help=argparse.SUPPRESS)
    ap.add_argument('--reliable', default='1', help=argparse.SUPPRESS)
    ap.add_argument('--msg', default='path', help=argparse.SUPPRESS)
    ap.add_argument('--out', default='ros_costs.json')
    a = ap.parse_args(argv)
    if a.echo:
        return echo_main(a.echo, a.reliable == '1', a.msg)
    if a.sink:
        return sink_main()
    if a.counter:
        return counter_main(a.counter)
    before = _common.loadavg()
    rclpy.init()
    sizes = [int(x) for x in a.sizes.split(',')]
    rows, us, ps = part1(sizes)
    t1 = _common.table(['N', 'SystemState bytes', 'build (Python) us', 'serialize us', 'deserialize us',
                        'N agents x deserialize ms', 'flat float64[] bytes', 'flat: build us', 'flat: serialize us',
                        'flat: deserialize us', 'cdr encode us', 'cdr decode us'],
                       [[r['n'], r['bytes'], f'{r["build_us"]:.0f}', f'{r["serialize_us"]:.0f}',
                         f'{r["deserialize_us"]:.0f}', f'{r["all_agents_deserialize_ms"]:.2f}', r['flat']['bytes'],
                         f'{r["flat"]["build_us"]:.0f}', f'{r["flat"]["serialize_us"]:.0f}',
                         f'{r["flat"]["deserialize_us"]:.0f}', f'{r["cdr_encode_us"]:.0f}',
                         f'{r["cdr_decode_us"]:.0f}'] for r in rows])
    t1 += (f'\n\nOne UavState (a per-UAV topic): {us["bytes"]} bytes, serialize {us["serialize_us"]:.0f} us, '
           f'deserialize {us["deserialize_us"]:.0f} us. PathParameter: {ps["bytes"]} bytes, serialize '
           f'{ps["serialize_us"]:.0f} us, deserialize {ps["deserialize_us"]:.0f} us.')
    rts = []
    for kind in ('events', 'single'):
        for reliable in (True, False):
            for msg in ('path', 'state3', 'state24'):
                if msg == 'state24' and not reliable:
                    continue
                r = round_trips(kind, reliable, msg, a.round_trips)
                print(f'  {r}', file=sys.stderr, flush=True)
                rts.append(r)
    t2 = _common.table(['executor', 'QoS', 'message', 'round trips', 'lost', 'median ms', 'p90 ms'],
                       [[r['executor'], 'reliable' if r['reliable'] else 'best effort', r['msg'], r['n'], r['lost'],
                         '-' if r['median_ms'] is None else f'{r["median_ms"]:.3f}',
                         '-' if r['p90_ms'] is None else f'{r["p90_ms"]:.3f}'] for r in rts])
    fan = publish_fanout()
    t3 = _common.table(['subscriber processes', 'publish SystemState N=3: median us', 'p90 us'],
                       [[r['subscribers'], f'{r["median_us"]:.0f}', f'{r["p90_us"]:.0f}'] for r in fan])
    rx = receive_cost()
    t4 = _common.table(['messages', 'rate Hz', 'receiver CPU us per message', 'publish median us', 'publish p90 us'],
                       [[rx['messages'], f'{rx["rate_hz"]:.0f}', f'{rx["rx_cpu_us_per_msg"]:.0f}',
                         f'{rx["publish_median_us"]:.0f}', f'{rx["publish_p90_us"]:.0f}']])
    rclpy.try_shutdown()
    info = _common.machine_info()
    info['load_average_before'] = before
    print('Message costs in one process (best of 5 blocks)\n' + t1)
    print('\nRound trip between two processes (publish -> echo -> back)\n' + t2)
    print('\nPublish cost against the number of subscribers (reliable; raw subscribers)\n' + t3)
    print('\nCPU of one received message (raw PathParameter, EventsExecutor, another process)\n' + t4)
    print(f'\nload average {info["load_average"]} (before {before})')
    print('wrote', _common.write_json(a.out, {'benchmark': 'rclpy message costs and round trips', 'machine': info,
                                              'messages': rows, 'uav_state': us, 'path_parameter': ps,
                                              'round_trips': rts, 'publish_fanout': fan, 'receive': rx,
                                              'tables': {'messages': t1, 'round_trips': t2, 'fanout': t3,
                                                         'receive': t4}}))
    return 0


if __name__ == '__main__':
    sys.exit(main())

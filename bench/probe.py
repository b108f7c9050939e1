#!/usr/bin/env python3
"""Timing probe for a running CPF system (used by bench/lockstep.py and bench/realtime.py).

    python bench/probe.py --out FILE.json [--uavs N --cmds] [--keep-states]

Subscribes to /cpf/state (and with --cmds to /uav<i>/cmd, i = 1..N) as RAW subscriptions: the
CDR bytes are not deserialised while the system runs (only the header stamp and the step index
are read from fixed offsets), so that the probe costs the system as little as possible. Every
callback records the probe's receive time (time.monotonic_ns()) and, where the RMW provides them,
the DDS source timestamp (the publisher's write time, system clock) and the reception timestamp.
QoS: best effort, keep_last 1000 (compatible with the reliable writers; never back-pressures them).

--keep-states keeps the raw states and deserialises them after the run (stale flags, counters).
SIGINT/SIGTERM: write --out and exit 0. Prints "[probe] ready" once the subscriptions exist.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cpf_core import cdr
from cpf_core.ros.spin import make_executor, spin
from cpf_msgs.msg import ForceCommand, SystemState

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                 durability=DurabilityPolicy.VOLATILE)


_STATE = cdr.SystemStateCodec()


def parse_state(raw: bytes):
    """(stamp_ns, step) of a serialised cpf_msgs/SystemState (cpf_core.cdr, fixed offsets)."""
    return _STATE.peek(raw)


def parse_cmd(raw: bytes):
    """(stamp_ns, uav_id, step) of a serialised cpf_msgs/ForceCommand."""
    _, (sec, nsec, uid, step, *_) = cdr.FORCE_COMMAND_CODEC.decode(raw)
    return cdr.stamp_ns(sec, nsec), uid, step


def _ts(info, key):
    try:
        return int(info[key])
    except (KeyError, TypeError, ValueError):
        return None


class Probe(Node):
    def __init__(self, n, cmds, keep):
        super().__init__('cpf_bench_probe')
        self.keep = keep
        self.states = []        # (recv_mono_ns, stamp_ns, step, src_ts, rcv_ts)
        self.raw_states = []
        self.cmds = []          # (recv_mono_ns, stamp_ns, uav_id, step, src_ts, rcv_ts)
        self.errors = 0
        self.create_subscription(SystemState, '/cpf/state', self.on_state, QOS, raw=True)
        if cmds:
            for i in range(1, n + 1):
                self.create_subscription(ForceCommand, f'/uav{i}/cmd', self.on_cmd, QOS, raw=True)

    def on_state(self, raw, info):
        now = time.monotonic_ns()
        try:
            stamp, step = parse_state(raw)
        except (cdr.CdrError, struct.error):
            self.errors += 1
            return
        self.states.append((now, stamp, step, _ts(info, 'source_timestamp'), _ts(info, 'received_timestamp')))
        if self.keep:
            self.raw_states.append(raw)

    def on_cmd(self, raw, info):
        now = time.monotonic_ns()
        try:
            stamp, uid, step = parse_cmd(raw)
        except (cdr.CdrError, struct.error):
            self.errors += 1
            return
        self.cmds.append((now, stamp, uid, step, _ts(info, 'source_timestamp'), _ts(info, 'received_timestamp')))

    def result(self):
        out = {'states': self.states, 'cmds': self.cmds, 'parse_errors': self.errors,
               'wall_to_mono_ns': time.time_ns() - time.monotonic_ns()}
        if self.keep and self.raw_states:
            from rclpy.serialization import deserialize_message
            per_step = []
            last = None
            for raw in self.raw_states:
                m = deserialize_message(raw, SystemState)
                per_step.append((int(m.step), sum(1 for u in m.uavs if u.command_stale)))
                last = m
            out['stale_per_state'] = per_step
            out['last_state'] = {'step': int(last.step), 'mode': int(last.mode), 'n': len(last.uavs),
                                 'stale_commands': int(last.stale_commands),
                                 'rejected_commands': int(last.rejected_commands),
                                 'saturated_commands': int(last.saturated_commands),
                                 'slack_transitions': int(last.slack_transitions)}
            # the parser agrees with the deserialiser
            out['parser_checked'] = parse_state(self.raw_states[-1])[1] == int(last.step)
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', required=True)
    ap.add_argument('--uavs', type=int, default=0)
    ap.add_argument('--cmds', action='store_true', help='also time /uav<i>/cmd, i = 1..--uavs')
    ap.add_argument('--keep-states', action='store_true')
    ap.add_argument('--executor', choices=('single', 'events'), default='single',
                    help='single (default: supports message info = DDS timestamps) or events')
    a = ap.parse_args()
    rclpy.init()
    node = Probe(a.uavs, a.cmds, a.keep_states)
    stop = {'flag': False}

    def finish(*_):
        stop['flag'] = True
    signal.signal(signal.SIGTERM, finish)
    signal.signal(signal.SIGINT, finish)
    ex = make_executor(a.executor)
    ex.add_node(node)
    print('[probe] ready', flush=True)
    try:
        spin(ex, until=lambda: stop['flag'], timeout=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        res = node.result()
        tmp = a.out + '.tmp'
        with open(tmp, 'w') as f:
            json.dump(res, f)
        os.replace(tmp, a.out)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

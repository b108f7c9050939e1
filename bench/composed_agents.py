#!/usr/bin/env python3
"""Experiment: the N agent nodes composed in ONE process (one executor), instead of N processes.

    python bench/composed_agents.py --uavs N [--executor events|single]

Unchanged cpf_agent.agent_node.AgentNode instances (/uav<i>/agent, uav_id and use_sim_time from a
generated parameter file), all added to one executor spun with spin_once as agent_node.main()
does. The wire protocol is unchanged (every message still goes through DDS), so the sim and the
mission need not know. Used by bench/variants.py; SIGINT/SIGTERM stop it.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from cpf_agent.agent_node import AgentNode


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--uavs', type=int, required=True)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    a = ap.parse_args()
    fd, params = tempfile.mkstemp(prefix='cpf_composed_', suffix='.yaml')
    with os.fdopen(fd, 'w') as f:
        for i in range(1, a.uavs + 1):
            f.write(f'/uav{i}/agent:\n  ros__parameters:\n    uav_id: {i}\n    use_sim_time: true\n')
    rclpy.init(args=['composed_agents', '--ros-args', '--params-file', params])
    stop = {'flag': False}

    def finish(*_):
        stop['flag'] = True
    signal.signal(signal.SIGTERM, finish)
    signal.signal(signal.SIGINT, finish)
    nodes = [AgentNode(namespace=f'/uav{i}') for i in range(1, a.uavs + 1)]
    bad = [n.uav_id for k, n in enumerate(nodes) if n.uav_id != k + 1]
    if bad:
        print(f'composed_agents: parameter file not applied (uav_ids {bad})', file=sys.stderr)
        return 2
    if a.executor == 'events':
        from rclpy.experimental import EventsExecutor
        ex = EventsExecutor()
    else:
        ex = SingleThreadedExecutor()
    for n in nodes:
        ex.add_node(n)
    print(f'[composed] {a.uavs} agents in one process ({a.executor} executor)', flush=True)
    try:
        while not stop['flag'] and rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
        os.unlink(params)
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Process `composed_agents`: the agent nodes of several UAVs in ONE process, on one executor.

    ros2 run cpf_agent composed_agents --ids 1,2,3 [--ros-args -p gamma_timeout:=2.0 ...]
    ros2 run cpf_agent composed_agents --ids 1-12  (ranges allowed)

Each UAV still gets its own node /uav<i>/agent (cpf_agent.agent_node.AgentNode) with its own
topics and parameters, so the sim, the mission and `ros2 node list` see the same system as with
one process per agent (the default of scripts/launch.sh, and the deployment model: agents on
separate computers). Only the process boundary goes: on one machine this saves the memory of
N - 1 processes and the CPU of the wake-ups (every message a process receives costs CPU, and the
neighbours' gammas of a complete graph are N(N-1) messages per step; bench/profile_notes.md,
"Composing agents in one process"). The agents then run one after the other on one core. The
state, which every agent reads, is received once: the first node holds the process's one
/cpf/state subscription and hands each state to every hosted node in turn (their decodes are one,
cpf_core.cdr.SystemStateCodec.decode), N - 1 receptions fewer per step.

Parameters given with --ros-args apply to every hosted node (gamma_timeout, status_period, ...);
uav_id is set per node from --ids. Like the `agent` process, it exits with 2 on bad arguments.
This is the pattern of ros2/examples' executors/composed.py: several nodes, one executor.
"""
from __future__ import annotations

import argparse
import sys

from rclpy.parameter import Parameter

from cpf_core.ros.qos import STATE_QOS
from cpf_core.ros.spin import run_node
from cpf_msgs.msg import SystemState

from .agent_node import LINGER, AgentNode


def parse_ids(text: str) -> list[int]:
    """'1,2,5-7' -> [1, 2, 5, 6, 7]; ValueError with the reason for anything else."""
    ids: list[int] = []
    for part in (p.strip() for p in str(text).split(',')):
        if not part:
            raise ValueError(f'empty entry in --ids {text!r}')
        lo, sep, hi = part.partition('-')
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f'--ids entry {part!r} is not an id or a range a-b of ids') from None
        if a < 1 or b < a:
            raise ValueError(f'--ids entry {part!r}: ids are integers >= 1 and a range is a-b with a <= b')
        ids.extend(range(a, b + 1))
    if len(set(ids)) != len(ids):
        raise ValueError(f'--ids {text!r} lists an id twice')
    return ids


def parse_slow(text: str) -> dict:
    """'2:0.03,5:0.01' -> {2: 0.03, 5: 0.01} (ValueError with the reason)."""
    out = {}
    for part in (p.strip() for p in (text or '').split(',') if p.strip()):
        try:
            i, sec = part.split(':')
            out[int(i)] = float(sec)
        except ValueError:
            raise ValueError(f'--slow entry {part!r} is not I:SECONDS') from None
    return out


def fan_out(nodes):
    """The callback of the process's one /cpf/state subscription: each state to every hosted node,
    in the order of --ids."""
    def on_state(raw) -> None:
        for node in nodes:
            node._on_state(raw)
    return on_state


def main(args=None):
    argv = list(sys.argv if args is None else args)
    ros_at = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    ap = argparse.ArgumentParser(prog='composed_agents', description=__doc__.splitlines()[0])
    ap.add_argument('--ids', required=True, help="UAV ids, comma-separated, ranges allowed: '1,2,3' or '1-12'")
    ap.add_argument('--slow', default='', metavar='I:S,...',
                    help="agent I's extra_compute parameter [s wall] (a slower computer, on purpose): '2:0.03'")
    try:
        a = ap.parse_args(argv[1:ros_at])
        ids = parse_ids(a.ids)
        slow = parse_slow(a.slow)
    except ValueError as e:
        print(f'composed_agents: {e}', file=sys.stderr)
        return 2

    def make():
        nodes = []
        try:
            for i in ids:
                over = [Parameter('uav_id', value=i)]
                if i in slow:
                    over.append(Parameter('extra_compute', value=slow[i]))
                nodes.append(AgentNode(namespace=f'/uav{i}', state_subscription=False, parameter_overrides=over))
            nodes[0].create_subscription(SystemState, '/cpf/state', fan_out(nodes), STATE_QOS, raw=True)
        except Exception:
            for n in nodes:
                n.destroy_node()
            raise
        nodes[0].get_logger().info(f'{len(nodes)} agents in one process: UAVs {ids}')
        return nodes
    return run_node(make, 'composed_agents', {ValueError: 'invalid settings'}, args=argv, linger=LINGER)

if __name__ == '__main__':
    sys.exit(main())

"""set_graph: swap the communication graph of a running system (no ``ros2`` CLI needed).

    set_graph complete|line|ring|star|FILE.yaml [--timeout S] [--service NAME] [--at-time T]

Calls /cpf/set_comm_graph and prints the answer. Exit status: 0 accepted, 1 rejected (or the
file could not be read), 2 no service answered within the timeout.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

PRESETS = ('complete', 'line', 'ring', 'star')

EXIT_ACCEPTED, EXIT_REJECTED, EXIT_NO_SERVICE = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='set_graph',
        description='Swap the communication graph of a running CPF system via /cpf/set_comm_graph.',
        epilog='FILE.yaml holds {ids: [1, 2, 3], edges: [[1, 2], [2, 3]]}. Exit status: 0 accepted, '
               '1 rejected (the reason is printed), 2 no service within the timeout.')
    p.add_argument('graph', help='complete | line | ring | star | FILE.yaml')
    p.add_argument('--timeout', type=float, default=10.0,
                   help='seconds to wait for the service and its answer (default 10)')
    p.add_argument('--service', default='/cpf/set_comm_graph', help='service name (default %(default)s)')
    p.add_argument('--at-time', type=float, default=None, metavar='T',
                   help='wait until the simulated time on /clock reaches T seconds, then call '
                        '(the service is found beforehand, so the swap lands within a few steps of T, '
                        'or of the first /clock after T when the sim thins it with clock_rate)')
    return p


def describe_graph(g) -> str:
    edges = ', '.join(f'{a}-{b}' for a, b in zip(g.edges_from, g.edges_to))
    return (f'{g.name or "custom"!r} revision {g.revision}: ids {list(g.ids)}, edges [{edges}], '
            f'lambda_2 = {g.algebraic_connectivity:.4f}')


def _wait_for_sim_time(node, t_target: float, deadline: float) -> bool:
    """Spin until /clock reaches t_target [s] or the wall-clock deadline passes."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    now = [-1.0]

    def on_clock(msg):
        now[0] = msg.clock.sec + 1e-9 * msg.clock.nanosec
    sub = node.create_subscription(Clock, '/clock', on_clock,
                                   QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        while now[0] < t_target:
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True
    finally:
        node.destroy_subscription(sub)


def main(argv=None) -> int:
    from cpf_core.ros.client import split_ros_args
    argv, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if not args.timeout > 0:
        print('error: --timeout must be > 0', file=sys.stderr)
        return EXIT_NO_SERVICE

    import rclpy
    from cpf_msgs.srv import SetCommGraph

    req = SetCommGraph.Request()
    spec = args.graph.strip()
    if spec.lower() in PRESETS:
        req.preset = spec.lower()
    else:
        try:
            with open(os.path.expanduser(spec), encoding='utf-8') as f:
                req.yaml = f.read()
        except OSError as e:
            print(f'rejected: cannot read graph file {spec!r} ({e.strerror or e}); '
                  f'give one of {", ".join(PRESETS)} or a YAML file', file=sys.stderr)
            return EXIT_REJECTED
        if not req.yaml.strip():
            print(f'rejected: graph file {spec!r} is empty', file=sys.stderr)
            return EXIT_REJECTED

    rclpy.init(args=['set_graph'] + ros_args)
    node = rclpy.create_node('set_graph_client')
    try:
        from cpf_core.ros.client import call, wait_ready
        cli = node.create_client(SetCommGraph, args.service)
        deadline = time.monotonic() + args.timeout
        why = wait_ready(node, cli, args.service, deadline, 'the mission node')
        if why:
            print(f'{why} ({args.timeout:g} s)', file=sys.stderr)
            return EXIT_NO_SERVICE
        if args.at_time is not None:
            if not _wait_for_sim_time(node, args.at_time, deadline):
                print(f'/clock did not reach {args.at_time:g} s within {args.timeout:g} s', file=sys.stderr)
                return EXIT_NO_SERVICE
        resp, why = call(node, cli, req, args.service, deadline)
        if why:
            print(f'{why} ({args.timeout:g} s)', file=sys.stderr)
            return EXIT_NO_SERVICE
        if resp.accepted:
            print(f'accepted: {describe_graph(resp.graph)}')
            return EXIT_ACCEPTED
        print(f'rejected: {resp.reason}')
        print(f'graph in force: {describe_graph(resp.graph)}')
        return EXIT_REJECTED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())

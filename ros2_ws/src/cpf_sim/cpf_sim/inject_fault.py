"""inject_fault: make a vehicle of a running system fail (no ``ros2`` CLI needed).

    inject_fault UAV KIND [--at T] [--timeout S] [--service NAME]

KIND is ``release`` (UAV's hook detaches from the load) or ``agent_dies`` (its agent stops
answering; the vehicle's failsafe then releases the hook). Calls /cpf/inject_fault (served by the
sim, cpf_msgs/srv/InjectFault) and prints the answer. Exit status: 0 accepted, 1 refused (the
reason is printed), 2 no service answered within the timeout.
"""
from __future__ import annotations

import argparse
import sys
import time

EXIT_ACCEPTED, EXIT_REFUSED, EXIT_NO_SERVICE = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='inject_fault', description='Make a vehicle of a running CPF system fail, via /cpf/inject_fault.',
        epilog='Exit status: 0 accepted, 1 refused (the reason is printed: an unknown UAV or kind, a time in '
               'the past, a second fault on the UAV, or fewer than two UAVs left attached), 2 no service within the timeout.')
    p.add_argument('uav', type=int, help='the UAV id (1..N)')
    p.add_argument('kind', help='release | agent_dies')
    p.add_argument('--at', type=float, default=-1.0, metavar='T',
                   help='simulated time [s] at which it fails (default: at the next step)')
    p.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the service and its answer (default 10)')
    p.add_argument('--service', default='/cpf/inject_fault', help='service name (default %(default)s)')
    return p


def main(argv=None) -> int:
    from cpf_core.ros.client import split_ros_args
    argv, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if not args.timeout > 0:
        print('error: --timeout must be > 0', file=sys.stderr)
        return EXIT_NO_SERVICE
    if args.uav < 0:
        print(f'refused: unknown UAV {args.uav}', file=sys.stderr)
        return EXIT_REFUSED

    import rclpy
    from cpf_msgs.srv import InjectFault

    req = InjectFault.Request(uav_id=args.uav, kind=args.kind, at=args.at)
    rclpy.init(args=['inject_fault'] + ros_args)
    node = rclpy.create_node('inject_fault_client')
    try:
        from cpf_core.ros.client import call, wait_ready
        cli = node.create_client(InjectFault, args.service)
        deadline = time.monotonic() + args.timeout
        why = wait_ready(node, cli, args.service, deadline, 'the sim')
        if not why:
            resp, why = call(node, cli, req, args.service, deadline)
        if why:
            print(f'{why} ({args.timeout:g} s)', file=sys.stderr)
            return EXIT_NO_SERVICE
        if resp.accepted:
            when = 'at the next step' if args.at < 0 else f'at t = {args.at:g} s'
            print(f'accepted: UAV {args.uav} {args.kind} {when} ({resp.rejected_requests} requests refused so far)')
            return EXIT_ACCEPTED
        print(f'refused: {resp.reason} ({resp.rejected_requests} requests refused so far)')
        return EXIT_REFUSED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())

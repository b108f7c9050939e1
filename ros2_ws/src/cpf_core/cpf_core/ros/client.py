"""The one-shot service call of the command-line clients (set_graph, inject_fault), with rclpy.

    node = rclpy.create_node('my_client')
    cli = node.create_client(SrvType, name)
    why = wait_ready(node, cli, name, deadline)        # '' once the service is there
    resp, why = call(node, cli, request, name, deadline)

``deadline`` is a time.monotonic() value; ``why`` says what went wrong, for the user ('' if nothing).
"""
from __future__ import annotations

import os
import time


def split_ros_args(argv) -> tuple[list, list]:
    """(the client's own arguments, the ROS arguments from ``--ros-args`` on)."""
    argv = list(argv)
    if '--ros-args' in argv:
        k = argv.index('--ros-args')
        return argv[:k], argv[k:]
    return argv, []


def wait_ready(node, cli, name: str, deadline: float, server: str = 'the node that serves it') -> str:
    """Wait until the service ``name`` is there; '' or why not (the deadline passed)."""
    while not cli.service_is_ready():
        left = deadline - time.monotonic()
        if left <= 0:
            return (f'no service {name} within the timeout: is {server} running '
                    f'(same ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")})?')
        cli.wait_for_service(timeout_sec=min(0.2, left))
    return ''


def call(node, cli, request, name: str, deadline: float):
    """(response, '') or (None, why): the call's answer before the deadline."""
    import rclpy
    future = cli.call_async(request)
    while not future.done():
        left = deadline - time.monotonic()
        if left <= 0:
            return None, (f'no answer from {name} within the timeout; the request may still have been '
                          'carried out (a reply is lost if the server answers before it has discovered '
                          'this client, ros2/rmw_fastrtps#842): check before you send it again')
        rclpy.spin_until_future_complete(node, future, timeout_sec=min(0.2, left))
    resp = future.result()
    return (resp, '') if resp is not None else (None, f'no answer from {name}')

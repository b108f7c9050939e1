"""The executor and spin loop every process of the system uses (a ROS-side module: imports rclpy).

The EventsExecutor makes a lockstep step about three times cheaper than rclpy's wait-set
SingleThreadedExecutor (bench/profile_notes.md). With the rclpy 7.1.x wheels its spin() runs no
callback at all (subscriptions, timers and services alike); spin_once(timeout) runs them all,
including subscriptions created and destroyed at runtime and steady-clock timers. So every node
loops on spin_once here.
"""
from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor


def make_executor(kind: str = 'events') -> Executor:
    """'events' (the default everywhere) or 'single' (the SingleThreadedExecutor, for comparison)."""
    if kind == 'single':
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def spin(executor: Executor, context=None, until: Callable[[], bool] = lambda: False,
         timeout: float = 0.5) -> None:
    """spin_once(timeout) until rclpy shuts down or until() is true. KeyboardInterrupt and
    ExternalShutdownException reach the caller, whose main() handles them."""
    while rclpy.ok(context=context) and not until():
        executor.spin_once(timeout_sec=timeout)

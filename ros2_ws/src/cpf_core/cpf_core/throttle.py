"""Throttling of repeated log lines by key (pure module, no rclpy).

rclpy binds one severity to each logging call site: a helper that logs ``info`` and ``warning``
from the same line raises ``ValueError`` and kills the node. So this class only decides *whether*
and *what* to log; the caller logs the returned line at a severity fixed at its own call site::

    line = self.throttle('non-finite', f'rejected command: {reason}')
    if line:
        self.get_logger().warning(line)
"""
from __future__ import annotations

import math
import time
from collections import Counter
from typing import Callable, Hashable


class Throttle:
    """At most one line per ``period`` seconds per key, with the number suppressed since."""

    def __init__(self, period: float, clock: Callable[[], float] = time.monotonic):
        self.period = float(period)
        self.clock = clock
        self._last: dict = {}
        self._count: Counter = Counter()

    def __call__(self, key: Hashable, text: str) -> str | None:
        """The line to log now for ``key`` (``text`` plus the count suppressed since the last
        one), or None if one was logged less than ``period`` ago."""
        now = self.clock()
        self._count[key] += 1
        if now - self._last.get(key, -math.inf) < self.period:
            return None
        extra = self._count[key] - 1
        self._last[key] = now
        self._count[key] = 0
        return text + (f' (+{extra} more since the last report)' if extra > 0 else '')


# the severities of the (severity, key, text) lines that the pure engines return for their nodes to log
INFO, WARNING, ERROR = 'info', 'warning', 'error'


def log_lines(logger, throttle: Throttle, lines) -> None:
    """Log (severity, key or None, text) lines on ``logger`` (an rclpy logger: ``info``,
    ``warning``, ``error``); a line with a key is throttled by (severity, key). Each severity has
    its own call site here, as rclpy requires."""
    for level, key, text in lines:
        line = text if key is None else throttle((level, key), text)
        if line is None:
            continue
        if level == ERROR:
            logger.error(line)
        elif level == WARNING:
            logger.warning(line)
        else:
            logger.info(line)

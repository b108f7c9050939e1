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

"""Machine information and markdown tables for benchmark reports (no rclpy).

Shared by ``cpf_tools.single_process`` and the benchmarks in bench/ (via bench/_common.py).
"""
from __future__ import annotations

import os
import platform
import time


def cpu_model() -> str:
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def loadavg():
    return [round(x, 2) for x in os.getloadavg()]


def machine_info() -> dict:
    return {'nproc': os.cpu_count(), 'cpu_model': cpu_model(), 'machine': platform.machine(),
            'python': platform.python_version(), 'load_average': loadavg(),
            'time': time.strftime('%Y-%m-%dT%H:%M:%S%z')}


def table(headers, rows, floatfmt='{:.3g}') -> str:
    """A GitHub-markdown table (also readable on a terminal)."""
    def cell(x):
        if isinstance(x, float):
            return floatfmt.format(x)
        return '' if x is None else str(x)
    body = [[cell(x) for x in r] for r in rows]
    w = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(headers)]
    line = lambda cells: '| ' + ' | '.join(c.rjust(w[i]) for i, c in enumerate(cells)) + ' |'  # noqa: E731
    out = [line(headers), '|' + '|'.join('-' * (x + 2) for x in w) + '|']
    out += [line(r) for r in body]
    return '\n'.join(out)

"""Helpers shared by the benchmarks (no rclpy here): paths, machine info, tables, JSON, targets."""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RESULTS = os.path.join(HERE, 'results')
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.sh')
PAPER = os.path.join(ROOT, 'config', 'paper.yaml')


def add_src_paths():
    """Make the pure modules importable without the colcon install (as the package tests do)."""
    for pkg in ('cpf_mission', 'cpf_agent', 'cpf_sim'):
        p = os.path.join(SRC, pkg)
        if p not in sys.path:
            sys.path.insert(0, p)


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


def best_median(values, higher_is_better=True):
    """(best, median) of a list of numbers (None if empty)."""
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return (max(v) if higher_is_better else min(v)), statistics.median(v)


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


def verdict(value, target, kind) -> dict:
    """kind 'min': value must be >= target; 'max': value must be < (or <=) target.
    Returns pass flag and the margin as a factor (value/target or target/value, > 1 is good)."""
    if value is None:
        return {'value': None, 'target': target, 'kind': kind, 'pass': False, 'factor': None,
                'text': 'not measured'}
    if kind == 'min':
        ok = value >= target
        factor = value / target if target else None
    else:
        ok = value <= target
        factor = target / value if value else float('inf')
    if ok:
        text = f'pass (x{factor:.2f} margin)' if factor is not None else 'pass'
    else:
        short = (1.0 / factor) if factor else float('inf')
        text = f'MISS by x{short:.2f}' if kind == 'min' else f'MISS: x{short:.2f} over'
    return {'value': value, 'target': target, 'kind': kind, 'pass': bool(ok),
            'factor': None if factor is None else round(factor, 3), 'text': text}


def write_json(name: str, data: dict) -> str:
    os.makedirs(RESULTS, exist_ok=True)
    path = os.path.join(RESULTS, name)
    with open(path, 'w') as f:
        json.dump(data, f, indent=2, default=float)
        f.write('\n')
    return path


def read_json(name: str):
    try:
        with open(os.path.join(RESULTS, name)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def cpu_ms_per_step(procs, rtf, dt_ms=10.0):
    """CPU milliseconds per simulated step over the stepping window, total and by role
    (sim, agents, monitor, mission, recorder): CPU share over the window x wall time per step
    (dt / RTF). From procstat results; the probe is excluded."""
    if not rtf:
        return {}
    wall_ms = dt_ms / rtf
    roles = {'sim': 0.0, 'agents': 0.0, 'monitor': 0.0, 'mission': 0.0, 'recorder': 0.0}
    for p in procs:
        name = p['name']
        if name == 'probe' or p['cpu_percent'] is None:
            continue
        key = ('agents' if name.endswith('/agent') or name == 'composed_agents' else
               'recorder' if name.startswith('recorder') else name)
        if key in roles:
            roles[key] += p['cpu_percent'] / 100.0 * wall_ms
    out = {k: round(v, 3) for k, v in roles.items()}
    out['total'] = round(sum(out.values()), 3)
    return out

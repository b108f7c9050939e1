"""Helpers shared by the benchmarks (no rclpy here): paths, tables, JSON, targets. Machine info
and tables come from cpf_tools.report (also used by cpf_tools.single_process)."""
from __future__ import annotations

import json
import os
import statistics

from cpf_tools.report import loadavg, machine_info, table  # noqa: F401 (used as _common.table etc.)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RESULTS = os.path.join(HERE, 'results')
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.sh')
PAPER = os.path.join(ROOT, 'config', 'paper.yaml')


def best_median(values, higher_is_better=True):
    """(best, median) of a list of numbers (None if empty)."""
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return (max(v) if higher_is_better else min(v)), statistics.median(v)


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

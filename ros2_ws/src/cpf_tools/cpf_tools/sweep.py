"""A sweep over a YAML grid (scenario parameters x seeds) on the single-process loop, as Dask tasks.

    scripts/sweep.sh GRID.yaml [--out DIR] [--workers 2 | --scheduler tcp://host:8786] [--dry-run]

The grid file (docs/sweeps.md; config/sweeps/radio.yaml is one)::

    name: radio                     # the outputs' name
    scenario: config/paper.yaml     # the base scenario (merged over paper.yaml); default: paper.yaml
    duration: 25.0                  # [s sim] optional: the runs' length (default: the scenario's)
    law: paper                      # optional: paper | tilt, as launch.sh --law
    grid:                           # dotted scenario keys and their values: every combination
      comm.delay: [0.0, 0.1, 0.5]
      comm.loss: [0.0, 0.3]
    seeds:                          # every point once per seed, the seed written into every key listed
      keys: [comm.seed]
      values: [1, 2, 3]
    metrics: [coordination_error_max, path_error_max]   # METRICS below

Each case (a point and a seed) is one run of cpf_tools.loop_data (the same states as a lockstep
bag of that scenario), measured by cpf_tools.bagmetrics and cpf_tools.metrics_wind. Every case's
scenario is built and validated before anything runs: a bad key or value refuses the sweep, with
the count of cases refused and the first reason. Writes to --out (default runs/sweeps/NAME):
``NAME.json`` (the grid, the commit, every case), ``NAME.md`` (a table per point: the worst and the
mean over the seeds) and ``NAME.png`` (a heat map per metric over the first two grid keys, the
worst over the seeds and the other keys; a line for one key). The runs go through
cpf_tools.tasks (a LocalCluster of --workers processes, or --scheduler's cluster), with a progress
bar on stderr; the results are those of a sequential run (--workers 0), case for case.
"""
from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from typing import NamedTuple

import yaml

from .doc_blocks import ROOT
from .tasks import add_arguments, run_tasks

__all__ = ['METRICS', 'Grid', 'GridError', 'load_grid', 'grid_from_dict', 'cases', 'run_case', 'sweep', 'main']

METRICS = {   # name: (unit, what; from bagmetrics.compute_metrics or metrics_wind.wind_metrics)
    'coordination_error_max': ('m', 'max |gamma_i - gamma_j| after the settling time'),
    'path_error_max': ('m', "the UAVs' largest path error after the settling time"),
    'tension_spread_cruise_max': ('1', 'cruise tension spread (max - min) / mean, at its largest'),
    'tension_max': ('N', 'the largest wire tension'),
    'slack_transitions_after_2s': ('1', 'wires going slack after 2 s'),
    'wire_residual_max': ('m', "the wires' largest length residual"),
    'load_speed_profile_error_max': ('m/s', "the load's speed against the profile, at its worst"),
    'late_commands': ('1', 'commands that came after their step'),
    'load_error_rmse': ('m', '||p_load - p_L(gamma_mean)|| in cruise, RMS'),
    'load_error_max': ('m', '||p_load - p_L(gamma_mean)|| in cruise, at its largest'),
    'path_error_rmse': ('m', "the UAVs' path error in cruise, RMS"),
    'tension_spread_mean': ('1', 'cruise tension spread, mean'),
    'tension_spread_max': ('1', 'cruise tension spread, at its largest'),
    'tilt_max_deg': ('deg', "the UAVs' largest tilt"),
}
_KEYS = {'name', 'scenario', 'duration', 'law', 'grid', 'seeds', 'metrics'}


class GridError(ValueError):
    """A bad grid file: the message names the key."""


class Grid(NamedTuple):
    name: str
    scenario: str            # the base scenario's path ('' the paper's)
    duration: float | None   # [s sim]
    law: str                 # '' the scenario's
    keys: tuple              # the grid's dotted keys, in the file's order
    values: tuple            # a tuple of values per key
    seed_keys: tuple
    seeds: tuple
    metrics: tuple


def load_grid(path: str) -> Grid:
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise GridError(f'{path}: {e}') from None
    return grid_from_dict(doc, os.path.dirname(os.path.abspath(path)))


def grid_from_dict(d, base_dir: str = ROOT) -> Grid:
    if not isinstance(d, dict):
        raise GridError('a grid file is a mapping (name, scenario, grid, seeds, metrics)')
    extra = sorted(set(d) - _KEYS)
    if extra:
        raise GridError(f'unknown key {extra[0]!r} (known: {", ".join(sorted(_KEYS))})')
    grid = d.get('grid')
    if not isinstance(grid, dict) or not grid:
        raise GridError('grid: a mapping of dotted scenario keys to lists of values, at least one')
    for k, v in grid.items():
        if not isinstance(k, str) or not k or not isinstance(v, list) or not v:
            raise GridError(f'grid.{k}: a non-empty list of values')
    seeds = d.get('seeds', {'keys': [], 'values': [1]})
    if not isinstance(seeds, dict) or set(seeds) - {'keys', 'values'}:
        raise GridError('seeds: a mapping with keys (dotted scenario keys) and values (integers)')
    skeys, svals = seeds.get('keys', []), seeds.get('values', [1])
    if not isinstance(skeys, list) or not all(isinstance(k, str) for k in skeys):
        raise GridError('seeds.keys: a list of dotted scenario keys')
    if not isinstance(svals, list) or not svals or not all(isinstance(s, int) and not isinstance(s, bool) for s in svals):
        raise GridError('seeds.values: a non-empty list of integers')
    metrics = d.get('metrics', ['coordination_error_max', 'path_error_max'])
    bad = [m for m in (metrics if isinstance(metrics, list) else [metrics]) if m not in METRICS]
    if not isinstance(metrics, list) or not metrics or bad:
        raise GridError(f'metrics: unknown {bad[0]!r}; known: {", ".join(METRICS)}' if bad else 'metrics: a list')
    dur = d.get('duration')
    if dur is not None and (isinstance(dur, bool) or not isinstance(dur, (int, float)) or not dur > 0):
        raise GridError(f'duration: a positive number of seconds, not {dur!r}')
    law = d.get('law', '') or ''
    if law not in ('', 'paper', 'tilt'):
        raise GridError(f'law: paper or tilt, not {law!r}')
    scn = d.get('scenario', '') or ''
    if scn and not os.path.isabs(scn):
        scn = next((p for p in (os.path.join(base_dir, scn), os.path.join(ROOT, scn)) if os.path.isfile(p)), scn)
    if scn and not os.path.isfile(scn):
        raise GridError(f'scenario: {d["scenario"]!r} does not exist')
    return Grid(str(d.get('name', 'sweep')), scn, None if dur is None else float(dur), law, tuple(grid),
                tuple(tuple(v) for v in grid.values()), tuple(skeys), tuple(svals), tuple(metrics))


def cases(g: Grid) -> list:
    """[(point {key: value}, seed)]: every combination of the grid's values, with every seed."""
    return [(dict(zip(g.keys, p)), s) for p in itertools.product(*g.values) for s in g.seeds]


def scenario_doc(g: Grid, point: dict, seed: int) -> dict:
    """The case's scenario mapping: the base file's, with the point's and the seed's keys set."""
    doc = {}
    if g.scenario:
        with open(g.scenario, encoding='utf-8') as f:
            doc = yaml.safe_load(f) or {}
    doc = copy.deepcopy(doc)
    for key, value in [*point.items(), *((k, seed) for k in g.seed_keys)]:
        node = doc
        *parents, leaf = key.split('.')
        for p in parents:
            if not isinstance(node.setdefault(p, {}), dict):
                raise GridError(f'{key}: {p} is not a section of the scenario')
            node = node[p]
        node[leaf] = value
    return doc


def check(g: Grid) -> list:
    """[(case, the scenario's error)] of the cases whose scenario does not validate."""
    from cpf_core.scenario import ScenarioError, scenario_from_dict
    bad = []
    for point, seed in cases(g):
        try:
            scenario_from_dict(scenario_doc(g, point, seed), source=g.scenario)
        except (ScenarioError, GridError) as e:
            bad.append(((point, seed), str(e)))
    return bad


def run_case(item) -> dict:
    """One case (grid, point, seed) on the in-process loop: its metrics and its wall time [s]."""
    g, point, seed = item
    from . import bagmetrics, loop_data
    from .metrics_wind import wind_metrics
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        yaml.safe_dump(scenario_doc(g, point, seed), f)
    t0 = time.monotonic()
    try:
        data = loop_data.run(scenario=f.name, duration=g.duration, law=g.law or None)
    finally:
        os.unlink(f.name)
    m = {**wind_metrics(data), **bagmetrics.compute_metrics(data)}
    return {'point': point, 'seed': seed, **{k: _plain(m[k]) for k in g.metrics},
            'wall_s': round(time.monotonic() - t0, 2)}


def _plain(x):
    return None if x is None else (int(x) if isinstance(x, (bool, int)) else float(x))


def sweep(g: Grid, workers: int = 2, scheduler: str | None = None) -> list:
    """Every case's result, in cases(g)'s order."""
    return run_tasks(run_case, [(g, p, s) for p, s in cases(g)], workers=workers, scheduler=scheduler, label=g.name,
                     line=lambda r: ', '.join(f'{k} {v}' for k, v in r['point'].items()) + f', seed {r["seed"]}')


def points(g: Grid, rows: list) -> list:
    """[(point, {metric: (worst, mean)})] over the seeds, in the grid's order."""
    out = []
    for k in range(0, len(rows), len(g.seeds)):
        group = rows[k:k + len(g.seeds)]
        stats = {}
        for m in g.metrics:
            v = [r[m] for r in group if r[m] is not None and not math.isnan(r[m])]
            stats[m] = (max(v), sum(v) / len(v)) if v else (float('nan'), float('nan'))
        out.append((group[0]['point'], stats))
    return out


def table(g: Grid, rows: list) -> str:
    head = [*g.keys, *(f'{m} [{METRICS[m][0]}] worst / mean' for m in g.metrics)]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for point, stats in points(g, rows):
        lines.append('| ' + ' | '.join([*(str(point[k]) for k in g.keys),
                                        *(f'{w:.4g} / {m:.4g}' for w, m in stats.values())]) + ' |')
    return '\n'.join(lines)


def figure(g: Grid, rows: list, path: str) -> None:
    """A heat map per metric over the first two keys (the worst over the seeds and the other keys);
    one key: the metric against it, a dot per seed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    n = len(g.metrics)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 3.8), squeeze=False)
    for ax, m in zip(axes[0], g.metrics):
        if len(g.keys) == 1:
            xs = list(range(len(g.values[0])))
            ax.plot(xs, [s[m][0] for _, s in points(g, rows)], 'o-', label='worst seed')
            for r in rows:
                ax.plot(g.values[0].index(r['point'][g.keys[0]]), r[m], '.', color='0.5')
            ax.set_xticks(xs, [str(v) for v in g.values[0]])
            ax.set_xlabel(g.keys[0])
            ax.set_ylabel(f'{m} [{METRICS[m][0]}]')
            ax.legend(fontsize=8)
        else:
            grid = np.full((len(g.values[1]), len(g.values[0])), np.nan)
            for r in rows:
                i, j = g.values[1].index(r['point'][g.keys[1]]), g.values[0].index(r['point'][g.keys[0]])
                if r[m] is not None and not math.isnan(r[m]):
                    grid[i, j] = r[m] if np.isnan(grid[i, j]) else max(grid[i, j], r[m])
            im = ax.imshow(grid, origin='lower', aspect='auto', cmap='viridis')
            lo, hi = (np.nanmin(grid), np.nanmax(grid)) if np.isfinite(grid).any() else (0.0, 0.0)
            for (i, j), v in np.ndenumerate(grid):      # dark text on the bright half of the colours
                ax.text(j, i, f'{v:.3g}', ha='center', va='center', fontsize=7,
                        color='k' if hi > lo and v > (lo + hi) / 2 else 'w')
            ax.set_xticks(range(len(g.values[0])), [str(v) for v in g.values[0]])
            ax.set_yticks(range(len(g.values[1])), [str(v) for v in g.values[1]])
            ax.set_xlabel(g.keys[0])
            ax.set_ylabel(g.keys[1])
            fig.colorbar(im, ax=ax, label=f'[{METRICS[m][0]}]')
        ax.set_title(f'{m}\nworst of {len(g.seeds)} seed(s)' + (' and the other keys' if len(g.keys) > 2 else ''),
                     fontsize=9)
    fig.suptitle(f'{g.name}: {os.path.basename(g.scenario) or "paper.yaml"}', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(g: Grid, rows: list, out: str, wall: float) -> dict:
    """NAME.json, NAME.md and NAME.png in ``out``: their paths."""
    os.makedirs(out, exist_ok=True)
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    paths = {x: os.path.join(out, f'{g.name}.{x}') for x in ('json', 'md', 'png')}
    with open(paths['json'], 'w') as f:
        json.dump({'commit': commit, 'date': time.strftime('%Y-%m-%d'), 'wall_s': round(wall, 1),
                   'grid': g._asdict(), 'cases': rows}, f, indent=1)
        f.write('\n')
    with open(paths['md'], 'w') as f:
        f.write(f'# Sweep {g.name} (commit {commit})\n\n{len(rows)} runs of the single-process loop on '
                f'{os.path.relpath(g.scenario, ROOT) if g.scenario else "paper.yaml"}'
                f'{f", {g.duration} s" if g.duration else ""}, seeds {list(g.seeds)} in {list(g.seed_keys)}; '
                f'{wall:.0f} s.\n\n{table(g, rows)}\n')
    figure(g, rows, paths['png'])
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='sweep', description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('grid', help='the grid YAML file')
    ap.add_argument('--out', default=None, help='output directory (default runs/sweeps/NAME)')
    ap.add_argument('--dry-run', action='store_true', help='list the cases and check their scenarios; run nothing')
    add_arguments(ap)
    a = ap.parse_args(argv)
    try:
        g = load_grid(a.grid)
    except GridError as e:
        print(f'sweep: {a.grid}: {e}', file=sys.stderr)
        return 2
    bad = check(g)
    todo = cases(g)
    if bad:
        (point, seed), why = bad[0]
        print(f'sweep: {a.grid}: {len(bad)} of {len(todo)} cases refused; the first, {point} seed {seed}: {why}',
              file=sys.stderr)
        return 2
    if a.dry_run:
        for point, seed in todo:
            print(json.dumps({**point, 'seed': seed}))
        print(f'{len(todo)} cases, every scenario valid', file=sys.stderr)
        return 0
    if a.workers < 0:
        ap.error('--workers must be >= 0')
    t0 = time.monotonic()
    rows = sweep(g, a.workers, a.scheduler)
    paths = write(g, rows, a.out or os.path.join(ROOT, 'runs', 'sweeps', g.name), time.monotonic() - t0)
    print(table(g, rows))
    print('wrote ' + ', '.join(paths.values()), file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())

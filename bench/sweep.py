#!/usr/bin/env python3
"""A sweep of single-process cases as Dask tasks against the same cases in one process (issue 31).

    python3 bench/sweep.py [--cases 40] [--duration 10] [--workers 2] [--out sweep.json]

The cases are the paper's mission for --duration seconds against the radio (a grid of comm.delay x
comm.loss, two seeds of the link model each; cpf_tools.sweep), --cases of them. They run first in
this process, one after the other (``--workers 0``), then on a LocalCluster of --workers processes
started for them (its start-up and shut-down counted), and the two results are compared case for
case and field by field. Prints a table and writes bench/results/sweep.json. A benchmark, not a
test: it asserts nothing (test_sweep.py checks the equality). Target (issue 31): 40 cases on a
2-worker LocalCluster >= 1.7x faster than one process, identical results.
"""
from __future__ import annotations

import argparse
import itertools
import time

import _common

from cpf_tools import sweep

DELAYS = (0.0, 0.05, 0.1, 0.25, 0.5)
LOSSES = (0.0, 0.1, 0.3, 0.5)


def grid(cases: int, duration: float) -> tuple:
    """(the Grid, the first ``cases`` of its cases): delay x loss x seeds 1, 2, ..."""
    seeds = max(1, -(-cases // (len(DELAYS) * len(LOSSES))))
    g = sweep.grid_from_dict({'name': 'bench_sweep', 'duration': duration,
                              'grid': {'comm.delay': list(DELAYS), 'comm.loss': list(LOSSES)},
                              'seeds': {'keys': ['comm.seed'], 'values': list(range(1, seeds + 1))},
                              'metrics': ['coordination_error_max', 'path_error_max', 'wire_residual_max']})
    items = [(g, p, s) for p, s in itertools.islice(sweep.cases(g), cases)]
    return g, items


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--cases', type=int, default=40)
    ap.add_argument('--duration', type=float, default=10.0, help='[s sim] per case')
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--out', default='sweep.json', help='file name in bench/results (or a path)')
    a = ap.parse_args(argv)
    info = _common.run_info(vars(a))
    _, items = grid(a.cases, a.duration)
    times, results = {}, {}
    for label, workers in (('one process', 0), (f'LocalCluster, {a.workers} workers', a.workers)):
        t0 = time.perf_counter()
        results[label] = sweep.run_tasks(sweep.run_case, items, workers=workers, label=f'bench {label}')
        times[label] = time.perf_counter() - t0
    one, dask = results.values()
    same = [{k: v for k, v in r.items() if k != 'wall_s'} for r in one] == \
        [{k: v for k, v in r.items() if k != 'wall_s'} for r in dask]
    base = times['one process']
    # the cases' own wall times (run_case's wall_s): what is left of the wall time is the cluster's
    # start-up, shut-down and hand-offs, and the workers' idle tail
    rows = [{'how': k, 'cases': len(items), 'wall_s': round(t, 2), 'speedup': round(base / t, 3),
             'identical': same, 'case_wall_sum_s': round(sum(r['wall_s'] for r in results[k]), 2)}
            for k, t in times.items()]
    print(_common.table(['how', 'cases', 'wall [s]', 'the cases\' own wall [s], summed', 'speed-up', 'identical results'],
                        [[r['how'], r['cases'], f'{r["wall_s"]:.1f}', f'{r["case_wall_sum_s"]:.1f}', f'{r["speedup"]:.2f}',
                          r['identical']] for r in rows]))
    print(f'per case (one process): {base / len(items):.2f} s; target: >= 1.7x with 2 workers, identical')
    path = _common.write_json(a.out, {'rows': rows, 'duration': a.duration}, info)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

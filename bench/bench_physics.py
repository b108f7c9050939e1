#!/usr/bin/env python3
"""Micro-benchmark of cpf_sim.dynamics: cost of one 10 ms physics step against N.

    python3 bench/bench_physics.py [--steps 100] [--repeats 15] [--sizes 1,3,6,12,24,48]

Each N flies the symmetric formation (mu = 60 deg, L = 3 m; N = 1 hangs straight above the load)
with hover forces plus a small varying perturbation and yaw rates, all wires taut: the
production path of the simulator (RK4, Udwadia-Kalaba wires, attitude loop, StepInfo). The time
per step is the best block mean over ``repeats`` blocks of ``steps`` steps (the machine is shared:
the minimum is the least noisy estimate); the median is reported too. Prints a table and writes
bench/results/physics.json. A benchmark, not a test: it asserts nothing.
Target (issue 3): <= 0.3 ms per step for N = 3, growing no worse than linearly in N up to 24.
"""
from __future__ import annotations

import argparse
import math
import platform
import statistics
import time

import numpy as np

import _common

from cpf_core.geometry import formation_offsets
from cpf_core.scenario import load_scenario
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state
from cpf_sim.params import SimParams


def setup(n):
    P = SimParams.from_scenario(load_scenario(uav_count=n))
    mu = np.full(n, math.radians(60.0)) if n > 1 else np.array([math.pi / 2])
    rho = formation_offsets(mu, 2 * np.pi * np.arange(n) / n, P.wire_length)
    load = np.array([0.0, 0.0, -10.0])
    state, f = hover_state(P, load + rho, load)
    return P, state, f


def prepare(n, steps):
    P, state, f = setup(n)
    dyn = Dynamics(P)
    rng = np.random.default_rng(n)
    pert = rng.normal(0.0, 0.05, (steps, n, 3))         # small force perturbations [N]
    yaw = rng.normal(0.0, 0.2, (steps, n))
    cmds = [(f + pert[k], yaw[k]) for k in range(steps)]
    s = state
    for k in range(min(50, steps)):                     # warm-up
        s, _ = dyn.step(s, cmds[k])
    return dyn, state, cmds


def block(dyn, state, cmds):
    """Mean time [s] of one step over the block; also checks the wires stayed taut."""
    s = state
    t0 = time.perf_counter()
    for c in cmds:
        s, info = dyn.step(s, c)
    dt = (time.perf_counter() - t0) / len(cmds)
    return dt, bool(s.taut.all() and s.slack_transitions == 0)


def bench_all(sizes, steps, repeats):
    """Blocks round-robin over N, so that every N sees the same machine load on average."""
    cases = {n: prepare(n, steps) for n in sizes}
    times = {n: [] for n in sizes}
    taut = {n: True for n in sizes}
    for _ in range(repeats):
        for n in sizes:
            dt, ok = block(*cases[n])
            times[n].append(dt)
            taut[n] &= ok
    for n in sizes:
        if not taut[n]:
            print(f'  note: N = {n} left the taut regime')
    return {n: (min(v) * 1e3, statistics.median(v) * 1e3) for n, v in times.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=100)
    ap.add_argument('--repeats', type=int, default=15)
    ap.add_argument('--sizes', default='1,3,6,12,24,48')
    ap.add_argument('--out', default='physics.json', help='file name in bench/results (or a path)')
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    sizes = [int(x) for x in a.sizes.split(',')]
    rows = []
    res = bench_all(sizes, a.steps, a.repeats)
    print(f'{"N":>4} {"ms/step (best)":>15} {"ms/step (median)":>17} {"x real time":>12} {"per UAV [ms]":>13}')
    for n in sizes:
        best, med = res[n]
        rows.append({'n': n, 'ms_per_step_best': round(best, 4), 'ms_per_step_median': round(med, 4),
                     'realtime_factor': round(10.0 / best, 1)})
        print(f'{n:>4} {best:>15.3f} {med:>17.3f} {10.0 / best:>12.1f} {best / n:>13.4f}', flush=True)
    by_n = {r['n']: r['ms_per_step_best'] for r in rows}
    result = {
        'benchmark': 'cpf_sim.dynamics.Dynamics.step, one 10 ms step (RK4 at 100 Hz, taut wires, incl. StepInfo)',
        'steps_per_block': a.steps, 'repeats': a.repeats,
        'numpy': np.__version__, 'arch': platform.machine(),
        'results': rows,
        'target': {'n3_ms_per_step_max': 0.3,
                   'n3_ms_per_step': by_n.get(3),
                   'n24_over_n3': round(by_n[24] / by_n[3], 2) if 3 in by_n and 24 in by_n else None,
                   'linear_bound_n24_over_n3': 8.0},
    }
    path = _common.write_json(a.out, result, run)
    print(f'load average {_common.loadavg()} (at the start {run["load_start"]}); wrote {path}')


if __name__ == '__main__':
    main()

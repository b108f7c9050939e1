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

With a rigid load (issue 32, ``--rigid``, default config/box.yaml and config/bar.yaml): the same
blocks from each scenario's start state, under its hover forces plus the same perturbation, with
the compiled RK4 step (``kernels.rk4_rigid``) and with the numpy RK4 stages it replaced
(``Dynamics._rk4_numpy``, forced), alternating; the rest of the step (the wires' lengths, the
box test, StepInfo) is the same compiled code in both. The ratio is the numpy stages' time over
the compiled step's, measured in the same run.
"""
from __future__ import annotations

import argparse
import math
import os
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
    return warmed(Dynamics(P), state, f, n, steps)


def warmed(dyn, state, f, seed, steps):
    """(dyn, state, the block's commands): the hover forces f plus seeded small perturbations and yaw
    rates, dyn warmed up on the first 50."""
    n = dyn.n
    rng = np.random.default_rng(seed)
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


def prepare_rigid(config, steps, numpy_stages):
    """(Dynamics, start state, commands) of a rigid-load scenario at its start state (the load at rest
    in the formation's first pose), hover forces plus the block's perturbation; ``numpy_stages``: the
    Dynamics integrates with its numpy stages (the compiled step's reference)."""
    from cpf_sim.initial import initial_state
    P, state, f, _ = initial_state(load_scenario(config))
    dyn = Dynamics(P)
    if numpy_stages:
        dyn._rk4 = dyn._rk4_numpy
    return warmed(dyn, state, f, 100 + dyn.n, steps)


def bench_rigid(configs, steps, repeats):
    """{config: (compiled best ms, numpy best ms, taut)}: the two paths alternating block by block."""
    cases = {(c, k): prepare_rigid(c, steps, k) for c in configs for k in (False, True)}
    times = {key: [] for key in cases}
    taut = {key: True for key in cases}
    for _ in range(repeats):
        for key, case in cases.items():
            dt, ok = block(*case)
            times[key].append(dt)
            taut[key] &= ok
    return {c: (min(times[(c, False)]) * 1e3, min(times[(c, True)]) * 1e3, taut[(c, False)] and taut[(c, True)])
            for c in configs}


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
    ap.add_argument('--rigid', default='config/box.yaml,config/bar.yaml',
                    help='rigid-load scenarios to time, compiled against numpy stages ("" for none)')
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
    rigid = []
    configs = [c for c in a.rigid.split(',') if c]
    if configs:
        print(f'\n{"rigid load":>18} {"N":>3} {"compiled ms/step":>17} {"numpy stages ms/step":>21} {"ratio":>6}')
        for c, (fast, slow, ok) in bench_rigid([c if os.path.isabs(c) else os.path.join(_common.ROOT, c) for c in configs], a.steps, a.repeats).items():
            name = os.path.basename(c)
            n = len(load_scenario(c).uavs)
            rigid.append({'scenario': name, 'n': n, 'ms_per_step_compiled': round(fast, 4),
                          'ms_per_step_numpy': round(slow, 4), 'ratio': round(slow / fast, 2), 'taut': ok})
            print(f'{name:>18} {n:>3} {fast:>17.3f} {slow:>21.3f} {slow / fast:>6.2f}' + ('' if ok else '  (left the taut regime)'),
                  flush=True)
    result = {
        'benchmark': 'cpf_sim.dynamics.Dynamics.step, one 10 ms step (RK4 at 100 Hz, taut wires, incl. StepInfo)',
        'steps_per_block': a.steps, 'repeats': a.repeats,
        'numpy': np.__version__, 'arch': platform.machine(),
        'results': rows,
        'rigid': rigid,
        'target': {'n3_ms_per_step_max': 0.3,
                   'n3_ms_per_step': by_n.get(3),
                   'n24_over_n3': round(by_n[24] / by_n[3], 2) if 3 in by_n and 24 in by_n else None,
                   'linear_bound_n24_over_n3': 8.0},
    }
    path = _common.write_json(a.out, result, run)
    print(f'load average {_common.loadavg()} (at the start {run["load_start"]}); wrote {path}')


if __name__ == '__main__':
    main()

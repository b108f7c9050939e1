#!/usr/bin/env python3
"""Where a lockstep step's wall time goes: the chain sim -> agents -> sim, from DDS write times.

    python bench/critical_path.py [--uavs 3] [--duration 20] [--repeats 2] [--extra "--compose-agents"]

Runs scripts/launch.sh (lockstep) with bench/probe.py --cmds and takes, for every step k after
the first second, the DDS source timestamps (the publisher's write call) of state k, of each
command answering k and of state k + 1:

* state k -> first / median / last command k: how long the agents take to answer, the last one
  being what the sim waits for (N agents share the machine's cores);
* last command -> state k + 1: the sim's part (delivery, taking the commands, physics, encoding,
  publishing).
Medians and 90th percentiles over the steps, and the RTF of the same run. The probe adds one
reader to /cpf/state and to every /uav<i>/cmd (a little extra publish cost). Asserts nothing.
"""
from __future__ import annotations

import argparse
import shlex
import statistics
import sys

import _common
from _system import probe_rtf, run_system


def breakdown(probe: dict, n: int, skip_steps: int = 100) -> dict:
    """Per-step phases [ms] from the probe's source timestamps (see the module docstring)."""
    state = {}
    for _, _, step, src, _ in probe['states']:
        if src:
            state.setdefault(step, src)
    cmds = {}
    for _, _, uid, step, src, _ in probe['cmds']:
        if src:
            cmds.setdefault(step, {}).setdefault(uid, src)
    rows = []
    for k in sorted(state):
        if k < skip_steps or k + 1 not in state or len(cmds.get(k, {})) != n:
            continue
        c = sorted(t - state[k] for t in cmds[k].values())
        rows.append((c[0], c[len(c) // 2], c[-1], state[k + 1] - state[k] - c[-1], state[k + 1] - state[k]))
    out = {'steps': len(rows)}
    for i, name in enumerate(('first_cmd', 'median_cmd', 'last_cmd', 'sim_part', 'step')):
        v = sorted(r[i] / 1e6 for r in rows)
        out[name] = {'median': statistics.median(v) if v else None,
                     'p90': v[int(0.9 * (len(v) - 1))] if v else None}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--uavs', type=int, default=3)
    ap.add_argument('--duration', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--repeats', type=int, default=2)
    ap.add_argument('--extra', default='', help='more launch.sh options, e.g. "--compose-agents"')
    ap.add_argument('--out', default='critical_path.json')
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    runs = []
    for rep in range(a.repeats):
        print(f'[critical_path] N={a.uavs} {a.extra} run {rep + 1}/{a.repeats}', file=sys.stderr, flush=True)
        r = run_system(a.uavs, a.duration, f'critical_n{a.uavs}_{rep}', cmds=True,
                       extra_args=shlex.split(a.extra))
        probe = r.get('probe') or {}
        if not probe.get('states') or not probe.get('cmds'):
            print('[critical_path]   no probe data', file=sys.stderr)
            continue
        b = breakdown(probe, a.uavs)
        b["rtf"] = probe_rtf(probe["states"])["rtf"]
        b['rc'] = r['rc']
        b['load_average'] = _common.loadavg()
        runs.append(b)

    def f(x):
        return '-' if x is None else f'{x:.3f}'
    tab = _common.table(['run', 'steps', 'RTF', 'state -> 1st cmd ms', 'state -> median cmd', 'state -> last cmd',
                         'last cmd -> next state', 'step ms (median)', 'step p90'],
                        [[i + 1, b['steps'], f(b['rtf']), f(b['first_cmd']['median']), f(b['median_cmd']['median']),
                          f(b['last_cmd']['median']), f(b['sim_part']['median']), f(b['step']['median']),
                          f(b['step']['p90'])] for i, b in enumerate(runs)])
    print(f'Lockstep critical path, N={a.uavs} {a.extra} (medians over steps; DDS write times)\n' + tab)
    print(f'\nload average {_common.loadavg()} (at the start {run["load_start"]})')
    print('wrote', _common.write_json(a.out, {'benchmark': 'lockstep critical path', 'uavs': a.uavs,
                                              'extra': a.extra, 'runs': runs, 'table': tab}, run))
    return 0


if __name__ == '__main__':
    sys.exit(main())

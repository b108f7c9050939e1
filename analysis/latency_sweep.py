"""How the closed loop tolerates a state-to-command latency, with and without compensation.

    python analysis/latency_sweep.py [--quick] [--out analysis/results]

Runs the single-process loop (cpf_tools.single_process.ClosedLoop: the same protocol and
modules as the nodes in lockstep, and the same states, field by field, as a recorded lockstep
run: tests/test_loop_data_equals_bag.py), with ``uavs.latency_steps: d`` on every UAV
(the command for state k acts from step k + d, cpf_sim.commands), for

* N = 3 (the paper's scenario, 25 s: the start, the acceleration and 7 s of cruise),
* N = 6 and N = 12 on a ring (21 s, as tests/test_large_teams.py),

each with the agents' latency compensation on (cpf_agent.latency: the law at the UAV's state
predicted over d steps) and off (the law at the state as measured). Per run: slack transitions
after 2 s, the largest wire residual, the coordination and path errors after 5 s, and the
largest tension spread (max - min) / mean after 5 s. Writes ``latency_sweep.json`` and
``latency_sweep.md`` to --out; progress on stderr. About 15 minutes on the project's 2-core
machine with --workers 2 (--quick: N = 3 and 6, d in {0, 3, 5}). A run into the default --out also
rewrites the block ``latency_margins`` of docs/latency.md (cpf_tools.doc_blocks: the largest
latency holding the bounds per team); --tables-only does only that, from the committed
latency_sweep.json.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = ((3, 'complete', 25.0), (6, 'ring', 21.0), (12, 'ring', 21.0))
LATENCIES = {3: (0, 1, 2, 3, 5, 8, 12, 16, 20, 30), 6: (0, 1, 2, 3, 5, 8, 12, 20, 30), 12: (0, 2, 3, 5, 8, 12, 20)}
QUICK = {3: (0, 3, 5), 6: (0, 3, 5)}
SLACK_AFTER, SETTLE = 2.0, 5.0      # [s sim]


def run(n: int, graph: str, duration: float, d: int, compensate: bool) -> dict:
    from cpf_tools.measured_loop import MeasuredLoop
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        yaml.safe_dump({'uavs': {'latency_steps': d}, 'graph': graph}, f)
    try:
        loop = MeasuredLoop(n, f.name, duration=duration)
    finally:
        os.unlink(f.name)
    for a in loop.agents:
        a.core.compensate = compensate
    steps = int(round(duration / loop.dt))
    slack_at, spread = None, 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        loop.step()
        t = (k + 1) * loop.dt
        if slack_at is None and t >= SLACK_AFTER:
            slack_at = loop.state.slack_transitions
        if t >= SETTLE:
            T = loop.info.tension
            spread = max(spread, float((T.max() - T.min()) / T.mean()) if T.mean() > 0 else float('inf'))
    s = loop.summary()
    return {'n': n, 'graph': graph, 'latency_steps': d, 'compensate': compensate, 'duration': duration,
            'slack_after_2s': int(s['slack_transitions'] - slack_at), 'residual_max': s['max_residual'],
            'coordination_error_after_5s': s['coord_error_worst_after_5s'],
            'path_error_after_5s': s['path_error_worst_after_5s'], 'tension_spread_after_5s': spread,
            'late_commands': int(loop.gate.late), 'wall_s': round(time.perf_counter() - t0, 1)}


def _run_item(item) -> dict:
    return run(*item)


def holds(r: dict) -> bool:
    """The issue-6 / issue-14 bounds: no slack after 2 s, residual < 1e-6 m, coordination < 0.01 m,
    path < 0.05 m, spread < 5 % (acceleration) after 5 s."""
    return (r['slack_after_2s'] == 0 and r['residual_max'] < 1e-6 and r['coordination_error_after_5s'] < 0.01
            and r['path_error_after_5s'] < 0.05 and r['tension_spread_after_5s'] < 0.05)


def table(rows: list) -> str:
    out = ['| N | graph | latency [steps] | [ms] | compensation | slack after 2 s | residual max [m] | '
           'coordination after 5 s [m] | path after 5 s [m] | tension spread after 5 s | bounds |',
           '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        out.append(f"| {r['n']} | {r['graph']} | {r['latency_steps']} | {10 * r['latency_steps']} | "
                   f"{'on' if r['compensate'] else 'off'} | {r['slack_after_2s']} | {r['residual_max']:.2g} | "
                   f"{r['coordination_error_after_5s']:.2g} | {r['path_error_after_5s']:.3f} | "
                   f"{100 * r['tension_spread_after_5s']:.2f} % | {'hold' if holds(r) else '**missed**'} |")
    return '\n'.join(out)


def margins(rows: list) -> list:
    """Per (N, compensation): the largest latency of the sweep up to which every run holds the bounds."""
    out = []
    for n, graph, _ in CASES:
        for comp in (True, False):
            rs = sorted((r for r in rows if r['n'] == n and r['compensate'] == comp), key=lambda r: r['latency_steps'])
            if not rs:
                continue
            best = -1
            for r in rs:
                if not holds(r):
                    break
                best = r['latency_steps']
            out.append({'n': n, 'graph': graph, 'compensate': comp, 'largest_latency_holding': best,
                        'swept': [r['latency_steps'] for r in rs]})
    return out


def missed(r: dict) -> str:
    """What a run that does not hold the bounds (holds) misses, in words."""
    out = []
    if r['slack_after_2s']:
        out.append(f"{r['slack_after_2s']} slack transitions")
    if r['residual_max'] >= 1e-6:
        out.append(f"residual {r['residual_max']:.2g} m")
    if r['coordination_error_after_5s'] >= 0.01:
        out.append(f"coordination {r['coordination_error_after_5s']:.2g} m")
    if r['path_error_after_5s'] >= 0.05:
        out.append(f"path {r['path_error_after_5s']:.3g} m")
    if not r['tension_spread_after_5s'] < 0.05:
        out.append(f"spread {100 * r['tension_spread_after_5s']:.0f} %")
    return ', '.join(out)


def margin_table(rows: list, margins_: list) -> str:
    """Per team: the largest latency of the sweep holding every bound, with the prediction and
    without it, and what the next latency swept misses."""
    def cell(n: int, comp: bool) -> str:
        m = next((x for x in margins_ if x['n'] == n and x['compensate'] == comp), None)
        if m is None:
            return 'not swept'
        best = m['largest_latency_holding']
        later = sorted((r for r in rows if r['n'] == n and r['compensate'] == comp and r['latency_steps'] > best),
                       key=lambda r: r['latency_steps'])
        if not later:
            return f'≥ {best} steps ({10 * best} ms), the largest swept'
        return f"{best} steps ({10 * best} ms; at {later[0]['latency_steps']}: {missed(later[0])})"
    out = ['| team | largest latency holding every bound, with the prediction | without it |', '|---|---|---|']
    for n, graph, _ in CASES:
        out.append(f"| N = {n} {graph} | {cell(n, True)} | {cell(n, False)} |")
    return '\n'.join(out)


def blocks(path: str | None = None) -> dict:
    """The docs' block ``latency_margins`` from the committed results (or ``path``): nothing is run."""
    with open(path or os.path.join(ROOT, 'analysis', 'results', 'latency_sweep.json')) as f:
        saved = json.load(f)
    return {'latency_margins': f"Swept on commit `{saved['commit'][:7]}` by `python analysis/latency_sweep.py` "
            '(`analysis/results/latency_sweep.json`, `.md`: every run); this table is written by '
            '`python analysis/latency_sweep.py --tables-only`.\n\n' + margin_table(saved['rows'], saved['margins'])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='latency_sweep', description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='N = 3 and 6, latency 0, 3, 5 steps')
    from cpf_tools.tasks import add_arguments
    add_arguments(ap)
    ap.add_argument('--out', default=os.path.join(ROOT, 'analysis', 'results'), help='output directory')
    ap.add_argument('--tables-only', action='store_true',
                    help='run nothing: rewrite the tables in README.md and docs/*.md from --out/latency_sweep.json')
    a = ap.parse_args(argv)
    if a.tables_only:
        from cpf_tools import doc_blocks as _blocks
        return _blocks.write_and_report(blocks(os.path.join(a.out, 'latency_sweep.json')))
    plan = []
    for n, graph, dur in CASES:
        for d in (QUICK if a.quick else LATENCIES).get(n, ()):
            for comp in ((True, False) if d > 0 else (True,)):
                plan.append((n, graph, dur, d, comp))
    # the runs are independent and deterministic: Dask tasks (cpf_tools.tasks)
    plan.sort(key=lambda x: -x[0])                   # the long N = 12 runs first
    from cpf_tools.tasks import run_tasks
    rows = run_tasks(_run_item, plan, workers=a.workers, scheduler=a.scheduler, label='latency_sweep', line=lambda r: (
        f'N={r["n"]} {r["graph"]} latency {r["latency_steps"]} compensation {"on" if r["compensate"] else "off"}: '
        f'slack after 2 s {r["slack_after_2s"]}, residual {r["residual_max"]:.2g} m, coordination '
        f'{r["coordination_error_after_5s"]:.2g} m, path {r["path_error_after_5s"]:.3f} m ({r["wall_s"]:.0f} s)'))
    rows.sort(key=lambda r: (r['n'], r['latency_steps'], not r['compensate']))
    from cpf_tools import report
    info = report.machine_info()
    m = margins(rows)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'latency_sweep.json'), 'w') as f:
        json.dump({'analysis': 'latency sweep, single-process loop (= lockstep)', 'quick': a.quick, 'machine': info,
                   'commit': subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=ROOT, capture_output=True,
                                            text=True).stdout.strip(),
                   'rows': rows, 'margins': m}, f, indent=2, default=float)
        f.write('\n')
    md = ['# Latency sweep (analysis/latency_sweep.py)', '',
          f"Generated {time.strftime('%Y-%m-%d')}{' (--quick)' if a.quick else ''}; single-process loop, the same "
          'states as lockstep. Bounds: no slack transition after 2 s, residual < 1e-6 m, coordination < 0.01 m, '
          'path < 0.05 m and tension spread < 5 % after 5 s.', '', table(rows), '',
          '| N | graph | compensation | largest latency holding the bounds [steps] |', '|---|---|---|---|']
    md += [f"| {x['n']} | {x['graph']} | {'on' if x['compensate'] else 'off'} | {x['largest_latency_holding']} "
           f"(swept {x['swept']}) |" for x in m]
    with open(os.path.join(a.out, 'latency_sweep.md'), 'w') as f:
        f.write('\n'.join(md) + '\n')
    print('\n'.join(md))
    from cpf_tools import doc_blocks as _blocks
    _blocks.after_run(a.out, blocks)
    return 0


if __name__ == '__main__':
    sys.exit(main())

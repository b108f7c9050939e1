"""How the coordination depends on how gamma crosses the network, on the paper's scenario.

    python bench/comm_sweep.py [--quick] [--out bench/results]

Runs the real multi-process system in lockstep (scripts/launch.sh --record, deterministic), once
per setting, and reads each bag with cpf_tools.bagmetrics:

* against ``--comm-threshold`` 0, 1e-4, 1e-3, 1e-2 and 0.05 m (delay 0, no loss);
* against ``--comm-delay`` 0 .. 0.5 s and ``--comm-loss`` 0 .. 0.5, at the default threshold.

For each run: the coordination error max|gamma_i - gamma_j| after 5 s, the path-following error
after 5 s, the gamma messages per second per agent (mean over the agents, whole run), the wire
residual, and whether the issue-6 coordination bound (< 0.01 m) holds. Writes
``comm_sweep.json``, ``comm_sweep.md`` (the tables) and ``comm_sweep.png`` to --out.
Progress goes to stderr. About 5 minutes on the project's 2-core machine (--quick: 3 runs).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

from _system import WORK, run_system

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
THRESHOLDS = (0.0, 1e-4, 1e-3, 1e-2, 0.05)
DELAYS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5)
LOSSES = (0.0, 0.1, 0.3, 0.5)
BOUND = 0.01


def run_one(args: list, duration: float, label: str) -> dict:
    """One recorded lockstep run of the paper scenario with launch.sh args; the bag's metrics."""
    from cpf_tools import bagmetrics
    tag = f'comm_sweep_{label}'
    r = run_system(3, duration, tag, record=True, probe=False, extra_args=args, timeout=900.0)
    if r['rc'] != 0:
        raise RuntimeError(f'{label}: launch.sh exited {r["rc"]}; logs in {r["log_dir"]}')
    m = bagmetrics.compute_metrics(bagmetrics.load_bag(os.path.join(WORK, tag, 'bag')))
    rates = m.get('gamma_messages_per_s') or {}
    out = {'args': args, 'coordination_error_max': m['coordination_error_max'],
           'path_error_max': m['path_error_max'], 'wire_residual_max': m['wire_residual_max'],
           'gamma_messages_per_s': sum(rates.values()) / max(len(rates), 1),
           'gammas_dropped': sum((m.get('agent_gammas_dropped') or {}).values()),
           'real_time_factor': m['real_time_factor'], 'wall': r['wall_total_s']}
    print(f'[comm_sweep] {label:28s} coord {out["coordination_error_max"]:.3g} m, path '
          f'{out["path_error_max"]:.3g} m, {out["gamma_messages_per_s"]:.1f} gamma/s per agent, '
          f'{out["wall"]:.0f} s wall', file=sys.stderr, flush=True)
    return out


def markdown(res: dict, default_threshold: float) -> str:
    def table(title, key, rows, unit):
        lines = [f'**{title}**', '', f'| {key} [{unit}] | coordination error after 5 s [m] | path error after 5 s [m] '
                 f'| γ messages / s per agent | γ dropped | < {BOUND} m |', '|---|---|---|---|---|---|']
        for v, r in rows:
            lines.append(f'| {v:g} | {r["coordination_error_max"]:.3g} | {r["path_error_max"]:.3g} | '
                         f'{r["gamma_messages_per_s"]:.1f} | {r["gammas_dropped"]} | '
                         f'{"yes" if r["coordination_error_max"] < BOUND else "**no**"} |')
        return '\n'.join(lines) + '\n'
    return '\n'.join([
        table('Against the threshold (no delay, no loss)', 'threshold', res['threshold'], 'm'),
        table(f'Against the link delay (threshold {default_threshold:g} m, no loss)', 'delay', res['delay'], 's'),
        table(f'Against the loss (threshold {default_threshold:g} m, no delay)', 'loss', res['loss'], '0..1')])


def plot(res: dict, path: str, default_threshold: float) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (key, label) in zip(axes, (('threshold', 'threshold [m]'), ('delay', 'link delay [s]'),
                                       ('loss', 'loss probability'))):
        xs = [v for v, _ in res[key]]
        ax.semilogy(xs, [max(r['coordination_error_max'], 1e-9) for _, r in res[key]], 'o-', label='coordination error')
        ax.axhline(BOUND, color='r', lw=0.8, ls='--', label=f'bound {BOUND} m')
        ax.set_xlabel(label)
        ax.set_ylabel('max |γi − γj| after 5 s [m]')
        ax2 = ax.twinx()
        ax2.plot(xs, [r['gamma_messages_per_s'] for _, r in res[key]], 's:', color='tab:green')
        ax2.set_ylabel('γ messages / s per agent', color='tab:green')
        if key == 'threshold':
            ax.set_xscale('symlog', linthresh=1e-4)
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(loc='upper left', fontsize=8)
    fig.suptitle(f'Paper scenario, lockstep: event-triggered γ (delay and loss at threshold {default_threshold:g} m)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=os.path.join(ROOT, 'bench', 'results'))
    ap.add_argument('--quick', action='store_true', help='one run per sweep (a smoke test)')
    ap.add_argument('--duration', type=float, default=0.0, help='sim seconds per run (0: the scenario\'s)')
    a = ap.parse_args(argv)
    from cpf_core.scenario import load_scenario
    paper = load_scenario(os.path.join(ROOT, 'config', 'paper.yaml'))
    default = paper.comm.threshold
    duration = a.duration if a.duration > 0 else paper.duration
    sweeps = {'threshold': THRESHOLDS, 'delay': DELAYS, 'loss': LOSSES}
    if a.quick:
        sweeps = {'threshold': (THRESHOLDS[2],), 'delay': (0.1,), 'loss': (0.3,)}
    res = {k: [] for k in sweeps}
    t0 = time.monotonic()
    for key, values in sweeps.items():
        for v in values:
            args = (['--comm-threshold', f'{v:g}'] if key == 'threshold' else
                    [f'--comm-{key}', f'{v:g}', '--comm-threshold', f'{default:g}'])
            res[key].append((v, run_one(args, duration, f'{key}-{v:g}')))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'comm_sweep.json'), 'w') as f:
        json.dump({'default_threshold': default, 'bound': BOUND, 'wall': time.monotonic() - t0,
                   **{k: [[v, r] for v, r in rows] for k, rows in res.items()}}, f, indent=1)
    md = markdown(res, default)
    with open(os.path.join(a.out, 'comm_sweep.md'), 'w') as f:
        f.write(md)
    plot(res, os.path.join(a.out, 'comm_sweep.png'), default)
    print(md)
    return 0


if __name__ == '__main__':
    sys.exit(main())

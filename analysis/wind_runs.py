"""Today's law in wind (issue 29): the paper's controller with the tension sharing, measured in the
issue's four winds, the baseline that a controller that looks at the load (issue 30) must beat.

    python analysis/wind_runs.py [--configs circle3,ring6,figure8] [--winds calm,tether,breeze,strong]
                                 [--seeds 5] [--workers 2 | --scheduler ADDRESS] [--no-bags] [--out analysis/results] [--tables-only]

For each configuration and wind, five seeds of the turbulence (1..5; calm air has none, so one run)
on the in-process loop (cpf_tools.loop_data.run: the same states as the nodes), measured with
cpf_tools.metrics_wind; then one lockstep bag per configuration and wind (seed 1, ``scripts/launch.sh
--config ... --compose-agents --record``), whose metrics and states must equal the loop's run of the
same seed, field by field. Writes ``wind_runs.json``, ``wind_runs.md`` and the figures
``wind_baseline.png`` (load error per case) and ``wind_strong_circle3.png`` (the wind figure of the
strong wind's bag, cpf_tools.plot) to --out; progress on stderr; the tables into docs/wind.md
(blocks ``wind_runs``; ``--tables-only`` does only that and redraws wind_baseline.png, from the
committed wind_runs.json).
About 25 minutes on the project's 2-core machine (8 with --no-bags). Use a ROS_DOMAIN_ID of your own.

The winds (every one blows east, across the circle's centre; 1/7 power-law shear about 10 m, the
path's height; Dryden turbulence with the scale lengths of 10 m, MIL-F-8785C low altitude):

| wind | mean | turbulence | gust |
|---|---|---|---|
| calm | 0: still air, every body's quadratic drag | - | - |
| tether | 1.2 m/s | sigma 0.5 m/s | - |
| breeze | 5 m/s | sigma 1.5 m/s | - |
| strong | 8 m/s | sigma 2.5 m/s | 4 m/s, 1 - cos, 2 s, 2 s into the cruise (20 s; 14 s on the figure-8) |

``paper`` (no wind: section: the paper's plant with the UAVs' linear D v and no drag on the load) is
a further reference row.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

# configuration: (scenario YAML over paper.yaml, the strong wind's gust start [s]: 2 s into the cruise, what it is)
FIG8_LENGTH = 26.220576          # [m] the lemniscate of a = 5 m (cpf_core.paths)
CONFIGS = {
    'circle3': ('', 20.0, "N = 3 complete, the paper's circle at 3 m/s"),
    'ring6': ('uavs: {count: 6}\ngraph: ring\n', 20.0, "N = 6 ring, the paper's circle at 3 m/s"),
    'figure8': ('duration: 32.0\n'
                'path: {kind: lemniscate, center: [0.0, 0.0, -10.0], a: 5.0, heading_deg: 0.0}\n'
                'profile:\n'
                '  - {gamma_start: 0.0, gamma_end: 2.0, v_start: 0.3, v_end: 1.0}\n'
                f'  - {{gamma_start: 2.0, gamma_end: {FIG8_LENGTH - 2.0:.6f}, v_start: 1.0, v_end: 1.0}}\n'
                f'  - {{gamma_start: {FIG8_LENGTH - 2.0:.6f}, gamma_end: {FIG8_LENGTH:.6f}, v_start: 1.0, v_end: 0.0}}\n',
                14.0, 'N = 3 complete, a figure-8 (lemniscate, a = 5 m) at 1 m/s'),
}
_AIR = ("  mean: {{speed: {speed}, direction: [0.0, 1.0, 0.0], height: 10.0, shear: power, exponent: 0.142857}}\n"
        "  turbulence: {{seed: {seed}, sigma: {sigma}, height: 10.0}}\n")
WINDS = {   # name: (mean [m/s], sigma [m/s], gust amplitude [m/s] or 0, what it is)
    'calm': (0.0, 0.0, 0.0, 'calm (still air)'),
    'tether': (1.2, 0.5, 0.0, "Tether_Lift's level: 1.2 m/s, σ 0.5 m/s"),
    'breeze': (5.0, 1.5, 0.0, 'fresh breeze: 5 m/s, σ 1.5 m/s'),
    'strong': (8.0, 2.5, 4.0, 'strong: 8 m/s, σ 2.5 m/s, a 4 m/s gust of 2 s'),
    'paper': (None, None, None, "the paper's plant (no wind: section)"),
}
SHORT = {'calm': 'calm (still air)', 'tether': "Tether_Lift's\n1.2 m/s, σ 0.5", 'breeze': 'fresh breeze\n5 m/s, σ 1.5',
         'strong': 'strong\n8 m/s, σ 2.5, gust 4', 'paper': "the paper's plant\n(no wind: section)"}
METRICS = ('load_error_rmse', 'load_error_max', 'path_error_rmse', 'path_error_max', 'tension_spread_mean',
           'tension_spread_max', 'slack_transitions', 'limit_time', 'tilt_max_deg', 'load_wind_rms',
           'load_drag_max', 'uav_drag_max')
# the states compared between a bag and the loop's run of the same seed (with the metrics)
COMPARED = ('t', 'uav_pos', 'uav_vel', 'load_pos', 'load_vel', 'tension', 'commanded_force', 'uav_wind',
            'uav_drag', 'load_wind', 'load_drag', 'slack_transitions')


def scenario_text(config: str, wind: str, seed: int) -> str:
    """The scenario YAML of one run (merged over paper.yaml by cpf_core.scenario)."""
    base, gust_start, _ = CONFIGS[config]
    mean, sigma, gust, _ = WINDS[wind]
    text = f'{base}name: wind_{config}_{wind}_s{seed}\n'
    if mean is None:
        return text
    if mean == 0.0:
        return text + 'wind: {}\n'
    text += 'wind:\n' + _AIR.format(speed=mean, seed=seed, sigma=sigma)
    if gust:
        text += (f'  gusts: [{{amplitude: {gust}, direction: [0.0, 1.0, 0.0], start: {gust_start}, '
                 'duration: 2.0}]\n')
    return text


def seeds_of(wind: str, seeds: int) -> list:
    """Calm air and the paper's plant have no turbulence: one run."""
    return [1] if WINDS[wind][1] in (None, 0.0) else list(range(1, seeds + 1))


def _write(work: str, config: str, wind: str, seed: int) -> str:
    path = os.path.join(work, f'{config}_{wind}_s{seed}.yaml')
    with open(path, 'w') as f:
        f.write(scenario_text(config, wind, seed))
    return path


def loop_run(args) -> dict:
    """One seed on the in-process loop: its metrics (and, with keep, the data's compared series)."""
    work, config, wind, seed, keep = args
    from cpf_tools import loop_data
    from cpf_tools.metrics_wind import wind_metrics
    t0 = time.monotonic()
    data = loop_data.run(scenario=_write(work, config, wind, seed))
    out = {'config': config, 'wind': wind, 'seed': seed, 'wall_s': round(time.monotonic() - t0, 1),
           **{k: wind_metrics(data)[k] for k in METRICS + ('cruise_window',)}}
    if keep:
        import numpy as np
        np.savez(os.path.join(work, f'{config}_{wind}_s{seed}.npz'), **{k: data[k] for k in COMPARED})
    return out


def bag_check(work: str, config: str, wind: str, loop: dict) -> dict:
    """One lockstep bag of seed 1: its metrics and states against the loop's run of seed 1."""
    import numpy as np
    from cpf_tools import bagmetrics
    from cpf_tools.analysis_runs import record
    from cpf_tools.metrics_wind import wind_metrics
    case = f'{config}_{wind}'
    _, fig, wall = record(case, work, ['--config', _write(work, config, wind, 1)])
    data = bagmetrics.load_bag(os.path.join(work, case, 'bag'))
    ref = np.load(os.path.join(work, f'{config}_{wind}_s1.npz'))
    differ = [k for k in COMPARED if not np.array_equal(np.asarray(data[k]), ref[k])]
    m = wind_metrics(data)
    differ += [k for k in METRICS if not (m[k] == loop[k] or (m[k] != m[k] and loop[k] != loop[k]))]
    return {'case': case, 'wall_s': wall, 'steps': int(len(data['t'])), 'equal': not differ, 'differ': differ,
            'figure': os.path.join(fig, 'wind.png')}


def summarise(runs: list) -> list:
    """Per (config, wind): the mean and the worst of every metric over the seeds."""
    import numpy as np
    out = []
    for config in CONFIGS:
        for wind in WINDS:
            rs = [r for r in runs if r['config'] == config and r['wind'] == wind]
            if not rs:
                continue
            row = {'config': config, 'wind': wind, 'seeds': [r['seed'] for r in rs]}
            for k in METRICS:
                v = np.array([r[k] for r in rs], dtype=float)
                row[k] = {'mean': float(np.mean(v)), 'worst': float(np.max(v))}
            out.append(row)
    return out


def _mw(c: dict, scale: float = 1.0, fmt: str = '.3f') -> str:
    m, w = c['mean'] * scale, c['worst'] * scale
    return f'{m:{fmt}}' if abs(m - w) <= 1e-12 * max(1.0, abs(w)) else f'{m:{fmt}} ({w:{fmt}})'


def table(saved: dict) -> str:
    """The results' table (``saved``: the results file's 'results', with 'summary' and 'bags')."""
    rows = ['Each cell: the mean over the seeds, and in brackets the worst. The load error is the load\'s '
            'distance from the load path at the team\'s mean gamma, in cruise.', '',
            '| configuration | wind | load error RMSE [m] | load error max [m] | UAV path error RMSE [m] | '
            'tension spread, cruise mean [%] | slack transitions | time at a limit [s] | largest tilt [deg] | '
            'wind at the load, rms [m/s] | bag = loop |',
            '|---|---|---|---|---|---|---|---|---|---|---|']
    bags = {b['case']: b for b in saved.get('bags', [])}
    for r in saved['summary']:
        b = bags.get(f'{r["config"]}_{r["wind"]}')
        eq = '–' if b is None else ('yes' if b['equal'] else 'NO: ' + ', '.join(b['differ']))
        n = len(r['seeds'])
        rows.append(f'| {CONFIGS[r["config"]][2]} | {WINDS[r["wind"]][3]}{"" if n > 1 else " (1 run)"} | '
                    f'{_mw(r["load_error_rmse"])} | {_mw(r["load_error_max"])} | {_mw(r["path_error_rmse"])} | '
                    f'{_mw(r["tension_spread_mean"], 100, ".1f")} | {_mw(r["slack_transitions"], 1, ".0f")} | '
                    f'{_mw(r["limit_time"], 1, ".2f")} | {_mw(r["tilt_max_deg"], 1, ".1f")} | '
                    f'{_mw(r["load_wind_rms"], 1, ".2f")} | {eq} |')
    return '\n'.join(rows)


def blocks(path=None) -> dict:
    """The docs' block ``wind_runs`` from the committed results (or ``path``): nothing is run."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('wind_runs', table, path)


def _root() -> str:
    from cpf_tools.doc_blocks import ROOT
    return ROOT


def figure(saved: dict, commit: str, out: str) -> None:
    """wind_baseline.png: the load error (RMSE bars, max markers) of every configuration and wind."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    winds = [w for w in WINDS if any(r['wind'] == w for r in saved['summary'])]
    configs = [c for c in CONFIGS if any(r['config'] == c for r in saved['summary'])]
    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    width = 0.8 / max(1, len(configs))
    for j, c in enumerate(configs):
        rs = {r['wind']: r for r in saved['summary'] if r['config'] == c}
        x = np.arange(len(winds)) + (j - (len(configs) - 1) / 2) * width
        rm = [rs[w]['load_error_rmse']['mean'] if w in rs else np.nan for w in winds]
        rw = [rs[w]['load_error_rmse']['worst'] if w in rs else np.nan for w in winds]
        mx = [rs[w]['load_error_max']['worst'] if w in rs else np.nan for w in winds]
        ax.bar(x, rm, width, label=f'{CONFIGS[c][2]}: RMSE (mean over seeds)', color=f'C{j}', alpha=0.8)
        ax.errorbar(x, rm, yerr=[np.zeros(len(rm)), np.array(rw) - np.array(rm)], fmt='none', ecolor='k', lw=0.8)
        ax.plot(x, mx, 'v', color=f'C{j}', mec='k', ms=6)
    ax.plot([], [], 'v', color='0.6', mec='k', label='max (worst seed)')
    ax.set_xticks(np.arange(len(winds)), [SHORT[w] for w in winds])
    ax.set_yscale('log')
    ax.set_ylabel('load error in cruise [m]: |p_load - p_L(γ̄)|')
    ax.set_title(f"The paper's law in wind: the load's distance from its path (commit {commit})")
    ax.grid(True, which='both', axis='y', alpha=0.3)
    ax.legend(fontsize=7, loc='upper left')
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='wind_runs', description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('--configs', default=','.join(CONFIGS), help=f'comma-separated from {", ".join(CONFIGS)}')
    ap.add_argument('--winds', default=','.join(WINDS), help=f'comma-separated from {", ".join(WINDS)}')
    ap.add_argument('--seeds', type=int, default=5, help='turbulence seeds 1..K per windy case (default 5)')
    from cpf_tools.tasks import add_arguments, run_tasks
    add_arguments(ap)
    ap.add_argument('--no-bags', action='store_true', help='no lockstep bags (the loop only)')
    ap.add_argument('--out', default=os.path.join(_root(), 'analysis', 'results'), help='output directory')
    ap.add_argument('--keep', metavar='DIR', help='keep the scenarios, bags and logs in DIR')
    ap.add_argument('--tables-only', action='store_true',
                    help='run nothing: rewrite the tables in docs/*.md and wind_baseline.png from --out/wind_runs.json')
    a = ap.parse_args(argv)
    from cpf_tools import doc_blocks
    if a.tables_only:
        from cpf_tools.analysis_runs import load
        saved = load(os.path.join(a.out, 'wind_runs.json'))
        figure(saved['results'], saved['commit'], os.path.join(a.out, 'wind_baseline.png'))
        return doc_blocks.write_and_report(blocks(os.path.join(a.out, 'wind_runs.json')))
    configs, winds = [c for c in a.configs.split(',') if c], [w for w in a.winds.split(',') if w]
    bad = [c for c in configs if c not in CONFIGS] + [w for w in winds if w not in WINDS]
    if bad or a.seeds < 1 or a.workers < 0:
        ap.error(f'unknown configuration or wind {bad}' if bad else '--seeds must be >= 1 and --workers >= 0')
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=_root(), capture_output=True,
                            text=True).stdout.strip()           # the tree the runs start from
    work = a.keep or tempfile.mkdtemp(prefix='wind_runs_')
    os.makedirs(work, exist_ok=True)
    os.makedirs(a.out, exist_ok=True)
    jobs = [(work, c, w, s, s == 1 and not a.no_bags and w != 'paper') for c in configs for w in winds
            for s in seeds_of(w, a.seeds)]
    try:
        runs = run_tasks(loop_run, jobs, workers=a.workers, scheduler=a.scheduler, label='wind_runs loop', line=lambda r: (
            f'{r["config"]} {r["wind"]} seed {r["seed"]}: load error RMSE {r["load_error_rmse"]:.3f} m, max '
            f'{r["load_error_max"]:.3f} m, slack {r["slack_transitions"]} ({r["wall_s"]:.0f} s)'))
        bags = []
        if not a.no_bags:
            todo = [(c, w) for c in configs for w in winds if w != 'paper']
            for k, (c, w) in enumerate(todo):
                loop = next(r for r in runs if r['config'] == c and r['wind'] == w and r['seed'] == 1)
                b = bag_check(work, c, w, loop)
                print(f'[wind_runs] bag {k + 1}/{len(todo)} {b["case"]}: {b["steps"]} states, bag = loop: '
                      f'{b["equal"]} {b["differ"] or ""} ({b["wall_s"]:.0f} s)', file=sys.stderr, flush=True)
                if b['case'] == 'circle3_strong' and os.path.exists(b['figure']):
                    shutil.copy(b['figure'], os.path.join(a.out, 'wind_strong_circle3.png'))
                b.pop('figure')
                bags.append(b)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    results = {'seeds': a.seeds, 'runs': runs, 'summary': summarise(runs), 'bags': bags}
    saved = {'commit': commit, 'date': time.strftime('%Y-%m-%d'), 'results': results}
    with open(os.path.join(a.out, 'wind_runs.json'), 'w') as f:
        json.dump(saved, f, indent=1)
        f.write('\n')
    with open(os.path.join(a.out, 'wind_runs.md'), 'w') as f:
        f.write(f'# The paper\'s law in wind (commit {commit}, {saved["date"]})\n\n{table(results)}\n')
    figure(results, commit, os.path.join(a.out, 'wind_baseline.png'))
    print(table(results))
    doc_blocks.after_run(a.out, lambda path: blocks(path))
    return 0 if all(b['equal'] for b in bags) else 1


if __name__ == '__main__':
    sys.exit(main())

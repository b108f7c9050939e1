"""The figure nobody publishes (issue 30): the load's error against the wind's level and against the
radio's delay x loss, for the paper's law and the tilt law on the same axes.

    python analysis/load_law_sweeps.py [--workers 2 | --scheduler ADDRESS] [--out analysis/results] [--tables-only]

Every run is the paper's mission (N = 3 complete, the circle at 3 m/s) on the in-process loop (the
same states as the nodes), with config/sensors.yaml's sensors (seed 1):

- the wind: a mean wind from the east of WIND_LEVELS m/s at 10 m with turbulence of sigma = 0.3 x
  the mean (analysis/wind_runs.py's Dryden and shear, seed 1; 0: still air);
- the radio, in Tether_Lift's wind (1.2 m/s, sigma 0.5 m/s): a delay of DELAYS s on every link and a
  loss of LOSSES (comm: delay, loss; seed 1), with a latency of 3 steps.

Each is measured with cpf_tools.metrics_wind (the load's distance from p_L(gamma_bar) in cruise).
Writes ``load_law_sweeps.json``, ``.md`` and ``load_law_sweeps.png`` to --out, and the table into
docs/load_control.md (block ``load_law_sweeps``; ``--tables-only`` does only that, from the
committed json). About 5 minutes on 2 cores.
"""
from __future__ import annotations

import os
import sys

WIND_LEVELS = (0.0, 1.2, 2.5, 5.0, 6.5, 8.0)     # [m/s] the mean wind at 10 m
DELAYS = (0.0, 0.1, 0.25, 0.5)                   # [s]
LOSSES = (0.0, 0.3, 0.5)
LAWS = ('paper', 'tilt')
AIR = ("wind:\n  mean: {{speed: {speed}, direction: [0.0, 1.0, 0.0], height: 10.0, shear: power, exponent: 0.142857}}\n"
       "  turbulence: {{seed: 1, sigma: {sigma}, height: 10.0}}\n")


def _sensors() -> str:
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py').sensors_text(1) + '\n'


def jobs() -> list:
    """[(sweep, x, loss, law, scenario YAML over paper.yaml)]."""
    out = []
    for law in LAWS:
        for w in WIND_LEVELS:
            air = AIR.format(speed=w, sigma=round(0.3 * w, 6)) if w > 0 else 'wind: {}\n'
            out.append(('wind', w, 0.0, law, air))
        for loss in LOSSES:
            for d in DELAYS:
                radio = f'comm: {{delay: {d}, loss: {loss}, seed: 1}}\nuavs: {{latency_steps: 3}}\n'
                out.append(('radio', d, loss, law, AIR.format(speed=1.2, sigma=0.5) + radio))
    return out


def run_one(job) -> dict:
    sweep, x, loss, law, text = job
    from cpf_tools.doc_blocks import load_script
    w, m, wall = load_script('analysis/load_law_runs.py').measure(text + _sensors() + f'load_control: {{law: {law}}}\n')
    return {'sweep': sweep, 'x': x, 'loss': loss, 'law': law, 'wall_s': wall,
            'load_error_rmse': w['load_error_rmse'], 'load_error_max': w['load_error_max'],
            'tension_spread_max': w['tension_spread_max'], 'slack_after_2s': int(m['slack_transitions_after_2s'])}


def table(results: list) -> str:
    def cell(r):
        return f'{100 * r["load_error_rmse"]:.2f} / {100 * r["load_error_max"]:.1f}' + \
            (f' ({r["slack_after_2s"]} slack)' if r['slack_after_2s'] else '')
    by = {(r['sweep'], r['x'], r['loss'], r['law']): r for r in results}
    rows = ['| mean wind [m/s] | ' + ' | '.join(f'{w:g}' for w in WIND_LEVELS) + ' |',
            '|---|' + '---|' * len(WIND_LEVELS)]
    for law in LAWS:
        rows.append(f'| {law} | ' + ' | '.join(cell(by[('wind', w, 0.0, law)]) if ('wind', w, 0.0, law) in by else '–'
                                                for w in WIND_LEVELS) + ' |')
    rows += ['', '| delay [s] | ' + ' | '.join(f'{d:g}' for d in DELAYS) + ' |', '|---|' + '---|' * len(DELAYS)]
    for law in LAWS:
        for loss in LOSSES:
            rows.append(f'| {law}, loss {loss:g} | ' + ' | '.join(
                cell(by[('radio', d, loss, law)]) if ('radio', d, loss, law) in by else '–' for d in DELAYS) + ' |')
    return ('Load error RMSE / max [cm] in cruise; real sensors (config/sensors.yaml, seed 1); the radio rows in '
            "Tether_Lift's wind with a latency of 3 steps.\n\n" + '\n'.join(rows))


def figure(results: list, path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6))
    style = {'paper': dict(color='tab:red', marker='o'), 'tilt': dict(color='tab:blue', marker='s')}
    name = {'paper': "the paper's law", 'tilt': 'the tilt law'}
    for law in LAWS:
        rs = sorted((r for r in results if r['sweep'] == 'wind' and r['law'] == law), key=lambda r: r['x'])
        a.plot([r['x'] for r in rs], [100 * r['load_error_rmse'] for r in rs], label=name[law], **style[law])
        for loss, ls in zip(LOSSES, ('-', '--', ':')):
            rs = sorted((r for r in results if r['sweep'] == 'radio' and r['law'] == law and r['loss'] == loss),
                        key=lambda r: r['x'])
            b.plot([r['x'] for r in rs], [100 * r['load_error_rmse'] for r in rs], linestyle=ls,
                   label=f'{name[law]}, loss {loss:g}', **style[law])
    a.set(xlabel='mean wind at 10 m [m/s] (turbulence σ = 0.3 × mean)', ylabel='load error RMSE in cruise [cm]',
          yscale='log', title='the load against the wind')
    b.set(xlabel='delay on every link [s]', ylabel='load error RMSE in cruise [cm]', yscale='log',
          title="against the radio (Tether_Lift's wind, latency 3 steps)")
    for ax in (a, b):
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("N = 3, the paper's circle at 3 m/s, real sensors: the paper's law and the tilt law")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('load_law_sweeps', table, path)


def main(argv=None) -> int:
    from cpf_tools import doc_blocks
    runs = doc_blocks.load_script('analysis/load_law_runs.py')
    return runs.study('load_law_sweeps', __doc__, argv, jobs(), run_one, lambda r: (
        f'{r["sweep"]} {r["x"]:g} loss {r["loss"]:g} {r["law"]}: load error RMSE {100 * r["load_error_rmse"]:.2f} cm'),
        'The load against the wind and the radio, both laws', table, blocks,
        after=lambda out, results: figure(results, os.path.join(out, 'load_law_sweeps.png')))

if __name__ == '__main__':
    sys.exit(main())

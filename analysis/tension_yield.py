"""The tension sharing's yield κ under the tilt law (issue 30, load_control.tension_yield): how stiffly
each UAV holds against its wire, against the load's error and the tension spread.

    python analysis/tension_yield.py [--workers 2 | --scheduler ADDRESS] [--out analysis/results]
                                     [--tables-only]

Each of analysis/load_law_runs.py's cases but the strong wind is flown by the tilt law (paper.yaml's
gains) with κ in KAPPAS, with perfect sensing and wind seed 1 (load_law_runs' perfect rows at
κ = 0.5), and at REAL_KAPPAS also with config/sensors.yaml's sensors for seeds 1 to SEEDS (the seed
of the sensors and of the wind, as load_law_runs; a real row is the worst seed of each figure).
Along its wire a UAV gives way to an excess tension by (1 + κ) / k_s (k_s = 27.5 N/m,
docs/tension_sharing.md): lower κ holds the load stiffer and makes the tensions carry what the air
does to it. Each run is measured as in load_law_runs (cpf_tools.metrics_wind in cruise; slack
transitions after 2 s), and each cell is marked where it meets every bound of the issue's row
(``bounds``: cpf_tools.targets; the issue asks them with noise on, worst of 5 seeds; calm: at most
the paper's law's errors with the same sensing, flown here too). Writes ``tension_yield.json``,
``.md`` and ``tension_yield.png`` (the load's RMSE against the tension spread, a line per case
through κ) to --out, and the table into docs/load_control.md (block ``tension_yield``;
--tables-only does only that). About 10 minutes on 2 cores.
"""
from __future__ import annotations

import os
import sys

KAPPAS = (0.5, 0.0, -0.5, -0.8, -1.0)    # paper.yaml's 0.5 first; -1 cancels the measured force along the wire
CASES = ('calm', 'push', 'gust', 'tether', 'tether_figure8', 'tether_ring6', 'breeze', 'breeze_ring6', 'breeze_radio')
REAL_KAPPAS = (0.5, -0.5)              # also with config/sensors.yaml's sensors, for seeds 1 .. SEEDS
SEEDS = 5
LABELS = {'calm': "calm, the paper's mission, N = 3", 'push': 'a steady 0.5 N push on the load, east, N = 3',
          'gust': "config/gust.yaml's 2 N, 2 s push, N = 3", 'tether': "Tether_Lift's wind, the circle, N = 3",
          'tether_figure8': "Tether_Lift's wind, a figure-8 at 1 m/s, N = 3",
          'tether_ring6': "Tether_Lift's wind, the circle, N = 6 ring", 'breeze': 'the fresh breeze, the circle, N = 3',
          'breeze_ring6': 'the fresh breeze, the circle, N = 6 ring',
          'breeze_radio': 'the fresh breeze, the circle, N = 3, comm delay 0.1 s, loss 0.3, latency 3 steps'}
# the bounds of each case's row (cpf_tools.targets); calm: at most the paper's law's errors with the same
# sensing, flown in the same study (PAPER_CASES)
PAPER_CASES = ('calm',)


def targets() -> dict:
    from cpf_tools import targets as T
    return {'push': T.LOAD_PUSH, 'gust': T.LOAD_GUST, 'tether': T.LOAD_TETHER, 'tether_ring6': T.LOAD_TETHER,
            'tether_figure8': T.LOAD_FIGURE8, 'breeze': T.LOAD_BREEZE, 'breeze_ring6': T.LOAD_BREEZE,
            'breeze_radio': T.LOAD_RADIO}


def _runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py')


def law_text(kappa: float) -> str:
    """The load_control: section of the tilt law with the yield ``kappa``."""
    return f'load_control: {{law: tilt, tension_yield: {kappa!r}}}\n'


def jobs() -> list:
    """(case, kappa, sensing, seed, the scenario YAML over paper.yaml) of every run; kappa None: the
    paper's law (PAPER_CASES, the calm row's bound)."""
    runs = _runs()
    cases = runs.cases()
    real = lambda c, seed: cases[c][1](seed) + runs.sensors_text(seed) + '\n'
    out = [(c, k, 'perfect', 1, cases[c][1](1) + law_text(k)) for c in CASES for k in KAPPAS]
    out += [(c, k, 'real', seed, real(c, seed) + law_text(k))
            for c in CASES for k in REAL_KAPPAS for seed in range(1, SEEDS + 1)]
    out += [(c, None, 'perfect', 1, cases[c][1](1) + PAPER_LAW) for c in PAPER_CASES]
    out += [(c, None, 'real', seed, real(c, seed) + PAPER_LAW) for c in PAPER_CASES for seed in range(1, SEEDS + 1)]
    return out


PAPER_LAW = 'load_control: {law: paper}\n'
FIELDS = ('load_error_rmse', 'load_error_max', 'path_error_rmse', 'path_error_max', 'tension_spread_mean',
          'tension_spread_max', 'slack_after_2s', 'coordination_error_max')


def run_one(job) -> dict:
    case, kappa, sensing, seed, text = job
    return {'case': case, 'kappa': kappa, 'sensing': sensing, 'seed': seed,
            **_runs().measured(text, extra=('path_error_max',))}


def worst(results: list) -> dict:
    """{(case, sensing, kappa): the worst seed of each figure of its runs, with 'seeds'}
    (load_law_runs.worst)."""
    key = lambda r: (r['case'], r['sensing'], r['kappa'])
    return {key(r): r for r in _runs().worst(results, key, FIELDS)}


def bounds(case: str, sensing: str, by: dict) -> tuple:
    """The cpf_tools.targets table of the issue's row of ``case``; calm: LOAD_CALM and the paper's law's
    load error with the same sensing (``by``: worst()'s; () when it was not flown)."""
    from cpf_tools import targets as T
    if case != 'calm':
        return targets()[case]
    paper = by.get((case, sensing, None))
    if paper is None:
        return ()
    return (T.Target('load.load_error_rmse', '<=', paper['load_error_rmse'], "calm: at most the paper's law's RMSE [m]"),
            T.Target('load.load_error_max', '<=', paper['load_error_max'], "... and its largest error [m]")) + T.LOAD_CALM


def meets(r: dict, table) -> bool:
    """Whether the row ``r`` meets every target of ``table`` (cpf_tools.targets; a table that is empty: no)."""
    from cpf_tools import targets as T
    metrics = dict(r, load=r, slack_transitions_after_2s=r['slack_after_2s'])
    return bool(table) and not T.check(metrics, table)


def _bounds_text(table) -> str:
    """The targets in the table's last column: the load's in cm and %, the rest by name."""
    names = {'load.load_error_rmse': ('RMSE', 100, ' cm'), 'load.load_error_max': ('max', 100, ' cm'),
             'load.tension_spread_max': ('spread', 100, ' %'), 'coordination_error_max': ('coordination', 100, ' cm'),
             'path_error_max': ('UAV path error', 100, ' cm')}
    parts = []
    for t in table:
        if t.key == 'slack_transitions_after_2s':
            parts.append('no slack')
        else:
            name, scale, unit = names[t.key]
            parts.append(f'{name} {t.op.replace("<=", "≤")} {scale * t.bound:.3g}{unit}')
    return ', '.join(parts) if parts else '-'


def judged_rows(by: dict, variants, cell, missing: str, paper: dict) -> list:
    """The table rows of each case of CASES and sensing: ``cell(r)`` of each variant's row ``by[(case, sensing,
    variant)]`` (``missing`` where there is none) marked **met** where it meets its case's bounds (bounds, with
    the paper's law's rows ``paper`` keyed (case, sensing, None)), and the bounds in the last column."""
    rows = []
    for sensing in ('perfect', 'real'):
        for case in CASES:
            if not any((case, sensing, v) in by for v in variants):
                continue
            row_bounds = bounds(case, sensing, paper)
            cells = [missing if (case, sensing, v) not in by else
                     cell(by[(case, sensing, v)]) + (' **met**' if meets(by[(case, sensing, v)], row_bounds) else '')
                     for v in variants]
            seeds = max(by[(case, sensing, v)]['seeds'] for v in variants if (case, sensing, v) in by)
            label = 'perfect' if sensing == 'perfect' else f'real, worst of {seeds}'
            rows.append(f'| {LABELS[case]} | {label} | ' + ' | '.join(cells) + f' | {_bounds_text(row_bounds)} |')
    return rows


def table(results: list) -> str:
    kappas = sorted({r['kappa'] for r in results if r['kappa'] is not None},
                    key=lambda k: KAPPAS.index(k) if k in KAPPAS else len(KAPPAS))
    head = ' | '.join(f'κ = {k:g}' + (' (paper.yaml)' if k == KAPPAS[0] else '') for k in kappas)
    rows = ['Each cell: load error RMSE / max [cm]; cruise tension spread mean / max [%]; slack transitions after 2 s; '
            '**met** where every bound of the issue\'s row holds (its last column, `cpf_tools.targets`; the issue asks '
            'them with noise on, worst of 5 seeds; calm: at most the paper\'s law\'s errors with the same sensing).', '',
            f'| case | sensing | {head} | the issue\'s bounds |',
            '|---|---|' + '---|' * len(kappas) + '---|']
    by = worst(results)
    cell = lambda r: (f"{100 * r['load_error_rmse']:.2f} / {100 * r['load_error_max']:.2f}; "
                      f"{100 * r['tension_spread_mean']:.1f} / {100 * r['tension_spread_max']:.1f}; {r['slack_after_2s']}")
    rows += judged_rows(by, kappas, cell, '', by)
    return '\n'.join(rows) + ('\n\nThe spring network against the measurements, as ratios to κ = 0.5\'s (`model`; κ = −1 '
                               'taken as −0.999):\n\n' + model_table(results))


def model(kappas=KAPPAS) -> list:
    """The spring network of docs/load_control.md ("The load on its wires", analysis/load_swing_theory.py,
    paper.yaml's numbers) for each kappa: (kappa, K [N/m], the static lean under a force on the load,
    the tension spread it costs, and the spread a UAV's own displacement costs), the last three as
    ratios to KAPPAS[0]'s. Along its wire a UAV is a spring k / (1 + kappa): K = S k / (1 + kappa)
    + K_g k / (k + k_w); a force F on the load leans it by F / K and changes the tensions by
    a_i k x / (1 + kappa), so in proportion to 1 / (K (1 + kappa)); a UAV pushed by delta off its wire's
    length changes its tension by k delta / (1 + kappa). kappa = -1 is taken as -0.999 (K is infinite there)."""
    from cpf_tools.doc_blocks import load_script
    lst = load_script('analysis/load_swing_theory.py')
    P = lst.model_params()
    at = {k: lst.derived(dict(P, kappa=max(k, -0.999))) for k in kappas}
    k0 = kappas[0]
    y = lambda k: 1.0 + max(k, -0.999)
    return [(k, at[k]['K'], at[k0]['K'] / at[k]['K'], at[k0]['K'] * y(k0) / (at[k]['K'] * y(k)), y(k0) / y(k))
            for k in kappas]


def model_table(results: list) -> str:
    """model() beside the measured ratios to kappa 0.5's: the gust's (a force on the load only) largest
    error and spread, and Tether_Lift's wind's spread (the air on the UAVs as well)."""
    by = {(r['case'], r['kappa']): r for r in results if r['sensing'] == 'perfect'}
    k0 = KAPPAS[0]
    rows = ['| κ | K [N/m] | lean, model | the gust\'s max, measured | spread from a force on the load, model | '
            'the gust\'s spread max, measured | spread from a UAV\'s own motion, model | Tether_Lift\'s wind\'s spread max '
            '(circle, N = 3), measured |', '|---|---|---|---|---|---|---|---|']
    for k, K, lean, load_spread, uav_spread in model():
        g, g0, t, t0 = by.get(('gust', k)), by.get(('gust', k0)), by.get(('tether', k)), by.get(('tether', k0))
        ratio = lambda a, b, key: '' if a is None or b is None else f'{a[key] / b[key]:.2f}'
        rows.append(f'| {k:g} | {"∞" if K > 1e3 else f"{K:.1f}"} | {lean:.2f} | {ratio(g, g0, "load_error_max")} | '
                    f'{load_spread:.2f} | {ratio(g, g0, "tension_spread_max")} | {"∞" if uav_spread > 1e2 else f"{uav_spread:.2f}"} | '
                    f'{ratio(t, t0, "tension_spread_max")} |')
    return '\n'.join(rows)


def figure(results: list, path: str) -> None:
    """The load's RMSE against the cruise tension spread's max, a line per case through κ (perfect
    sensing), each κ's point marked by its own symbol."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 6))
    marks = dict(zip(KAPPAS, ('o', 's', '^', 'D', 'v')))
    for i, case in enumerate(CASES):
        rs = sorted((r for r in results if r['case'] == case and r['sensing'] == 'perfect' and r['kappa'] is not None),
                    key=lambda r: -r['kappa'])
        if not rs:
            continue
        color = f'C{i}'
        ax.plot([100 * r['tension_spread_max'] for r in rs], [100 * r['load_error_rmse'] for r in rs],
                color=color, label=case)
        for r in rs:
            ax.plot(100 * r['tension_spread_max'], 100 * r['load_error_rmse'], marks.get(r['kappa'], 'x'),
                    color=color)
    for k, m in marks.items():
        ax.plot([], [], m, color='k', label=f'κ = {k:g}')
    ax.set(xlabel='cruise tension spread, max [%]', ylabel='load error RMSE in cruise [cm]', xscale='log',
           yscale='log', title="The tilt law's tension yield κ: the load's error against the tension spread "
                               '(perfect sensing, wind seed 1)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('tension_yield', table, path)


def progress(r: dict) -> str:
    """The progress line of one run (the paper's law's: kappa None)."""
    law = "the paper's law" if r['kappa'] is None else f"κ {r['kappa']:g}"
    return (f"{r['case']} {r['sensing']} seed {r['seed']} {law}: {100 * r['load_error_rmse']:.2f} cm, spread max "
            f"{100 * r['tension_spread_max']:.0f} %, slack {r['slack_after_2s']}")


def main(argv=None) -> int:
    return _runs().study('tension_yield', __doc__, argv, jobs(), run_one, progress,
                         "The tilt law's tension yield κ (analysis/tension_yield.py)", table, blocks,
                         after=lambda out, results: figure(results, os.path.join(out, 'tension_yield.png')))


if __name__ == '__main__':
    sys.exit(main())

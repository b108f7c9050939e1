"""The tilt law against the paper's law (issue 30): the same missions flown by both, on the
in-process loop (the same states as the nodes), with perfect sensing and with config/sensors.yaml's.

    python analysis/load_law_runs.py [--cases calm,push,gust,tether,breeze,tether_figure8,breeze_radio,
                                      tether_ring6,breeze_ring6,strong_ring6] [--seeds 5]
                                     [--workers 2 | --scheduler ADDRESS] [--out analysis/results] [--tables-only]

Each case is flown with ``load_control.law: paper`` and ``tilt`` (paper.yaml's gains): once with
perfect sensing (seed 1 of the wind), and with the sensors of config/sensors.yaml for seeds 1 ..
--seeds (the seed of the sensors and of the wind). Each run is measured with cpf_tools.metrics_wind
(the load's distance from p_L(gamma_bar) in cruise, the UAVs' path error, the cruise tension
spread, the slack transitions after 2 s); a noisy row is the worst seed of each figure. Writes
``load_law_runs.json`` and ``.md`` to --out, and the table into docs/load_control.md (block
``load_law_runs``; ``--tables-only`` does only that, from the committed json). About 25 minutes
on 2 cores. The winds are analysis/wind_runs.py's.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

# case: (what it is, the scenario YAML over paper.yaml without its law)
PUSH = ('disturbance: {pushes: [{target: load, shape: constant, amplitude: 0.5, direction: [0.0, 1.0, 0.0], '
        'start: 0.0, duration: 45.0}]}\n')
GUST = ('disturbance: {pushes: [{target: load, shape: one_minus_cos, amplitude: 2.0, direction: [0.0, 1.0, 0.0], '
        'start: 19.0, duration: 2.0}]}\n')


RADIO = 'comm: {{delay: 0.1, loss: 0.3, seed: {seed}}}\nuavs: {{latency_steps: 3}}\n'   # the radio row


def _wind_runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/wind_runs.py')


def cases() -> dict:
    """case: (what it is, a function of the seed giving the scenario YAML over paper.yaml)."""
    w = _wind_runs()
    return {
        'calm': ("the paper's mission, calm", lambda seed: ''),
        'push': ('... a steady 0.5 N push on the load, east', lambda seed: PUSH),
        'gust': ('... the 2 N, 2 s push of config/gust.yaml', lambda seed: GUST),
        'tether': ("... Tether_Lift's wind (1.2 m/s, σ 0.5 m/s)", lambda seed: w.scenario_text('circle3', 'tether', seed)),
        'breeze': ('... a fresh breeze (5 m/s, σ 1.5 m/s)', lambda seed: w.scenario_text('circle3', 'breeze', seed)),
        'tether_figure8': ("a figure-8 at 1 m/s in Tether_Lift's wind",
                           lambda seed: w.scenario_text('figure8', 'tether', seed)),
        'breeze_radio': ('... the fresh breeze, comm delay 0.1 s, loss 0.3, latency 3 steps',
                         lambda seed: w.scenario_text('circle3', 'breeze', seed) + RADIO.format(seed=seed)),
        'tether_ring6': ("N = 6 ring, the paper's circle, Tether_Lift's wind",
                         lambda seed: w.scenario_text('ring6', 'tether', seed)),
        'breeze_ring6': ('... the fresh breeze', lambda seed: w.scenario_text('ring6', 'breeze', seed)),
        'strong_ring6': ('... strong (8 m/s, σ 2.5 m/s, a 4 m/s gust)', lambda seed: w.scenario_text('ring6', 'strong', seed)),
    }


def sensors_text(seed: int) -> str:
    """config/sensors.yaml's sensors: section with the seed ``seed``."""
    import yaml
    from cpf_tools import doc_blocks
    with open(os.path.join(doc_blocks.ROOT, 'config', 'sensors.yaml')) as f:
        s = yaml.safe_load(f)['sensors']
    s['seed'] = int(seed)
    return 'sensors: ' + yaml.safe_dump(s, default_flow_style=True, sort_keys=False)


KEYS = ('load_error_rmse', 'load_error_max', 'path_error_rmse', 'tension_spread_mean', 'tension_spread_max')


def fly_text(text: str) -> tuple:
    """(the in-process loop's data of the scenario YAML ``text`` over paper.yaml, as
    cpf_tools.loop_data.run gives it, wall [s])."""
    from cpf_tools import loop_data
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write(text)
    t0 = time.monotonic()
    try:
        data = loop_data.run(scenario=f.name)
    finally:
        os.unlink(f.name)
    return data, round(time.monotonic() - t0, 1)


def measure(text: str) -> tuple:
    """(cpf_tools.metrics_wind's, bagmetrics' metrics, wall [s]) of the in-process loop's run of the
    scenario YAML ``text`` (over paper.yaml)."""
    return _flown(text)[:3]


def _flown(text: str) -> tuple:
    """measure(text) and the run's data."""
    from cpf_tools import bagmetrics
    from cpf_tools.metrics_wind import wind_metrics
    data, wall = fly_text(text)
    return wind_metrics(data), bagmetrics.compute_metrics(data), wall, data


def measured(text: str, extra=(), also=None) -> dict:
    """A row's figures from ``measure(text)``: the wall time [s], KEYS, the slack transitions after 2 s,
    the coordination error's max [m], bagmetrics' ``extra`` keys, and what ``also(the run's data)`` gives."""
    w, m, wall, data = _flown(text)
    return {'wall_s': wall, **{k: w[k] for k in KEYS}, 'slack_after_2s': int(m['slack_transitions_after_2s']),
            'coordination_error_max': m['coordination_error_max'], **{k: m[k] for k in extra},
            **({} if also is None else also(data))}


def run_one(args) -> dict:
    case, law, text, sensing, seed = args
    return {'case': case, 'law': law, 'sensing': sensing, 'seed': seed,
            **measured(text + f'load_control: {{law: {law}}}\n')}


def worst(results: list, key=lambda r: (r['case'], r['law'], r.get('sensing', 'perfect')),
          fields=KEYS + ('slack_after_2s', 'coordination_error_max')) -> list:
    """One row per ``key`` (here (case, law, sensing)), with 'seeds': a noisy one is the worst seed of
    each of ``fields``."""
    rows = {}
    for r in results:
        k = key(r)
        if k not in rows:
            rows[k] = dict(r, seeds=1)
        else:
            w = rows[k]
            w['seeds'] += 1
            for f in fields:
                w[f] = max(w[f], r[f])
    return list(rows.values())


def table(results: list) -> str:
    rows = ['| case | law | sensing | load error RMSE [cm] | load error max [cm] | UAV path error RMSE [cm] | '
            'cruise tension spread, mean / max [%] | slack after 2 s |', '|---|---|---|---|---|---|---|---|']
    names = cases()
    for r in worst(results):
        sensing = 'perfect' if r.get('sensing', 'perfect') == 'perfect' else f'real, worst of {r["seeds"]}'
        rows.append(f'| {names[r["case"]][0]} | {r["law"]} | {sensing} | {100 * r["load_error_rmse"]:.2f} | '
                    f'{100 * r["load_error_max"]:.2f} | {100 * r["path_error_rmse"]:.2f} | '
                    f'{100 * r["tension_spread_mean"]:.1f} / {100 * r["tension_spread_max"]:.1f} | '
                    f'{r["slack_after_2s"]} |')
    return '\n'.join(rows)


def blocks(path=None) -> dict:
    """The docs' block ``load_law_runs`` from the committed results (or ``path``): nothing is run."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('load_law_runs', table, path)


PAGE = 'docs/load_control.md'        # the page a study's table goes into unless it names another


def command_line(name: str, doc: str, add=None, page: str = PAGE):
    """The parser the load-law scripts share: --workers, --scheduler, --out, --tables-only (and
    ``add(ap)``'s); ``page`` is the doc page the script's table is written into."""
    from cpf_tools import doc_blocks
    ap = argparse.ArgumentParser(prog=name, description=doc.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=doc)
    if add is not None:
        add(ap)
    from cpf_tools.tasks import add_arguments
    add_arguments(ap)
    ap.add_argument('--out', default=os.path.join(doc_blocks.ROOT, 'analysis', 'results'), help='output directory')
    ap.add_argument('--tables-only', action='store_true',
                    help=f'run nothing: rewrite the table in {page} from --out/{name}.json')
    return ap


def fly(name: str, todo: list, run, a, line) -> tuple:
    """(commit, results): ``run`` over ``todo`` as Dask tasks (cpf_tools.tasks: ``a.workers``
    processes of a LocalCluster, or ``a.scheduler``'s cluster), in order, with a progress bar and
    ``line(result)`` on stderr for each."""
    import subprocess
    from cpf_tools import doc_blocks
    from cpf_tools.tasks import run_tasks
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=doc_blocks.ROOT, capture_output=True,
                            text=True).stdout.strip()
    return commit, run_tasks(run, todo, workers=a.workers, scheduler=a.scheduler, label=name,
                             line=lambda r: f'{line(r)} ({r["wall_s"]:.0f} s)')


def save(name: str, out: str, commit: str, results: list, title: str, table_fn, blocks_fn) -> None:
    """``name``.json (commit, date, results) and .md (``title`` and the table) into ``out``; the
    docs' block when ``out`` is analysis/results (cpf_tools.doc_blocks.after_run)."""
    import json
    from cpf_tools import doc_blocks
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, f'{name}.json'), 'w') as f:
        json.dump({'commit': commit, 'date': time.strftime('%Y-%m-%d'), 'results': results}, f, indent=1)
        f.write('\n')
    with open(os.path.join(out, f'{name}.md'), 'w') as f:
        f.write(f'# {title} (commit {commit})\n\n{table_fn(results)}\n')
    print(table_fn(results))
    doc_blocks.after_run(out, lambda path: blocks_fn(path))


def study(name: str, doc: str, argv, todo, run, line, title: str, table_fn, blocks_fn,
          page: str = PAGE, after=None) -> int:
    """The main() of a study script: its command line (``page``: the doc page of its table);
    with --tables-only, its table rewritten from --out/``name``.json; else ``run`` over ``todo``
    (fly), ``after(out, results)`` (a figure), and the results saved (save)."""
    from cpf_tools import doc_blocks
    ap = command_line(name, doc, page=page)
    a = ap.parse_args(argv)
    if a.tables_only:
        return doc_blocks.write_and_report(blocks_fn(os.path.join(a.out, f'{name}.json')))
    if a.workers < 0:
        ap.error('--workers must be >= 0')
    commit, results = fly(name, todo, run, a, line)
    if after is not None:
        os.makedirs(a.out, exist_ok=True)
        after(a.out, results)
    save(name, a.out, commit, results, title, table_fn, blocks_fn)
    return 0


def main(argv=None) -> int:
    from cpf_tools import doc_blocks
    names = cases()

    def add(ap):
        ap.add_argument('--cases', default=','.join(names), help=f'comma-separated from {", ".join(names)}')
        ap.add_argument('--seeds', type=int, default=5,
                        help='seeds of the sensors and the wind with real sensing (default 5)')
    ap = command_line('load_law_runs', __doc__, add)
    a = ap.parse_args(argv)
    if a.tables_only:
        return doc_blocks.write_and_report(blocks(os.path.join(a.out, 'load_law_runs.json')))
    chosen = [c for c in a.cases.split(',') if c]
    bad = [c for c in chosen if c not in names]
    if bad or a.workers < 0 or a.seeds < 0:
        ap.error(
            f'unknown case(s) {bad}' if bad else '--workers and --seeds must be >= 0')
    jobs = [(c, law, names[c][1](1), 'perfect', 1) for c in chosen for law in ('paper', 'tilt')]
    jobs += [(c, law, names[c][1](seed) + sensors_text(seed) + '\n', 'real', seed)
             for c in chosen for law in ('paper', 'tilt') for seed in range(1, a.seeds + 1)]
    commit, results = fly('load_law_runs', jobs, run_one, a, lambda r: (
        f'{r["case"]} {r["law"]} {r["sensing"]} seed {r["seed"]}: load error RMSE {100 * r["load_error_rmse"]:.2f} cm, '
        f'max {100 * r["load_error_max"]:.2f} cm'))
    save('load_law_runs', a.out, commit, results, "The tilt law against the paper's law", table, blocks)
    return 0


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env python3
"""Lockstep real-time factor of the whole multi-process system against N, beside the
single-process baseline, plus the cost of recording.

    python bench/lockstep.py [--quick] [--sizes 3,6,12,24] [--durations 45,10,6,3]
                             [--repeats 2,2,2,1] [--record-durations 45,10] [--no-record]

Each run is ``scripts/launch.sh --uavs N --duration D --quiet --log-dir ...`` (sim, mission and
N agent processes, plus launch.sh's monitor), with bench/probe.py listening to /cpf/state (raw,
best effort) and a /proc sampler on launch.sh's process tree. The RTF of a run is measured three
ways:
  * probe  (reported): simulated-time span of the states it received (stamps) over their
           receive-time span; it excludes start-up and shutdown;
  * simlog : the sim's own log stamps of 'every UAV has answered: running' -> 'end of the run';
  * summary: what launch.sh's summary prints (cpf_tools.monitor).
The baseline is cpf_tools.single_process's closed loop for the same N and duration, run right
after each distributed run; overhead = baseline RTF / distributed RTF (best of each).

Recording on (``launch.sh --record``): the cases of RECORD_CASES (N = 3 with the defaults; N = 12
with the defaults, with --compose-agents, and on the ring graph with --compose-agents; N = 6 on
the ring, a point mass, beside N = 6 carrying config/bar.yaml's rigid bar, issue 32's speed row, one
process per agent and with --compose-agents),
each followed by the baseline for the same N, scenario and duration. The ratio distributed / baseline
with recording on, N = 3 and N = 12, is the report's headline (bench/make_readme.py).
CPU per process is over the stepping phase only. Prints tables and writes
bench/results/lockstep.json. Asserts nothing.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import _common
from _system import probe_rtf, run_system
from cpf_tools.measured_loop import run_baseline

FULL = {'sizes': '3,6,12,24', 'durations': '45,10,6,3', 'repeats': '2,2,2,1', 'record_durations': '45,10'}
QUICK = {'sizes': '3,6,12,24', 'durations': '10,2,1,1', 'repeats': '1,1,1,1', 'record_durations': '10,2'}
# (key, N, launch.sh options, the baseline's graph or scenario file); the duration is
# --record-durations' value for N = 3 (first) or any other N (second)
RECORD_CASES = [('n3', 3, [], None),
                ('n12', 12, [], None),
                ('n12_composed', 12, ['--compose-agents'], None),
                ('n12_ring_composed', 12, ['--compose-agents', '--graph', 'ring'], 'ring'),
                ('n6_ring', 6, ['--graph', 'ring'], 'ring'),
                ('n6_bar', 6, ['--config', 'config/bar.yaml'], 'config/bar.yaml'),
                ('n6_ring_composed', 6, ['--compose-agents', '--graph', 'ring'], 'ring'),
                ('n6_bar_composed', 6, ['--compose-agents', '--config', 'config/bar.yaml'], 'config/bar.yaml')]


def _ints(s):
    return [int(x) for x in str(s).split(',') if x]


def _floats(s):
    return [float(x) for x in str(s).split(',') if x]


def summarize_run(r):
    """The numbers of one distributed run."""
    pr = probe_rtf(r['probe']['states']) if r.get('probe') else {'rtf': None}
    procs = r['procs']
    agents = [p for p in procs if p['name'].endswith('/agent')]
    sim = next((p for p in procs if p['name'] == 'sim'), None)
    rec = [p for p in procs if p['name'].startswith('recorder')]
    summ = r['summary']['text']

    def field(label):
        for line in summ.splitlines():
            if line.startswith(label):
                return line[len(label):].strip()
        return None
    rtf, src = pr['rtf'], 'probe'
    if not rtf and r['sim_log'].get('rtf'):  # the probe matched too late (very short run): sim log
        rtf, src = r['sim_log']['rtf'], 'simlog'
    return {
        'rc': r['rc'], 'rtf_probe': rtf, 'rtf_source': src, 'rtf_simlog': r['sim_log'].get('rtf'),
        'rtf_summary': r['summary']['rtf'], 'ms_per_step_median': pr.get('ms_per_step_median'),
        'ms_per_step_p90': pr.get('ms_per_step_p90'), 'states_received': pr.get('states_received'),
        'startup_s': r['startup_s'], 'wall_total_s': r['wall_total_s'],
        'cpu_sim_percent': sim['cpu_percent'] if sim else None,
        'cpu_agent_mean_percent': round(statistics.mean(a['cpu_percent'] for a in agents if a['cpu_percent'] is not None), 1)
        if agents and any(a['cpu_percent'] is not None for a in agents) else None,
        'cpu_total_percent': round(sum(p['cpu_percent'] or 0 for p in procs), 1),
        'rss_agent_max_mb': max((a['peak_rss_mb'] for a in agents), default=None),
        'rss_sim_mb': sim['peak_rss_mb'] if sim else None,
        'cpu_recorder_percent': round(sum(p['cpu_percent'] or 0 for p in rec), 1) if rec else None,
        'bag_mb': r.get('bag_mb'),
        'coord_error': field('coordination error'), 'path_error': field('path-following error'),
        'progress': field('mission progress (gamma)'),
        'commands': field('commands rejected/saturated/stale'),
        'slack_transitions': field('slack transitions'),
        'cpu_ms_per_step': _common.cpu_ms_per_step(procs, rtf),
        'machine_cpu': r.get('machine_cpu'),
        'procs': procs, 'log_dir': r['log_dir'],
    }


def baseline_scenario(graph):
    """None (the built-in paper scenario), a scenario file of the repository (``graph`` ends in
    .yaml), or a temporary copy of the paper scenario on another graph."""
    if not graph:
        return None
    if graph.endswith('.yaml'):
        return os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', graph)
    import tempfile
    import yaml
    from cpf_core.scenario import builtin_scenario_path
    with open(builtin_scenario_path('paper')) as f:
        doc = yaml.safe_load(f)
    doc['graph'] = graph
    fd, path = tempfile.mkstemp(prefix=f'cpf-bench-{graph}-', suffix='.yaml')
    with os.fdopen(fd, 'w') as f:
        yaml.safe_dump(doc, f)
    return path


def bench(sizes, durations, repeats, record_durations, do_record, log=print, budget=None, record_cases=None):
    """``budget`` [s wall]: repetitions after the first of each N are skipped once it is spent."""
    rows = []
    t_start = time.monotonic()
    for n, d, rep in zip(sizes, durations, repeats):
        runs, bases = [], []
        for k in range(rep):
            if k > 0 and budget is not None and time.monotonic() - t_start > budget:
                log(f'[lockstep] N={n}: repetition {k + 1} skipped (time budget of {budget:g} s spent)')
                break
            log(f'[lockstep] N={n} D={d:g} s run {k + 1}/{rep} (load {_common.loadavg()})')
            r = summarize_run(run_system(n, d, f'lockstep_n{n}_{k}'))
            r['load_average'] = _common.loadavg()
            runs.append(r)
            log(f'[lockstep]   distributed RTF {r["rtf_probe"]} (simlog {r["rtf_simlog"]}, summary '
                f'{r["rtf_summary"]}), start-up {r["startup_s"]} s, rc {r["rc"]}')
            if k == 0 or n == 3:          # the baseline is deterministic; its RTF noise matters most for N=3
                b = run_baseline(n, d, 1)
                bases.append(b)
                log(f'[lockstep]   baseline RTF {b["rtf"]}')
        rtfs = [r['rtf_probe'] for r in runs if r['rtf_probe']]
        brt = [b['rtf'] for b in bases]
        best, med = _common.best_median(rtfs)
        bbest, bmed = _common.best_median(brt)
        rows.append({'n': n, 'duration': d, 'repeats': len(runs), 'rtf_best': best, 'rtf_median': med,
                     'rtf_simlog': [r['rtf_simlog'] for r in runs], 'rtf_summary': [r['rtf_summary'] for r in runs],
                     'baseline_rtf_best': bbest, 'baseline_rtf_median': bmed,
                     'overhead_ratio': (bbest / best) if best and bbest else None,
                     'baseline_closed_loop': bases[-1]['closed_loop'],
                     'baseline_ms_per_step_physics': bases[-1]['ms_per_step_physics'],
                     'baseline_ms_per_step_agents': bases[-1]['ms_per_step_agents'],
                     'baseline_ms_per_step': min(b['ms_per_step'] for b in bases),
                     'runs': runs})
    record = []
    for key, n, args, graph in (RECORD_CASES if do_record else []):
        if record_cases and key not in record_cases:
            continue
        d = record_durations[0] if n == 3 else record_durations[-1]
        log(f'[lockstep] record {key}: N={n} D={d:g} s --record {" ".join(args)} (load {_common.loadavg()})')
        r = summarize_run(run_system(n, d, f'lockstep_record_{key}', record=True, extra_args=args))
        r['load_average'] = _common.loadavg()
        try:
            b = run_baseline(n, d, 2 if n == 3 else 1, baseline_scenario(graph))
        except Exception as e:       # noqa: BLE001 (one failed case must not lose the others' results)
            log(f'[lockstep]   baseline FAILED: {type(e).__name__}: {e}')
            b = {'rtf_best': None, 'rtf_all': [], 'closed_loop': None, 'error': f'{type(e).__name__}: {e}'}
        log(f'[lockstep]   recording RTF {r["rtf_probe"]} (bag {r["bag_mb"]} MB, rc {r["rc"]}); '
            f'baseline RTF {b["rtf_best"]}')
        same = next((x for x in rows if x['n'] == n and not args), None)
        rec = {'case': key, 'n': n, 'duration': d, 'launch_args': args,
               'graph': 'ring' if graph and graph.endswith('.yaml') else graph or 'complete',
               'run': r, 'rtf': r['rtf_probe'], 'baseline_rtf': b['rtf_best'],
               'baseline_rtf_all': b['rtf_all'], 'baseline_closed_loop': b['closed_loop'],
               'ratio': (r['rtf_probe'] / b['rtf_best']) if r['rtf_probe'] and b['rtf_best'] else None,
               'rtf_without_record_best': same['rtf_best'] if same else None, 'baseline_error': b.get('error')}
        if rec['rtf'] and rec['rtf_without_record_best']:
            rec['slowdown'] = rec['rtf_without_record_best'] / rec['rtf']
        record.append(rec)
    return rows, record


def tables(rows, record):
    def f(x, fmt='{:.2f}'):
        return '-' if x is None else fmt.format(x)
    t1 = _common.table(
        ['N', 'sim s', 'runs', 'RTF best', 'RTF median', 'RTF simlog', 'RTF summary', 'ms/step', 'baseline RTF best',
         'baseline median', 'overhead (base/dist)', 'CPU ms/step dist.', 'CPU ms/step base', 'start-up s',
         'CPU sim %', 'CPU agent %', 'CPU total %', 'RSS agent MB', 'steal %', 'load avg'],
        [[r['n'], f'{r["duration"]:g}', r['repeats'], f(r['rtf_best']), f(r['rtf_median']),
          '/'.join(f(x) for x in r['rtf_simlog']), '/'.join(f(x, '{:.1f}') for x in r['rtf_summary']),
          f(r['runs'][0]['ms_per_step_median'], '{:.1f}'), f(r['baseline_rtf_best']), f(r['baseline_rtf_median']),
          f(r['overhead_ratio']), f(r['runs'][0]['cpu_ms_per_step'].get('total'), '{:.1f}'),
          f(r['baseline_ms_per_step'], '{:.1f}'),
          '/'.join(f(x, '{:.0f}') for x in (x['startup_s'] for x in r['runs'])),
          f(r['runs'][0]['cpu_sim_percent'], '{:.0f}'), f(r['runs'][0]['cpu_agent_mean_percent'], '{:.0f}'),
          f(r['runs'][0]['cpu_total_percent'], '{:.0f}'), f(r['runs'][0]['rss_agent_max_mb'], '{:.0f}'),
          f((r['runs'][0].get('machine_cpu') or {}).get('steal_percent'), '{:.0f}'),
          ' '.join(f'{x:.1f}' for x in r['runs'][-1]['load_average'])] for r in rows])
    t2 = _common.table(
        ['N', 'distributed: gamma', 'distributed: coord err', 'distributed: path err', 'distributed: rej/sat/stale',
         'slack', 'baseline: gamma', 'baseline: coord err now', 'baseline: coord err worst >5 s',
         'baseline: path err worst >5 s', 'baseline: saturated', 'baseline: slack', 'baseline physics ms/step'],
        [[r['n'], (r['runs'][0].get('progress') or '').split(' /')[0], r['runs'][0]['coord_error'],
          r['runs'][0]['path_error'], r['runs'][0]['commands'], r['runs'][0]['slack_transitions'],
          f'{r["baseline_closed_loop"]["gamma_mean"]:.2f}', f'{r["baseline_closed_loop"]["coord_error_now"]:.2e}',
          f'{r["baseline_closed_loop"]["coord_error_worst_after_5s"]:.2e}',
          f'{r["baseline_closed_loop"]["path_error_worst_after_5s"]:.4f}',
          r['baseline_closed_loop']['saturated_commands'], r['baseline_closed_loop']['slack_transitions'],
          f(r['baseline_ms_per_step_physics'])] for r in rows])
    t3 = ''
    if record:
        t3 = _common.table(['N', 'launch.sh options', 'graph', 'sim s', 'RTF with --record', 'baseline RTF (same run)',
                            'distributed / baseline', 'RTF without --record (best)', 'slowdown', 'recorder CPU %',
                            'bag MB', 'load avg'],
                           [[x['n'], ' '.join(x['launch_args']) or '(defaults)', x['graph'], f'{x["duration"]:g}',
                             f(x['rtf']), f(x['baseline_rtf']), f(x['ratio'], '{:.3f}'), f(x['rtf_without_record_best']),
                             f(x.get('slowdown')), f(x['run']['cpu_recorder_percent'], '{:.0f}'),
                             f(x['run']['bag_mb'], '{:.1f}'), ' '.join(f'{v:.1f}' for v in x['run']['load_average'])]
                            for x in record])
    return t1, t2, t3


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='short runs, one each')
    ap.add_argument('--sizes')
    ap.add_argument('--durations', help='simulated seconds per N (comma-separated, same order as --sizes)')
    ap.add_argument('--repeats', help='runs per N (comma-separated)')
    ap.add_argument('--record-durations', help='simulated seconds of the recording runs: N = 3, N = 12')
    ap.add_argument('--no-record', action='store_true')
    ap.add_argument('--record-cases', help='comma-separated subset of ' + ','.join(c[0] for c in RECORD_CASES))
    ap.add_argument('--budget', type=float, default=None,
                    help='wall seconds after which further repetitions are skipped (run_all.sh sets it)')
    ap.add_argument('--out', default='lockstep.json')
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    d = QUICK if a.quick else FULL
    sizes = _ints(a.sizes or d['sizes'])
    durs = _floats(a.durations or d['durations'])
    reps = _ints(a.repeats or d['repeats'])
    if len(durs) < len(sizes):
        durs += [durs[-1]] * (len(sizes) - len(durs))
    if len(reps) < len(sizes):
        reps += [reps[-1]] * (len(sizes) - len(reps))
    rec_d = _floats(a.record_durations or d['record_durations'])
    rows, record = bench(sizes, durs, reps, rec_d, not a.no_record,
                         log=lambda m: print(m, file=sys.stderr, flush=True), budget=a.budget,
                         record_cases=a.record_cases.split(',') if a.record_cases else None)
    t1, t2, t3 = tables(rows, record)
    print('Lockstep RTF (probe) and single-process baseline\n' + t1)
    print('\nSame closed loop? (launch summary vs baseline)\n' + t2)
    if t3:
        print('\nRecording on, against the baseline of the same run\n' + t3)
    print(f'\nload average {_common.loadavg()} (at the start: {run["load_start"]}); commit {run["commit"]}'
          f'{" (dirty tree)" if run["dirty"] else ""}; ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    path = _common.write_json(a.out, {'benchmark': 'lockstep RTF of the multi-process system vs single process',
                                      'quick': a.quick, 'rows': rows, 'record': record,
                                      'tables': {'rtf': t1, 'closed_loop': t2, 'record': t3}}, run)
    print(f'wrote {path}')
    failed = [x['case'] for x in record if x['run']['rc'] != 0 or x.get('baseline_error')]
    failed += [f'N={r["n"]}' for r in rows for x in r['runs'] if x['rc'] != 0]
    if failed:
        print(f'lockstep.py: failed runs: {", ".join(failed)}', file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())

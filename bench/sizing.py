#!/usr/bin/env python3
"""Sizing: the CPU per agent per step and the largest N that keeps realtime, per launch option.

Both beside the single-process loop measured in the same run.

    python bench/sizing.py [--quick] [--sizes 3,6,12,24] [--duration 6] [--busy-core] [--out sizing.json]

For every N (3, 6, 12 and 24; 3, 6, 12 with --quick; the ring graph for N > 3) and every launch
option -- one process per agent (the default) or all agents in one (``--compose-agents``), each
with ``--latency 0`` and ``--latency 3`` -- one ``scripts/launch.sh --realtime --duration S`` run
(default policy ``pace``: a step whose command has not arrived waits for it), without the probe,
with the /proc sampler (bench/procstat.py) on launch.sh's process tree. From each run:

  * RTF: the sim's own log stamps, 'every UAV has answered: running' -> 'end of the run'
    (launch.sh's summary, which rounds to 0.1, is kept beside it);
  * paced steps (SystemState.paced_steps), slack transitions and late commands: the sim's
    'end of the run' line; states skipped by the agents: the summary;
  * agent CPU per agent-step [ms]: the CPU share of the agent processes (or of the one composed
    process) over the stepping phase x the wall time per step (dt / RTF) / N; the same for the
    sim and for the whole system (sim, agents, mission, monitor);
  * keeps realtime: RTF >= 0.95, at most 5 % of the steps paced, and a normal end (rc 0).

The baseline is cpf_tools.single_process's ClosedLoop (sim + N agents in one process, no ROS) for
the same N, graph and latency, run right after that N's launches: its 'ms_per_step_agent_each'
(wall time in the agents' code per agent and step), scaled by the process's CPU time over its
wall time (on a shared machine the wall time includes time the process waited for a core, which
the distributed system's CPU seconds do not); best of --repeats runs. ratio = distributed agent
CPU per agent-step / baseline's: what ROS (serialisation, executor, DDS) adds to an agent's step.

Per option, the largest N that keeps realtime (with every smaller N measured keeping it too).
``--busy-core``: every run, the baselines included, beside a busy loop that holds one core (a
``python3 -c 'while True: pass'`` process started first and stopped at the end, also on a
failure), as issue 31's target is stated; bench/run_all.sh measures so.
To size another computer: run the single-process loop there (``python -m cpf_tools.measured_loop
--sizes N``), multiply its 'agent ms (each)' by this ratio: that is one agent's CPU per 10 ms step
there (an onboard computer runs one agent: it needs that well under 10 ms, and an answer within
the latency); a laptop that runs the whole team needs about N x that + the sim's CPU per step
(the table) under cores x 10 ms, and, with --compose-agents, N x that under 10 ms (one process,
one core).

The sim's duration of a run is S (default 6 s, 3 with --quick), shortened for an N whose option
ran below real time at the previous N so that no run steps for much longer than --wall-cap
seconds (the table shows each run's S). Progress on stderr, the table on stdout; with --out the
results (bench/_common.write_json, with the run's provenance) go to FILE (a bare name: into
$CPF_BENCH_RESULTS or bench/results). Asserts nothing.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import signal
import subprocess
import tempfile
import time

import _common
from _system import _stop, run_system

OPTIONS = [('separate, latency 0', False, 0), ('separate, latency 3', False, 3),
           ('composed, latency 0', True, 0), ('composed, latency 3', True, 3)]
KEYS = ('separate-d0', 'separate-d3', 'composed-d0', 'composed-d3')     # --options
RTF_OK = 0.95          # keeps realtime: RTF at least this ...
PACED_OK = 0.05        # ... and at most this fraction of the steps paced (a paced step costs >= 1 tick)
FULL = {'sizes': '3,6,12,24', 'duration': 6.0, 'min_duration': 2.0, 'wall_cap': 30.0,
        'baseline_duration': 2.0, 'repeats': 2}
QUICK = {'sizes': '3,6,12', 'duration': 3.0, 'min_duration': 1.5, 'wall_cap': 12.0,
         'baseline_duration': 1.0, 'repeats': 1}


def log(msg):
    print(f'[sizing] {msg}', file=sys.stderr, flush=True)


def graph_for(n):
    return 'ring' if n > 3 else None


def scenario_file(graph, latency):
    """A temporary copy of the scenario launch.sh runs (config/paper.yaml) on ``graph`` (None: its
    own) with uavs.latency_steps = ``latency``, for the single-process loop."""
    import yaml
    with open(_common.PAPER) as f:
        doc = yaml.safe_load(f)
    if graph:
        doc['graph'] = graph
    doc.setdefault('uavs', {})['latency_steps'] = int(latency)
    fd, path = tempfile.mkstemp(prefix=f'cpf-sizing-{graph or "default"}-d{latency}-', suffix='.yaml')
    with os.fdopen(fd, 'w') as f:
        yaml.safe_dump(doc, f)
    return path


def baseline(n, latency, duration, repeats):
    """The single-process loop for N, the graph of graph_for(N) and ``latency``: best (least agent
    CPU per agent-step) of ``repeats`` runs."""
    from cpf_tools.measured_loop import MeasuredLoop
    path = scenario_file(graph_for(n), latency)
    runs = []
    try:
        for _ in range(repeats):
            loop = MeasuredLoop(n, path)
            c0, w0 = time.process_time(), time.perf_counter()
            r = loop.run(duration)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            frac = min(1.0, cpu / wall) if wall > 0 else 1.0
            runs.append({'rtf': r['rtf'], 'ms_per_step': r['ms_per_step'],
                         'ms_per_step_agent_each': r['ms_per_step_agent_each'],
                         'cpu_over_wall': round(frac, 3),
                         'agent_cpu_ms_per_agent_step': round(r['ms_per_step_agent_each'] * frac, 4),
                         'slack_transitions': r['closed_loop']['slack_transitions']})
    finally:
        os.unlink(path)
    best = min(runs, key=lambda x: x['agent_cpu_ms_per_agent_step'])
    return dict(best, n=n, latency=latency, graph=graph_for(n) or 'scenario', duration=duration,
                runs=runs)


def _summary_field(text, label):
    for line in (text or '').splitlines():
        if line.startswith(label):
            return line[len(label):].strip()
    return None


def measure(n, composed, latency, duration):
    """One launch.sh --realtime run and its numbers."""
    extra = ['--graph', 'ring'] if n > 3 else []
    if composed:
        extra.append('--compose-agents')
    tag = f'sizing_n{n}_{"composed" if composed else "separate"}_d{latency}'
    r = run_system(n, duration, tag, realtime=True, probe=False, latency=latency, extra_args=extra,
                   timeout=240.0 + 40.0 * duration)
    sl = r['sim_log']
    rtf = sl.get('rtf') or r['summary']['rtf']
    steps = sl.get('steps_end')
    cpu = _common.cpu_ms_per_step(r['procs'], rtf) if rtf else {}
    agents = [p for p in r['procs'] if p['name'].endswith('/agent') or p['name'] == 'composed_agents']
    # no agent process seen (not started, or not recognised by procstat): not measured, not 0
    agent_step = round(cpu['agents'] / n, 4) if agents and cpu.get('agents') is not None else None
    paced = sl.get('paced_steps')
    paced_frac = paced / steps if paced is not None and steps else None
    keeps = bool(r['rc'] == 0 and rtf is not None and rtf >= RTF_OK and paced_frac is not None
                 and paced_frac <= PACED_OK)
    summ = r['summary']['text']
    return {'n': n, 'composed': composed, 'latency': latency, 'graph': 'ring' if n > 3 else 'scenario',
            'duration': duration, 'launch_args': ['--realtime', '--latency', str(latency)] + extra,
            'rc': r['rc'], 'rtf': rtf, 'rtf_summary': r['summary']['rtf'], 'steps': steps,
            'paced_steps': paced, 'paced_fraction': paced_frac, 'late_commands': sl.get('late'),
            'slack_transitions': sl.get('slack_transitions'),
            'states_skipped': _summary_field(summ, 'agents behind'),
            'cpu_ms_per_step': cpu, 'agent_cpu_ms_per_agent_step': agent_step,
            'agent_processes': len(agents), 'agents_cpu_s': round(sum(p['cpu_s'] for p in agents), 2),
            'rss_agents_mb': round(sum(p['peak_rss_mb'] for p in agents), 1),
            'machine_cpu': r.get('machine_cpu'), 'startup_s': r['startup_s'],
            'wall_total_s': r['wall_total_s'], 'keeps_realtime': keeps, 'load_average': _common.loadavg(),
            'summary': summ, 'log_dir': r['log_dir'], 'procs': r['procs']}


def option_name(composed, latency):
    return f'{"composed" if composed else "separate"}, latency {latency}'


def largest_realtime(rows):
    """{option: {'n': largest N keeping realtime with every smaller measured N keeping it (None: not
    even the smallest), 'tested': [N...], 'first_miss': the smallest N that did not}}."""
    out = {}
    for name, composed, lat in OPTIONS:
        rs = sorted((r for r in rows if r['composed'] == composed and r['latency'] == lat), key=lambda r: r['n'])
        if not rs:
            continue
        best, miss = None, None
        for r in rs:
            if r['keeps_realtime'] and miss is None:
                best = r['n']
            elif not r['keeps_realtime'] and miss is None:
                miss = r['n']
        ratios = [r['ratio'] for r in rs if r.get('ratio')]
        out[name] = {'n': best, 'tested': [r['n'] for r in rs], 'first_miss': miss,
                     'ratio_median': round(statistics.median(ratios), 3) if ratios else None}
    return out


def f(x, fmt='{:.2f}'):
    return '-' if x is None else fmt.format(x)


def tables(rows, largest):
    t1 = _common.table(
        ['N', 'option', 'sim s', 'RTF', 'paced steps', 'slack transitions', 'slack, single process',
         'agent CPU per agent-step ms',
         'single process ms', 'ratio', 'sim CPU ms/step', 'total CPU ms/step', 'busy %', 'keeps realtime'],
        [[r['n'], option_name(r['composed'], r['latency']), f'{r["duration"]:g}', f(r['rtf']),
          f'{r["paced_steps"]}/{r["steps"]}' if r['paced_steps'] is not None else '-',
          '-' if r['slack_transitions'] is None else r['slack_transitions'],
          '-' if r.get('baseline_slack_transitions') is None else r['baseline_slack_transitions'],
          f(r['agent_cpu_ms_per_agent_step']), f(r.get('baseline_ms')), f(r.get('ratio')),
          f(r['cpu_ms_per_step'].get('sim'), '{:.1f}'), f(r['cpu_ms_per_step'].get('total'), '{:.1f}'),
          f((r.get('machine_cpu') or {}).get('busy_percent'), '{:.0f}'),
          'yes' if r['keeps_realtime'] else 'no'] for r in rows])
    t2 = _common.table(
        ['option', 'largest realtime N', 'N measured', 'first N below realtime', 'ratio (median over N)'],
        [[k, '< ' + str(v['tested'][0]) if v['n'] is None else v['n'], ', '.join(map(str, v['tested'])),
          '-' if v['first_miss'] is None else v['first_miss'], f(v['ratio_median'])]
         for k, v in largest.items()])
    return t1, t2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__.split('\n\n', 3)[3],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--quick', action='store_true',
                    help=f'rehearsal: N {QUICK["sizes"]}, {QUICK["duration"]:g} s sim each, one single-process run per N and latency')
    ap.add_argument('--sizes', help=f'comma-separated N (default {FULL["sizes"]})')
    ap.add_argument('--duration', type=float, help=f'simulated seconds per run (default {FULL["duration"]:g})')
    ap.add_argument('--min-duration', type=float, help='the shortest a shortened run is [s sim]')
    ap.add_argument('--wall-cap', type=float,
                    help=f'shorten a run expected below real time so that it steps about this long [s wall] '
                         f'(default {FULL["wall_cap"]:g})')
    ap.add_argument('--baseline-duration', type=float, help='simulated seconds of each single-process run')
    ap.add_argument('--repeats', type=int, help='single-process runs per N and latency (best is used)')
    ap.add_argument('--options', default=None,
                    help='comma-separated subset of ' + ','.join(KEYS) + ' (default: all four)')
    ap.add_argument('--busy-core', action='store_true',
                    help='run everything beside a busy loop that holds one core (issue 31)')
    ap.add_argument('--out', metavar='FILE', help='write the results as JSON (a bare name: into bench/results)')
    a = ap.parse_args(argv)
    busy = None
    if a.busy_core:
        busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'], start_new_session=True)
        log(f'a busy loop holds one core beside every run (pid {busy.pid})')
    try:
        return _main(ap, a)
    finally:
        if busy is not None:
            _stop(busy, signal.SIGKILL, 5.0)


def _main(ap, a) -> int:
    d = QUICK if a.quick else FULL
    for k in ('sizes', 'duration', 'min_duration', 'wall_cap', 'baseline_duration', 'repeats'):
        if getattr(a, k) is None:
            setattr(a, k, d[k])
    run = _common.run_info(a)
    sizes = [int(x) for x in str(a.sizes).split(',') if x.strip()]
    wanted = [o.strip() for o in a.options.split(',') if o.strip()] if a.options else list(KEYS)
    bad = [w for w in wanted if w not in KEYS]
    if bad:
        ap.error(f'unknown option(s) {", ".join(bad)} in --options (use {", ".join(KEYS)})')
    options = [o for o, k in zip(OPTIONS, KEYS) if k in wanted]
    t0 = time.monotonic()
    log(f'N {sizes}, options {[o[0] for o in options]}, {a.duration:g} s sim per run, load {_common.loadavg()}, '
        f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    rows, baselines = [], []
    prev = {}            # option -> (N, RTF) of its last run
    for n in sizes:
        for name, composed, lat in options:
            dur = a.duration
            if name in prev and prev[name][1]:
                # expected RTF if the work grows with N: keep the stepping phase near the wall cap
                exp_rtf = min(1.0, prev[name][1] * prev[name][0] / n)
                dur = max(a.min_duration, min(a.duration, round(a.wall_cap * exp_rtf, 1)))
            log(f'N={n} {name}: launch.sh --realtime --duration {dur:g} (load {_common.loadavg()}, '
                f'{time.monotonic() - t0:.0f} s so far)')
            r = measure(n, composed, lat, dur)
            prev[name] = (n, r['rtf'])
            log(f'  rc {r["rc"]}, RTF {f(r["rtf"])}, paced {r["paced_steps"]}/{r["steps"]}, slack '
                f'{r["slack_transitions"]}, agent CPU {f(r["agent_cpu_ms_per_agent_step"])} ms per agent-step, '
                f'start-up {r["startup_s"]} s, wall {r["wall_total_s"]} s')
            rows.append(r)
        for lat in sorted({o[2] for o in options}):
            log(f'N={n} single-process loop, latency {lat}: {a.baseline_duration:g} s x {a.repeats}')
            try:
                b = baseline(n, lat, a.baseline_duration, a.repeats)
            except Exception as e:      # noqa: BLE001 (a failed baseline must not lose the runs)
                log(f'  baseline FAILED: {type(e).__name__}: {e}')
                b = {'n': n, 'latency': lat, 'error': f'{type(e).__name__}: {e}',
                     'agent_cpu_ms_per_agent_step': None}
            else:
                log(f'  {b["agent_cpu_ms_per_agent_step"]} ms CPU per agent-step ({b["ms_per_step_agent_each"]} ms '
                    f'wall, CPU/wall {b["cpu_over_wall"]}), RTF {b["rtf"]}')
            baselines.append(b)
            for r in rows:
                if r['n'] == n and r['latency'] == lat:
                    bm = b.get('agent_cpu_ms_per_agent_step')
                    r['baseline_ms'] = bm
                    r['baseline_ms_wall'] = b.get('ms_per_step_agent_each')
                    r['baseline_slack_transitions'] = b.get('slack_transitions')
                    am = r['agent_cpu_ms_per_agent_step']
                    r['ratio'] = round(am / bm, 3) if am and bm else None
    largest = largest_realtime(rows)
    t1, t2 = tables(rows, largest)
    total = time.monotonic() - t0
    print('Sizing: CPU per agent per step and the largest realtime N (launch.sh --realtime, policy pace'
          + (', beside a busy loop that holds one core' if a.busy_core else '') + ')\n' + t1)
    print(f'\nLargest N that keeps realtime (RTF >= {RTF_OK}, <= {PACED_OK:.0%} paced steps), per option\n' + t2)
    print(f'\n{len(rows)} runs in {total:.0f} s; load average {_common.loadavg()} (at the start: '
          f'{run["load_start"]}); commit {run["commit"]}{" (dirty tree)" if run["dirty"] else ""}; '
          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    if a.out:
        path = _common.write_json(a.out, {
            'benchmark': 'sizing: CPU per agent per step and the largest N that keeps realtime, per launch option, '
                         'beside the single-process loop',
            'quick': a.quick, 'sizes': sizes, 'options': [o[0] for o in options], 'busy_core': a.busy_core,
            'criterion': {'rtf_min': RTF_OK, 'paced_fraction_max': PACED_OK, 'rc': 0},
            'cores': os.cpu_count(), 'wall_s': round(total, 1),
            'rows': rows, 'baselines': baselines, 'largest_realtime_n': largest,
            'tables': {'runs': t1, 'largest': t2}}, run)
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

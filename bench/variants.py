#!/usr/bin/env python3
"""Design experiments: lockstep RTF of the same system with one thing changed at a time.

    python bench/variants.py [--quick] [--sizes 3,12] [--durations 10,3] [--repeats 2]

The nodes are started here directly (the same executables and parameters as scripts/launch.sh),
so that things launch.sh does not expose can be varied without touching the packages:

  launch.sh-like     sim + mission + N agent processes + the monitor (what launch.sh runs)
  no monitor         the same without the monitor (it subscribes to every topic, best effort)
  no monitor/markers also the sim's -p publish_markers:=false
  agents: single     ... and the agents with CPF_AGENT_EXECUTOR=single (SingleThreadedExecutor)
  composed agents    ... the N agents as nodes of ONE process, one EventsExecutor
                     (cpf_agent's `composed_agents`, launch.sh --compose-agents; same nodes and topics)
  clock 10 Hz        no monitor/markers, and /clock every 10th step (launch.sh --clock-rate 10)
  ring graph         no monitor/markers, on the ring graph (2N gamma messages per step, not N(N-1))

RTF from bench/probe.py (stamps of /cpf/state over their receive times). CPU over the stepping
phase from /proc. Prints a table, writes bench/results/variants.json. Asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

import _common
from _common import PAPER, ROOT
from _system import PROBE, WORK, _stop, env, in_env, parse_sim_log, probe_rtf
from procstat import TreeSampler

INSTALL = os.path.join(ROOT, 'ros2_ws', 'install')
EXE = {'sim': f'{INSTALL}/cpf_sim/lib/cpf_sim/sim', 'mission': f'{INSTALL}/cpf_mission/lib/cpf_mission/mission',
       'agent': f'{INSTALL}/cpf_agent/lib/cpf_agent/agent', 'agents': f'{INSTALL}/cpf_agent/lib/cpf_agent/composed_agents',
       'monitor': f'{INSTALL}/cpf_tools/lib/cpf_tools/monitor'}

_BASE = dict(monitor=False, markers=False, executor='events', composed=False, clock_rate=0.0, graph='')
VARIANTS = {
    'launch.sh-like': dict(_BASE, monitor=True, markers=True),
    'no monitor': dict(_BASE, markers=True),
    'no monitor/markers': dict(_BASE),
    'agents: single': dict(_BASE, executor='single'),
    'composed agents': dict(_BASE, composed=True),
    # launch.sh --clock-rate 10: /clock every 10th step
    'clock 10 Hz': dict(_BASE, clock_rate=10.0),
    # a sparse graph: N(N-1) gamma deliveries per step on the complete graph, 2N on the ring
    'ring graph': dict(_BASE, graph='ring'),
    'ring graph + clock 10 Hz': dict(_BASE, graph='ring', clock_rate=10.0),
    'composed + ring + clock 10 Hz': dict(_BASE, composed=True, graph='ring', clock_rate=10.0),
}


def run_variant(n, duration, name, tag, timeout=600.0):
    v = VARIANTS[name]
    base = os.path.join(WORK, tag)
    shutil.rmtree(base, ignore_errors=True)
    os.makedirs(base)
    e = env()
    e['RCUTILS_COLORIZED_OUTPUT'] = '0'
    e['CPF_AGENT_EXECUTOR'] = v['executor']
    procs = {}

    def start(key, cmd):
        log = open(os.path.join(base, key.replace('/', '_') + '.log'), 'w')
        procs[key] = subprocess.Popen(in_env(cmd), stdout=log, stderr=subprocess.STDOUT, env=e,
                                      start_new_session=True, cwd=ROOT)
    sampler = TreeSampler(os.getpid(), period=0.25).start()
    probe_out = os.path.join(base, 'probe.json')
    rtf = None
    try:
        start('probe', ['python', PROBE, '--out', probe_out, '--uavs', str(n)])
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and '[probe] ready' not in open(os.path.join(base, 'probe.log')).read():
            time.sleep(0.1)
        common = ['-p', f'scenario:={PAPER}', '-p', f'uav_count:={n}']
        start('mission', [EXE['mission'], '--ros-args'] + common + ['-p', 'use_sim_time:=true']
              + (['-p', f'graph:={v["graph"]}'] if v['graph'] else []))
        if v['composed']:
            start('composed', [EXE['agents'], '--ids', f'1-{n}'])
        else:
            for i in range(1, n + 1):
                start(f'agent{i}', [EXE['agent'], '--ros-args', '-p', f'uav_id:={i}'])
        start('sim', [EXE['sim'], '--ros-args'] + common +
              ['-p', 'realtime:=false', '-p', f'duration:={duration:g}',
               '-p', f'publish_markers:={"true" if v["markers"] else "false"}',
               '-p', f'clock_rate:={v["clock_rate"]:g}'])
        if v['monitor']:
            start('monitor', [EXE['monitor'], '--uavs', str(n), '--quiet', '--summary', os.path.join(base, 'summary.txt')])
        try:
            rc = procs['sim'].wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            rc = 'timeout'
    finally:
        for key in [k for k in procs if k not in ('sim', 'probe')] + ['sim', 'probe']:
            if key in procs:
                _stop(procs[key], signal.SIGINT, 10.0 if key != 'probe' else 30.0)
        sampler.stop()
    try:
        with open(probe_out) as f:
            pdata = json.load(f)
        pr = probe_rtf(pdata['states'])
        rtf = pr['rtf']
        run = [s for s in pdata['states'] if s[2] > 0]
        window = (run[0][0] / 1e9, run[-1][0] / 1e9) if len(run) >= 2 else None
    except (OSError, ValueError, KeyError):
        pr, window = {}, None
    pl = [p for p in sampler.result(window) if p['name'] != 'probe']
    sl = parse_sim_log(os.path.join(base, 'sim.log'))
    rtf_source = 'probe'
    if not rtf and sl.get('rtf'):            # the probe matched too late (very short run): sim log
        rtf, rtf_source = sl['rtf'], 'simlog'
        if sl['t_running'] and sl['t_end']:
            off = time.time() - time.monotonic()
            pl = [p for p in sampler.result((sl['t_running'] - off, sl['t_end'] - off)) if p['name'] != 'probe']
    return {'variant': name, 'rtf_source': rtf_source, 'n': n, 'duration': duration, 'rc': rc, 'rtf': rtf, 'rtf_simlog': sl.get('rtf'),
            'ms_per_step_median': pr.get('ms_per_step_median'),
            'cpu_total_percent': round(sum(p['cpu_percent'] or 0 for p in pl), 1),
            'cpu_sim_percent': next((p['cpu_percent'] for p in pl if p['name'] == 'sim'), None),
            'cpu_agents_percent': round(sum(p['cpu_percent'] or 0 for p in pl
                                            if p['name'].endswith('/agent') or p['name'] == 'composed_agents'), 1),
            'cpu_monitor_percent': next((p['cpu_percent'] for p in pl if p['name'] == 'monitor'), None),
            'rss_agents_mb': round(sum(p['peak_rss_mb'] for p in pl
                                       if p['name'].endswith('/agent') or p['name'] == 'composed_agents'), 1),
            'cpu_ms_per_step': _common.cpu_ms_per_step(pl, rtf),
            'machine_cpu': sampler.system(window),
            'procs': pl, 'load_average': _common.loadavg()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--sizes', default=None)
    ap.add_argument('--durations', default=None)
    ap.add_argument('--repeats', type=int, default=None)
    ap.add_argument('--variants', default=','.join(VARIANTS))
    ap.add_argument('--budget', type=float, default=None,
                    help='wall seconds after which further repetitions are skipped (run_all.sh sets it)')
    ap.add_argument('--out', default='variants.json')
    a = ap.parse_args(argv)
    sizes = [int(x) for x in (a.sizes or ('3' if a.quick else '3,12')).split(',')]
    durs = [float(x) for x in (a.durations or ('4' if a.quick else '6,1')).split(',')]
    durs += [durs[-1]] * (len(sizes) - len(durs))
    reps = a.repeats or (1 if a.quick else 2)
    names = [x for x in a.variants.split(',') if x]

    def names_for(n):
        # large N: only the launch.sh-like system, the lean one and the composed agents (time budget)
        return names if n <= 6 or a.variants != ','.join(VARIANTS) else \
            [x for x in names if x in ('launch.sh-like', 'no monitor/markers', 'composed agents', 'clock 10 Hz',
                                       'ring graph', 'ring graph + clock 10 Hz', 'composed + ring + clock 10 Hz')]
    for x in names:
        if x not in VARIANTS:
            ap.error(f'unknown variant {x!r} (known: {", ".join(VARIANTS)})')
    before = _common.loadavg()
    results = []
    t_start = time.monotonic()
    for rep in range(reps):                # all N once, then the repetitions while the budget lasts
        if rep > 0 and a.budget is not None and time.monotonic() - t_start > a.budget:
            print(f'[variants] repetition {rep + 1} skipped (time budget of {a.budget:g} s spent)', file=sys.stderr)
            break
        for n, d in zip(sizes, durs):
            for name in names_for(n):      # round robin: every variant sees about the same load
                print(f'[variants] N={n} {name} run {rep + 1}/{reps} (load {_common.loadavg()})',
                      file=sys.stderr, flush=True)
                r = run_variant(n, d, name, f'variant_n{n}_{name.replace(" ", "_").replace("/", "_")}_{rep}')
                print(f'[variants]   RTF {r["rtf"]}', file=sys.stderr, flush=True)
                results.append(r)
    rows = []
    for n, d in zip(sizes, durs):
        for name in names_for(n):
            rs = [r for r in results if r['n'] == n and r['variant'] == name]
            if not rs:
                continue
            rt = [r['rtf'] for r in rs if r['rtf']]
            best, med = _common.best_median(rt)
            last = rs[-1]
            rows.append({'n': n, 'duration': d, 'variant': name, 'rtf_best': best, 'rtf_median': med,
                         'rtf_all': rt, 'cpu_total_percent': statistics.median(r['cpu_total_percent'] for r in rs),
                         'cpu_sim_percent': last['cpu_sim_percent'], 'cpu_agents_percent': last['cpu_agents_percent'],
                         'cpu_monitor_percent': last['cpu_monitor_percent'], 'rss_agents_mb': last['rss_agents_mb'],
                         'cpu_ms_per_step': min((r['cpu_ms_per_step'] for r in rs if r['cpu_ms_per_step']),
                                                key=lambda c: c['total'], default={}),
                         'steal_percent': statistics.median((r['machine_cpu'] or {}).get('steal_percent', 0) for r in rs)})

    def f(x, fmt='{:.2f}'):
        return '-' if x is None else fmt.format(x)
    tab = _common.table(['N', 'sim s', 'variant', 'RTF best', 'RTF median', 'ms/step (best)', 'CPU ms/step total',
                         'sim', 'agents', 'monitor', 'CPU total %',
                         'CPU sim %', 'CPU agents %', 'CPU monitor %', 'RSS agents MB (sum)', 'steal %'],
                        [[r['n'], f'{r["duration"]:g}', r['variant'], f(r['rtf_best']), f(r['rtf_median']),
                          f(10.0 / r['rtf_best'] if r['rtf_best'] else None, '{:.1f}'),
                          f(r['cpu_ms_per_step'].get('total'), '{:.1f}'), f(r['cpu_ms_per_step'].get('sim'), '{:.2f}'),
                          f(r['cpu_ms_per_step'].get('agents'), '{:.2f}'), f(r['cpu_ms_per_step'].get('monitor'), '{:.2f}'),
                          f(r['cpu_total_percent'], '{:.0f}'),
                          f(r['cpu_sim_percent'], '{:.0f}'), f(r['cpu_agents_percent'], '{:.0f}'),
                          f(r['cpu_monitor_percent'], '{:.0f}'), f(r['rss_agents_mb'], '{:.0f}'),
                          f(r['steal_percent'], '{:.0f}')] for r in rows])
    info = _common.machine_info()
    info['load_average_before'] = before
    print('Lockstep RTF with one design choice changed at a time\n' + tab)
    print(f'\nload average {info["load_average"]} (before {before}); nproc {info["nproc"]}; {info["cpu_model"]}')
    print('wrote', _common.write_json(a.out, {'benchmark': 'design variants (lockstep RTF)', 'quick': a.quick,
                                              'machine': info, 'rows': rows, 'runs': results, 'table': tab}))


if __name__ == '__main__':
    main()

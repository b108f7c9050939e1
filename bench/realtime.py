#!/usr/bin/env python3
"""Realtime mode (``launch.sh --realtime``): control-loop latency, stale steps, CPU and memory.

    python bench/realtime.py [--quick] [--sizes 3,12] [--durations 45,10]

Per run, bench/probe.py subscribes (raw, best effort) to /cpf/state and every /uav<i>/cmd in one
process and takes receive times there, so that

  latency(i, k) = receive time of UAV i's command answering step k - receive time of state k

approximates the loop latency as the sim sees it (state publication -> command arrival at the
sim): the probe receives the state about when the agents do, and the command about when the sim
does. The receive times are the DDS reception timestamps of the probe's RMW (taken on arrival,
so a busy probe does not distort them); the probe's callback times are shown too. 'From write'
is command reception minus the state's DDS source timestamp (the sim's write call), which adds
the state's own transport. Reported: p50/p99/max over all (i, k), and of the per-step worst UAV.

Stale steps: the fraction of states on which any UAV's command was stale (UavState.command_stale,
the sim's own flag; in realtime it means 'no new command for lockstep_timeout'), the sim's
SystemState.stale_commands at the end, and, stricter, the fraction of steps on which some UAV's
command for step k arrived after state k + 1 was published (the sim then integrated an older
command: a 'missed tick').

CPU [% of one core] and RSS per process from /proc over the stepping phase. Prints tables and
writes bench/results/realtime.json. Asserts nothing.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys

import _common
from _system import run_system

FULL = {'sizes': '3,12', 'durations': '45,10'}
QUICK = {'sizes': '3,12', 'durations': '10,2'}


def pct(values, q):
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def stats_ms(values_ns):
    v = [x / 1e6 for x in values_ns]
    if not v:
        return {'n': 0, 'p50': None, 'p99': None, 'max': None, 'mean': None}
    return {'n': len(v), 'p50': pct(v, 50), 'p99': pct(v, 99), 'max': max(v), 'mean': statistics.mean(v)}


def analyse(n, probe):
    states = probe['states']          # (mono, stamp, step, src_ts, rcv_ts)
    cmds = probe['cmds']              # (mono, stamp, uid, step, src_ts, rcv_ts)
    st = {}
    for s in states:
        st.setdefault(s[2], s)        # first reception of each step (step 0 is republished)
    steps = sorted(st)
    # receive times: the DDS reception timestamps where the RMW gives them (taken on arrival,
    # independent of the probe's executor backlog), else the probe's callback times
    use_dds = bool(states) and all(s[4] is not None for s in states) and all(c[5] is not None for c in cmds)
    lat, lat_cb, lat_src, worst, worst_src = [], [], [], {}, {}
    answered = {}
    for c in cmds:
        k = c[3]
        s = st.get(k)
        if s is None:
            continue
        if c[2] in answered.setdefault(k, {}):
            continue
        answered[k][c[2]] = c
        d_cb = c[0] - s[0]
        d = (c[5] - s[4]) if use_dds else d_cb
        lat.append(d)
        lat_cb.append(d_cb)
        worst[k] = max(worst.get(k, -1 << 62), d)
        if s[3] is not None and c[5] is not None:
            dd = c[5] - s[3]
            lat_src.append(dd)
            worst_src[k] = max(worst_src.get(k, -1 << 62), dd)
    # steps whose state and next state were both received, with every UAV's answer
    full = [k for k in steps if k + 1 in st and len(answered.get(k, {})) == n and k > 0]
    missed = 0
    ti = 4 if use_dds else 0
    ci = 5 if use_dds else 0
    for k in full:
        t_next = st[k + 1][ti]
        if any(c[ci] > t_next for c in answered[k].values()):
            missed += 1
    # commands never seen for a received state (lost to best effort, or never sent)
    unanswered = sum(1 for k in steps if k > 0 and len(answered.get(k, {})) < n)
    out = {'states_received': len(steps), 'first_step': steps[0] if steps else None,
           'last_step': steps[-1] if steps else None,
           'latency_clock': 'DDS reception timestamps' if use_dds else 'probe callback times',
           'latency_ms': stats_ms(lat), 'latency_worst_uav_ms': stats_ms(list(worst.values())),
           'latency_callback_ms': stats_ms(lat_cb),
           'latency_from_source_ms': stats_ms(lat_src), 'latency_from_source_worst_uav_ms': stats_ms(list(worst_src.values())),
           'steps_checked_for_missed_tick': len(full), 'missed_tick_steps': missed,
           'missed_tick_fraction': missed / len(full) if full else None,
           'states_without_all_commands': unanswered}
    sp = probe.get('stale_per_state')
    if sp:
        seen = {}
        for k, c in sp:
            seen.setdefault(k, c)
        run = {k: c for k, c in seen.items() if k > 0}
        out['stale_steps'] = sum(1 for c in run.values() if c > 0)
        out['stale_fraction'] = out['stale_steps'] / len(run) if run else None
        out['stale_flags_checked'] = len(run)
    out['last_state'] = probe.get('last_state')
    if out['last_state']:
        ls = out['last_state']
        out['sim_stale_commands'] = ls['stale_commands']
        out['sim_steps'] = ls['step']
    if len(steps) >= 2:
        a, b = st[steps[0]], st[steps[-1]]
        out['rtf'] = (b[1] - a[1]) / (b[0] - a[0]) if b[0] > a[0] else None
    return out


def bench(sizes, durations, log=print, extra_args=()):
    rows = []
    for n, d in zip(sizes, durations):
        log(f'[realtime] N={n} D={d:g} s {" ".join(extra_args)} (load {_common.loadavg()})')
        r = run_system(n, d, f'realtime_n{n}', realtime=True, cmds=True, keep_states=True,
                       timeout=max(120.0, 4 * d + 120.0), extra_args=extra_args)
        a = analyse(n, r['probe']) if r.get('probe') else {}
        a.update({'n': n, 'duration': d, 'extra_args': list(extra_args), 'rc': r['rc'], 'procs': r['procs'], 'startup_s': r['startup_s'],
                  'summary': r['summary']['text'], 'load_average': _common.loadavg(), 'log_dir': r['log_dir']})
        log(f'[realtime]   p50/p99/max {a.get("latency_ms")}, stale {a.get("stale_fraction")}, '
            f'missed ticks {a.get("missed_tick_fraction")}')
        rows.append(a)
    return rows


def tables(rows):
    def f(x, fmt='{:.2f}'):
        return '-' if x is None else fmt.format(x)
    t1 = _common.table(
        ['N', 'wall s', 'states', 'latency p50 ms', 'p99 ms', 'max ms', 'worst-UAV p50', 'worst-UAV p99',
         'from write p50', 'from write p99', 'callback p50', 'callback p99', 'stale steps', 'sim stale_commands', 'missed ticks', 'RTF', 'load avg'],
        [[r['n'], f'{r["duration"]:g}', r.get('states_received'), f(r['latency_ms']['p50']), f(r['latency_ms']['p99']),
          f(r['latency_ms']['max']), f(r['latency_worst_uav_ms']['p50']), f(r['latency_worst_uav_ms']['p99']),
          f(r['latency_from_source_ms']['p50']), f(r['latency_from_source_ms']['p99']),
          f(r['latency_callback_ms']['p50']), f(r['latency_callback_ms']['p99']),
          f'{r.get("stale_steps")} ({100 * (r.get("stale_fraction") or 0):.2f} %)', r.get('sim_stale_commands'),
          f'{r.get("missed_tick_steps")} ({100 * (r.get("missed_tick_fraction") or 0):.2f} %)', f(r.get('rtf'), '{:.3f}'),
          ' '.join(f'{x:.1f}' for x in r['load_average'])] for r in rows if 'latency_ms' in r])
    prow = []
    for r in rows:
        for p in r.get('procs', []):
            prow.append([r['n'], p['name'], f(p['cpu_percent'], '{:.1f}'), f(p['rss_mb'], '{:.0f}'),
                         f(p['peak_rss_mb'], '{:.0f}')])
    t2 = _common.table(['N', 'process', 'CPU % (one core)', 'RSS MB', 'peak RSS MB'], prow)
    return t1, t2


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--sizes')
    ap.add_argument('--durations', help='seconds per N (comma-separated)')
    ap.add_argument('--out', default='realtime.json')
    ap.add_argument('--launch-args', default='', help="extra launch.sh options, e.g. '--compose-agents'")
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    d = QUICK if a.quick else FULL
    sizes = [int(x) for x in (a.sizes or d['sizes']).split(',') if x]
    durs = [float(x) for x in (a.durations or d['durations']).split(',') if x]
    if len(durs) < len(sizes):
        durs += [durs[-1]] * (len(sizes) - len(durs))
    rows = bench(sizes, durs, log=lambda m: print(m, file=sys.stderr, flush=True),
                 extra_args=a.launch_args.split())
    t1, t2 = tables(rows)
    print('Realtime mode: loop latency (state -> command, probe receive times) and stale steps\n' + t1)
    print('\nCPU and memory per process (stepping phase)\n' + t2)
    print(f'\nload average {_common.loadavg()} (at the start: {run["load_start"]}); commit {run["commit"]}'
          f'{" (dirty tree)" if run["dirty"] else ""}; ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    path = _common.write_json(a.out, {'benchmark': 'realtime mode: loop latency, stale steps, CPU/RSS per process',
                                      'quick': a.quick, 'launch_args': a.launch_args, 'rows': rows,
                                      'tables': {'latency': t1, 'procs': t2}}, run)
    print(f'wrote {path}')


if __name__ == '__main__':
    main()

#!/usr/bin/env python3
"""The lockstep transport limit (issue 31, item 3): a ping-pong with the messages of a lockstep
step and no compute, beside the real system's lockstep step and the compute per step, same run.

    python bench/transport.py [--quick] [--sizes 3,12] [--layouts separate,composed]
                              [--steps 2000] [--warmup 200] [--repeats 2] [--observers 2]
                              [--durations 10,6] [--system-repeats 1] [--no-system] [--out transport.json]

Ping-pong (bench/transport_peer.py): a "sim" process publishes a SystemState for N UAVs (the real
SimEngine's bytes) on /cpf/state and /clock; N agent endpoints (one process each, or, with the
layout ``composed``, all in one process on one executor as agents_host) answer each state with a
ForceCommand on /uav<i>/cmd, broadcast gamma every E steps to their graph neighbours (and wait for
the neighbours' gamma that exists for a step), and an AgentStatus every 10 steps; the sim publishes
the next state in the callback of the last of the N commands. The same topics, types, QoS
(cpf_core.ros.qos) and executor (cpf_core.ros.spin.run_node) as the nodes; ``--observers`` best-effort
readers of /cpf/state stand for launch.sh's monitor (the first also takes /uav<i>/status) and the
benchmark probe. N = 3 on the complete graph, N > 3 on the ring (as lockstep.py's ring case).

Per N and layout, in this order: the ping-pong step [ms] (median, p90, mean over --steps after
--warmup; the best repeat by mean), the real lockstep step = 10 ms / RTF (``scripts/launch.sh
--uavs N --duration D`` [--graph ring] [--compose-agents] through _system.run_system, RTF from the
probe), the compute per step [ms] right after it (cpf_tools.measured_loop.run_baseline: the
single-process loop, same N and graph, best of 2), and ratio = lockstep step / (ping-pong mean + compute); target <= 1.5.
Prints a table and writes bench/results/transport.json ($CPF_BENCH_RESULTS). Asserts nothing.
Every process it starts it stops (also on an error or Ctrl-C); ROS_DOMAIN_ID from the environment.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import _common
from _system import WORK, _stop, probe_rtf, run_system

PEER = os.path.join(_common.HERE, 'transport_peer.py')
DT_MS = 10.0                 # [ms sim] one step
TARGET = 1.5                 # lockstep step / (limit + compute), at most (issue 31)
# [steps] between one agent's gamma broadcasts: the event-triggered rate of bench/results/messages.json
# (N = 3 complete: 445 gammas / 3 agents / 3001 steps; N = 12 ring: 1350 / 12 / 3001)
GAMMA_EVERY = {3: 20, 12: 27}
FULL = dict(steps=2000, warmup=200, repeats=2, durations='10,6', system_repeats=1, baseline_durations='10,3')
QUICK = dict(steps=300, warmup=50, repeats=1, durations='2,1', system_repeats=1, baseline_durations='2,1')


def graph_of(n: int) -> str:
    return 'complete' if n <= 3 else 'ring'


def degree(n: int, graph: str) -> int:
    return n - 1 if graph == 'complete' or n <= 3 else 2


def pct(values, q):
    v = sorted(values)
    return v[int(q * (len(v) - 1))] if v else None


def start(cmd, log_path):
    """A peer in a session of its own, that dies with this process (CPF_PARENT_PID: run_node's guard)."""
    env = dict(os.environ, CPF_PARENT_PID=str(os.getpid()), PYTHONUNBUFFERED='1')
    log = open(log_path, 'w')
    try:
        return subprocess.Popen([sys.executable, PEER] + cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True, cwd=_common.ROOT)
    finally:
        log.close()


def stop_children():
    """The safety net: SIGINT, then SIGTERM, then SIGKILL to the process group of every child of this
    process still alive (each was started in a session of its own: a peer, launch.sh, the probe)."""
    me = os.getpid()
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open(f'/proc/{pid}/stat') as f:
                ppid = int(f.read().rsplit(')', 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == me:
            for sig, grace in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0)):
                try:
                    os.killpg(int(pid), sig)
                except (ProcessLookupError, PermissionError):
                    break
                t_end = time.monotonic() + grace
                while time.monotonic() < t_end and os.path.exists(f'/proc/{pid}'):
                    try:
                        os.waitpid(int(pid), os.WNOHANG)
                    except ChildProcessError:
                        pass
                    time.sleep(0.05)
                if not os.path.exists(f'/proc/{pid}'):
                    break


def interrupted(*_):
    raise KeyboardInterrupt


def ping_pong(n, layout, a, tag):
    """One ping-pong run: the sim's step times [ms] after the warm-up, or None (then 'error')."""
    graph, every = graph_of(n), a.gamma_every if a.gamma_every is not None else GAMMA_EVERY.get(n, 20)
    base = os.path.join(WORK, 'transport', tag)
    os.makedirs(base, exist_ok=True)
    out = os.path.join(base, 'sim.json')
    for old in os.listdir(base):
        if old.endswith('.json'):
            os.unlink(os.path.join(base, old))
    common = ['--uavs', str(n), '--graph', graph, '--gamma-every', str(every)]
    procs = []
    try:
        for k in range(1, a.observers + 1):
            procs.append(start(['observer', '--index', str(k), '--uavs', str(n)] + (['--status'] if k == 1 else []),
                               os.path.join(base, f'observer{k}.log')))
        groups = [[i] for i in range(1, n + 1)] if layout == 'separate' else [list(range(1, n + 1))]
        for ids in groups:
            procs.append(start(['agents', '--ids', ','.join(map(str, ids)), '--warmup', str(a.warmup),
                                '--out', os.path.join(base, f'agents{ids[0]}.json')] + common,
                               os.path.join(base, f'agents{ids[0]}.log')))
        sim = start(['sim', '--observers', str(a.observers), '--steps', str(a.steps), '--warmup', str(a.warmup),
                     '--out', out] + common, os.path.join(base, 'sim.log'))
        procs.append(sim)
        try:
            rc = sim.wait(timeout=90 + 0.1 * (a.steps + a.warmup))
        except subprocess.TimeoutExpired:
            rc = 'timeout'
    finally:
        for p in reversed(procs):
            _stop(p, signal.SIGINT, 5.0)
    try:
        with open(out) as f:
            d = json.load(f)
    except (OSError, ValueError):
        return {'error': f'no result (sim rc {rc}; logs in {base})'}
    ms = d.pop('step_ms')
    cpu = []
    for ids in groups:
        try:
            with open(os.path.join(base, f'agents{ids[0]}.json')) as fh:
                cpu.append(json.load(fh)['cpu_s'])
        except (OSError, ValueError, KeyError):
            cpu = None
            break
    d['agents_cpu_ms_per_step'] = 1e3 * sum(cpu) / len(ms) if cpu else None
    d.update(rc=rc, graph=graph, gamma_every=every, median_ms=statistics.median(ms), p90_ms=pct(ms, 0.9),
             p99_ms=pct(ms, 0.99), mean_ms=statistics.fmean(ms), min_ms=min(ms),
             receptions_per_step=round(2 * n + a.observers + (n / 10 if a.observers else 0)
                                       + (n * degree(n, graph) / every if every else 0), 2))
    return d


def ring_scenario():
    """A temporary copy of the paper's scenario on the ring graph (for the single-process loop)."""
    import yaml
    from cpf_core.scenario import builtin_scenario_path
    with open(builtin_scenario_path('paper')) as f:
        doc = yaml.safe_load(f)
    doc['graph'] = 'ring'
    fd, path = tempfile.mkstemp(prefix='cpf-transport-ring-', suffix='.yaml')
    with os.fdopen(fd, 'w') as f:
        yaml.safe_dump(doc, f)
    return path


def compute(n, duration):
    """ms per step of the single-process loop (sim + N agents, no ROS), same N and graph: best of 2."""
    from cpf_tools.measured_loop import run_baseline
    scn = ring_scenario() if graph_of(n) == 'ring' else None
    try:
        b = run_baseline(n, duration, 2, scn)
    finally:
        if scn:
            os.unlink(scn)
    return {k: b[k] for k in ('ms_per_step', 'ms_per_step_physics', 'ms_per_step_agents', 'ms_per_step_glue',
                              'rtf_all', 'duration')}


def system(n, layout, duration, tag):
    """The real lockstep run: launch.sh through _system.run_system (with the probe)."""
    extra = (['--graph', 'ring'] if graph_of(n) == 'ring' else []) + (['--compose-agents'] if layout == 'composed' else [])
    r = run_system(n, duration, tag, extra_args=extra)
    pr = probe_rtf(r['probe']['states']) if r.get('probe') else {'rtf': None}
    rtf, src = (pr['rtf'], 'probe') if pr.get('rtf') else (r['sim_log'].get('rtf'), 'simlog')
    return {'rc': r['rc'], 'launch_args': ['--uavs', str(n), '--duration', f'{duration:g}'] + extra,
            'rtf': rtf, 'rtf_source': src, 'rtf_simlog': r['sim_log'].get('rtf'),
            'step_ms': DT_MS / rtf if rtf else None, 'probe_median_ms': pr.get('ms_per_step_median'),
            'probe_p90_ms': pr.get('ms_per_step_p90'), 'cpu_ms_per_step': _common.cpu_ms_per_step(r['procs'], rtf),
            'log_dir': r['log_dir']}


def f(x, fmt='{:.2f}'):
    return '-' if x is None else fmt.format(x)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--quick', action='store_true', help='a short rehearsal (few steps, short runs)')
    ap.add_argument('--sizes', default='3,12', help='comma-separated N')
    ap.add_argument('--layouts', default='separate,composed', help='separate (one process per agent), composed')
    ap.add_argument('--steps', type=int, help='ping-pong steps measured (after --warmup) [default 2000]')
    ap.add_argument('--warmup', type=int, help='ping-pong steps not measured [default 200]')
    ap.add_argument('--repeats', type=int, help='ping-pong runs per case; the best by mean is reported [default 2]')
    ap.add_argument('--observers', type=int, default=2, help='best-effort /cpf/state readers (monitor, probe)')
    ap.add_argument('--gamma-every', type=int, default=None, help='[steps] between gamma broadcasts (0: none; '
                    'default: the event-triggered rate of messages.json, 20 for N = 3, 27 for N = 12)')
    ap.add_argument('--durations', help='[s sim] of the real runs, one per N [default 10,6]')
    ap.add_argument('--baseline-durations', help='[s sim] of the single-process runs, one per N [default 10,3]')
    ap.add_argument('--system-repeats', type=int, help='real runs per case; the best RTF is reported [default 1]')
    ap.add_argument('--no-system', action='store_true', help='the ping-pong only')
    ap.add_argument('--out', default='transport.json', help='file name in bench/results (or a path)')
    a = ap.parse_args(argv)
    for k, v in (QUICK if a.quick else FULL).items():
        if getattr(a, k) is None:
            setattr(a, k, v)
    info = _common.run_info(vars(a))
    signal.signal(signal.SIGTERM, interrupted)         # as Ctrl-C: stop what was started, then exit
    sizes = [int(x) for x in a.sizes.split(',') if x]
    layouts = [x for x in a.layouts.split(',') if x]
    durs = [float(x) for x in str(a.durations).split(',')]
    bdurs = [float(x) for x in str(a.baseline_durations).split(',')]
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    rows = []
    try:
        for idx, n in enumerate(sizes):
            d, bd = durs[min(idx, len(durs) - 1)], bdurs[min(idx, len(bdurs) - 1)]
            for layout in layouts:
                pps = [ping_pong(n, layout, a, f'n{n}_{layout}_{k}') for k in range(a.repeats)]
                for p in pps:
                    log(f'[transport] N={n} {layout}: ping-pong ' + (p['error'] if 'error' in p else
                        f'median {p["median_ms"]:.3f} ms, p90 {p["p90_ms"]:.3f} ms, mean {p["mean_ms"]:.3f} ms'))
                ok = [p for p in pps if 'error' not in p]
                pp = min(ok, key=lambda p: p['mean_ms']) if ok else pps[0]
                sysr = []
                for k in range(0 if a.no_system else a.system_repeats):
                    sysr.append(system(n, layout, d, f'transport_n{n}_{layout}_{k}'))
                    log(f'[transport] N={n} {layout}: lockstep RTF {f(sysr[-1]["rtf"])} ({sysr[-1]["rtf_source"]}), '
                        f'step {f(sysr[-1]["step_ms"])} ms, rc {sysr[-1]["rc"]}')
                cmp = None
                if not a.no_system:            # right after the real run, as lockstep.py's baseline
                    cmp = compute(n, bd)
                    log(f'[transport] N={n}: compute {cmp["ms_per_step"]:.2f} ms/step (single process, '
                        f'load {_common.loadavg()})')
                best = max((s for s in sysr if s['rtf']), key=lambda s: s['rtf'], default=None)
                limit = pp.get('mean_ms')
                ratio = (best['step_ms'] / (limit + cmp['ms_per_step'])) if best and limit and cmp else None
                rows.append({'n': n, 'layout': layout, 'graph': graph_of(n), 'ping_pong': pp, 'ping_pong_runs': pps,
                             'compute': cmp, 'system': best, 'system_runs': sysr, 'ratio': ratio,
                             'verdict': _common.verdict(ratio, TARGET, 'max') if ratio else None,
                             'load_average': _common.loadavg()})
    except KeyboardInterrupt:
        log('[transport] interrupted: stopping what it started')
        return 130
    finally:
        stop_children()
    headers = ['N', 'agents', 'graph', 'state B', 'recv/step', 'ping-pong median ms', 'p90 ms', 'mean ms (limit)',
               'ping-pong CPU sim/agents ms', 'compute ms', 'limit + compute ms', 'lockstep RTF', 'lockstep step ms',
               'lockstep CPU sim/agents ms', 'ratio', f'target <= {TARGET:g}']
    table = _common.table(headers, [[
        r['n'], r['layout'], r['graph'], r['ping_pong'].get('state_bytes', '-'), f(r['ping_pong'].get('receptions_per_step'), '{:.1f}'),
        f(r['ping_pong'].get('median_ms'), '{:.3f}'), f(r['ping_pong'].get('p90_ms'), '{:.3f}'),
        f(r['ping_pong'].get('mean_ms'), '{:.3f}'),
        f'{f(r["ping_pong"].get("sim_cpu_ms_per_step"))}/{f(r["ping_pong"].get("agents_cpu_ms_per_step"))}',
        f(r['compute'] and r['compute']['ms_per_step']),
        f(r['compute'] and r['ping_pong'].get('mean_ms') and r['compute']['ms_per_step'] + r['ping_pong']['mean_ms']),
        f(r['system'] and r['system']['rtf']), f(r['system'] and r['system']['step_ms']),
        '/'.join(f((r['system'] or {}).get('cpu_ms_per_step', {}).get(k)) for k in ('sim', 'agents')),
        f(r['ratio'], '{:.3f}'),
        r['verdict']['text'] if r['verdict'] else '-'] for r in rows])
    print(table)
    print(f'\nping-pong: {a.steps} steps after {a.warmup}, best of {a.repeats} by mean; {a.observers} observers; '
          f'lockstep step = {DT_MS:g} ms / RTF (probe); compute = single-process loop ms/step (best of 2); '
          f'load average {_common.loadavg()} (start {info["load_start"]}); ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    path = _common.write_json(a.out, {'benchmark': 'lockstep transport limit (ping-pong) vs lockstep step and compute',
                                      'quick': a.quick, 'target_ratio_max': TARGET, 'rows': rows, 'table': table}, info)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

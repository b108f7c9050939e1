#!/usr/bin/env python3
"""Where the time goes: py-spy profiles of the sim and one agent during a lockstep run.

    python bench/profile.py [--uavs 3] [--duration 30] [--seconds 8] [--rate 250] [--agent 2]

Starts ``launch.sh --uavs N --duration D`` (lockstep), waits until it steps, then samples the sim
and agent ``--agent`` at the same time with ``py-spy record --nonblocking --format raw`` (needs
py-spy in the venv: ``pip install py-spy``) for ``--seconds`` wall seconds. Idle samples are not
recorded, so 'active %' = samples / (rate x seconds) is the share of wall time the process ran
Python or a C call made from Python (it is not CPU time: a runnable process waiting for a core
counts too). Each sample is put in the first category (in the order below) one of whose
patterns appears in its stack; the table gives the share of the active samples and the wall
milliseconds per simulated step that this represents. Also prints the top leaf functions.
Writes bench/results/profile.json (and the raw stacks under $CPF_BENCH_WORKDIR). Asserts nothing.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import _common
from _system import PROBE, WORK, _stop, env, in_env, parse_sim_log
from procstat import descendants, proc_name

SIM_CATS = [
    ('physics (Dynamics.step)', ('Dynamics.',)),
    ('build SystemState msg (state_msg)', ('state_msg',)),
    ('markers', ('marker_msg',)),
    ('publish (serialize + DDS write)', ('Publisher.publish',)),
    ('command gate / _on_cmd', ('CommandGate', '_on_cmd')),
    ('other node Python', ('sim_node.py',)),
    ('executor (Python part)', ('spin_once', 'executors.py')),
]
AGENT_CATS = [
    ('control + coordination math (AgentCore.step)', ('AgentCore.step',)),
    ('publish (serialize + DDS write)', ('Publisher.publish',)),
    ('build/read messages (msg classes)', ('/msg/_',)),
    ('gamma callback', ('_on_gamma',)),
    ('timers (arm/cancel)', ('timer.py',)),
    ('other node Python', ('agent_node.py',)),
    ('executor (Python part)', ('spin_once', 'executors.py')),
]


def load_raw(path):
    stacks = []
    with open(path) as f:
        for line in f:
            line = line.rstrip('\n')
            if not line:
                continue
            stack, _, count = line.rpartition(' ')
            try:
                stacks.append((stack.split(';'), int(count)))
            except ValueError:
                continue
    return stacks


def categorize(stacks, cats):
    out = collections.Counter()
    leaves = collections.Counter()
    for frames, c in stacks:
        joined = ';'.join(frames)
        if frames[-1].startswith('main (') or frames[-1].startswith('spin (') and 'spin.py' in frames[-1]:
            # the leaf is the spin_once line of main() or of cpf_core.ros.spin.spin(): time inside
            # the C++ executor (rmw take, deserialisation, dispatch); idle waiting is not sampled
            out['executor (C++: take, deserialize, dispatch)'] += c
            leaves[frames[-1]] += c
            continue
        for name, pats in cats:
            if any(p in joined for p in pats):
                out[name] += c
                break
        else:
            out['other'] += c
        leaves[frames[-1]] += c
    return out, leaves


def find_pid(root, want, deadline):
    while time.monotonic() < deadline:
        for p in descendants(root):
            if proc_name(p) == want:
                return p
        time.sleep(0.2)
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--uavs', type=int, default=3)
    ap.add_argument('--duration', type=float, default=30.0, help='simulated seconds of the run')
    ap.add_argument('--seconds', type=float, default=8.0, help='wall seconds of sampling')
    ap.add_argument('--rate', type=int, default=250)
    ap.add_argument('--agent', type=int, default=2)
    ap.add_argument('--out', default='profile.json')
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    pyspy = shutil.which('py-spy') or os.path.join(_common.ROOT, '.venv', 'bin', 'py-spy')
    if not os.path.exists(pyspy):
        print('profile.py: py-spy not found; install it into the venv: .venv/bin/pip install py-spy', file=sys.stderr)
        return 2
    base = os.path.join(WORK, f'profile_n{a.uavs}')
    shutil.rmtree(base, ignore_errors=True)
    os.makedirs(base)
    logdir = os.path.join(base, 'logs')
    probe_out = os.path.join(base, 'probe.json')
    plog = os.path.join(base, 'probe.log')
    pr = subprocess.Popen(in_env(['python', PROBE, '--out', probe_out]), stdout=open(plog, 'w'),
                          stderr=subprocess.STDOUT, env=env(), start_new_session=True, cwd=_common.ROOT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and '[probe] ready' not in open(plog).read() and pr.poll() is None:
        time.sleep(0.1)
    lp = subprocess.Popen([_common.LAUNCH, '--uavs', str(a.uavs), '--duration', f'{a.duration:g}', '--quiet',
                           '--log-dir', logdir], stdout=open(os.path.join(base, 'launch.out'), 'w'),
                          stderr=subprocess.STDOUT, env=env(), start_new_session=True, cwd=_common.ROOT)
    result = {'uavs': a.uavs, 'seconds': a.seconds, 'rate': a.rate, 'processes': {}}
    try:
        deadline = time.monotonic() + 180
        sim = find_pid(lp.pid, 'sim', deadline)
        agent = find_pid(lp.pid, f'uav{a.agent}/agent', deadline)
        # wait until it steps
        while time.monotonic() < deadline:
            if parse_sim_log(os.path.join(logdir, 'sim.log'))['t_running']:
                break
            time.sleep(0.2)
        time.sleep(1.0)
        t0 = time.time()
        m0 = time.monotonic_ns()
        procs = []
        for name, pid in (('sim', sim), (f'uav{a.agent}/agent', agent)):
            if pid is None:
                continue
            raw = os.path.join(base, name.replace('/', '_') + '.raw')
            p = subprocess.Popen([pyspy, 'record', '--pid', str(pid), '--duration', f'{a.seconds:g}',
                                  '--rate', str(a.rate), '--nonblocking', '--format', 'raw', '-o', raw],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            procs.append((name, p, raw))
        for name, p, raw in procs:
            try:
                out, _ = p.communicate(timeout=a.seconds + 60)
            except subprocess.TimeoutExpired:
                p.kill()
                out = ''
            result['processes'][name] = {'raw': raw, 'pyspy_output': out.strip().splitlines()[-2:] if out else []}
        t1 = time.time()
        m1 = time.monotonic_ns()
    finally:
        rc = _stop(lp) if lp.poll() is None else lp.returncode   # sampling done: stop the run (SIGINT)
    # RTF over the sampling window, from the probe's receive times of /cpf/state
    _stop(pr, signal.SIGINT, 30.0)
    rtf = None
    try:
        with open(probe_out) as f:
            states = json.load(f)['states']
        win = [s for s in states if m0 <= s[0] <= m1 and s[2] > 0]
        if len(win) >= 2:
            rtf = (win[-1][1] - win[0][1]) / (win[-1][0] - win[0][0])
    except (OSError, ValueError, KeyError):
        pass
    steps_per_s = 100.0 * rtf if rtf else None       # dt = 10 ms
    result['rtf_window'] = rtf
    result['launch_rc'] = rc
    rows = []
    for name, info in result['processes'].items():
        if not os.path.exists(info['raw']):
            continue
        stacks = load_raw(info['raw'])
        cats, leaves = categorize(stacks, SIM_CATS if name == 'sim' else AGENT_CATS)
        total = sum(cats.values())
        possible = a.rate * a.seconds
        info['active_percent'] = round(100.0 * total / possible, 1)
        info['categories'] = {}
        for cname, c in cats.most_common():
            share = c / total if total else 0.0
            ms = (c / a.rate) / (a.seconds * steps_per_s) * 1e3 if steps_per_s else None
            info['categories'][cname] = {'samples': c, 'share': round(share, 4),
                                         'ms_per_step': round(ms, 3) if ms is not None else None}
            rows.append([name, cname, f'{100 * share:.1f}', '-' if ms is None else f'{ms:.3f}'])
        info['top_leaves'] = [(k, v) for k, v in leaves.most_common(12)]
        rows.append([name, f'(active {info["active_percent"]} % of wall time)', '', ''])
    tab = _common.table(['process', 'category', '% of active samples', 'wall ms per step'], rows)
    print(f'py-spy, lockstep N={a.uavs}, {a.seconds:g} s at {a.rate} Hz; RTF while sampling '
          f'{rtf if rtf is None else round(rtf, 2)}')
    print(tab)
    for name, pi in result['processes'].items():
        if 'top_leaves' in pi:
            print(f'\ntop leaf frames, {name}:')
            for k, v in pi['top_leaves'][:8]:
                print(f'  {v:6d}  {k}')
    print(f'\nload average {_common.loadavg()} (at the start {run["load_start"]})')
    result.update({'table': tab, 'window_epoch': [t0, t1]})
    print('wrote', _common.write_json(a.out, result, run))
    return 0


if __name__ == '__main__':
    sys.exit(main())

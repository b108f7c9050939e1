#!/usr/bin/env python3
"""The current commit against a base commit (default 5483629), built side by side (issue 31).

    python3 bench/versus.py [--base REV] [--repeats 5] [--quick] [--out versus.json]

The base is checked out as a git worktree in $CPF_BENCH_WORKDIR/base-<sha>/main (default
/tmp/cpf_bench; reused if it is at that commit), beside a link ``shared`` -> ../shared of this
checkout, with its .venv a link to this checkout's venv, and its ros2_ws built with colcon
--symlink-install as scripts/setup.sh builds it (skipped when its stamp names the commit). Each
measurement runs in a child process in one tree's environment (its scripts/env.sh; the files the
child imports are checked to lie in that tree); the repeats alternate the order of the trees, so
that both see the same load, and the best of the repeats counts for each tree:

* physics step: cpf_sim.dynamics.Dynamics.step as bench_physics.py times it (hover formation,
  seeded perturbations), best block mean [ms], N = 3 and 12;
* agent step: N = 3, the paper's mission; the time ClosedLoop.answer_all takes (every agent
  decodes the state, runs its protocol and law, its command and gamma are handed on), without
  ClosedLoop.state_bytes (the sim's serialisation), after a warm-up, per agent and step [ms];
* single-process loop: cpf_tools.single_process.ClosedLoop(n=N) stepped for a fixed simulated
  time after its construction [ms per 10 ms step, and RTF]; N = 12 on the ring graph (a copy of
  the paper's scenario with graph: ring, as lockstep.py's baseline_scenario makes it);
* lockstep with recording, N = 3: each tree's own ``scripts/launch.sh --uavs 3 --duration D
  --record BAG`` (its sim, mission, agents and recorder, in its environment), with this
  checkout's bench/probe.py on /cpf/state (lockstep.py's RTF: the states' stamps over their receive
  times); ``--lockstep-repeats`` runs per tree, alternating, after the child runs; the best RTF.

Speed-up = base time / current time (for the lockstep RTF: current RTF / base RTF). Prints a table
and writes bench/results/versus.json. A benchmark, not a test: it asserts nothing. Targets (issue
31): physics and agent step >= 4x, loop >= 3x, lockstep RTF >= 2x.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.realpath(os.path.dirname(HERE))
MARK = 'VERSUS-JSON '
LOCKSTEP_TARGET = 2.0       # issue 31: lockstep RTF, N = 3 with recording, >= 2x the base's
# (key, what, issue-31 target speed-up)
ROWS = (('physics_n3', 'physics step, N = 3 [ms]', 4.0), ('physics_n12', 'physics step, N = 12 [ms]', 4.0),
        ('agent_n3', 'one agent step (protocol + law), N = 3 [ms]', 4.0),
        ('loop_n3', 'single-process loop, N = 3 [ms/step]', 3.0),
        ('loop_n12', 'single-process loop, N = 12 ring [ms/step]', 3.0))


# ---------------------------------------------------------------- the child: runs in one tree's environment
def physics(n, steps, blocks):
    """Best block mean [ms] of Dynamics.step (bench_physics.py's setup, identical in both trees)."""
    import numpy as np
    from cpf_core.geometry import formation_offsets
    from cpf_core.scenario import load_scenario
    from cpf_sim.dynamics import Dynamics
    from cpf_sim.initial import hover_state
    from cpf_sim.params import SimParams
    P = SimParams.from_scenario(load_scenario(uav_count=n))
    rho = formation_offsets(np.full(n, math.radians(60.0)), 2 * np.pi * np.arange(n) / n, P.wire_length)
    load = np.array([0.0, 0.0, -10.0])
    state, f = hover_state(P, load + rho, load)
    dyn, rng = Dynamics(P), np.random.default_rng(n)
    pert, yaw = rng.normal(0.0, 0.05, (steps, n, 3)), rng.normal(0.0, 0.2, (steps, n))   # [N], [rad/s]
    cmds = [(f + pert[k], yaw[k]) for k in range(steps)]
    s = state
    for c in cmds[:50]:                                  # warm-up
        s, _ = dyn.step(s, c)
    best = math.inf
    for _ in range(blocks):
        s, t0 = state, time.perf_counter()
        for c in cmds:
            s, _ = dyn.step(s, c)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e3


def ring_scenario(tmpdir):
    import yaml
    from cpf_core.scenario import builtin_scenario_path
    with open(builtin_scenario_path('paper')) as f:
        doc = yaml.safe_load(f)
    doc['graph'] = 'ring'
    path = os.path.join(tmpdir, 'paper_ring.yaml')
    with open(path, 'w') as f:
        yaml.safe_dump(doc, f)
    return path


def loop(n, duration, warmup, scenario=None):
    """ClosedLoop(n) for ``duration`` s sim: ms per step over the run; agents' ms per agent-step after ``warmup`` s."""
    from cpf_tools.single_process import ClosedLoop
    acc = {'answer': 0.0, 'bytes': 0.0, 'on': False}

    def timed(fn, key):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                if acc['on']:
                    acc[key] += time.perf_counter() - t0
        return wrapper
    cl = ClosedLoop(n=n, scenario=scenario, duration=duration)
    cl.answer_all, cl.state_bytes = timed(cl.answer_all, 'answer'), timed(cl.state_bytes, 'bytes')
    steps, warm = int(round(duration / cl.dt)), int(round(warmup / cl.dt))
    t0 = time.perf_counter()
    for k in range(steps):
        acc['on'] = k >= warm
        cl.step()
    wall = time.perf_counter() - t0
    agent = (acc['answer'] - acc['bytes']) / ((steps - warm) * cl.n)
    return {'ms_per_step': 1e3 * wall / steps, 'agent_ms': 1e3 * agent, 'steps': steps, 'dt': cl.dt,
            'state_bytes_ms': 1e3 * acc['bytes'] / (steps - warm)}


def child(cfg):
    import tempfile
    import cpf_agent
    import cpf_core
    import cpf_sim.dynamics
    import cpf_tools.single_process
    out = {'files': [m.__file__ for m in (cpf_core, cpf_agent, cpf_sim.dynamics, cpf_tools.single_process)]}
    out['physics_n3'] = physics(3, cfg['steps'], cfg['blocks'])
    out['physics_n12'] = physics(12, cfg['steps'], cfg['blocks'])
    r3 = loop(3, cfg['dur3'], cfg['warmup'])
    out.update(agent_n3=r3['agent_ms'], loop_n3=r3['ms_per_step'], state_bytes_n3=r3['state_bytes_ms'])
    with tempfile.TemporaryDirectory(prefix='cpf-versus-') as d:
        out['loop_n12'] = loop(12, cfg['dur12'], cfg['warmup'], ring_scenario(d))['ms_per_step']
    print(MARK + json.dumps(out), flush=True)


# ---------------------------------------------------------------- the parent: worktree, build, runs, table
def sh(*cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, check=True, **kw).stdout.strip()


def ensure_base(rev, log):
    """The base worktree at ``rev``, built (reused when its stamp names the commit); returns (sha, tree)."""
    sha = sh('git', '-C', ROOT, 'rev-parse', '--verify', f'{rev}^{{commit}}')
    work = os.environ.get('CPF_BENCH_WORKDIR') or '/tmp/cpf_bench'
    top = os.path.join(work, f'base-{sha[:7]}')
    tree = os.path.join(top, 'main')
    os.makedirs(top, exist_ok=True)
    if os.path.isdir(tree):
        at = sh('git', '-C', tree, 'rev-parse', 'HEAD')
        if at != sha:
            raise SystemExit(f'versus.py: {tree} is at {at[:10]}, not {sha[:10]}; '
                             'move it away or set another CPF_BENCH_WORKDIR')
    else:
        log(f'[versus] git worktree add {tree} {sha[:10]}')
        sh('git', '-C', ROOT, 'worktree', 'add', '--detach', tree, sha)
    shared = os.path.realpath(os.path.join(ROOT, '..', 'shared'))
    if os.path.isdir(shared) and not os.path.lexists(os.path.join(top, 'shared')):
        os.symlink(shared, os.path.join(top, 'shared'))
    venv = os.path.join(ROOT, '.venv')
    if not os.path.lexists(os.path.join(tree, '.venv')):
        os.symlink(venv, os.path.join(tree, '.venv'))
    ws, stamp = os.path.join(tree, 'ros2_ws'), os.path.join(tree, 'ros2_ws', 'install', '.cpf-versus-stamp')
    if os.path.isfile(os.path.join(ws, 'install', 'setup.bash')) and os.path.isfile(stamp):
        with open(stamp) as f:
            if f.read().strip() == sha:
                return sha, tree
    log(f'[versus] building {ws} with colcon (log: {top}/colcon.log)')
    from _system import clean_env
    env = clean_env()
    env.update(VIRTUAL_ENV=venv, PATH=f'{venv}/bin:{env["PATH"]}', CMAKE_PREFIX_PATH=venv, AMENT_PREFIX_PATH=venv)
    t0 = time.monotonic()
    with open(os.path.join(top, 'colcon.log'), 'w') as f:     # as scripts/setup.sh's step 2
        rc = subprocess.run(['colcon', 'build', '--symlink-install', '--event-handlers', 'console_cohesion-',
                             'summary-', '--cmake-args', '-DBUILD_TESTING=OFF',
                             f'-DPython3_EXECUTABLE={venv}/bin/python3'],
                            cwd=ws, env=env, stdout=f, stderr=subprocess.STDOUT).returncode
    if rc:
        raise SystemExit(f'versus.py: colcon build of {ws} failed; see {top}/colcon.log')
    with open(stamp, 'w') as f:
        f.write(sha + '\n')
    log(f'[versus] built in {time.monotonic() - t0:.0f} s')
    return sha, tree


def measure(tree, cfg):
    """One child run in ``tree``'s environment; checks that it imported that tree's packages."""
    from _system import clean_env
    code = 'source "$1/scripts/env.sh" >/dev/null 2>&1; shift; exec python3 "$@"'
    r = subprocess.run(['bash', '-c', code, 'versus', tree, os.path.abspath(__file__), '--child', json.dumps(cfg)],
                       env=clean_env(), capture_output=True, text=True)
    line = next((x for x in r.stdout.splitlines() if x.startswith(MARK)), None)
    if r.returncode or line is None:
        raise SystemExit(f'versus.py: the run in {tree} failed:\n{r.stderr[-3000:]}')
    out = json.loads(line[len(MARK):])
    wrong = [p for p in out['files'] if not os.path.realpath(p).startswith(os.path.realpath(tree) + os.sep)]
    if wrong:
        raise SystemExit(f'versus.py: the run in {tree} imported other files: {wrong}')
    return out


def bag_states(bag):
    """The /cpf/state messages in a rosbag2 directory (None if it cannot be read)."""
    from pathlib import Path
    try:
        from rosbags.highlevel import AnyReader
        with AnyReader([Path(bag)]) as r:
            return sum(c.msgcount for c in r.connections if c.topic == '/cpf/state')
    except Exception:                    # noqa: BLE001 (a bag that cannot be read counts as none)
        return None


def lockstep(who, tree, r, duration, log):
    """One recording run of ``tree``'s launch.sh (None: this checkout), N = 3: its probe RTF, rc,
    and how many of the run's states its bag holds (a recorder that falls behind loses some)."""
    from _system import WORK, probe_rtf, run_system
    t0 = time.monotonic()
    tag = f'versus_record_{who}_{r}'
    run = run_system(3, duration, tag, record=True, tree=tree)
    rtf = probe_rtf(run['probe']['states'])['rtf'] if run.get('probe') else None
    states, steps = bag_states(os.path.join(WORK, tag, 'bag')), run['sim_log'].get('steps_end')
    log(f'[versus] lockstep N=3 --record {who} run {r + 1}: RTF {rtf if rtf is None else round(rtf, 3)}, '
        f'rc {run["rc"]}, bag {run.get("bag_mb")} MB with {states} states of {steps} steps '
        f'({time.monotonic() - t0:.0f} s)')
    return {'rtf': rtf, 'rc': run['rc'], 'bag_mb': run.get('bag_mb'), 'wall_total_s': run['wall_total_s'],
            'bag_states': states, 'steps': steps}


def lockstep_best(runs):
    """The run with the best RTF of those that ended normally (rc 0 and an RTF), else None."""
    ok = [x for x in runs if x['rc'] == 0 and x['rtf']]
    return max(ok, key=lambda x: x['rtf']) if ok else None


def rows_from(best, base_label, rtf=None):
    """Table rows and JSON rows from the best times [ms] of each tree ({'base': {...}, 'current': {...}})
    and the best lockstep RTFs (``rtf``: {'base': x, 'current': y}; None: not measured)."""
    table, data = [], []
    for key, what, target in ROWS:
        b, c = best['base'][key], best['current'][key]
        up = b / c
        met = up >= target
        data.append({'key': key, 'what': what, 'base_ms': round(b, 4), 'current_ms': round(c, 4),
                     'speedup': round(up, 2), 'target_speedup': target, 'met': met})
        table.append([what, f'{b:.4g}', f'{c:.4g}', f'{up:.2f}x', f'>= {target:g}x', 'yes' if met else 'NO'])
    if rtf is not None:
        what = 'lockstep RTF, N = 3 with recording'
        b, c = rtf['base'], rtf['current']
        up = c / b if b and c else None
        met = up is not None and up >= LOCKSTEP_TARGET
        data.append({'key': 'lockstep_record_n3', 'what': what, 'base_rtf': b and round(b, 3),
                     'current_rtf': c and round(c, 3), 'speedup': up and round(up, 2),
                     'target_speedup': LOCKSTEP_TARGET, 'met': met})
        table.append([what, f'{b:.3g}' if b else 'failed', f'{c:.3g}' if c else 'failed',
                      f'{up:.2f}x' if up else '', f'>= {LOCKSTEP_TARGET:g}x', 'yes' if met else 'NO'])
    for key, n in (('loop_n3', 3), ('loop_n12', 12)):
        table.append([f'single-process loop, N = {n}: RTF', f'{10.0 / best["base"][key]:.3g}',
                      f'{10.0 / best["current"][key]:.3g}', '', '', ''])
    return ['what', base_label, 'current', 'speed-up (base / current)', 'issue-31 target', 'met?'], table, data


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['--child']:
        return child(json.loads(argv[1]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--base', default='5483629', help='the commit to compare with (default 5483629)')
    ap.add_argument('--repeats', type=int, default=None,
                    help='child runs per tree, alternating (default 5; 2 with --quick)')
    ap.add_argument('--lockstep-repeats', type=int, default=None,
                    help='lockstep recording runs per tree, alternating (default 3; 1 with --quick; 0: none)')
    ap.add_argument('--quick', action='store_true', help='a rehearsal: 2 repeats, short runs')
    ap.add_argument('--out', default='versus.json', help='file name in bench/results (or a path)')
    a = ap.parse_args(argv)
    import _common
    info = _common.run_info(vars(a))
    log = lambda s: print(s, file=sys.stderr, flush=True)   # noqa: E731
    repeats = a.repeats or (2 if a.quick else 5)
    cfg = ({'steps': 100, 'blocks': 3, 'dur3': 2.0, 'dur12': 1.0, 'warmup': 0.5} if a.quick else
           {'steps': 100, 'blocks': 10, 'dur3': 10.0, 'dur12': 3.0, 'warmup': 1.0})   # durations [s sim]
    lrep = a.lockstep_repeats if a.lockstep_repeats is not None else (1 if a.quick else 3)
    ldur = 10.0 if a.quick else 30.0                    # [s sim] of a lockstep recording run
    sha, tree = ensure_base(a.base, log)
    trees = {'base': tree, 'current': ROOT}
    runs = {'base': [], 'current': []}
    for r in range(repeats):
        for who in (('base', 'current') if r % 2 == 0 else ('current', 'base')):
            t0 = time.monotonic()
            runs[who].append(measure(trees[who], cfg))
            log(f'[versus] repeat {r + 1}/{repeats} {who}: loop N=3 {runs[who][-1]["loop_n3"]:.3f} ms/step '
                f'({time.monotonic() - t0:.0f} s)')
    best = {w: {k: min(x[k] for x in v) for k, *_ in ROWS} for w, v in runs.items()}
    record = {'base': [], 'current': []}
    for r in range(lrep):
        for who in (('base', 'current') if r % 2 == 0 else ('current', 'base')):
            record[who].append(lockstep(who, tree if who == 'base' else None, r, ldur, log))
    chosen = {w: lockstep_best(v) for w, v in record.items()}
    rtf = {w: x and x['rtf'] for w, x in chosen.items()} if lrep else None
    headers, table, data = rows_from(best, sha[:7], rtf)
    for row in data:
        if row['key'] == 'lockstep_record_n3':
            row['bag_states'] = {w: x and [x['bag_states'], x['steps']] for w, x in chosen.items()}
    print(_common.table(headers, table))
    print(f'best of {repeats} child runs per tree; times in ms (a step = 10 ms simulated); RTF = 10 ms / ms per step; '
          f'lockstep: best of {lrep} recording runs per tree, {ldur:g} s simulated each')
    result = {'benchmark': f'the current commit against {sha[:10]}, built side by side (issue 31)',
              'base': {'commit': sha, 'tree': tree}, 'current': {'commit': info['commit'], 'tree': ROOT},
              'settings': dict(cfg, repeats=repeats, lockstep_repeats=lrep, lockstep_duration=ldur), 'rows': data,
              'lockstep_record_n3': record,
              'rtf': {w: {k: round(10.0 / best[w][k], 3) for k in ('loop_n3', 'loop_n12')} for w in best},
              'runs': runs, 'table': _common.table(headers, table)}
    print('wrote', _common.write_json(a.out, result, info))
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Run the whole multi-process system once (scripts/launch.sh) with the timing probe and the
/proc sampler, and collect what the benchmarks need (no rclpy in this process).

``run_system(n, duration, ...)`` returns a dict:
  rc, wall_total_s (launch.sh start to exit), sim-log times (the sim's own wall-clock log stamps
  of 'every UAV has answered: running' and 'end of the run'), the launch summary (text and the
  RTF it prints), the probe's data (receive times of /cpf/state and optionally /uav<i>/cmd), the
  per-process CPU/RSS, and the log directory.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time

from _common import HERE, LAUNCH, ROOT
from procstat import TreeSampler

ENV_SH = os.path.join(ROOT, 'scripts', 'env.sh')
PROBE = os.path.join(HERE, 'probe.py')
WORK = os.environ.get('CPF_BENCH_WORKDIR', '/tmp/cpf_bench')

_LOG_RE = re.compile(r'^\[(\w+)\] \[(\d+\.\d+)\] \[([^\]]+)\]: (.*)$')


def in_env(cmd):
    """argv that runs ``cmd`` (a list) inside the project's environment (scripts/env.sh)."""
    return ['bash', '-c', f'set +u; source "{ENV_SH}" >/dev/null 2>&1; exec "$@"', 'bash'] + list(cmd)


def env(domain=None):
    e = dict(os.environ)
    e.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain is not None:
        e['ROS_DOMAIN_ID'] = str(domain)
    e['PYTHONUNBUFFERED'] = '1'
    return e


def clean_env(base=None):
    """``base`` (default: this process's environment) without this checkout's overlay: its ros2_ws
    off PYTHONPATH, AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH, COLCON_PREFIX_PATH, LD_LIBRARY_PATH and
    PATH, and no CPF_ROOT or FASTRTPS_DEFAULT_PROFILES_FILE. The venv stays: another checkout built
    beside this one (bench/versus.py) shares it."""
    e = dict(os.environ if base is None else base)
    ws = os.path.realpath(os.path.join(ROOT, 'ros2_ws'))

    def ours(p):
        p = os.path.realpath(p)
        return p == ws or p.startswith(ws + os.sep)
    for k in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'LD_LIBRARY_PATH', 'PATH'):
        e[k] = ':'.join(p for p in e.get(k, '').split(':') if p and not ours(p))
    for k in ('CPF_ROOT', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        e.pop(k, None)
    return e


def _stop(proc, sig=signal.SIGINT, grace=15.0):
    """Signal a process started with start_new_session=True (its group), wait, escalate."""
    if proc.poll() is not None:
        return proc.returncode
    for s, g in ((sig, grace), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, s)
        except ProcessLookupError:
            break
        try:
            return proc.wait(timeout=g)
        except subprocess.TimeoutExpired:
            continue
    return proc.poll()


_END_COUNTS = {'paced_steps': r'paced steps (\d+)', 'slack_transitions': r'slack transitions (\d+)',
               'late': r'late (\d+)', 'stale': r'stale (\d+)', 'saturated': r'saturated (\d+)'}


def parse_sim_log(path):
    """Wall-clock stamps [s, epoch] of the sim's 'running' and 'end of the run' lines, the sim
    time at the end, the warnings (stale etc.), and the counts of the end line (paced_steps,
    slack_transitions, late, stale, saturated; None where the line does not give them)."""
    out = {'t_running': None, 't_end': None, 'sim_end': None, 'steps_end': None, 'warnings': 0}
    out.update({k: None for k in _END_COUNTS})
    try:
        with open(path, errors='replace') as f:
            lines = f.readlines()
    except OSError:
        return out
    for line in lines:
        m = _LOG_RE.match(line.strip())
        if not m:
            continue
        level, stamp, _, text = m.groups()
        t = float(stamp)
        if level in ('WARN', 'WARNING'):
            out['warnings'] += 1
        if 'every UAV has answered' in text or text.startswith('start-up: no command'):
            out['t_running'] = out['t_running'] or t
        m2 = re.search(r'end of the run at t = ([\d.]+) s \(step (\d+)\)', text)
        if m2:
            out['t_end'] = t
            out['sim_end'] = float(m2.group(1))
            out['steps_end'] = int(m2.group(2))
            tail = text[m2.end():]
            for key, rx in _END_COUNTS.items():
                m3 = re.search(rx, tail)
                if m3:
                    out[key] = int(m3.group(1))
    if out['t_running'] and out['t_end'] and out['t_end'] > out['t_running']:
        out['rtf'] = out['sim_end'] / (out['t_end'] - out['t_running'])
    else:
        out['rtf'] = None
    return out


def parse_summary(path):
    try:
        with open(path) as f:
            text = f.read()
    except OSError:
        return {'text': '', 'rtf': None}
    m = re.search(r'real-time factor\s+([\d.]+|nan)x', text)
    rtf = float(m.group(1)) if m and m.group(1) != 'nan' else None
    return {'text': text, 'rtf': rtf}


def probe_rtf(states):
    """RTF from the probe: sim-time (stamp) span over receive-time span of the states with step > 0.
    Also the inter-arrival wall time per step (median, p90) [ms] and the number of states."""
    run = [s for s in states if s[2] > 0]
    out = {'states_received': len(states), 'first_step': run[0][2] if run else None,
           'last_step': run[-1][2] if run else None, 'rtf': None}
    if len(run) >= 2 and run[-1][0] > run[0][0]:
        out['rtf'] = (run[-1][1] - run[0][1]) / (run[-1][0] - run[0][0])
        d = sorted((b[0] - a[0]) / 1e6 / max(1, b[2] - a[2]) for a, b in zip(run, run[1:]) if b[2] > a[2])
        if d:
            out['ms_per_step_median'] = d[len(d) // 2]
            out['ms_per_step_p90'] = d[int(0.9 * (len(d) - 1))]
    return out


def run_system(n, duration, tag, realtime=False, record=False, cmds=False, keep_states=False,
               domain=None, timeout=600.0, sample_period=0.25, extra_args=(), probe=True, latency=None,
               tree=None):
    """One launch.sh run. ``tag`` names the work directory (under $CPF_BENCH_WORKDIR);
    ``latency``: launch.sh --latency (steps, or 'D1,...,DN'; None: the scenario's); ``extra_args``:
    more launch.sh options; ``probe=False``: no probe process (the stepping window and the RTF
    then come from the sim's log stamps); ``tree``: another checkout whose scripts/launch.sh runs,
    in an environment without this checkout's overlay (``clean_env``); the probe stays this
    checkout's."""
    base = os.path.join(WORK, tag)
    shutil.rmtree(base, ignore_errors=True)
    os.makedirs(base)
    logdir = os.path.join(base, 'logs')
    e = env(domain)
    pr = None
    probe_out = os.path.join(base, 'probe.json')
    if probe:
        pcmd = ['python', PROBE, '--out', probe_out, '--uavs', str(n)]
        if cmds:
            pcmd.append('--cmds')
        if keep_states:
            pcmd.append('--keep-states')
        plog = open(os.path.join(base, 'probe.log'), 'w')
        pr = subprocess.Popen(in_env(pcmd), stdout=plog, stderr=subprocess.STDOUT, env=e,
                              start_new_session=True, cwd=ROOT)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                with open(os.path.join(base, 'probe.log')) as f:
                    if '[probe] ready' in f.read():
                        break
            except OSError:
                pass
            if pr.poll() is not None:
                break
            time.sleep(0.1)
    launch, cwd, le = LAUNCH, ROOT, e
    if tree is not None:
        launch, cwd, le = os.path.join(tree, 'scripts', 'launch.sh'), tree, clean_env(e)
    args = [launch, '--uavs', str(n), '--duration', f'{duration:g}', '--quiet', '--log-dir', logdir]
    if realtime:
        args.append('--realtime')
    bag = None
    if record:
        bag = os.path.join(base, 'bag')
        args += ['--record', bag]
    if latency is not None:
        args += ['--latency', str(latency)]
    args += list(extra_args)
    t0 = time.monotonic()
    with open(os.path.join(base, 'launch.out'), 'w') as lo:
        lp = subprocess.Popen(args, stdout=lo, stderr=subprocess.STDOUT, env=le, start_new_session=True, cwd=cwd)
        sampler = TreeSampler(lp.pid, period=sample_period).start()
        try:
            rc = lp.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            rc = _stop(lp)
            rc = 'timeout' if rc is None else rc
        sampler.stop()
    wall = time.monotonic() - t0
    probe_data = None
    if pr is not None:
        _stop(pr, signal.SIGINT, 30.0)
        try:
            with open(probe_out) as f:
                probe_data = json.load(f)
        except (OSError, ValueError):
            probe_data = None
    sim_log = parse_sim_log(os.path.join(logdir, 'sim.log'))
    # the stepping phase in time.monotonic(): from the probe, else from the sim's log stamps
    window = None
    run = [s for s in (probe_data or {}).get('states', []) if s[2] > 0]
    if len(run) >= 2:
        window = (run[0][0] / 1e9, run[-1][0] / 1e9)
    elif sim_log['t_running'] and sim_log['t_end']:
        off = time.time() - time.monotonic()
        window = (sim_log['t_running'] - off, sim_log['t_end'] - off)
    startup = None
    if sim_log['t_running']:
        startup = round(sim_log['t_running'] - (t0 + time.time() - time.monotonic()), 2)
    res = {'n': n, 'duration': duration, 'realtime': realtime, 'record': record, 'rc': rc,
           'latency': latency, 'extra_args': list(extra_args),
           'wall_total_s': round(wall, 2), 'startup_s': startup, 'log_dir': logdir,
           'procs': sampler.result(window), 'procs_whole_run': sampler.result(),
           'machine_cpu': sampler.system(window), 'window': window,
           'sim_log': sim_log,
           'summary': parse_summary(os.path.join(logdir, 'summary.txt')), 'probe': probe_data}
    if bag and os.path.isdir(bag):
        size = sum(os.path.getsize(os.path.join(dp, f)) for dp, _, fs in os.walk(bag) for f in fs)
        res['bag_mb'] = round(size / 1e6, 2)
    return res

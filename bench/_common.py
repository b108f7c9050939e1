"""Helpers shared by the benchmarks (no rclpy here): paths, tables, JSON, verdicts, and the
provenance every results file carries (``run_info``: commit, dirty tree, date, machine, load at
the start, settings). Machine info and tables come from cpf_tools.report (also used by
cpf_tools.single_process).

    python bench/_common.py --check-clean   # exit 1 (and name the files) if the tree is dirty
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

from cpf_tools.report import cpu_model, loadavg, machine_info, table  # noqa: F401 (used as _common.table etc.)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
# CPF_BENCH_RESULTS: where results are written and read (run_all.sh --quick points it to a
# scratch directory, so that a rehearsal never overwrites the committed results)
RESULTS = os.environ.get('CPF_BENCH_RESULTS') or os.path.join(HERE, 'results')
# what a measurement does not depend on: the results and the report generated from them
NOT_MEASURED = ('bench/results', 'bench/README.md')
PATHSPEC = ['--', '.'] + [f':!{p}' for p in NOT_MEASURED]


def git(*args, check=False) -> subprocess.CompletedProcess:
    return subprocess.run(['git', '-C', ROOT, *args], capture_output=True, text=True, check=check)


def head_commit() -> str | None:
    r = git('rev-parse', 'HEAD')
    return r.stdout.strip() if r.returncode == 0 else None


def dirty_files() -> list[str]:
    """Changed, staged or untracked (not ignored) files outside bench/results and bench/README.md."""
    r = git('status', '--porcelain', '--untracked-files=normal', *PATHSPEC)
    return [line[3:] for line in r.stdout.splitlines() if line.strip()]


def memory_gb() -> float | None:
    try:
        with open('/proc/meminfo') as f:
            for line in f:
                if line.startswith('MemTotal:'):
                    return round(int(line.split()[1]) / 1024 ** 2, 1)
    except OSError:
        pass
    return None


def run_info(settings=None) -> dict:
    """Provenance of a benchmark run, taken at its START (call it first in main()): the commit and
    whether the tree was dirty (outside bench/results and bench/README.md), the date (UTC), the
    machine (CPU model, cores, memory), the load average, and the settings (the parsed arguments
    as a dict, and argv). write_json() stores it as the results file's "run" and adds the load
    at the end; make_readme.py refuses results whose "run" is not from the current commit."""
    if settings is not None and not isinstance(settings, dict):
        settings = dict(vars(settings))
    dirty = dirty_files()
    return {'script': os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else None,
            'argv': list(sys.argv[1:]), 'settings': settings or {},
            'commit': head_commit(), 'dirty': bool(dirty), 'dirty_files': dirty[:20],
            'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
            'machine': {'cpu_model': cpu_model(), 'cores': os.cpu_count(), 'memory_gb': memory_gb(),
                        'python': sys.version.split()[0]},
            'load_start': loadavg(), 'ros_domain_id': os.environ.get('ROS_DOMAIN_ID')}
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.sh')
PAPER = os.path.join(ROOT, 'config', 'paper.yaml')


def best_median(values, higher_is_better=True):
    """(best, median) of a list of numbers (None if empty)."""
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return (max(v) if higher_is_better else min(v)), statistics.median(v)


def verdict(value, target, kind) -> dict:
    """kind 'min': value must be >= target; 'max': value must be < (or <=) target.
    Returns pass flag and the margin as a factor (value/target or target/value, > 1 is good)."""
    if value is None:
        return {'value': None, 'target': target, 'kind': kind, 'pass': False, 'factor': None,
                'text': 'not measured'}
    if kind == 'min':
        ok = value >= target
        factor = value / target if target else None
    else:
        ok = value <= target
        factor = target / value if value else float('inf')
    if ok:
        text = f'pass (x{factor:.2f} margin)' if factor is not None else 'pass'
    else:
        short = (1.0 / factor) if factor else float('inf')
        text = f'MISS by x{short:.2f}' if kind == 'min' else f'MISS: x{short:.2f} over'
    return {'value': value, 'target': target, 'kind': kind, 'pass': bool(ok),
            'factor': None if factor is None else round(factor, 3), 'text': text}


def write_json(name: str, data: dict, run: dict) -> str:
    """Write results/<name> (or $CPF_BENCH_RESULTS/<name>) with ``run`` (from run_info() at the
    start of the run, plus the load at the end) as its first key."""
    os.makedirs(RESULTS, exist_ok=True)
    path = name if os.path.isabs(name) else os.path.join(RESULTS, name)
    out = {'run': dict(run, load_end=loadavg(), finished=time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()))}
    out.update(data)
    with open(path, 'w') as f:
        json.dump(out, f, indent=2, default=float)
        f.write('\n')
    return path


def read_json(name: str):
    try:
        with open(os.path.join(RESULTS, name)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def cpu_ms_per_step(procs, rtf, dt_ms=10.0):
    """CPU milliseconds per simulated step over the stepping window, total and by role
    (sim, agents, monitor, mission, recorder): CPU share over the window x wall time per step
    (dt / RTF). From procstat results; the probe is excluded."""
    if not rtf:
        return {}
    wall_ms = dt_ms / rtf
    roles = {'sim': 0.0, 'agents': 0.0, 'monitor': 0.0, 'mission': 0.0, 'recorder': 0.0}
    for p in procs:
        name = p['name']
        if name == 'probe' or p['cpu_percent'] is None:
            continue
        key = ('agents' if name.endswith('/agent') or name == 'composed_agents' else
               'recorder' if name.startswith('recorder') else name)
        if key in roles:
            roles[key] += p['cpu_percent'] / 100.0 * wall_ms
    out = {k: round(v, 3) for k, v in roles.items()}
    out['total'] = round(sum(out.values()), 3)
    return out


def _main(argv=None) -> int:
    """For run_all.sh: --check-clean; --start-run FILE -- ARGS (the run's provenance, at its start);
    --finish-run FILE --total S --stages FILE --quick BOOL (writes results/run_all.json)."""
    import argparse
    argv = list(sys.argv[1:] if argv is None else argv)
    rest = []
    if '--' in argv:
        rest = argv[argv.index('--') + 1:]
        argv = argv[:argv.index('--')]
    ap = argparse.ArgumentParser(description='benchmark helpers')
    ap.add_argument('--check-clean', action='store_true',
                    help='exit 1 if the tree has changes outside bench/results and bench/README.md')
    ap.add_argument('--start-run', metavar='FILE')
    ap.add_argument('--finish-run', metavar='FILE')
    ap.add_argument('--total', type=float)
    ap.add_argument('--stages', metavar='FILE')
    ap.add_argument('--quick', default='false')
    a = ap.parse_args(argv)
    if a.start_run:
        info = run_info({'run_all_args': rest})
        info.update(script='run_all.sh', argv=rest)
        with open(a.start_run, 'w') as f:
            json.dump(info, f)
        return 0
    if a.finish_run:
        with open(a.finish_run) as f:
            info = json.load(f)
        stages, failed = {}, []
        with open(a.stages) as f:
            for line in f:
                name, secs, status = line.split()
                stages[name] = float(secs)
                if status != 'ok':
                    failed.append(name)
        print('wrote', write_json('run_all.json', {'benchmark': 'bench/run_all.sh', 'quick': a.quick == 'true',
                                                   'total_s': a.total, 'stages': stages, 'failed': failed}, info))
        return 0
    if a.check_clean:
        d = dirty_files()
        if d:
            print('the tree is dirty (results measured on it would not be from a commit):\n  '
                  + '\n  '.join(d), file=sys.stderr)
            return 1
        print(f'clean at {head_commit()}')
    return 0


if __name__ == '__main__':
    sys.exit(_main())

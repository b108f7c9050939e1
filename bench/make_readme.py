#!/usr/bin/env python3
"""Regenerate bench/README.md from bench/results/*.json (the last stage of bench/run_all.sh).

    python bench/make_readme.py [--results DIR] [--out FILE] [--mark-stale] [--no-headline] [--headline-only]

Every results file carries its provenance ("run", written by bench/_common.run_info): the commit,
whether the tree was dirty, the date, the machine, the load at the start and the settings. An
input is CURRENT when it was measured on a clean tree whose commit has the same tree as HEAD
outside bench/results and bench/README.md (committing the results makes a new commit, which
changes nothing that was measured):

    git diff --quiet <commit> HEAD -- . ':!bench/results' ':!bench/README.md'

By default the script REFUSES (exit 2, naming each file and why) to write a report from any
input that is not current: no provenance, a dirty tree, another tree, or an unknown commit.
--mark-stale writes it anyway, with every stale table marked "NOT CURRENT" in red and the
report titled a draft; run_all.sh --quick uses it for rehearsals, whose report goes to a scratch
directory and is never committed. A file without provenance is never rendered, even then.
Missing inputs are listed as not measured.

Unless --no-headline (or --out is not bench/README.md, or an input is stale), the block
``bench_headline`` of the pages (README.md, docs/*.md: docs/benchmarks.md holds it) is replaced by
the headline figures, so that the pages quote the report, not a copy of it (the markers and the
writing: cpf_tools.doc_blocks). --headline-only rewrites only that block, from the results as they
are (it names the commit they were measured on), and writes no report.
"""
from __future__ import annotations

import argparse
import os
import sys

import _common
from _common import HERE, ROOT, table, verdict

from cpf_tools import doc_blocks as _blocks  # the pages' generated blocks

FILES = ('physics.json', 'single_process.json', 'lockstep.json', 'critical_path.json', 'realtime.json',
         'realtime_n12_composed.json', 'sizing.json', 'messages.json', 'profile.json', 'sweep.json', 'versus.json',
         'transport.json', 'run_all.json')
RED = '🔴'
HEADLINE = 'bench_headline'        # the pages' block that quotes the headline

HOW = """\
# Benchmarks

Measured on the machine named below, a 2-core VM shared with other engineers' jobs (with CPU
steal): every table carries the commit, the date, the load at its start and its settings. Speeds
are given beside a baseline measured in the same run (the same closed loop in one process without
ROS) so that a ratio, which moves much less than the load, says how the system is doing. No
benchmark asserts anything, and no timing enters the test suite. Where the time goes, as a dated
log: [profile_notes.md](profile_notes.md).

## How to regenerate

```bash
bash bench/run_all.sh            # every benchmark, then this README; refuses a dirty tree
bash bench/run_all.sh --quick    # rehearsal: short runs into a scratch directory, nothing committed
bash bench/run_all.sh --help
```

`run_all.sh` rewrites `results/*.json` and this file (`make_readme.py`); commit both. The report
refuses any input that is not from the current commit (`make_readme.py --help`). The duration of
the last full run is in "Run" below: the one place that states it.

| script | measures |
|---|---|
| `bench_physics.py` | cost of one 10 ms physics step (pure `cpf_sim`), N = 1..48 |
| `baseline.py` | the closed loop of `launch.sh` (sim + N agents, pure modules) in one process without ROS (`cpf_tools.single_process`): the baseline |
| `lockstep.py` | lockstep RTF of the multi-process system (`scripts/launch.sh`, through `_system.py`) for N = 3, 6, 12, 24, and with recording on, each beside the baseline run right after it |
| `critical_path.py` | the lockstep step's chain sim -> agents -> sim from DDS write times, N = 3 |
| `realtime.py` | `launch.sh --realtime`: state -> command latency p50/p99/max, stale steps, missed ticks, CPU and RSS per process |
| `sizing.py` | `launch.sh --realtime` for N = 3, 6, 12, 24 with each launch option (one process per agent or `--compose-agents`, `--latency 0` or `3`): agent CPU per agent-step beside the single-process loop's, and the largest N that keeps realtime |
| `messages.py` | messages received per lockstep step (from the bag and the live ROS graph) |
| `profile.py` | py-spy profile of the sim and one agent during a lockstep run |
| `sweep.py` | 40 single-process cases as Dask tasks on a 2-worker LocalCluster against the same cases in one process, and whether the results are identical |
| `transport.py` | the lockstep transport limit: a ping-pong of one lockstep step's messages with no compute (`transport_peer.py`), beside the real lockstep step and the compute per step, N = 3 and 12, one process per agent and composed |
| `versus.py` | the physics step, one agent step, the single-process loop and lockstep with recording (N = 3) of this commit against 5483629 (or `--base`), built side by side in a worktree |

They run from the repository root or from `bench/`, in the project's environment (`source
scripts/env.sh`); `ROS_DOMAIN_ID` from the environment, `CPF_BENCH_WORKDIR` (default
`/tmp/cpf_bench`) for logs and probe data, `CPF_BENCH_RESULTS` (default `bench/results`) for the
JSON. Analysis that is not a benchmark (the threshold, delay and loss sweep, the delay margin
from theory) is in [analysis/](../analysis/).

RTF = simulated seconds per wall second. The lockstep RTF is measured by `probe.py` (stamps of
`/cpf/state` over their receive times, start-up and shutdown excluded); the sim's own log stamps
('simlog') and launch.sh's summary are shown beside it. 'CPU ms/step' is the CPU time all the
system's processes spend per simulated step (CPU share x wall time per step).
"""


# ------------------------------------------------------------------ provenance
def currency(data, head=None) -> tuple[bool, str]:
    """(current?, why not) for one results file's data (see the module docstring)."""
    run = (data or {}).get('run') if isinstance(data, dict) else None
    if not run or not run.get('commit'):
        return False, 'no provenance (no "run" with a commit: written before bench/_common.run_info)'
    if run.get('dirty'):
        df = run.get('dirty_files') or []
        files = ', '.join(df[:4]) + (f' and {len(df) - 4} more' if len(df) > 4 else '')
        return False, f'measured on a dirty tree ({files})' if files else 'measured on a dirty tree'
    head = head or _common.head_commit()
    r = _common.git('diff', '--quiet', run['commit'], head, *_common.PATHSPEC)
    if r.returncode == 0:
        return True, ''
    if r.returncode == 1:
        return False, f'measured on {run["commit"][:10]}, whose tree differs from HEAD {head[:10]} outside bench/results'
    return False, f'commit {run["commit"][:10]} is unknown here ({r.stderr.strip().splitlines()[0] if r.stderr.strip() else "git diff failed"})'


def load_inputs(results_dir, head=None):
    """{file: data} of the results present, and {file: why not current} of the stale ones."""
    data, stale = {}, {}
    for name in FILES:
        d = _read(os.path.join(results_dir, name))
        if d is None:
            continue
        ok, why = currency(d, head)
        if not ok:
            stale[name] = why
        if isinstance(d, dict) and (d.get('run') or {}).get('commit'):
            data[name] = d          # without provenance: refused, and never rendered (an older schema)
    return data, stale


def _read(path):
    import json
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def stamp(name, d, stale) -> str:
    """The provenance line under a table: commit, date, load at the start and end, settings."""
    run = d.get('run') or {}
    c = (run.get('commit') or '?')[:10]
    load = ' '.join(f'{x:.1f}' for x in run.get('load_start') or [])
    load_end = ' '.join(f'{x:.1f}' for x in run.get('load_end') or [])
    args = ' '.join(run.get('argv') or []) or '(defaults)'
    text = (f'`{name}`: commit `{c}`{" (dirty)" if run.get("dirty") else ""}, {run.get("date", "?")}, '
            f'load average {load or "?"} at the start, {load_end or "?"} at the end; '
            f'`{run.get("script") or "?"} {args}`')
    if name in stale:
        text = f'{RED} **NOT CURRENT**: {stale[name]}. ' + text
    return '\n' + text + '\n'


def short(d):
    return ((d or {}).get('run') or {}).get('commit', '?')[:7] if d else '-'


# ------------------------------------------------------------------ targets
def fmt(x, f='{:.3g}'):
    return '-' if x is None else f.format(x)


def _target_rows(D):
    """The current targets, each with the distributed value, the baseline of the same run and their
    ratio where a baseline applies (speeds); realtime is paced by the wall clock, which is its
    baseline; counts and memory need none. Rows: (what, distributed, baseline, ratio, target,
    result, source file)."""
    rows, headline = [], []
    ls = D.get('lockstep.json') or {}
    rec = {r['case']: r for r in ls.get('record') or []}
    for case, what, target in (('n3', 'lockstep N = 3, recording on, defaults', 6.0),
                               ('n12', 'lockstep N = 12, recording on, defaults', None),
                               ('n12_composed', 'lockstep N = 12, recording on, `--compose-agents`', 1.5),
                               ('n12_ring_composed', 'lockstep N = 12 ring, recording on, `--compose-agents`', 2.0),
                               ('n6_ring', 'lockstep N = 6 ring, recording on, a point mass (beside the bar)', None),
                               ('n6_bar', 'lockstep N = 6 ring, recording on, the rigid bar (`config/bar.yaml`)', 2.0),
                               ('n6_ring_composed', 'lockstep N = 6 ring, recording on, `--compose-agents`, a point mass '
                                '(beside the bar)', None),
                               ('n6_bar_composed', 'lockstep N = 6 ring, recording on, `--compose-agents`, the rigid bar',
                                2.0)):
        r = rec.get(case)
        if r is None and case.startswith('n6'):
            continue                  # lockstep.json from before issue 32's rows
        v = verdict(r['rtf'] if r else None, target, 'min') if target else None
        head = case in ('n3', 'n12')
        issue = 'issue 32' if case.startswith('n6') else 'issue 13'
        none = '- (beside the bar: the same N and graph)' if case.startswith('n6_ring') else \
            '- (issue 13 grades N = 12 with `--compose-agents`)'
        row = [('**headline**: ' if head else '') + what, fmt(r and r['rtf']), fmt(r and r['baseline_rtf']),
               ('**' + fmt(r and r['ratio']) + '**') if head else fmt(r and r['ratio']),
               f'RTF ≥ {target:g}× ({issue})' if target else none,
               v['text'] if v else '-', 'lockstep.json']
        rows.append(row)
        if head:
            headline.append((what, r))
    by = {r['n']: r for r in ls.get('rows') or []}
    if 3 in by or not ls:
        r = by.get(3)
        ratio = (1.0 / r['overhead_ratio']) if r and r.get('overhead_ratio') else None
        v1, v2 = verdict(r and r['rtf_best'], 10.0, 'min'), verdict(ratio, 0.5, 'min')
        rows.append(['lockstep N = 3, no recording', fmt(r and r['rtf_best']), fmt(r and r['baseline_rtf_best']),
                     fmt(ratio), 'RTF ≥ 10×; ratio ≥ 0.5 (issue 7)', f'{v1["text"]}; ratio {v2["text"]}', 'lockstep.json'])
    if 12 in by or not ls:
        r = by.get(12)
        ratio = (1.0 / r['overhead_ratio']) if r and r.get('overhead_ratio') else None
        rows.append(['lockstep N = 12, no recording', fmt(r and r['rtf_best']), fmt(r and r['baseline_rtf_best']),
                     fmt(ratio), 'RTF ≥ 2× (issue 7)', verdict(r and r['rtf_best'], 2.0, 'min')['text'], 'lockstep.json'])
    msgs = {r['label']: r for r in (D.get('messages.json') or {}).get('rows') or []}
    m = msgs.get('N=3 complete, default (event-triggered)')
    rows.append(['receptions per lockstep step, N = 3, cruise', fmt(m and m['receptions_per_step_cruise']), '-', '-',
                 '≤ 8 (issue 13)', verdict(m and m['receptions_per_step_cruise'], 8.0, 'max')['text'], 'messages.json'])
    rt = {r['n']: r for r in (D.get('realtime.json') or {}).get('rows') or []}
    r = rt.get(3)
    p99 = ((r or {}).get('latency_ms') or {}).get('p99')
    v = verdict(p99, 5.0, 'max')
    stale = (r or {}).get('sim_stale_commands')
    if r is not None:
        ok = stale == 0 and not (r.get('stale_fraction') or 0)
        v['text'] += '; ' + ('no stale step' if ok else f'MISS: {stale} stale (uav, step) pairs')
    rows.append(['realtime N = 3: p99 state -> command; stale steps', fmt(p99), 'wall clock', '-',
                 'p99 < 5 ms, no stale step (issue 7)', v['text'], 'realtime.json'])
    r12 = ((D.get('realtime_n12_composed.json') or {}).get('rows') or [None])[0]
    p99 = ((r12 or {}).get('latency_ms') or {}).get('p99')
    v1, v2 = verdict((r12 or {}).get('rtf'), 0.95, 'min'), verdict(p99, 10.0, 'max')
    rows.append(['realtime N = 12, `--compose-agents`: sim RTF; p99 state -> command',
                 f'{fmt((r12 or {}).get("rtf"))}; {fmt(p99)} ms', 'wall clock', '-', 'RTF ≥ 0.95, p99 < 10 ms (issue 13)',
                 f'{v1["text"]}; {v2["text"]}', 'realtime_n12_composed.json'])
    sz = D.get('sizing.json') or {}
    r = next((x for x in sz.get('rows') or [] if x['n'] == 12 and x['composed'] and x['latency'] == 3), None)
    lg = sz.get('largest_realtime_n') or {}
    largest = ', '.join(f'{kind} ' + ' / '.join(_largest_text(lg[f'{kind}, latency {d}']) if f'{kind}, latency {d}' in lg
                                                  else '-' for d in (0, 3)) for kind in ('separate', 'composed'))
    largest = (largest + ' (latency 0 / 3)') if lg else ''
    rows.append(['realtime sizing, N = 12 ring, `--compose-agents --latency 3`: agent CPU per agent-step [ms]',
                 fmt(r and r.get('agent_cpu_ms_per_agent_step')), fmt(r and r.get('baseline_ms')),
                 fmt(r and r.get('ratio')), '- (issue 20: measured for sizing, no bound)',
                 f'largest realtime N: {largest}' if largest else 'not measured', 'sizing.json'])
    ph = D.get('physics.json') or {}
    sp = {r['n']: r for r in (D.get('single_process.json') or {}).get('results') or []}
    v = (ph.get('target') or {}).get('n3_ms_per_step')
    rows.append(['physics step, N = 3 [ms]', fmt(v), fmt((sp.get(3) or {}).get('ms_per_step_physics')) +
                 ' (inside the baseline)', '-', '≤ 0.3 ms (issue 7)', verdict(v, 0.3, 'max')['text'], 'physics.json'])
    rss = [p['peak_rss_mb'] for f in ('lockstep.json', 'realtime.json')
           for p in _procs(D.get(f)) if p['name'].endswith('/agent')]
    v = max(rss) if rss else None
    rows.append(['RSS per agent process [MB], lockstep and realtime', fmt(v), '-', '-', '< 120 MB (issue 7)',
                 verdict(v, 120.0, 'max')['text'], 'lockstep.json, realtime.json'])
    return rows, headline


def _largest_text(v):
    """'6' / '< 3' (not even the smallest N measured kept realtime) from largest_realtime_n's entry."""
    if v.get('n') is None:
        return f'< {v["tested"][0]}' if v.get('tested') else '-'
    return str(v['n'])


def _bag_states_text(vs, base) -> str:
    """' States in the best run's bag: ...' from versus.json's lockstep row ('' if not recorded)."""
    row = next((r for r in vs['rows'] if r.get('key') == 'lockstep_record_n3'), None)
    got = (row or {}).get('bag_states') or {}
    parts = [f'{who} {v[0]} of {v[1]}' for who, v in ((base, got.get('base')), ('current', got.get('current'))) if v]
    return (' States in the best run\'s bag, of the steps it ran: ' + ', '.join(parts) +
            ' (a recorder that falls behind loses states).') if parts else ''


def sizing_tables(sz) -> tuple[str, str]:
    """The two tables of the sizing section, from sizing.json's rows and largest_realtime_n."""
    def f(x, form='{:.2f}'):
        return '-' if x is None else form.format(x)
    runs = []
    for r in sz.get('rows') or []:
        cpu = r.get('cpu_ms_per_step') or {}
        runs.append([r['n'], f'{"composed" if r["composed"] else "separate"}, latency {r["latency"]}',
                     f'{r["duration"]:g}', f(r.get('rtf')),
                     f'{r["paced_steps"]}/{r["steps"]}' if r.get('paced_steps') is not None else '-',
                     '-' if r.get('slack_transitions') is None else r['slack_transitions'],
                     '-' if r.get('baseline_slack_transitions') is None else r['baseline_slack_transitions'],
                     f(r.get('agent_cpu_ms_per_agent_step')), f(r.get('baseline_ms')), f(r.get('ratio')),
                     f(cpu.get('sim'), '{:.1f}'), f(cpu.get('total'), '{:.1f}'),
                     f((r.get('machine_cpu') or {}).get('busy_percent'), '{:.0f}'),
                     'yes' if r.get('keeps_realtime') else 'no'])
    t1 = table(['N', 'option', 'sim s', 'RTF', 'paced steps', 'slack transitions', 'slack, single process',
                'agent CPU per agent-step ms',
                'single process ms, same run', 'ratio', 'sim CPU ms/step', 'total CPU ms/step', 'machine busy %',
                'keeps realtime'], runs)
    t2 = table(['option', 'largest N that keeps realtime', 'N measured', 'first N below realtime',
                'ratio (median over N)'],
               [[k, _largest_text(v), ', '.join(str(x) for x in v.get('tested') or []),
                 '-' if v.get('first_miss') is None else v['first_miss'], f(v.get('ratio_median'))]
                for k, v in (sz.get('largest_realtime_n') or {}).items()])
    return t1, t2


def _procs(d):
    if not d:
        return []
    out = []
    for row in d.get('rows') or []:
        out += row.get('procs') or []
        for r in row.get('runs') or []:
            out += r.get('procs') or []
    return out


# ------------------------------------------------------------------ the report
def build(D, stale) -> tuple[str, list]:
    out = [HOW]
    if stale:
        out.insert(0, f'> {RED} **DRAFT, NOT CURRENT**: {len(stale)} input(s) are not from the current commit '
                      f'(marked below). Regenerate with `bash bench/run_all.sh` before quoting any figure.\n')
    # ---- run
    ra = D.get('run_all.json')
    out.append('## Run\n')
    if ra:
        run = ra['run']
        mc = run.get('machine') or {}
        t = ra.get('total_s')
        out.append(f'Machine: {mc.get("cores")} cores, {mc.get("cpu_model")}, {mc.get("memory_gb")} GB, Python '
                   f'{mc.get("python")}. `bash bench/run_all.sh {" ".join(run.get("argv") or [])}`'
                   f'{" (quick rehearsal)" if ra.get("quick") else ""} took '
                   f'**{int(t // 60)} min {int(t % 60)} s** ({t:.0f} s); stages: '
                   + ', '.join(f'{k} {v:.0f} s' for k, v in (ra.get('stages') or {}).items())
                   + (f'; failed: {", ".join(ra["failed"])}' if ra.get('failed') else '') + '.\n')
        out.append(stamp('run_all.json', ra, stale))
    else:
        out.append('No run of `bench/run_all.sh` is recorded here (`results/run_all.json`): the duration of a '
                   'full regeneration is not measured yet.\n')
    # ---- targets
    rows, headline = _target_rows(D)
    out.append('## Current targets\n')
    out.append('The headline is the ratio of the distributed system\'s RTF to the single-process loop\'s, '
               'recording on (`launch.sh --record`), lockstep, N = 3 and N = 12, the baseline run right after '
               'the distributed run for the same N, graph and duration. Realtime targets are paced by the wall '
               'clock, which is their baseline; counts and memory need none.\n')
    body = []
    for r in rows:
        files = [f.strip() for f in r[6].split(',')]
        mark = ''.join(f' {RED}' for f in files if f in stale)
        miss = any(f not in D for f in files)
        body.append(r[:6] + [', '.join(short(D.get(f)) for f in files) + mark + (' (not measured)' if miss else '')])
    out.append(table(['what', 'distributed', 'single process, same run', 'ratio', 'target', 'result', 'commit'],
                     body) + '\n')
    out.append('Retired: "recording on ≥ 5×" (issue 6; issue 13 set ≥ 6×), the N = 12 row with '
               '`--clock-rate 10` (variants.py, retired with it) and the agent `/clock` profile row (the agents '
               'take no `/clock`).\n')
    # ---- sections
    ph = D.get('physics.json')
    if ph:
        out.append('## Physics step (bench_physics.py)\n')
        out.append(table(['N', 'ms/step best', 'ms/step median', 'x real time'],
                         [[r['n'], r['ms_per_step_best'], r['ms_per_step_median'], r['realtime_factor']]
                          for r in ph['results']]))
        out.append('\nTaut wires, hover forces plus noise (the production path of `Dynamics.step`).\n')
        if ph.get('rigid'):
            out.append(table(['rigid load', 'N', 'compiled ms/step', 'numpy stages ms/step', 'ratio'],
                             [[r['scenario'], r['n'], r['ms_per_step_compiled'], r['ms_per_step_numpy'], r['ratio']]
                              for r in ph['rigid']]))
            out.append('\nA rigid load (issue 32) from its scenario\'s start state, the same perturbation: the compiled '
                       'RK4 step (`kernels.rk4_rigid`) against the numpy RK4 stages it replaced (the rest of the step the '
                       'same compiled code in both), alternating in the same run; ratio = numpy / compiled.\n')
        out.append(stamp('physics.json', ph, stale))
    sp = D.get('single_process.json')
    if sp:
        out.append('## Single-process baseline (baseline.py)\n')
        out.append(sp['table'])
        out.append('\nThe N > 3 scenarios are `launch.sh --uavs N`: the rescaled formation, every wire taut '
                   '(bench/test_single_process.py checks N = 6 and 12).\n')
        out.append(stamp('single_process.json', sp, stale))
    ls = D.get('lockstep.json')
    if ls:
        t = ls['tables']
        out.append('## Lockstep, multi-process (lockstep.py)\n')
        out.append(t['rtf'])
        out.append('\nSame closed loop (launch summary vs the baseline):\n')
        out.append(t['closed_loop'])
        out.append('\nThe monitor judges the coordination from the statuses, every 0.1 s, the baseline from every '
                   'step; runs shorter than the 5 s settling time leave "worst after 5 s" empty.\n')
        if t.get('record'):
            out.append('\nRecording on (`--record`), each case beside the baseline run right after it:\n')
            out.append(t['record'])
        out.append(stamp('lockstep.json', ls, stale))
    cp = D.get('critical_path.json')
    if cp:
        out.append('## Lockstep critical path (critical_path.py)\n')
        out.append(cp['table'])
        out.append(f'\nlaunch.sh N={cp["uavs"]} {cp.get("extra") or ""} with the probe on /cpf/state and every '
                   '/uav<i>/cmd; times between DDS write timestamps, medians over the steps.\n')
        out.append(stamp('critical_path.json', cp, stale))
    for name, title in (('realtime.json', 'Realtime mode (realtime.py)'),
                        ('realtime_n12_composed.json', 'Realtime N = 12 with `--compose-agents` (realtime.py)')):
        rt = D.get(name)
        if not rt:
            continue
        out.append(f'## {title}\n')
        out.append(rt['tables']['latency'])
        out.append('\nCPU and memory per process during the run:\n')
        out.append(rt['tables']['procs'])
        out.append('\nLatency: reception (DDS timestamp, in the probe process) of the command for step k minus that '
                   'of state k; "from write": minus the state\'s DDS source timestamp; "callback": the probe\'s '
                   'callback times. Stale: UavState.command_stale; missed ticks: the command for step k arrived '
                   'after state k+1 was published.\n')
        out.append(stamp(name, rt, stale))
    sz = D.get('sizing.json')
    if sz:
        crit = sz.get('criterion') or {}
        t1, t2 = sizing_tables(sz)
        out.append('## Sizing: CPU per agent per step and the largest realtime N (sizing.py)\n')
        out.append(t1)
        out.append(f'\nPer option, the largest N that keeps realtime (RTF ≥ {crit.get("rtf_min", 0.95):g}, at most '
                   f'{100 * crit.get("paced_fraction_max", 0.05):g} % of the steps paced, a normal end), with every '
                   'smaller N measured keeping it too:\n')
        out.append(t2)
        out.append('\nEach run is `launch.sh --realtime --latency D` '
                   + ('beside a busy loop that holds one core (issue 31\'s condition; the single-process runs too) '
                      if sz.get('busy_core') else '') +
                   '(policy `pace`: a step whose command has not '
                   'arrived waits for it, and counts as paced), the ring graph for N > 3, no probe. RTF: the sim\'s '
                   'log stamps of the stepping phase. Agent CPU per agent-step: the CPU of the agent processes (or '
                   'of the one `--compose-agents` process) over the stepping phase, per simulated step, over N; sim '
                   'and total (sim, agents, mission, monitor) per step likewise. "Single process": '
                   '`cpf_tools.single_process` for the same N, graph and latency, run right after that N\'s '
                   'launches: its agent time per agent-step, scaled by its CPU time over its wall time; ratio = '
                   'distributed / single process, what ROS adds to an agent\'s step. "Slack, single process": '
                   'the slack transitions of that shorter single-process run (slack in both is the controller\'s '
                   'with that latency, not realtime\'s).\n\n'
                   'To size another computer: run `python -m cpf_tools.measured_loop --sizes N` there and '
                   'multiply its "agent ms (each)" by the ratio: one agent\'s CPU per 10 ms step there. An onboard '
                   'computer runs one agent: it needs that well under 10 ms (and an answer within the latency, '
                   'D × 10 ms). A laptop that runs the whole team needs N × that plus the sim\'s CPU per step under '
                   'cores × 10 ms, and with `--compose-agents` N × that under 10 ms (one process, one core).\n')
        out.append(stamp('sizing.json', sz, stale))
    msgs = D.get('messages.json')
    if msgs:
        out.append('## Messages per lockstep step (messages.py)\n')
        out.append(msgs['table'])
        out.append('\nReceptions per step = the messages of each topic in the bag times the subscriptions of the '
                   'system\'s own nodes to it (live ROS graph; the recorder excluded), over the steps. "Before": '
                   'the every-step run plus one /clock per step for each agent and the mission node, as when they '
                   'took /clock.\n')
        out.append(stamp('messages.json', msgs, stale))
    prof = D.get('profile.json')
    if prof:
        out.append('## Profile (profile.py, py-spy)\n')
        out.append(prof['table'])
        out.append(f'\nlockstep N={prof["uavs"]}, {prof["seconds"]} s sampled at {prof["rate"]} Hz.\n')
        out.append(stamp('profile.json', prof, stale))
    sw = D.get('sweep.json')
    if sw:
        out.append('## A sweep on Dask (sweep.py)\n')
        out.append(table(['how', 'cases', 'wall [s]', 'speed-up', 'identical results'],
                         [[r['how'], r['cases'], r['wall_s'], r['speedup'], r['identical']] for r in sw['rows']]))
        out.append(f'\nEach case {sw["duration"]:g} s of the paper\'s mission against the radio '
                   '(cpf_tools.sweep); the LocalCluster\'s start-up and shut-down included. Issue 31\'s target: '
                   '40 cases on 2 workers >= 1.7x faster than one process, identical results.\n')
        out.append(stamp('sweep.json', sw, stale))
    vs = D.get('versus.json')
    if vs:
        base = vs['base']['commit'][:7]
        out.append(f'## The current commit against {base} (versus.py)\n')
        def cells(r):                        # a time row [ms], or the lockstep row (an RTF)
            b, c = (r['base_ms'], r['current_ms']) if 'base_ms' in r else (r['base_rtf'], r['current_rtf'])
            unit = ' ms' if 'base_ms' in r else 'x real time'
            return [r['what'], f'{fmt(b)}{unit}' if b else 'failed', f'{fmt(c)}{unit}' if c else 'failed',
                    f'{r["speedup"]:.2f}x' if r['speedup'] else '', f'>= {r["target_speedup"]:g}x',
                    'yes' if r['met'] else 'no']
        out.append(table(['what', base, 'current', 'speed-up', 'issue-31 target', 'met?'], [cells(r) for r in vs['rows']]))
        rtf = vs.get('rtf') or {}
        out.append(f'\nBoth trees in one run: {base} checked out in a worktree and built beside this one (same venv), '
                   'each measured in child processes in its own environment, the trees alternating, best of '
                   f'{vs["settings"]["repeats"]} runs each. Speed-up = {base}\'s time / the current time. Agent step: '
                   'ClosedLoop.answer_all without the state\'s serialisation, per agent and step; loop: ms per 10 ms '
                   f'step of ClosedLoop(n=N) (RTF N = 3: {fmt((rtf.get("base") or {}).get("loop_n3"))} against '
                   f'{fmt((rtf.get("current") or {}).get("loop_n3"))}; N = 12 ring: '
                   f'{fmt((rtf.get("base") or {}).get("loop_n12"))} against {fmt((rtf.get("current") or {}).get("loop_n12"))}).'
                   + (f' Lockstep: each tree\'s own `scripts/launch.sh --uavs 3 --record`, '
                      f'{vs["settings"]["lockstep_duration"]:g} s simulated, best RTF of {vs["settings"]["lockstep_repeats"]} '
                      'runs each (the probe\'s stamps over receive times); speed-up = current RTF / base RTF.'
                      + _bag_states_text(vs, base)
                      if vs['settings'].get('lockstep_repeats') else '') + '\n')
        out.append(stamp('versus.json', vs, stale))
    tr = D.get('transport.json')
    if tr:
        out.append('## The lockstep transport limit (transport.py)\n')
        out.append(tr['table'])
        out.append('\nPing-pong: the lockstep step\'s messages (the real state bytes, the commands, the gammas and '
                   'statuses at their measured rates, two readers of the state) with no compute, through the same '
                   'topics, QoS and executors as the nodes. Ratio = lockstep step / (ping-pong mean + the '
                   'single-process loop\'s compute per step); issue 31\'s target: <= 1.5 for N = 3 and N = 12.\n')
        out.append(stamp('transport.json', tr, stale))
    missing = [f for f in FILES if f not in D]
    if missing:
        out.append('## Not measured\n')
        out.append('No results file: ' + ', '.join(f'`{f}`' for f in missing) + '.\n')
    return '\n'.join(out), headline


def headline_block(D, headline) -> str:
    """The body of the block ``bench_headline``: the headline figures, their commit and date."""
    lines = []
    ra = D.get('run_all.json') or D.get('lockstep.json') or {}
    c = short(ra)
    date = ((ra.get('run') or {}).get('date') or '?')[:10]
    for what, r in headline:
        if r:
            lines.append(f'- {what}: {r["rtf"]:.2f}× real time, **{r["ratio"]:.2f}** of the single-process '
                         f'loop in the same run ({r["baseline_rtf"]:.2f}×).' if r['rtf'] and r['ratio'] else
                         f'- {what}: not measured.')
        else:
            lines.append(f'- {what}: not measured.')
    if ra:
        lines.append(f'\nMeasured on commit `{c}` ({date}) by `bash bench/run_all.sh`; every target, table and '
                     'the run\'s duration: `bench/README.md`; this block is written by '
                     '`python bench/make_readme.py` (`--headline-only`).')
    else:
        lines.append('\nNot measured on the current code yet: `bash bench/run_all.sh` fills these lines in; '
                     'the targets and every table: `bench/README.md`.')
    return '\n'.join(lines)


def blocks(results=None) -> dict:
    """{'bench_headline': body} from the results in ``results`` (default bench/results) as they are:
    what the pages quote (tests/test_doc_blocks.py). Nothing is measured and currency is not judged:
    the block names the commit it was measured on."""
    D, _ = load_inputs(results or os.path.join(HERE, 'results'), head='HEAD')
    return {HEADLINE: headline_block(D, _target_rows(D)[1])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--results', default=None, help='results directory (default $CPF_BENCH_RESULTS or bench/results)')
    ap.add_argument('--out', default=None, help='report file (default bench/README.md, or README.md in --results)')
    ap.add_argument('--mark-stale', action='store_true',
                    help='write the report even from inputs not from the current commit, marked NOT CURRENT in red')
    ap.add_argument('--no-headline', action='store_true', help="leave the pages' headline block alone")
    ap.add_argument('--headline-only', action='store_true',
                    help="write no report: rewrite only the pages' headline block from the results as they are")
    ap.add_argument('--head', default=None, help=argparse.SUPPRESS)   # tests: compare against this commit
    a = ap.parse_args(argv)
    results = a.results or _common.RESULTS
    default_results = os.path.abspath(results) == os.path.abspath(os.path.join(HERE, 'results'))
    out_path = a.out or (os.path.join(HERE, 'README.md') if default_results else os.path.join(results, 'README.md'))
    if a.headline_only:
        return _blocks.write_and_report(blocks(results))
    D, stale = load_inputs(results, a.head)
    if stale and not a.mark_stale:
        print('make_readme.py: REFUSED: these inputs are not from the current commit '
              f'(HEAD {(a.head or _common.head_commit() or "?")[:10]}); rerun their benchmarks on a clean tree '
              '(bash bench/run_all.sh), or pass --mark-stale for a draft:', file=sys.stderr)
        for k, v in stale.items():
            print(f'  {os.path.join(results, k)}: {v}', file=sys.stderr)
        return 2
    text, headline = build(D, stale)
    with open(out_path, 'w') as f:
        f.write(text)
    print(f'wrote {out_path}' + (f' ({len(stale)} input(s) marked NOT CURRENT)' if stale else ''))
    report = os.path.abspath(out_path) == os.path.abspath(os.path.join(HERE, 'README.md'))
    if report and not a.no_headline and not stale:
        _blocks.write_and_report({HEADLINE: headline_block(D, headline)})
    return 0


if __name__ == '__main__':
    sys.exit(main())

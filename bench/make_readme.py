#!/usr/bin/env python3
"""Regenerate bench/README.md from bench/results/*.json (run by bench/run_all.sh)."""
from __future__ import annotations

import os
import sys
import time

import _common
from _common import HERE, RESULTS, read_json, table, verdict

HOW = """\
# Benchmarks (issue 7)

Everything here is measured on the machine named below; it is shared with other engineers' test
runs (a VM with CPU steal), so every table carries the load average and runs are repeated where
the budget allows (best and median). No benchmark asserts anything, and no timing enters the
test suite. Design notes and profiles: [profile_notes.md](profile_notes.md).

## How to run

```bash
bench/run_all.sh            # everything, about 12-15 minutes; rewrites results/*.json and this README
bench/run_all.sh --quick    # short runs, one repetition each (about 6-8 minutes)
bench/run_all.sh --help
```

Single benchmarks (each prints its table and writes `results/<name>.json`; `--help` for options):

| script | measures |
|---|---|
| `bench_physics.py` | cost of one 10 ms physics step (pure `cpf_sim.dynamics`), N = 1..48 (owned by the sim engineer) |
| `single_process` (console script of `cpf_tools`; `run_all.sh` runs `python -m cpf_tools.single_process --out results/single_process.json`) | the launch.sh closed loop (sim + N agents, pure modules) in one process, no ROS: the baseline |
| `lockstep.py` | lockstep RTF of the multi-process system (`scripts/launch.sh`) for N = 3, 6, 12, 24 beside the baseline; recording cost |
| `critical_path.py` | the lockstep step's chain sim -> agents -> sim from DDS write times (state -> first/last command -> next state), N = 3 |
| `realtime.py` | `launch.sh --realtime`: state -> command latency p50/p99/max, stale steps, CPU and RSS per process |
| `variants.py` | design experiments: monitor, markers, agent executor, agents composed in one process (`--compose-agents`), /clock at 10 Hz (`--clock-rate 10`), the ring graph |
| `ros_costs.py` | rclpy costs: building/serialising/deserialising SystemState vs N against the byte codec `cpf_core.cdr`, round trips by executor and QoS, publish fan-out, the CPU of one received message |
| `profile.py` | py-spy profile of the sim and one agent during a lockstep run (needs `py-spy` in the venv) |

Run them from the repository root or from `bench/`, in the project's environment (`source
scripts/env.sh`, which `run_all.sh` does: they import the installed packages). They use `ROS_DOMAIN_ID` from the environment, and
`CPF_BENCH_WORKDIR` (default `/tmp/cpf_bench`) for logs and probe data. The pure-module test of the
baseline's closed loop: `scripts/test.sh bench/test_single_process.py`.

RTF = simulated seconds per wall second. The lockstep RTF is measured by `probe.py` (stamps of
`/cpf/state` over their receive times, start-up and shutdown excluded); the sim's own log stamps
('simlog') and launch.sh's summary are shown beside it. 'CPU ms/step' is the CPU time all the
system's processes spend per simulated step (CPU share x wall time per step): it depends much
less on the machine's load than the RTF does.
"""


def fmt(x, f='{:.3g}'):
    return '-' if x is None else f.format(x)


def main():
    phys = read_json('physics.json')
    sp = read_json('single_process.json')
    ls = read_json('lockstep.json')
    rt = read_json('realtime.json')
    var = read_json('variants.json')
    prof = read_json('profile.json')
    costs = read_json('ros_costs.json')
    crit = read_json('critical_path.json')
    out = [HOW]
    m = (ls or sp or {}).get('machine') or _common.machine_info()
    out.append('## Machine\n')
    out.append(f'`nproc` = {m.get("nproc")}, CPU: {m.get("cpu_model")}, Python {m.get("python")}; '
               f'generated {time.strftime("%Y-%m-%d %H:%M %Z")}.\n')
    # -------------------------------------------------------------- targets
    tg = {}
    if phys and phys.get('target', {}).get('n3_ms_per_step') is not None:
        tg['physics step N=3 <= 0.3 ms'] = verdict(phys['target']['n3_ms_per_step'], 0.3, 'max')
    if ls:
        tg.update(ls.get('targets', {}))
    if rt:
        tg.update(rt.get('targets', {}))
    fast = next((r for r in (var or {}).get('rows', []) if r['n'] == 12
                 and r['variant'] == 'composed + ring + clock 10 Hz'), None)
    if fast:
        tg['lockstep N=12 >= 2x, fastest options (variants: --compose-agents, ring, --clock-rate 10)'] = \
            verdict(fast['rtf_best'], 2.0, 'min')
    rss = [v['value'] for k, v in tg.items() if k.startswith('RSS per agent') and v['value'] is not None]
    if rss:
        for k in [k for k in tg if k.startswith('RSS per agent')]:
            del tg[k]
        tg['RSS per agent < 120 MB (all runs)'] = verdict(max(rss), 120.0, 'max')
    out.append('## Targets (issue 7)\n')
    out.append(table(['target', 'measured', 'result'],
                     [[k, fmt(v['value']), v['text']] for k, v in tg.items()]) + '\n')
    out.append('Misses are explained, with measurements, in [profile_notes.md](profile_notes.md).\n')
    # -------------------------------------------------------------- physics
    if phys:
        out.append('## Physics step (bench_physics.py)\n')
        out.append(table(['N', 'ms/step best', 'ms/step median', 'x real time'],
                         [[r['n'], r['ms_per_step_best'], r['ms_per_step_median'], r['realtime_factor']]
                          for r in phys['results']]))
        out.append(f'\nload average {phys.get("load_average")}, {phys.get("time")}. Taut wires, hover '
                   f'forces plus noise (the production path of `Dynamics.step`).\n')
    # -------------------------------------------------------------- single process
    if sp:
        out.append('## Single-process baseline (cpf_tools.single_process)\n')
        out.append(sp['table'])
        out.append(f'\nload average {sp["machine"]["load_average"]}, {sp["machine"]["time"]}. The N > 3 '
                   'scenarios are launch.sh --uavs N: the rescaled formation, initial gammas 0.05 m apart at the time of these results (0.25 m since the tension sharing), every '
                   'wire taut (bench/test_single_process.py checks N = 6 and 12).\n')
    # -------------------------------------------------------------- lockstep
    if ls:
        t = ls['tables']
        out.append('## Lockstep, multi-process (lockstep.py)\n')
        out.append(t['rtf'])
        out.append('\nSame closed loop (launch summary vs the baseline):\n')
        out.append(t['closed_loop'])
        out.append('\nThe distributed and the single-process loops agree (the monitor judges the coordination '
                   'from the statuses, every 0.1 s, the baseline from every step; runs shorter than the 5 s '
                   'settling time leave "worst after 5 s" empty).\n')
        if t.get('record'):
            out.append('\nRecording (`--record`, default mission):\n')
            out.append(t['record'])
        mc = ls['machine']
        out.append(f'\nload average {mc["load_average"]} (before {mc.get("load_average_before")}), {mc["time"]}'
                   f'{" (quick run)" if ls.get("quick") else ""}.\n')
    if crit:
        out.append('## Lockstep critical path (critical_path.py)\n')
        out.append(crit['table'])
        mc = crit['machine']
        out.append(f'\nlaunch.sh N={crit["uavs"]} {(crit.get("extra") or "") + " " if crit.get("extra") else ""}with the probe on /cpf/state and every '
                   f'/uav<i>/cmd; times between DDS write timestamps, medians over the steps. Load average '
                   f'{mc["load_average"]} (before {mc.get("load_average_before")}), {mc["time"]}.\n')
    # -------------------------------------------------------------- realtime
    if rt:
        out.append('## Realtime mode (realtime.py)\n')
        out.append(rt['tables']['latency'])
        out.append('\nCPU and memory per process during the run:\n')
        out.append(rt['tables']['procs'])
        mc = rt['machine']
        out.append(f'\nload average {mc["load_average"]} (before {mc.get("load_average_before")}), {mc["time"]}'
                   f'{" (quick run)" if rt.get("quick") else ""}. Latency: reception (DDS timestamp, in the probe '
                   'process) of the command for step k minus that of state k, which approximates the sim\'s view; '
                   '"from write": minus the state\'s DDS source timestamp (the sim\'s write call) instead; '
                   '"callback": the probe\'s callback times. Stale: UavState.command_stale (in realtime the sim '
                   'flags a command stale only after lockstep_timeout, 2 s); missed ticks: the command for step k '
                   'arrived after state k+1 was published, so the sim integrated an older command.\n')
    if var:
        out.append('## Design variants (variants.py)\n')
        out.append(var['table'])
        mc = var['machine']
        out.append(f'\nload average {mc["load_average"]} (before {mc.get("load_average_before")}), {mc["time"]}'
                   f'{" (quick run)" if var.get("quick") else ""}.\n')
    if costs:
        out.append('## rclpy message costs (ros_costs.py)\n')
        out.append(costs['tables']['messages'])
        out.append('\nRound trip between two processes:\n')
        out.append(costs['tables']['round_trips'])
        if costs['tables'].get('fanout'):
            out.append('\nPublish cost against the number of subscriber processes:\n')
            out.append(costs['tables']['fanout'])
        if costs['tables'].get('receive'):
            out.append('\nCPU of one received message in the receiving process (raw PathParameter at 1 kHz, '
                       'EventsExecutor), and the sender\'s publish time:\n')
            out.append(costs['tables']['receive'])
        out.append(f'\nload average {costs["machine"]["load_average"]}, {costs["machine"]["time"]}.\n')
    if prof:
        out.append('## Profile (profile.py, py-spy)\n')
        out.append(prof['table'])
        out.append(f'\nlockstep N={prof["uavs"]}, {prof["seconds"]} s sampled at {prof["rate"]} Hz; '
                   f'load average {prof["machine"]["load_average"]}, {prof["machine"]["time"]}.\n')
    # -------------------------------------------------------------- communication (issue 10)
    msgs = read_json('messages.json')
    rt12 = read_json('realtime_n12_composed.json')
    sweep_md = os.path.join(RESULTS, 'comm_sweep.md')
    if msgs or rt12 or os.path.exists(sweep_md):
        out.append('## Communication: messages per step, speed with recording, event-triggered γ\n')
        ctg = {}
        by = {r['label']: r for r in msgs or []}
        for label, key, target in (('N=3 complete, default (event-triggered)', 'N = 3 receives <= 8 messages per lockstep step in cruise', 8.0),):
            if label in by:
                ctg[key] = verdict(by[label]['receptions_per_step_cruise'], target, 'max')
        for label, key, target in (('N=3 complete, default (event-triggered)', 'lockstep N=3, defaults, recording on >= 6x', 6.0),
                                   ('N=12 complete, default', 'lockstep N=12 complete, recording on >= 1.5x', 1.5),
                                   ('N=12 ring, default', 'lockstep N=12 ring, recording on >= 2x', 2.0)):
            if label in by:
                ctg[key] = verdict(by[label]['real_time_factor_recording'], target, 'min')
        if rt12 and rt12.get('rows'):
            r = rt12['rows'][0]
            ctg['realtime N=12 (--compose-agents): sim RTF >= 0.95'] = verdict(r.get('rtf'), 0.95, 'min')
            ctg['realtime N=12 (--compose-agents): p99 state -> command < 10 ms'] = \
                verdict((r.get('latency_ms') or {}).get('p99'), 10.0, 'max')
        if ctg:
            out.append(table(['target', 'measured', 'result'],
                             [[k, fmt(v['value']), v['text']] for k, v in ctg.items()]) + '\n')
        out.append('What bounds the misses: with recording on, the recorder receives every topic too (a state, '
                   'N commands, /clock and the statuses per step: about 5 more receptions per step for N = 3), '
                   'so the N = 3 lockstep step costs about 13 receptions of about 0.15 ms of CPU each '
                   '(ros_costs.py) besides the physics and the control law, on 2 cores. Realtime N = 12 keeps '
                   'real time only with `--compose-agents` (the 12 agents in one process); its p99 latency is '
                   'at the 10 ms target.\n')
        if msgs:
            out.append('Receptions per step = the messages of each topic in the bag times the subscriptions of '
                       'the system\'s own nodes to it (read from the live ROS graph; the recorder excluded), over '
                       'the steps (`messages.py`). "Before": the every-step run plus one /clock per step for each '
                       'agent and the mission node, which took /clock before they were clocked by /cpf/state. '
                       'RTF from the bag\'s receive times, recording on.\n')
            out.append(table(['case', 'receptions/step', 'in cruise', 'before', 'RTF recording', 'coordination err. [m]',
                              'slack'],
                             [[r['label'], r['receptions_per_step'], r['receptions_per_step_cruise'],
                               '' if r.get('before_per_step') is None else r['before_per_step'],
                               r['real_time_factor_recording'], r['coordination_error_max'], r['slack_transitions']]
                              for r in msgs]) + '\n')
        if rt12 and rt12.get('tables'):
            out.append('Realtime N = 12 with `--compose-agents` (`realtime.py --sizes 12 --launch-args=--compose-agents`):\n')
            out.append(rt12['tables']['latency'] + '\n')
        if os.path.exists(sweep_md):
            out.append('Coordination against the broadcast threshold, the link delay and the loss, paper scenario, '
                       'lockstep, from bags (`comm_sweep.py`; the figure is `results/comm_sweep.png`; the delay '
                       'margin from theory: `comm_theory.py`):\n')
            out.append(open(sweep_md).read())
    path = os.path.join(HERE, 'README.md')
    with open(path, 'w') as f:
        f.write('\n'.join(out))
    print(f'wrote {path}')
    print('\n'.join(out[2:4]))
    return 0


if __name__ == '__main__':
    sys.exit(main())

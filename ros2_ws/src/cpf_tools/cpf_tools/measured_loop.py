"""The single-process closed loop measured: wall time per simulated second, the real-time factor
(RTF = simulated s / wall s) and how the time splits (physics, agents, glue), plus the closed
loop's numbers in the form of the launch summary (cpf_tools.monitor), so that a real run can be
compared. The loop itself is cpf_tools.single_process.

    single_process [--sizes 3,6,12,24] [--duration 10] [--repeats 2] [--out FILE.json]

Prints a table and, with --out, writes it and the results as JSON (bench/baseline.py writes
bench/results/single_process.json). Asserts nothing; bench/test_single_process.py tests the loop.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np

from cpf_tools import report
from cpf_tools.single_process import ClosedLoop

SETTLE = 5.0          # [s] as cpf_tools.monitor: worst errors are taken from this sim time on


class MeasuredLoop(ClosedLoop):
    """ClosedLoop with the time of each part of a step and the monitor's running numbers."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.coord_now = math.nan
        self.worst_coord = self.worst_path = self.path_now = 0.0
        self.tension_sum = float(np.sum(self.info.tension))
        self.tension_n = self.n
        self.max_residual = float(self.info.max_residual)
        self.t_phys = self.t_agents = 0.0

    def step(self) -> None:
        k = self.state.step
        t0 = time.perf_counter()
        self.answer_all()
        t1 = time.perf_counter()
        super_step = self.sim.advance()
        t2 = time.perf_counter()
        if not super_step.ok or super_step.diverged:
            raise RuntimeError(f'step {k}: {super_step.error or "the physics diverged"}')
        self.t_agents += t1 - t0
        self.t_phys += t2 - t1
        # metrics: gamma after the step (stamp t + dt), the path error of the answers to step k (stamp t)
        t = k * self.dt
        g = [a.gamma for a in self.agents if not a.team.gone]
        self.coord_now = max(g) - min(g)
        if t + self.dt >= SETTLE:
            self.worst_coord = max(self.worst_coord, self.coord_now)
        self.path_now = max([float(np.linalg.norm(a.last.result.output.z1)) for a in self.agents
                             if a.last is not None and a.last_state is not None and a.last_state.step == k and
                             a.proto.last_answered == k] or [0.0])
        if t >= SETTLE:
            self.worst_path = max(self.worst_path, self.path_now)
        self.tension_sum += float(np.sum(self.info.tension))
        self.tension_n += self.n
        self.max_residual = max(self.max_residual, float(self.info.max_residual))

    def run(self, duration: float) -> dict:
        steps = max(1, int(math.ceil(duration / self.dt - 1e-9)))
        t0 = time.perf_counter()
        for _ in range(steps):
            self.step()
        wall = time.perf_counter() - t0
        sim = steps * self.dt
        return {
            'n': self.n, 'duration': round(sim, 6), 'steps': steps, 'wall_s': round(wall, 4),
            'wall_per_sim_s': round(wall / sim, 5), 'rtf': round(sim / wall, 3),
            'ms_per_step': round(1e3 * wall / steps, 4),
            'ms_per_step_physics': round(1e3 * self.t_phys / steps, 4),
            'ms_per_step_agents': round(1e3 * self.t_agents / steps, 4),
            'ms_per_step_agent_each': round(1e3 * self.t_agents / steps / self.n, 4),
            'ms_per_step_glue': round(1e3 * (wall - self.t_phys - self.t_agents) / steps, 4),
            'gamma_messages_per_s': round(sum(len(b) for b in self.broadcasts.values()) / self.n / sim, 3),
            'closed_loop': self.summary(),
        }

    def summary(self) -> dict:
        s = self.state
        return {'gamma_mean': round(float(np.mean([a.gamma for a in self.agents])), 4),
                'gamma_end': round(float(self.spec.gamma_end), 4),
                'coord_error_now': self.coord_now, 'coord_error_worst_after_5s': self.worst_coord,
                'path_error_now': round(self.path_now, 6),
                'path_error_worst_after_5s': round(self.worst_path, 6),
                'load_speed': round(float(np.linalg.norm(s.vl)), 4),
                'mean_tension': round(self.tension_sum / max(self.tension_n, 1), 4),
                'max_residual': self.max_residual,
                'slack_transitions': int(s.slack_transitions),
                'saturated_commands': int(self.gate.saturated), 'rejected_commands': int(self.gate.rejected)}


def run_baseline(n: int, duration: float, repeats: int = 1, scenario: str | None = None) -> dict:
    """Best and median RTF over ``repeats`` fresh runs (the closed-loop numbers are the last run's:
    the loop is deterministic)."""
    runs = [MeasuredLoop(n, scenario).run(duration) for _ in range(repeats)]
    rtfs = [r['rtf'] for r in runs]
    best = max(runs, key=lambda r: r['rtf'])
    out = dict(best)
    out.update({'rtf_best': max(rtfs), 'rtf_median': round(statistics.median(rtfs), 3), 'rtf_all': rtfs,
                'repeats': repeats})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog='single_process', description=__doc__.splitlines()[0])
    ap.add_argument('--sizes', default='3,6,12,24', help='comma-separated N (default 3,6,12,24)')
    ap.add_argument('--duration', default='10,3,2,2',
                    help='simulated seconds per run: one value, or one per N (default 10,3,2,2)')
    ap.add_argument('--repeats', default='2,1,1,1',
                    help='runs per N: one value or one per N (default 2,1,1,1); best and median are reported')
    ap.add_argument('--scenario', default=None,
                    help='scenario YAML file (default: the built-in paper scenario)')
    ap.add_argument('--out', metavar='FILE', help='also write the table and the results to FILE (JSON)')
    a = ap.parse_args(argv)
    sizes = [int(x) for x in a.sizes.split(',') if x]
    durs = [float(x) for x in str(a.duration).split(',') if x]
    durs += [durs[-1]] * (len(sizes) - len(durs))
    reps = [int(x) for x in str(a.repeats).split(',') if x]
    reps += [reps[-1]] * (len(sizes) - len(reps))
    load_before = report.loadavg()
    rows, results = [], []
    for n, dur, rep in zip(sizes, durs, reps):
        r = run_baseline(n, dur, rep, a.scenario)
        results.append(r)
        c = r['closed_loop']
        rows.append([n, r['duration'], r['rtf_best'], r['rtf_median'], r['wall_per_sim_s'], r['ms_per_step'],
                     r['ms_per_step_physics'], r['ms_per_step_agent_each'], r['ms_per_step_glue'],
                     f'{c["coord_error_worst_after_5s"]:.2e}', f'{c["path_error_worst_after_5s"]:.4f}',
                     c['gamma_mean'], c['saturated_commands'], c['slack_transitions']])
        print(f'  N={n}: RTF best {r["rtf_best"]:.1f}x median {r["rtf_median"]:.1f}x', file=sys.stderr, flush=True)
    headers = ['N', 'sim s', 'RTF best', 'RTF median', 'wall s / sim s', 'ms/step', 'physics ms',
               'agent ms (each)', 'glue ms', 'coord err (worst >5 s) m', 'path err (worst >5 s) m',
               'gamma mean m', 'saturated', 'slack transitions']
    tab = report.table(headers, rows)
    info = report.machine_info()
    info['load_average_before'] = load_before
    print(tab)
    print(f'load average {info["load_average"]} (before: {load_before}); nproc {info["nproc"]}; {info["cpu_model"]}')
    if a.out:
        with open(a.out, 'w') as f:
            json.dump({'benchmark': 'single-process closed loop (pure modules, no ROS): sim + N agents in lockstep',
                       'scenario': a.scenario or 'built-in paper', 'machine': info, 'results': results,
                       'table': tab}, f, indent=2, default=float)
            f.write('\n')
        print(f'wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

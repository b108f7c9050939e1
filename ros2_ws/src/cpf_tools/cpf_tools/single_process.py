"""Single-process baseline: the launch.sh closed loop (sim + N agents) in ONE process, no ROS.

    single_process [--sizes 3,6,12,24] [--duration 10] [--repeats 2] [--out FILE.json]

The same scenario as ``scripts/launch.sh --uavs N`` (the built-in paper scenario, identical to
config/paper.yaml, rescaled with ``load_scenario(path, uav_count=N)``), built from the pure
modules exactly as the nodes build it:

* sim (sim_node.py): ``SimParams.from_scenario``, the initial state of ``cpf_sim.initial``
  (at rest in the formation's first pose, static tensions, hover forces), ``CommandGate`` (the
  command validation/saturation the sim applies) and ``Dynamics.step``;
* agents (agent_node.py + agent_mission.py): per UAV its own ``formation_paths(MissionSpec)``
  path, ``AgentCore`` with the mission's gains, mass, drag, gamma0; for step k each agent uses the
  state of step k (position, velocity, yaw of the quaternion, cable force) and its neighbours'
  (graph of the scenario) gamma tagged k, time-stamped with the state's time; ``AgentCore.step``
  integrates its own (gamma, gamma_dot) over one step; the command answers step k;
* lockstep: step k -> k+1 once every command for k is in.

It reports wall time per simulated second, the real-time factor (RTF = simulated s / wall s)
and how the time splits (physics, agents, glue), plus the closed loop's final numbers in the
same form as the launch summary (cpf_tools.monitor), so that a real run can be compared.
Prints a table and, with --out, writes it and the results as JSON (bench/run_all.sh writes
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

from cpf_core.geometry import yaw_from_quaternion
from cpf_agent.agent_core import AgentCore, NeighborGamma
from cpf_agent.controller import Gains
from cpf_agent.agent_mission import DDP_WINDOW, agent_reference
from cpf_core.disturbance import no_disturbance
from cpf_core.formation import formation_paths
from cpf_core.graph import graph_from_spec
from cpf_core.mission import MissionSpec
from cpf_core.scenario import load_scenario
from cpf_sim.commands import CommandGate
from cpf_sim.dynamics import Dynamics
from cpf_sim.state import rotation_to_quaternion
from cpf_sim.initial import initial_state as _initial_state
from cpf_tools import report

SETTLE = 5.0          # [s] as cpf_tools.monitor: worst errors are taken from this sim time on


def initial_state(scn):
    """The sim node's initial state (cpf_sim.initial), without the hover imbalance."""
    params, state, hover, _ = _initial_state(scn)
    return params, state, hover


class ClosedLoop:
    """Sim + N agents in one process, stepping in lockstep."""

    def __init__(self, n: int | None = None, scenario: str | None = None):
        scn = load_scenario(scenario, uav_count=n)
        self.scn = scn
        self.params, self.state, hover = initial_state(scn)
        P = self.params
        self.n = P.n_uav
        self.dt = P.dt
        self.dyn = Dynamics(P)
        self.gate = CommandGate(self.n, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=hover)
        # external forces of the scenario's disturbance: section, held over each step (as sim_node)
        self.disturbance = scn.disturbance if scn.disturbance is not None else no_disturbance(self.n)
        self.external = self.disturbance.forces(self.state.t)
        self.info = self.dyn.evaluate(self.state, self.gate.commands(), self.external)
        spec = MissionSpec.from_scenario(scn)          # what the Mission message carries
        self.ids = [int(i) for i in spec.ids]
        graph = graph_from_spec(scn.graph, scn.ids)
        self.neighbors = {i: [int(j) for j in graph.neighbors(i)] for i in self.ids}
        gains = Gains.from_mapping(spec.gains)
        self.agents = []
        for k, uid in enumerate(self.ids):
            fpath = formation_paths(spec)[k]           # each agent builds its own (agent_mission.py)
            ref = agent_reference(fpath, DDP_WINDOW, getattr(spec, 'load_mass', None))   # as the node
            self.agents.append(AgentCore(ref, float(spec.masses[k]),
                                         np.asarray(spec.drags[k], dtype=float).reshape(3), gains,
                                         float(spec.gravity), float(spec.gamma0[k])))
        self.gamma_end = float(spec.gamma_end)
        self.dt_ns = int(round(self.dt * 1e9))
        # metrics, as cpf_tools.monitor computes them
        self.coord_now = math.nan
        self.worst_coord = 0.0
        self.worst_path = 0.0
        self.path_now = 0.0
        self.tension_sum = float(np.sum(self.info.tension))
        self.tension_n = self.n
        self.max_residual = float(self.info.max_residual)
        self.t_phys = self.t_agents = 0.0

    def step(self):
        """One lockstep step k -> k + 1 (all agents answer step k, then the physics)."""
        s, info, gate = self.state, self.info, self.gate
        k = s.step
        t = (k * self.dt_ns) / 1e9                     # the state's header stamp
        # gamma tagged k of every agent (published after answering k - 1, or at start-up)
        published = {uid: NeighborGamma(a.gamma, a.gamma_dot, t, k) for uid, a in zip(self.ids, self.agents)}
        p, v, cf = s.p.tolist(), s.v.tolist(), info.cable_force.tolist()
        yaw = [yaw_from_quaternion(q) for q in rotation_to_quaternion(s.R).tolist()]
        t0 = time.perf_counter()
        path_err = 0.0
        for idx, (uid, a) in enumerate(zip(self.ids, self.agents)):
            nbs = {j: published[j] for j in self.neighbors[uid]}
            res = a.step(t, self.dt, p[idx], v[idx], float(yaw[idx]), cf[idx], nbs)
            path_err = max(path_err, float(np.linalg.norm(res.output.z1)))
            gate.offer(uid, k, res.output.force, res.output.yaw_rate)
        t1 = time.perf_counter()
        self.state, self.info = self.dyn.step(s, gate.commands(), external=self.external)
        self.external = self.disturbance.forces(self.state.t)
        gate.advance(self.state.step)
        t2 = time.perf_counter()
        self.t_agents += t1 - t0
        self.t_phys += t2 - t1
        # metrics: gamma tagged k + 1 (stamp t + dt), status of step k (stamp t)
        g = [a.gamma for a in self.agents]
        self.coord_now = max(g) - min(g)
        if t + self.dt >= SETTLE:
            self.worst_coord = max(self.worst_coord, self.coord_now)
        self.path_now = path_err
        if t >= SETTLE:
            self.worst_path = max(self.worst_path, path_err)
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
            'closed_loop': self.summary(),
        }

    def summary(self) -> dict:
        s = self.state
        return {'gamma_mean': round(float(np.mean([a.gamma for a in self.agents])), 4),
                'gamma_end': round(self.gamma_end, 4),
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
    runs = [ClosedLoop(n, scenario).run(duration) for _ in range(repeats)]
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

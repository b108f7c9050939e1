"""Single-process baseline: the launch.sh closed loop (sim + N agents) in ONE process, no ROS.

    single_process [--sizes 3,6,12,24] [--duration 10] [--repeats 2] [--out FILE.json]

The same system as ``scripts/launch.sh --uavs N`` in lockstep, built from the same pure modules
and run through the same protocol, so that it gives the same states, field by field
(tests/test_single_process_equals_lockstep.py):

* sim (sim_node.py): ``SimParams.from_scenario`` and the initial state of ``cpf_sim.initial``,
  ``CommandGate`` (validation, saturation, each UAV's gamma_step), ``Dynamics.step``, and each
  state serialised as the node publishes it (``cpf_sim.protocol.state_message``);
* agents (agent_node.py): each decodes that state (cpf_core.cdr), builds its model from the
  ``MissionSpec`` (``agent_mission_from_spec``), and runs its own ``AgentProtocol`` (the
  lockstep rules, the neighbours' estimated gamma of cpf_agent.estimate, the event trigger)
  and answers through ``cpf_agent.protocol.answer``; a broadcast gamma is handed to the
  neighbours' protocols at once, and the link model (delay, jitter, loss, bursts, outages of the
  scenario's ``comm:``) decides, in their protocols, when each may use it;
* lockstep: step k -> k+1 once every command for k is in.

It reports wall time per simulated second, the real-time factor (RTF = simulated s / wall s)
and how the time splits (physics, agents, glue), plus the closed loop's final numbers in the
same form as the launch summary (cpf_tools.monitor), so that a real run can be compared.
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

from cpf_agent.agent_core import AgentCore
from cpf_agent.agent_mission import DDP_WINDOW, agent_mission_from_spec
from cpf_agent.protocol import ANSWER, WAIT, AgentProtocol, answer
from cpf_agent.team import REPLAN, TeamWatch
from cpf_core import cdr
from cpf_core.comm import apply_overrides, outages_from_text
from cpf_core.disturbance import no_disturbance
from cpf_core.graph import graph_from_spec
from cpf_core.mission import MissionSpec
from cpf_core.scenario import load_scenario
from cpf_sim.commands import CommandGate
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import initial_state as _initial_state
from cpf_sim.faults import FaultKeeper
from cpf_sim.protocol import SimProtocol, state_message
from cpf_tools import report

SETTLE = 5.0          # [s] as cpf_tools.monitor: worst errors are taken from this sim time on


class LoopError(RuntimeError):
    """The in-process protocol did something the lockstep cannot (a wait, a rejected state)."""


def initial_state(scn):
    """The sim node's initial state (cpf_sim.initial), without the hover imbalance."""
    params, state, hover, _ = _initial_state(scn)
    return params, state, hover


class Agent:
    """One agent as agent_node.py holds it: its model, AgentCore and AgentProtocol."""

    def __init__(self, spec, uid: int, comm, neighbors, graph):
        self.uid = uid
        self.model = agent_mission_from_spec(spec, uid, DDP_WINDOW)
        self.base_model, self.base_graph = self.model, graph
        self.team = TeamWatch(uid, DDP_WINDOW)
        m = self.model
        self.core = AgentCore(m.ref_fn, m.mass, m.drag, m.gains, m.gravity, m.gamma0)
        self.proto = AgentProtocol(uav_id=uid)
        self.proto.set_comm(comm)
        self.proto.set_model(m.speed, dict(zip(m.ids, (float(g) for g in spec.gamma0))), m.gains.k_eta, m.gains.k2,
                            from_start=spec.ground is None)
        self.proto.set_neighbors(neighbors)
        self.proto.set_ready(True)
        self.last = None            # the last Answer

    @property
    def gamma(self) -> float:
        return self.core.gamma

    @property
    def gamma_dot(self) -> float:
        return self.core.gamma_dot


class ClosedLoop:
    """Sim + N agents in one process, stepping in lockstep. ``comm``: overrides of the scenario's
    comm: settings (cpf_core.comm.apply_overrides, as launch.sh --comm-* gives the mission; key
    ``outages``: the text of --comm-outage, cpf_core.comm.outages_from_text);
    ``duration`` [s sim]: when the run ends (its last state is flagged finished, as the sim's
    --duration; None: the scenario's); ``faults``: a tuple of cpf_core.faults.Fault instead of the
    scenario's (as the sim's ``faults`` parameter)."""

    def __init__(self, n: int | None = None, scenario: str | None = None, comm: dict | None = None,
                 duration: float | None = None, faults=None):
        scn = load_scenario(scenario, uav_count=n)
        self.scn = scn
        self.params, self.state, hover = initial_state(scn)
        P = self.params
        self.n = P.n_uav
        self.dt = P.dt
        self.dyn = Dynamics(P)
        self.gate = CommandGate(self.n, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=hover,
                                latency=scn.latency_steps)
        # external forces of the scenario's disturbance: section, held over each step (as sim_node)
        self.disturbance = scn.disturbance if scn.disturbance is not None else no_disturbance(self.n)
        self.external = self.disturbance.forces(self.state.t)
        self.info = self.dyn.evaluate(self.state, self.gate.commands(), self.external)
        self.saturated = np.zeros(len(self.info.saturated), dtype=bool)
        self.counted = (0, 0, 0)
        self.age = self.gate.age.copy()
        self.codec = cdr.SystemStateCodec()
        self.ids = np.arange(1, self.n + 1)
        dur = scn.duration if duration is None else float(duration)
        self.end_step = max(1, int(math.ceil(dur / self.dt - 1e-9)))
        spec = MissionSpec.from_scenario(scn)          # what the Mission message carries
        comm = dict(comm or {})
        outages = comm.pop('outages', '')
        self.comm = apply_overrides(spec.comm, comm)
        if outages:
            self.comm = self.comm.replace(outages=outages_from_text(outages, scn.ids))
        graph = graph_from_spec(scn.graph, scn.ids)
        self.neighbors = {int(i): [int(j) for j in graph.neighbors(i)] for i in spec.ids}
        self.agents = [Agent(spec, int(uid), self.comm, self.neighbors[int(uid)], graph) for uid in spec.ids]
        # vehicle faults (cpf_sim.faults), as sim_node; the sim's stale flags (cpf_sim.protocol, lockstep)
        self.faults = FaultKeeper(self.n, self.dt, [u.failsafe_timeout for u in scn.uavs],
                                  [u.failsafe_climb for u in scn.uavs], P.mass, P.gravity,
                                  scn.faults if faults is None else faults)
        self.gate.released = self.faults.released
        self.proto = SimProtocol(self.n, False, self.dt)
        self.state, self.info = self.faults.apply(self.dyn, self.state, self.info, self.gate.commands(), self.external)
        self.by_id = {a.uid: a for a in self.agents}
        self.gamma_end = float(spec.gamma_end)
        self.dt_ns = int(round(self.dt * 1e9))
        self.broadcasts = {a.uid: {} for a in self.agents}   # uid -> {tag: (stamp_ns, gamma, gamma_dot)}
        self.gammas_sent = 0
        for a in self.agents:                         # on the mission: gamma0 tagged 0, stamped 0
            self._broadcast(a, 0)
        # metrics, as cpf_tools.monitor computes them
        self.coord_now = math.nan
        self.worst_coord = 0.0
        self.worst_path = 0.0
        self.path_now = 0.0
        self.tension_sum = float(np.sum(self.info.tension))
        self.tension_n = self.n
        self.max_residual = float(self.info.max_residual)
        self.t_phys = self.t_agents = 0.0

    def _broadcast(self, a: Agent, stamp_ns: int) -> None:
        """agent_node._publish_gamma: the own gamma tagged own_step, to every neighbour at once."""
        g, gd, tag = float(a.core.gamma), float(a.core.gamma_dot), a.proto.own_step
        a.proto.broadcast(stamp_ns * 1e-9, g, gd, tag)
        self.broadcasts[a.uid].setdefault(tag, (stamp_ns, g, gd))
        for j in a.proto.neighbors:
            self._deliver(self.by_id[j], a.uid, tag, stamp_ns, g, gd)

    def _deliver(self, b: Agent, uid: int, tag: int, stamp_ns: int, g: float, gd: float) -> None:
        if b.team.gone:
            return                        # agent_node._on_gamma: a dead or departed agent listens no more
        reason, d = b.proto.offer_gamma(uid, uid, tag, g, gd, stamp_ns * 1e-9)
        if reason or d.action == ANSWER:
            raise LoopError(f'UAV {b.uid} took the gamma of UAV {uid} tagged {tag} as {reason or d.action}')

    def _replay(self, b: Agent, j: int) -> None:
        """A new neighbour j of agent b (a re-plan): b gets j's newest broadcasts, as DDS gives a new
        subscription the transient_local history (cpf_core.ros.qos.GAMMA_SUB_QOS keeps 10)."""
        from cpf_core.comm import GAMMA_SUB_DEPTH
        sent = self.broadcasts[j]
        for tag in sorted(sent)[-GAMMA_SUB_DEPTH:]:
            self._deliver(b, j, tag, *sent[tag])

    def state_bytes(self) -> bytes:
        s = self.state
        return state_message(self.codec, stamp_ns=s.step * self.dt_ns, state=s, info=self.info,
                             gamma_step=self.gate.gamma_step,
                             dt=self.dt, realtime=False, ids=self.ids, stale=self.proto.stale,
                             saturated=self.saturated, counted=self.counted, stale_commands=self.proto.stale_commands,
                             finished=s.step >= self.end_step, external=self.external,
                             latency=self.gate.latency, age=self.age, faults=self.faults.fields(),
                             rejected_faults=self.faults.rejected)

    def answer_all(self) -> float:
        """Every agent answers the current state (as its node would: check, offer, answer, command,
        broadcast); returns the largest path-following error [m]."""
        s, gate = self.state, self.gate
        k = s.step
        msg = self.codec.decode(self.state_bytes())
        path_err = 0.0
        for a in self.agents:
            problem = a.proto.check_state(msg)
            if problem:
                raise LoopError(f'UAV {a.uid} rejected state {k}: {problem}')
            if self._team(a, msg):
                continue                  # dead, or left the team: silent (the sim does not wait)
            d = a.proto.offer_state(msg)
            if d.republish:
                self._broadcast(a, msg.stamp_ns)
            if d.action == WAIT:          # a gamma that will never come (all that exist have): the timeout
                d = a.proto.timeout()
            if d.action != ANSWER:
                raise LoopError(f'UAV {a.uid} did not answer state {k} at once: {d.action}')
            a.last = ans = answer(a.proto, a.core, a.model, msg, d.stale)
            v = gate.offer(a.uid, k, ans.force, ans.yaw_rate, ans.reply.gamma_tag)
            if not v.accepted:
                raise LoopError(f'the gate rejected the command of UAV {a.uid} for step {k}: {v.reason}')
            if ans.reply.broadcast:
                self._broadcast(a, ans.reply.next_ns)
            path_err = max(path_err, float(np.linalg.norm(ans.result.output.z1)))
        return path_err

    def _team(self, a: Agent, msg) -> bool:
        """agent_node._on_team: what the state says of the team; True if agent a is out of it."""
        ev = a.team.check(msg, a.core.gamma, a.base_model, a.base_graph)
        if ev is not None and ev.kind == REPLAN:
            a.model = ev.model
            a.core.ref_fn = ev.model.ref_fn
            _, added = a.proto.set_neighbors(list(ev.neighbors))
            for j in added:
                self._replay(a, j)
        return bool(a.team.gone)

    def finish(self) -> None:
        """The agents answer the last state of the run (hover, a last broadcast), as the nodes do."""
        self.answer_all()

    def step(self):
        """One lockstep step k -> k + 1: every agent answers the state of step k, then the physics."""
        s, gate = self.state, self.gate
        k = s.step
        t0 = time.perf_counter()
        path_err = self.answer_all()
        t1 = time.perf_counter()
        stale = self.proto.stale_for_step(gate, k)        # as sim_node._advance
        self.proto.mark_stale(stale)
        self.faults.note_stale(stale)
        commands = self.faults.override(s, gate.in_force(k))
        self.state, self.info = self.dyn.step(s, commands, external=self.external)
        self.state, self.info = self.faults.apply(self.dyn, self.state, self.info, commands, self.external)
        self.faults.take_log()
        self.saturated = self.info.saturated | gate.saturated_now
        self.counted = (gate.rejected, gate.saturated, gate.late)
        self.age = gate.age.copy()
        self.external = self.disturbance.forces(self.state.t)
        gate.advance(self.state.step)
        t2 = time.perf_counter()
        self.t_agents += t1 - t0
        self.t_phys += t2 - t1
        # metrics: gamma after the step (stamp t + dt), status of step k (stamp t)
        t = k * self.dt
        g = [a.gamma for a in self.agents if not a.team.gone]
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
            'gamma_messages_per_s': round(sum(len(b) for b in self.broadcasts.values()) / self.n / sim, 3),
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

"""The sim's closed-loop step, written once (pure: no rclpy, no DDS).

``SimEngine`` owns what a step of the sim is: the command gate (cpf_sim.commands), the physics
(cpf_sim.dynamics), the vehicle faults (cpf_sim.faults), the outside forces (pushes and the
air's drag, cpf_sim.outside), the counters, and the lockstep/realtime protocol (cpf_sim.protocol). It takes
command bytes (``offer_command``), advances one step (``advance``) and gives state bytes
(``state_bytes``). The node (sim_node.py) is its I/O shell: subscriptions, timers, the service,
logs and markers; the single-process loop (cpf_tools.single_process) wires it to the agents by
direct calls. Both therefore make the same states, byte for byte.

The step from state k (``advance``):

1. which UAVs' commands are held for the step (``SimProtocol.stale_for_step``), booked;
2. the commands in force for step k (each UAV's for state k - its latency), with a released
   vehicle's failsafe instead (``FaultKeeper.override``);
3. the physics step, with the outside forces held over the step from its start;
4. the faults due at the new state's time (``FaultKeeper.apply``);
5. the counters of the commands that made the new state, the outside forces from it, and the
   gate's move to the next step.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cpf_core import cdr
from cpf_core.faults import FAULT_AGENT_DIES, faults_from_text
from cpf_core.throttle import ERROR, INFO, WARNING

from .commands import CommandGate
from .dynamics import Dynamics
from .faults import FaultKeeper
from .initial import initial_state
from .outside import OutsideForces
from .protocol import RunSettings, SimProtocol, command_topic_problem, state_message


@dataclass(frozen=True)
class Offered:
    """What became of one command's bytes (``SimEngine.offer_command``); ``log``: (severity, key,
    text) to log (throttled by key), or None."""
    accepted: bool
    reason: str                      # why it was rejected ('' if accepted)
    uid: int = 0                     # the command's uav_id (0: undecodable)
    step: int = -1                   # the state it answers
    values: tuple = ()               # (fx, fy, fz [N, ned], yaw_rate [rad/s])
    saturated: bool = False          # accepted, but clipped to a limit
    error: str = ''                  # the decoder's message of a malformed command
    topic_problem: bool = False      # rejected for naming another UAV than its topic's
    log: tuple | None = None


@dataclass(frozen=True)
class Advanced:
    """What one step did (``SimEngine.advance``); ``logs``: [(severity, key or None, text)]."""
    ok: bool                         # False: the physics refused the commands (nothing changed)
    error: str = ''
    diverged: bool = False           # the new state is not finite: the run must stop
    stale_begins: list = field(default_factory=list)   # ids 1..N whose episode of held commands begins
    stale_ends: list = field(default_factory=list)     # ids 1..N that answer again
    fault_lines: list = field(default_factory=list)    # what the faults did (FaultKeeper.take_log)
    logs: list = field(default_factory=list)


class SimEngine:
    """The sim of one scenario (cpf_core.scenario.Scenario). ``latency``: steps per UAV (None: the
    scenario's); ``faults``: a tuple of cpf_core.faults.Fault or their text `UAV:KIND:TIME,...`
    (None or '': the scenario's); ``failsafe_timeout`` [s sim] for every UAV (None: the scenario's
    per UAV); ``policy``: the realtime_policy; ``t_start`` [s wall] when the node came up."""

    def __init__(self, scn, *, realtime: bool = False, latency=None, faults=None, failsafe_timeout=None,
                 policy: str = 'pace', min_subscribers: int = 0, t_start: float = 0.0):
        self.scenario = scn
        self.realtime = bool(realtime)
        self.params, state, hover, self.imbalance = initial_state(scn)   # SetupError with the reason
        P = self.params
        self.n = n = P.n_uav
        self.dt = P.dt
        self.dt_ns = int(round(P.dt * 1e9))
        self.ids = np.arange(1, n + 1)
        self.dyn = Dynamics(P)
        self.gate = CommandGate(n, P.max_thrust, P.max_tilt, P.max_yaw_rate, initial_force=hover,
                                realtime=self.realtime, latency=scn.latency_steps if latency is None else latency)
        self.proto = SimProtocol(n, self.realtime, P.dt, min_subscribers=min_subscribers, t_start=t_start,
                                 policy=policy)
        if isinstance(faults, str):
            faults = faults_from_text(faults, n) if faults else None
        timeout = [u.failsafe_timeout for u in scn.uavs] if failsafe_timeout is None else failsafe_timeout
        self.faults = FaultKeeper(n, P.dt, timeout, [u.failsafe_climb for u in scn.uavs], P.mass, P.gravity,
                                  scn.faults if faults is None else faults)
        self.gate.released = self.faults.released      # released hooks: not waited for (cpf_sim.faults)
        # the outside forces (cpf_sim.outside), held over each step from its start
        self.air = OutsideForces(scn, P)
        self.outside = self.air.at(state)
        self.info = self.dyn.evaluate(state, self.gate.commands(), self.outside.forces)
        self.state, self.info = self.faults.apply(self.dyn, state, self.info, self.gate.commands(),
                                                  self.outside.forces)
        self.outside = self.air.at(self.state)
        # what the current state was made with (none for step 0), so that a republished state is the
        # same message whatever commands came in meanwhile
        self.saturated = np.zeros(len(self.info.saturated), dtype=bool)
        self.counted = (0, 0, 0)            # (rejected, saturated, late) commands
        self.age = self.gate.age.copy()     # [steps] command_age
        self.paced = 0                      # paced_steps
        self.gamma_step = self.gate.gamma_step.copy()   # each UAV's newest gamma tag
        self.finished = False               # the current state is the last of the run
        self.codec = cdr.SystemStateCodec()
        self.configure(RunSettings(duration=scn.duration, lockstep_timeout=scn.lockstep_timeout,
                                   startup_timeout=scn.startup_timeout, clock_rate=0.0))

    def configure(self, settings: RunSettings) -> None:
        """The run's settings in force (cpf_sim.protocol.run_settings)."""
        self.proto.configure(settings)

    # ------------------------------------------------------------------ commands
    def offer_command(self, raw: bytes, topic_id: int) -> Offered:
        """A serialised ForceCommand from /uav<topic_id>/cmd: decoded, checked and, if it is usable,
        held by the gate for its step. Every rejection is counted (SystemState.rejected_commands)."""
        try:
            _, (_, _, uid, step, fx, fy, fz, yaw_rate, gamma_step) = cdr.FORCE_COMMAND_CODEC.decode(raw)
        except cdr.CdrError as e:
            self.gate.reject('malformed')
            return Offered(False, 'malformed', error=str(e), log=(WARNING, ('reject', 'malformed'),
                                                                    f'rejected command on /uav{topic_id}/cmd: {e}'))
        values = (fx, fy, fz, yaw_rate)
        reason = command_topic_problem(uid, topic_id, self.n)
        if reason:
            self.gate.reject(reason)
            return Offered(False, reason, uid, step, values, topic_problem=True, log=(
                WARNING, ('reject', reason), f'rejected command on /uav{topic_id}/cmd (uav_id {uid}, step {step}): {reason}'))
        expected = self.gate.expected_step
        v = self.gate.offer(uid, step, (fx, fy, fz), yaw_rate, gamma_step)
        if not v.accepted:
            return Offered(False, v.reason, uid, step, values, log=(
                WARNING, ('reject', v.reason), f'rejected command of UAV {uid} for step {step} (waiting for step '
                                               f'{expected}): {v.reason}'))
        log = None if not v.saturated else (INFO, ('saturated', uid), f'command of UAV {uid} saturated (thrust, '
                                            f'yaw-rate or tilt limit): {fx:.3g}, {fy:.3g}, {fz:.3g} N, r {yaw_rate:.3g}')
        return Offered(True, '', uid, step, values, saturated=bool(v.saturated), log=log)

    # ------------------------------------------------------------------ stepping
    def advance(self) -> Advanced:
        """Integrate one step with the commands in force (the module doc's sequence)."""
        gate, k = self.gate, self.state.step
        stale = self.proto.stale_for_step(gate, k)
        begins, ends = self.proto.mark_stale(stale)
        self.faults.note_stale(stale)
        try:
            commands = self.faults.override(self.state, gate.in_force(k))
            state, info = self.dyn.step(self.state, commands, external=self.outside.forces)
            self.state, self.info = self.faults.apply(self.dyn, state, info, commands, self.outside.forces)
        except ValueError as e:                     # cannot happen: the gate checked every command
            return Advanced(False, str(e), stale_begins=begins, stale_ends=ends, logs=self._stale_logs(k, begins, ends))
        self.saturated = self.info.saturated | gate.saturated_now
        self.counted = (gate.rejected, gate.saturated, gate.late)
        self.age = gate.age.copy()
        self.paced = self.proto.paced_steps
        self.outside = self.air.at(self.state)
        lines = self.faults.take_log()
        if not np.all(np.isfinite(self.state.x)):
            return Advanced(True, diverged=True, stale_begins=begins, stale_ends=ends, fault_lines=lines,
                            logs=self._stale_logs(k, begins, ends))
        gate.advance(self.state.step)
        self.gamma_step = gate.gamma_step.copy()
        self.finished = self.proto.is_last(self.state.step)
        return Advanced(True, stale_begins=begins, stale_ends=ends, fault_lines=lines,
                        logs=self._step_logs(k, begins, ends, lines))

    def _stale_logs(self, k: int, begins, ends) -> list:
        logs = [(WARNING, None, f'UAV {i}: no command for step {k} within {self.proto.timeout_of(k):g} s; holding '
                                f'its last command (marked stale until it answers again)') for i in begins]
        return logs + [(INFO, None, f'UAV {i} answers again (step {k})') for i in ends]

    def _step_logs(self, k: int, begins, ends, fault_lines) -> list:
        s, info = self.state, self.info
        logs = self._stale_logs(k, begins, ends)
        logs += [(INFO, ('wire', i), f'wire of UAV {i + 1} {"taut again" if taut else "slack"} at t = {t:.4f} s '
                                     f'(transitions so far: {s.slack_transitions})') for (t, i, taut) in info.transitions]
        if info.model_break:
            logs.append((WARNING, 'model_break', f'step {s.step} (t = {s.t:.3f} s) is outside the model: '
                                                 f'{info.model_break} ({s.model_breaks} such steps so far; '
                                                 f'SystemState.model_breaks)'))
        return logs + [(ERROR, None, line) for line in fault_lines]

    def duration_text(self) -> str:
        p = self.proto
        return 'forever' if p.end_step == 0 else f'{p.duration:g} s ({p.end_step} steps)'

    def start_log(self) -> list:
        """What the sim says when it comes up: its run, and a first pose that cannot hold the load at rest."""
        scn, P = self.scenario, self.params
        logs = [(INFO, None, f'sim {scn.name!r}: {self.n} UAVs, dt {P.dt:g} s, '
                             f'{"realtime" if self.realtime else "lockstep"}, duration {self.duration_text()}, '
                             f'lockstep_timeout {self.proto.lockstep_timeout:g} s; hover tensions '
                             f'{np.round(self.info.tension, 4).tolist()} N (scenario {scn.source or "built-in"})')]
        if self.imbalance > 1e-9:
            logs.insert(0, (WARNING, None, f'the first pose cannot hold the load exactly at rest: {self.imbalance:.3g} N '
                                           f'unbalanced (least-squares tensions); the load starts with '
                                           f'{self.imbalance / scn.load_mass:.3g} m/s^2'))
        return logs

    def request_fault(self, uav, kind: str, at: float) -> tuple[str, str]:
        """/cpf/inject_fault: schedule a fault, or refuse it (counted); (why refused or '', the log line)."""
        why = self.faults.request(uav, kind, at, self.state.t)
        if why:
            return why, (f'fault request refused (UAV {uav}, {kind!r}, at {at:g} s): {why} '
                         f'({self.faults.rejected} refused so far)')
        f = [f for f in self.faults.scheduled if f.uav == uav][0]
        return '', f'fault scheduled: UAV {f.uav} {f.kind} at t = {f.at:g} s (now {self.state.t:.2f} s)'

    def late_report(self) -> str:
        """realtime_policy stop: which command is late, and by how much."""
        k, gate = self.state.step, self.gate
        late = self.proto.late_uavs(gate)
        owed = {i: k - int(gate.latency[i - 1]) for i in late}
        return (f'realtime is late at step {k} (t = {self.state.t:.3f} s): no command yet from UAV(s) '
                + ', '.join(f'{i} for state {owed[i]} (newest: state {int(gate.last_step[i - 1])})' for i in late)
                + '; this machine cannot keep up with these latencies (realtime_policy stop). Ending the run: '
                'use realtime_policy pace (the default) to slow the clock instead, or more latency_steps')

    def end_report(self) -> str:
        """The run's counters, said at its end."""
        s, gate, proto = self.state, self.gate, self.proto
        return (f'end of the run at t = {s.t:.3f} s (step {s.step}); rejected {gate.rejected} {dict(gate.by_reason)}, '
                f'saturated {gate.saturated}, stale {proto.stale_commands}, late {gate.late}, paced steps '
                f'{proto.paced_steps}, slack transitions {s.slack_transitions}, model breaks {s.model_breaks}, hooks '
                f'released {[int(i) + 1 for i in np.nonzero(self.faults.released)[0]]}, fault requests refused '
                f'{self.faults.rejected}')

    def gone(self, alive) -> np.ndarray:
        """(N,) bool: whose agent is gone, from whose command publisher is ``alive`` (N,) bool (DDS
        liveliness, the node's) and the ``agent_dies`` faults (an agent that died answers no more)."""
        return ~np.asarray(alive, dtype=bool) | (self.faults.fault == FAULT_AGENT_DIES)

    def finish_now(self) -> None:
        """The current state is the run's last (realtime_policy stop)."""
        self.finished = True

    # ------------------------------------------------------------------ state
    @property
    def stamp_ns(self) -> int:
        """[ns sim] of the current state."""
        return self.state.step * self.dt_ns

    def state_bytes(self) -> bytes:
        """The serialised SystemState of the current state (cpf_sim.protocol.state_message)."""
        return state_message(self.codec, stamp_ns=self.stamp_ns, state=self.state, info=self.info,
                             gamma_step=self.gamma_step, dt=self.dt, realtime=self.realtime, ids=self.ids,
                             stale=self.proto.stale, saturated=self.saturated, counted=self.counted,
                             stale_commands=self.proto.stale_commands, finished=self.finished,
                             outside=self.outside, latency=self.gate.latency, age=self.age,
                             paced_steps=self.paced, faults=self.faults.fields(), rejected_faults=self.faults.rejected)

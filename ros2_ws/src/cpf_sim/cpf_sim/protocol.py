"""The sim's side of the lockstep protocol, as a pure state machine (no rclpy, no DDS).

The protocol is described in docs/architecture.md ("Lockstep protocol"). The node
(sim_node.py) feeds it the events it sees (a command accepted by the CommandGate, a
housekeeping tick with the wall time) and does what it answers:

* ``START``: every UAV has answered step 0 once (and, with ``min_subscribers``, /cpf/state has
  that many subscriptions): leave step 0. ``START_TIMED_OUT``: startup_timeout passed first and
  every silent UAV's agent is *gone* (below): the silent UAVs are held with their hover command.
  ``START_LATE``: startup_timeout has passed, but a silent UAV's agent is alive (its first command
  is only late, e.g. over a slow link): keep waiting for it, as a step waits (the node warns,
  naming it). ``START_UNSUBSCRIBED``: every UAV answered but the subscriptions did not come
  within startup_timeout; start anyway.
* ``REPUBLISH``: before the start, republish step 0 every STARTUP_REPUBLISH s, so that a node
  that missed it (late discovery) gets it, once every reader has acknowledged the last copy
  (``acked``): on a slow link a reliable writer resends every unacknowledged copy, and copies
  piled up faster than the link drains them (a 250 kbit/s link, discovery still half done) were
  resent thousands of times a second and never got through. A reader that has not acknowledged
  does not stop the republication for good, though: a /cpf/state reader that the writer matched
  after the last copy gets no copy (volatile), so whenever more readers are matched than at the
  last copy (``subscriptions``) step 0 goes out again after STARTUP_REPUBLISH, acknowledged or
  not; and every STARTUP_REPUBLISH_UNACKED s it goes out while fewer than MAX_UNACKED_COPIES
  copies have gone out since everything was last acknowledged, then every
  STARTUP_REPUBLISH_BACKOFF s. So the unacknowledged copies pile up slowly (MAX_UNACKED_COPIES,
  then one per STARTUP_REPUBLISH_BACKOFF, plus one per newly matched reader), a reader that never
  acknowledges (its side of discovery still half done) cannot keep step 0 from the others, and
  a reader that missed every copy (matched and unmatched between two ticks) still gets one.
* ``ADVANCE``: integrate one step with the commands in force. In lockstep, as soon as every
  UAV has answered the step (a UAV already in a stale episode is not waited for again), or when
  lockstep_timeout has passed since the step was published and every UAV still missing is
  *gone*: its agent's process died or its node left (the node knows it from DDS liveliness,
  cpf_core.ros.qos.LIVELINESS_LEASE), or its agent died by an ``agent_dies`` fault. A UAV that is
  only late is waited for (``LATE``: the node warns, naming it), so a slow agent slows the
  run and never changes it: the gate holds a command, and the failsafe counts, only for a gone
  agent. In realtime the node's timer ticks
  at the physics rate, and what a tick does when a command is late is the ``realtime_policy``:

  - ``pace`` (the default): the step from k integrates each UAV's command for state k - d
    (d: its ``command_latency``, cpf_sim.commands); a tick at which one of them has not
    arrived waits for it (the step starts when it comes: the sim's clock slows, as simulators
    run below real time), counted once per step in ``paced_steps``; after lockstep_timeout the
    missing command is held (stale) and that UAV is not waited for again until it answers.
    So no command ever acts later than its latency, whatever the machine (a UAV that skipped
    a state has its newer command act early instead, cpf_sim.commands), at RTF <= 1. A UAV held
    stale is waited for again as soon as it answers anything.
  - ``stop``: the same, but the first late command ends the run (``STOP_LATE``; the node says
    which UAV and by how much, and exits with code 4).
  - ``hold``: every tick advances with the newest command of each UAV, however old (the
    behaviour before pacing: for comparison only, it integrates stale commands); a command
    older than lockstep_timeout is stale.

``stale_for_step`` is the set of UAVs whose command is held for the step (lockstep: not
answered; realtime: none accepted within lockstep_timeout); ``mark_stale`` books it and says
whose episode of silence begins or ends, for the node's one warning per episode.

The run's settings (``run_settings``: the node's parameters with the scenario's values where
they say "< 0: the scenario's") decide when the run ends (``is_last``) and on which steps
``/clock`` goes out (``clock_due``); ``command_topic_problem`` says why a command on
``/uav<i>/cmd`` names another UAV.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from cpf_core.throttle import WARNING

STARTUP_REPUBLISH = 0.5       # [s wall] period of the step-0 republication (every copy acknowledged, or a new reader)
STARTUP_REPUBLISH_UNACKED = 2.0  # [s wall] its period while a reader has not acknowledged the last copy
MAX_UNACKED_COPIES = 3        # [count] copies republished at that period, without a new reader, since everything was acknowledged
STARTUP_REPUBLISH_BACKOFF = 10.0  # [s wall] ... and then the period, for good: a start-up is never left without a copy

NOTHING = ''
START = 'start'
START_TIMED_OUT = 'start_timed_out'
START_UNSUBSCRIBED = 'start_unsubscribed'
REPUBLISH = 'republish'
ADVANCE = 'advance'
STOP_LATE = 'stop_late'
LATE = 'late'                 # lockstep: lockstep_timeout has passed, and a UAV that is not gone is still missing
START_LATE = 'start_late'     # startup_timeout has passed, and a UAV that is not gone has not answered step 0

REALTIME_POLICIES = ('pace', 'stop', 'hold')


@dataclass(frozen=True)
class RunSettings:
    duration: float                  # [s sim]; 0: forever
    lockstep_timeout: float          # [s wall]
    startup_timeout: float           # [s wall]
    clock_rate: float                # [Hz of sim time]; 0: /clock on every step


def run_settings(values: dict, duration: float, lockstep_timeout: float, startup_timeout: float) -> RunSettings:
    """The sim's parameters (validated: cpf_sim.node_params.PARAMETERS) with the scenario's
    duration and timeouts where a parameter is < 0."""
    def own(name, scenario):
        return scenario if values[name] < 0 else float(values[name])
    return RunSettings(duration=own('duration', duration),
                       lockstep_timeout=own('lockstep_timeout', lockstep_timeout),
                       startup_timeout=own('startup_timeout', startup_timeout),
                       clock_rate=float(values['clock_rate']))


def command_topic_problem(uid: int, topic_id: int, n: int) -> str:
    """Why a command with uav_id ``uid`` on /uav<topic_id>/cmd is rejected ('' if it is not)."""
    if uid == topic_id:
        return ''
    return 'unknown uav_id' if not 1 <= uid <= n else 'uav_id mismatch'


@dataclass
class SimProtocol:
    n: int
    realtime: bool
    dt: float                        # [s sim] physics step
    startup_timeout: float = math.inf  # [s wall] (configure)
    lockstep_timeout: float = math.inf  # [s wall] (configure)
    min_subscribers: int = 0
    t_start: float = 0.0             # [s wall] when the node came up
    started: bool = False
    stale: np.ndarray = None         # (N,) bool: the command in force for the current step is held
    stale_warned: np.ndarray = None  # (N,) bool: in an episode of silence (warned once)
    stale_commands: int = 0          # [count] UAV-steps integrated with a held command
    paced_steps: int = 0             # [count] realtime: steps started late, waiting for a due command
    policy: str = 'pace'             # realtime_policy (module doc)
    waiting_since: float | None = None  # [s wall] realtime: the tick since which the step waits
    silent_at: np.ndarray = None     # (N,) realtime: each UAV's newest answered state when its stale episode began
    duration: float = 0.0            # [s sim] of the run; 0: forever (configure)
    end_step: int = 0                # the last step of the run; 0: none (configure)
    clock_every: int = 1             # /clock on every clock_every-th step (configure)
    copy_readers: int = 0            # start-up: /cpf/state's matched readers at the last copy of step 0 (fewest since)
    unacked_copies: int = 0          # start-up: copies republished since every reader last acknowledged

    def __post_init__(self):
        self.stale = np.zeros(self.n, dtype=bool) if self.stale is None else self.stale
        self.stale_warned = np.zeros(self.n, dtype=bool) if self.stale_warned is None else self.stale_warned
        self.silent_at = np.full(self.n, -2, dtype=np.int64) if self.silent_at is None else self.silent_at

    def configure(self, r: RunSettings) -> None:
        """The run's settings in force (at start, and whenever a parameter changes)."""
        self.duration, self.lockstep_timeout, self.startup_timeout = r.duration, r.lockstep_timeout, r.startup_timeout
        self.end_step = 0 if r.duration == 0 else max(1, int(math.ceil(r.duration / self.dt - 1e-9)))
        # a rate above the physics rate: every step
        self.clock_every = 1 if r.clock_rate <= 0.0 else max(1, int(round(1.0 / (r.clock_rate * self.dt))))

    def is_last(self, step: int) -> bool:
        """Whether ``step`` ends the run (SystemState.finished)."""
        return bool(self.end_step) and step >= self.end_step

    def clock_due(self, step: int) -> bool:
        """Whether /clock goes out with the state of ``step``: every clock_every-th step, and
        always before the start (step 0, republished) and on the last step."""
        return step % self.clock_every == 0 or not self.started or self.is_last(step)

    def _subscribed(self, subscriptions: int) -> bool:
        return self.min_subscribers <= 0 or subscriptions >= self.min_subscribers

    # ------------------------------------------------------------------ events
    def on_command(self, gate, subscriptions: int) -> str:
        """After the gate accepted a command: START, ADVANCE or NOTHING."""
        if not self.started:
            return START if gate.all_ever() and self._subscribed(subscriptions) else NOTHING
        if not self.realtime and bool((gate.answered | self.stale | gate.released).all()):
            return ADVANCE
        if self.realtime and self.waiting_since is not None and self._all_due(gate):
            return ADVANCE                       # pace: the late command came; the step starts now
        return NOTHING

    def _excused(self, gate) -> np.ndarray:
        """(N,) bool, realtime: in a stale episode and silent since it began (not waited for). A
        UAV that answers anything again is waited for again: a slow agent is paced, not dropped."""
        return self.stale & (gate.last_step <= self.silent_at)

    def _all_due(self, gate) -> bool:
        """Realtime: every UAV's command for the current step has arrived (or it is silent in a
        stale episode, and not waited for)."""
        return bool((gate.due(gate.expected_step) | self._excused(gate)).all())

    def on_realtime_tick(self, gate, now: float) -> str:
        """A tick of the realtime timer at wall time ``now``: ADVANCE, STOP_LATE or NOTHING (wait)."""
        if self.policy == 'hold' or self._all_due(gate):
            return ADVANCE
        if self.policy == 'stop':
            return STOP_LATE
        if self.waiting_since is None:
            self.waiting_since = now
            self.paced_steps += 1
            return NOTHING
        return ADVANCE if now - self.waiting_since > self.lockstep_timeout else NOTHING

    def late_uavs(self, gate) -> list:
        """Ids (1..N) whose command for the current step has not arrived."""
        return [int(i) + 1 for i in np.nonzero(~(gate.due(gate.expected_step) | self._excused(gate)))[0]]

    def late_alive(self, gate, gone) -> list:
        """Lockstep: ids (1..N) of the UAVs missing for the current step that are not gone."""
        waiting = ~gate.answered & ~gate.released & ~self.stale
        if gone is not None:
            waiting &= ~np.asarray(gone, dtype=bool)
        return [int(i) + 1 for i in np.nonzero(waiting)[0]]

    def silent_alive(self, gate, gone) -> list:
        """Before the start: ids (1..N) of the UAVs that have never answered and are not gone."""
        waiting = ~gate.ever
        if gone is not None:
            waiting &= ~np.asarray(gone, dtype=bool)
        return [int(i) + 1 for i in np.nonzero(waiting)[0]]

    def on_tick(self, gate, now: float, t_published: float, subscriptions: int, gone=None, acked=True) -> str:
        """A housekeeping tick at wall time ``now``; the current state was published at t_published.
        ``gone`` (N,) bool: whose agent is gone (the module doc); None: every missing one is.
        ``acked``: every reader of the states has acknowledged the last one; ``subscriptions``: the
        matched readers of the states (START, REPUBLISH: the module doc)."""
        if self.started and self.realtime:
            return NOTHING
        if not self.started:
            if gate.all_ever() and self._subscribed(subscriptions):
                return START
            if now - self.t_start > self.startup_timeout:
                if gate.all_ever():
                    return START_UNSUBSCRIBED
                if gone is None or not self.silent_alive(gate, gone):
                    return START_TIMED_OUT
            if self._republish_due(now - t_published, subscriptions, acked):
                return REPUBLISH
            if now - self.t_start > self.startup_timeout:
                return START_LATE
            return NOTHING
        if now - t_published > self.lockstep_timeout and not gate.all_answered():
            return LATE if gone is not None and self.late_alive(gate, gone) else ADVANCE
        return NOTHING

    def _republish_due(self, since: float, subscriptions: int, acked: bool) -> bool:
        """Before the start: whether step 0 goes out again, ``since`` s after the last copy (the
        module doc, REPUBLISH); books the copy if it does."""
        if acked:
            self.unacked_copies = 0
        self.copy_readers = min(self.copy_readers, subscriptions)     # a reader left: one that comes is new
        if since < STARTUP_REPUBLISH:
            return False
        new_reader = subscriptions > self.copy_readers
        period = STARTUP_REPUBLISH_UNACKED if self.unacked_copies < MAX_UNACKED_COPIES else STARTUP_REPUBLISH_BACKOFF
        if not (acked or new_reader or since >= period):
            return False
        if not (acked or new_reader):
            self.unacked_copies += 1
        self.copy_readers = subscriptions
        return True

    def late_line(self, action: str, gate, gone, step: int, now: float, t_published: float) -> tuple:
        """The warning for LATE or START_LATE: (severity, throttle key, text), naming whom the sim waits for."""
        if action == START_LATE:
            return (WARNING, 'start_late', f'start-up: no command yet from UAV(s) {self.silent_alive(gate, gone)} '
                                           f'after {now - self.t_start:.1f} s (startup_timeout '
                                           f'{self.startup_timeout:g} s); waiting for them (their agents are '
                                           f'alive: a late agent is never held)')
        return (WARNING, 'late', f'step {step}: no command yet from UAV(s) {self.late_alive(gate, gone)} after '
                                 f'{now - t_published:.1f} s; waiting for them (their agents are alive: a late '
                                 f'agent slows the run, it is never held)')

    def start(self, gate, timed_out: bool) -> bool:
        """The node starts the run; returns whether it advances at once (lockstep, with every
        UAV's answer to step 0 in, or after the start-up timeout)."""
        self.started = True
        return not self.realtime and (timed_out or gate.all_answered())

    # ------------------------------------------------------------------ stale commands
    def stale_for_step(self, gate, step: int) -> np.ndarray:
        """Which UAVs' commands are held for the step from ``step`` (and resets the pace wait)."""
        self.waiting_since = None
        if self.realtime and self.policy == 'hold':
            lag = max(1, int(round(self.lockstep_timeout / self.dt)))
            return (~gate.ever | ((step - gate.last_step) > lag)) & ~gate.released
        if self.realtime:
            stale = ~gate.due(step)
            begins = stale & ~self.stale
            self.silent_at[begins] = gate.last_step[begins]
            return stale
        return ~gate.answered & ~gate.released

    def mark_stale(self, stale) -> tuple[list, list]:
        """Book the held commands of the step; returns (ids whose episode of silence begins,
        ids that answer again), ids 1..N."""
        self.stale = np.asarray(stale, dtype=bool).copy()
        self.stale_commands += int(np.count_nonzero(self.stale))
        begins = [int(i) + 1 for i in np.nonzero(self.stale & ~self.stale_warned)[0]]
        self.stale_warned |= self.stale
        ends = [int(i) + 1 for i in np.nonzero(self.stale_warned & ~self.stale)[0]]
        self.stale_warned &= self.stale
        return begins, ends

    def timeout_of(self, step: int) -> float:
        """[s wall] the timeout after which a command for ``step`` is held."""
        return self.startup_timeout if step == 0 else self.lockstep_timeout


def state_message(codec, *, stamp_ns: int, state, info, gamma_step, dt: float, realtime: bool, ids, stale,
                  saturated, counted, stale_commands: int, finished: bool, outside, latency, age,
                  paced_steps: int = 0, faults=None, rejected_faults: int = 0) -> bytes:
    """The serialised cpf_msgs/SystemState of a sim state (cpf_core.cdr.SystemStateCodec): what
    the sim node publishes, and what the single-process loop hands its agents, byte for byte.
    ``gamma_step``, ``age`` (each UAV's command_age) and ``counted`` ((rejected, saturated, late)
    commands) are as they were when the state was made, so that a republished state is the same message whatever commands came in since;
    ``outside``: its outside forces (cpf_sim.outside.Outside: the pushes, the wind and the drag at
    each body); ``faults``:
    (fault, released, released_at) per UAV (cpf_sim.faults.FaultKeeper.fields), None: none."""
    from cpf_core.cdr import MODE_LOCKSTEP, MODE_REALTIME
    from .state import rotation_to_quaternion
    s = state
    fault, released, released_at = faults if faults is not None else (None, None, None)
    n = len(ids)
    # ground contact: rows 0..N-1 the UAVs, row N the load (all False / 0 without a ground); a
    # rigid load's rows N.. are its box's corners: on the ground if one is, the forces and
    # events summed (a point mass has the one row N: the same numbers)
    events = s.contact_events
    ground = dict(on_ground=s.contact[:n], normal_force=info.normal_force[:n], contact_events=events[:n],
                  load_on_ground=bool(s.contact[n:].any()), load_sliding=bool(info.sliding[n:].any()),
                  load_normal_force=float(info.normal_force[n:].sum()),
                  load_friction_force=info.friction_force[n:].sum(axis=0),
                  load_contact_events=int(events[n:].sum()))
    return codec.encode(
        stamp_ns=stamp_ns, step=s.step, dt=dt, mode=MODE_REALTIME if realtime else MODE_LOCKSTEP,
        ids=ids, p=s.p, q=rotation_to_quaternion(s.R), v=s.v, w=s.w, cable_force=info.cable_force,
        tension=info.tension, residual=info.residual, thrust=info.thrust,
        commanded_force=info.commanded_force, taut=info.taut, stale=stale, saturated=saturated,
        load_p=s.pl, load_v=s.vl, load_a=info.load_acceleration,
        counters=(s.slack_transitions, counted[0], counted[1], stale_commands, counted[2], paced_steps,
                  s.model_breaks, rejected_faults, int(events.sum())),
        max_residual=info.max_residual, gamma_step=gamma_step, latency=latency, age=age, fault=fault,
        released=released, released_at=released_at, finished=finished, external_force=outside.pushes[0],
        load_external_force=outside.pushes[1], wind=outside.uav_wind, drag_force=outside.uav_drag,
        load_wind=outside.load_wind, load_drag_force=outside.load_drag, **_attitude(s), **ground)


def _attitude(state) -> dict:
    """LoadState.orientation and angular_velocity of a rigid load (cpf_sim.rigid); {} for a point
    mass (the codec's identity and 0)."""
    from .state import layout
    if state.x.shape[0] == layout(state.n).size:
        return {}
    return {'load_q': state.ql, 'load_w': state.wl}

"""The agent's side of the lockstep protocol, as a pure state machine (no rclpy, no DDS).

The protocol is described in docs/architecture.md ("Lockstep protocol"). This module decides,
for every input the node receives, what the node must do; the node (agent_node.py) only
decodes messages, calls these methods, runs the one-shot timer they ask for, computes the
command with AgentCore and publishes. So every case (a missing neighbour, a late gamma, a
superseded step, a timeout, a restart) is testable in one process.

Inputs and what they return:

* ``offer_state(state)`` -> :class:`Decision`: ``IGNORE`` (answered already, or the pending step
  again), ``WAIT_MISSION`` (kept pending until the mission and the graph are known), ``WAIT``
  (kept pending: arm the timer ``timeout``), or ``ANSWER`` (compute now, ``stale`` lists the
  neighbours whose gamma for the step is missing; ``joining``: a realtime late joiner waits for a
  neighbour's gamma first, see ``_join_waits``). ``republish`` asks the node to publish its
  gamma again (start-up republish of step 0, or a re-tag after a gap). Realtime: the states are
  answered in order, each with the gammas lockstep would use (``realtime_decided``): a state
  that comes while an older one waits is queued (IGNORE), and each input answers the oldest
  state once it can be; the run's last state is answered at once (docs/architecture.md,
  "Latency, and realtime mode").
* ``offer_gamma(j, uid, step, gamma, gamma_dot, t)`` -> ``(reason, decision)``: reason '' if the
  gamma was taken, else why it was ignored (counted in ``ignored_gammas``); decision ANSWER if
  it completed the pending step.
* ``timeout()`` -> ANSWER with the missing neighbours stale. Those neighbours are then *silent*:
  they are not waited for again until a gamma of theirs arrives, so a dead agent costs its
  neighbours one timeout, not one per step; it stays flagged stale on every step it misses.
* ``reply(state, stale, gamma)`` -> :class:`Reply`: the node computed the command of an
  answered state; the protocol books it (``answered``) and says what to send: the control law's
  force or, on the run's last state, hover; the command's gamma tag; whether to broadcast the
  own gamma (the event trigger, and always on the last state) and to publish the status
  (``status_due``); whether the run has ended.
* ``check_state(state)``: why a state cannot be answered ('' if it can).

A gamma is ignored (and counted) if it is not finite, names another sender than the topic's,
has an implausible value (|gamma| > GAMMA_LIMIT or |gamma_dot| > GAMMA_DOT_LIMIT), or is tagged
a step that cannot exist yet (more than ``future_margin`` steps after the newest state seen).
A gamma of an older step is harmless (a late joiner's transient_local history) and is kept.
"""
from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from cpf_core.comm import CommSettings
from cpf_core.link import arrival, lost

from .agent_core import NeighborBuffer, NeighborGamma, shared_load
from .estimate import NeighborEstimate, NominalTrack, Trigger, filter_time_constant

GAMMA_LIMIT = 1e6          # [m] |gamma| beyond this is no path parameter of any mission
GAMMA_DOT_LIMIT = 1e3      # [m/s]
FUTURE_MARGIN_LOCKSTEP = 2  # [steps] a neighbour's gamma k+1 may arrive before state k
FUTURE_MARGIN_REALTIME = 10
TAG_HISTORY = 64           # broadcast tags remembered per neighbour, at least (history(): more for long delays)
JOIN_WAIT = 2.0            # [s sim] realtime: how long a (re)started agent waits for a neighbour's gamma
QUEUE_LIMIT = 256          # [states] realtime: queued at most (pace keeps latency + 1; `hold` does not wait)

IGNORE = 'ignore'
WAIT_MISSION = 'wait_mission'
WAIT = 'wait'
ANSWER = 'answer'


@dataclass(frozen=True)
class Decision:
    action: str                      # IGNORE, WAIT_MISSION, WAIT or ANSWER
    state: Any = None                # the state to answer (ANSWER) or kept pending
    stale: tuple = ()                # ANSWER: neighbours whose gamma for the step is missing
    timeout: str = ''                # WAIT: 'startup_gamma_timeout' or 'gamma_timeout'
    republish: bool = False          # publish the own gamma (tagged own_step) now
    superseded: int = -1             # a pending step that this state replaced, else -1
    retagged_from: int = -1          # own_step before a re-tag (late start or skipped steps)
    joining: bool = False            # IGNORE: a late joiner waits for a neighbour's gamma


@functools.lru_cache(maxsize=1)
def paper_comm() -> CommSettings:
    """The communication settings before a mission brings its own: the paper scenario's (loaded
    once; CommSettings is frozen, so every agent of a process shares it)."""
    return CommSettings.paper()


@dataclass(frozen=True)
class Reply:
    """What the node sends for an answered state (AgentProtocol.reply)."""
    hover: bool                      # the run has ended: command hover, not the control law's force
    gamma_tag: int                   # ForceCommand.gamma_step
    broadcast: bool                  # publish the own gamma (tagged own_step, stamped next_ns) after the command
    next_ns: int                     # [ns sim] the next step's time: the stamp of the broadcast gamma
    status: bool                     # publish /uav<i>/status
    done: bool                       # the run has ended: stop after this answer


def status_due(last_ns: int | None, now_ns: int, period: float) -> bool:
    """Whether /uav<i>/status is due at sim time now_ns [ns], the last one having been published
    at last_ns (None: never); period [s sim], 0 = every step. Due on the first step at or after
    each multiple of the period, so that every agent reports on the same steps, also after one of
    them missed a step (realtime) or reported in between (a stale neighbour). A clock that went
    back (a restarted sim) makes it due at once. 1 us of slack absorbs the rounding of stamps."""
    if last_ns is None or period <= 0.0 or now_ns < last_ns:
        return True
    p = int(round(period * 1e9))
    return (now_ns + 1000) // p > (last_ns + 1000) // p


@dataclass
class AgentProtocol:
    """Bookkeeping of one agent. ``state`` objects are cpf_core.cdr.StateArrays (``step``,
    ``stamp``, ``stamp_ns``, ``dt``, ``realtime``, ``finished``, and per UAV ``ids``,
    ``gamma_step`` and ``stale``)."""

    uav_id: int
    last_answered: int = -1          # newest step answered
    own_step: int = 0                # step the agent's own gamma belongs to
    newest_state: int = -1           # newest state step seen (for the future-step check)
    pending: Any = None
    ready: bool = False              # mission and graph known
    neighbors: list = field(default_factory=list)
    buffers: dict = field(default_factory=dict)
    silent: set = field(default_factory=set)
    ignored_gammas: int = 0
    stale_steps: int = 0
    waiting_for_gamma: bool = False  # the pending state waits for neighbours' gamma (timer armed)
    realtime: bool = False           # mode of the newest state begun
    join_wait_since: float | None = None  # realtime: sim time [s] a late joiner began to wait
    join_blind: int | None = None    # a mid-run start first answered (step) holding no neighbour gamma
    join_late: int | None = None     # ... and the step at which it then joined the team (rejoin_gamma)
    comm: CommSettings = field(default_factory=lambda: paper_comm())   # in force (the mission's, once known)
    trigger: Trigger | None = None   # the own broadcasts (cpf_agent.estimate), once the mission is known
    dt: float = 0.01                 # [s sim] of the newest state
    speed: Any = None                # gamma -> v_L(gamma), the mission's speed profile (set_model)
    gamma0: dict = field(default_factory=dict)      # j -> the mission's gamma0 of neighbour j [m]
    from_start: bool = True          # the team's gamma follows the profile from step 0 (no ground: set_model)
    filter_T: float | None = None    # [s] of the neighbour filter, from the mission's gains (set_model)
    estimates: dict = field(default_factory=dict)   # j -> NeighborEstimate
    broadcast_reason: str = ''       # why the last reply broadcast
    _own_tag: int = -1               # tag of the newest own broadcast
    _gains: tuple | None = None      # (k_eta, K2) of the filter, from the mission (set_model)
    _links_of: Any = None            # the CommSettings that _links was built from
    _links: dict = field(default_factory=dict)   # j -> LinkModel j -> this agent
    tags: dict = field(default_factory=dict)   # j -> sorted tags j has broadcast (from the states)
    gammas_sent: int = 0             # distinct gammas broadcast (a republished tag counts once)
    gammas_received: int = 0         # neighbours' gammas the link model let through (_book)
    gammas_dropped: int = 0          # neighbours' gammas the link model dropped (_book)
    states_skipped: int = 0          # realtime: states that passed by unanswered (the agent was behind)
    seen: dict = field(default_factory=dict)   # j -> newest tag received from j
    unbooked: dict = field(default_factory=dict)   # j -> received tags not counted yet (_book)
    booked_lost: dict = field(default_factory=dict)  # j -> newest tag of j checked for a loss
    status_period: float = 0.0       # [s sim] of /uav<i>/status; 0: every answered step
    last_status_ns: int | None = None  # [ns sim] of the last status published
    rejected_states: int = 0         # states it could not answer (undecodable, no row for it, ...)
    phases: Any = None               # cpf_core.phases.PhaseRunner of the mission with a ground (phase_runner)
    held_until: int | None = None    # every gamma is held up to this step (hold_gamma); None: never held
    queue: list = field(default_factory=list)     # realtime: states received after ``pending``, oldest first
    heard: dict = field(default_factory=dict)     # j -> newest tag delivered from j (link-model losses too)
    decided: dict = field(default_factory=dict)   # realtime: j -> ([bound], [gamma_step]), ascending (_note_decided)
    sim_holds: set = field(default_factory=set)   # realtime: UAVs the newest state flags held (stale) or released
    end_gap: int = 0                 # realtime: steps dropped before the run's last state (answer coasts over them)

    # ------------------------------------------------------------------ phases
    def phase_runner(self, model, state=None, transport_ref=None):
        """The PhaseRunner of ``model`` (an AgentMission) if its mission starts on the ground, else
        None; made on first use and kept while the mission's content is the same. A mission that
        changes under a running ground mission because the team lost a vehicle (the re-plan,
        cpf_agent.team) keeps the runner and holds the team (HOLD at ``state``): the phases are
        not re-planned for N - 1. ``transport_ref()``: the agent's TRANSPORT reference where its
        gamma stands."""
        spec = getattr(model, 'spec', None)
        if spec is None or getattr(spec, 'ground', None) is None:
            self.phases = None
            return None
        r = self.phases
        if r is not None and (r.spec is spec or r.alias is spec):
            return r
        if r is not None and (r.spec.same_content(spec) or tuple(spec.lost) != tuple(r.spec.lost)):
            r.alias = spec
            if tuple(spec.lost) != tuple(r.spec.lost) and state is not None:
                lost = ', '.join(str(i) for i in spec.lost)
                r.hold(state, f'UAV {lost} lost: a mission from the ground is not re-planned for fewer UAVs',
                       transport_ref)
            return r
        from cpf_core.phases import PhaseRunner
        r = self.phases = PhaseRunner(spec, self.uav_id, spec.ground, spec.phases, model.speed)
        return r

    # ------------------------------------------------------------------ communication
    def set_comm(self, comm: CommSettings) -> None:
        """The communication settings in force (from the mission, or the agent's parameters)."""
        self.comm = comm
        if self.trigger is not None:
            t = self.trigger
            t.threshold, t.heartbeat, t.repeat, t.repeat_interval = (
                comm.threshold, comm.heartbeat, comm.repeat, comm.repeat_interval)

    def set_model(self, speed, gamma0: dict, k_eta: float, k2: float, *, from_start: bool) -> None:
        """What the mission says about every agent's gamma: its speed profile (gamma -> v_L), the
        initial gamma of each UAV and the gains of the neighbour filter (T = estimate.FILTER_FACTOR /
        (k_eta + K2)); ``from_start``: gamma moves along the profile from step 0 (False for a
        mission from the ground, whose gamma is held until TRANSPORT). A new one starts the
        estimates and the trigger afresh (on the step of the states, ``dt``; a state with another
        dt starts them again)."""
        self.speed, self.gamma0 = speed, {int(j): float(g) for j, g in gamma0.items()}
        self.from_start = bool(from_start)
        self._gains = (float(k_eta), float(k2))
        self.filter_T = filter_time_constant(k_eta, k2)
        c = self.comm
        force = self.trigger is None or self.trigger.force
        self.trigger = Trigger(speed, self.dt, c.threshold, c.heartbeat, c.repeat, c.repeat_interval, force=force)
        self.estimates = {}

    def broadcast_due(self, t: float, gamma: float, held: bool = False) -> str:
        """Why to broadcast the own gamma holding at sim time t ('': not now); ``held``: gamma is
        held by a phase outside TRANSPORT (heartbeats only)."""
        if self.trigger is None:
            return 'forced'
        return self.trigger.reason(self._step_of(t), gamma, held)

    def broadcast(self, t: float, gamma: float, gamma_dot: float, tag: int) -> None:
        """The node broadcast its gamma tagged ``tag`` (gamma_dot travels in the message for the
        tools; the receivers' estimate does not use it)."""
        self.gammas_sent += int(tag) > self._own_tag
        if self.trigger is not None:
            self.trigger.sent(int(tag), gamma, self.broadcast_reason or 'forced')
        self._own_tag = max(self._own_tag, int(tag))
        self.broadcast_reason = ''

    @property
    def gamma_step(self) -> int:
        """ForceCommand.gamma_step: the tag of the newest gamma broadcast (0 before any)."""
        return max(self._own_tag, 0)

    @property
    def history(self) -> int:
        """Broadcasts (and their tags) kept per neighbour: enough to reach back over the longest
        link delay when a neighbour broadcasts on every step."""
        return max(TAG_HISTORY, int(math.ceil(self.comm.max_delay / self.dt)) + 8)

    def _step_of(self, t: float) -> int:
        return int(round(float(t) / self.dt))

    def _link(self, j: int):
        """The link model j -> this agent (built once per comm settings: it is asked for on
        every step, per neighbour)."""
        if self._links_of is not self.comm:
            self._links_of, self._links = self.comm, {}
        lk = self._links.get(j)
        if lk is None:
            lk = self._links[j] = self.comm.link(j, self.uav_id)
        return lk

    def _note_tags(self, state) -> None:
        """Record which tags every other UAV has broadcast, from the state's gamma_step: of the
        neighbours, and of the others too, so that a UAV that becomes a neighbour (a graph swap, a
        re-plan after a loss) has its history, and its gamma that exists for a step over a delayed
        link is known at once (not its gamma0)."""
        for j, tag in zip(state.ids.tolist(), state.gamma_step.tolist()):
            if j != self.uav_id:
                self._note_tag(j, tag)

    def _note_tag(self, j: int, tag: int) -> None:
        known = self.tags.setdefault(j, [])
        if known and tag == known[-1]:               # the newest again (most states: gammas are event-triggered)
            return
        if not known or tag > known[-1]:
            known.append(tag)
            del known[:-self.history]
        elif tag not in known and tag > known[0]:     # an older tag seen late (start-up states)
            bisect.insort(known, tag)

    def _note_decided(self, state) -> None:
        """Realtime: what a state proves of each UAV's broadcasts (see realtime_decided). The
        paced sim made state k only once each UAV not flagged stale (nor released) had answered
        state k - 1 - d (d: its command_latency): its broadcasts tagged <= k - d are all decided
        then, and the newest of them is at most its gamma_step in the state."""
        k, ids = int(state.step), state.ids.tolist()
        held = np.asarray(state.stale, dtype=bool)
        if state.released is not None:
            held = held | np.asarray(state.released, dtype=bool)
        self.sim_holds = {int(ids[r]) for r in np.nonzero(held)[0]}
        lat = state.latency.tolist() if state.latency is not None else [0] * len(ids)
        for r, (j, g) in enumerate(zip(ids, state.gamma_step.tolist())):
            if j == self.uav_id or held[r]:
                continue
            bounds, gs = self.decided.setdefault(j, ([], []))
            bound = k - int(lat[r])
            if bounds and bound <= bounds[-1]:
                continue
            bounds.append(bound)
            gs.append(int(g))
            if len(bounds) > self.history:
                del bounds[0], gs[0]

    def realtime_decided(self, j: int, step: int) -> bool:
        """Realtime: whether this agent knows every broadcast of neighbour j that lockstep could
        use for ``step`` (the one that exists for it, required_tag, is then among the tags known).
        Those are the tags <= B = step - delay / dt (the link's least delay): known once j has
        answered state B - 1 (a state proves it: _note_decided) and DDS has delivered j's
        broadcasts up to the newest j had then (one writer delivers in order). Lockstep knows it
        from the state itself: the sim made state k only once every command for k - 1 was in.
        True for a UAV the sim holds (it answers no more) and before any broadcast can count."""
        b = int(math.floor(step - self._link(j).delay / self.dt + 1e-9))
        if b <= 0 or j in self.sim_holds or self.heard.get(j, -1) >= b:
            return True                              # (a broadcast tagged >= B: j has answered B - 1)
        bounds, gs = self.decided.get(j, ((), ()))
        i = bisect.bisect_left(bounds, b)
        return i < len(bounds) and self.heard.get(j, -1) >= gs[i]

    def required_tag(self, j: int, step: int) -> int | None:
        """The tag of neighbour j's gamma that exists for ``step`` on the link j -> this agent:
        the newest one j has broadcast whose delay has elapsed by then and that the link model
        does not lose; None if there is none (yet)."""
        link = self._link(j)
        t = step * self.dt
        for tag in reversed(self.tags.get(j, ())):
            when = arrival(self.comm.seed, j, self.uav_id, tag, link, self.dt)
            if when is not None and when <= t + 1e-9:
                return tag
        return None

    # ------------------------------------------------------------------ configuration
    def set_ready(self, ready: bool) -> Decision:
        """Mission and graph known (or not); answers a state kept pending meanwhile."""
        self.ready = bool(ready)
        if self.ready and self.pending is not None:
            state, self.pending = self.pending, None
            self.waiting_for_gamma = False
            return self._begin(state)
        return Decision(IGNORE)

    def set_neighbors(self, nbrs) -> tuple[list, list]:
        """The graph's neighbours of this agent; returns (removed, added) for the subscriptions.
        A change of neighbours makes the agent broadcast its gamma at the next step."""
        nbrs = sorted(int(j) for j in nbrs)
        removed = [j for j in self.neighbors if j not in nbrs]
        added = [j for j in nbrs if j not in self.neighbors]
        for j in removed:
            self.buffers.pop(j, None)
            self.estimates.pop(j, None)
            self.silent.discard(j)
            self.unbooked.pop(j, None)
            self.booked_lost.pop(j, None)
            self.seen.pop(j, None)
            self.heard.pop(j, None)
            self.decided.pop(j, None)
        for j in added:
            self.buffers[j] = NeighborBuffer(keep=self.history)
            if self.last_answered >= 0 and self.tags.get(j):   # mid-run: its broadcasts from before
                self.booked_lost[j] = self.tags[j][-1]              # are not this agent's to count
        if (removed or added) and self.trigger is not None:
            self.trigger.force = True
        self.neighbors = nbrs
        return removed, added

    # ------------------------------------------------------------------ inputs
    def offer_state(self, state) -> Decision:
        k = int(state.step)
        self.newest_state = max(self.newest_state, k)
        if float(state.dt) != self.dt:
            self.dt = float(state.dt)
            if self.speed is not None:
                self.set_model(self.speed, self.gamma0, *self._gains, from_start=self.from_start)
        self._note_tags(state)
        if state.realtime:
            self._note_decided(state)
        republish = k == 0 and self.own_step == 0 and self.pending is not None
        if k <= self.last_answered:
            return Decision(IGNORE, republish=republish)
        if self.pending is not None and k <= self.pending.step:
            return Decision(IGNORE, republish=republish)
        if self.queue and k <= self.queue[-1].step:
            return Decision(IGNORE)
        if self.ready and state.realtime and not state.finished and (
                self.queue or (self.pending is not None and self.waiting_for_gamma)):
            self.queue.append(state)          # realtime: answered in order, after the ones before it
            if len(self.queue) > QUEUE_LIMIT:
                del self.queue[:-1]           # far behind a sim that does not wait (hold): skip to the newest
            return self._next()
        superseded = self.pending.step if (self.pending is not None and self.ready) else -1
        if state.realtime and state.finished and self.ready:
            self.queue.clear()                # the run's last state: no command for those before it can act
            superseded = -1
        self.pending = None
        self.waiting_for_gamma = False
        if not self.ready:
            self.pending = state
            return Decision(WAIT_MISSION, state=state, superseded=superseded)
        d = self._begin(state)
        return replace(d, superseded=superseded) if superseded >= 0 else d

    def offer_gamma(self, j: int, uid: int, step: int, gamma: float, gamma_dot: float,
                    t: float, load=None) -> tuple[str, Decision]:
        if j not in self.buffers:
            return '', Decision(IGNORE)          # a late delivery on a dropped subscription
        reason = self.check_gamma(j, uid, step, gamma, gamma_dot)
        if reason:
            self.ignored_gammas += 1
            return reason, Decision(IGNORE)
        if int(step) > self.heard.get(j, -1):     # delivered in order: every older one has been too
            self.heard[j] = int(step)
        if self.realtime:
            self._note_tag(j, int(step))         # a tag no state has shown yet (realtime_decided)
        if lost(self.comm.seed, j, self.uav_id, int(step), self._link(j), self.dt):
            return '', self._next() if self.realtime else Decision(IGNORE)  # as if it never came
        if int(step) > self.seen.get(j, -1):     # a republished or replayed gamma is not a new one
            self.seen[j] = int(step)
            self.unbooked.setdefault(j, []).append(int(step))
        self.buffers[j].add(NeighborGamma(float(gamma), float(gamma_dot), float(t), int(step), shared_load(load)))
        self.silent.discard(j)
        if self.realtime:
            return '', self._next()
        if self.pending is not None and self.ready and self.waiting_for_gamma \
                and not self.missing(self.pending.step):
            return '', self._answer(self.pending, self.lacking(self.pending.step))
        return '', Decision(IGNORE)

    def timeout(self) -> Decision:
        if self.pending is None or not self.waiting_for_gamma:
            return Decision(IGNORE)
        self.silent.update(self.missing(self.pending.step))
        return self._answer(self.pending, self.lacking(self.pending.step))

    def check_state(self, state) -> str:
        """Why ``state`` cannot be answered ('' if it can); counted in rejected_states if it is
        newer than the last step answered (a repeat of an old one is not a new rejection)."""
        if state.index_of(self.uav_id) < 0:
            problem = f'/cpf/state has no UAV {self.uav_id}'
        elif not (math.isfinite(state.dt) and state.dt > 0.0):
            problem = f'/cpf/state has a bad dt ({state.dt})'
        else:
            return ''
        if state.step > self.last_answered:
            self.rejected_states += 1
        return problem

    def reply(self, state, stale, gamma: float, held: bool = False) -> Reply:
        """The node computed the command of ``state`` (own gamma ``gamma`` after the step): book
        it and say what to send. ``held``: gamma is held (a phase outside TRANSPORT): only
        heartbeats are broadcast, since no neighbour uses it, and each costs every receiver."""
        self.answered(state.step, stale)
        finished = bool(state.finished)
        next_ns = int(state.stamp_ns) + int(round(state.dt * 1e9))
        self.broadcast_reason = 'forced' if finished else self.broadcast_due(next_ns * 1e-9, gamma, held)
        broadcast = bool(self.broadcast_reason)
        status = finished or bool(stale) or status_due(self.last_status_ns, state.stamp_ns, self.status_period)
        if status:
            self.last_status_ns = int(state.stamp_ns)
        return Reply(hover=finished, gamma_tag=self.own_step if broadcast else self.gamma_step,
                     broadcast=broadcast, next_ns=next_ns, status=status, done=finished)

    def answered(self, step: int, stale) -> None:
        self.last_answered = int(step)
        self.own_step = int(step) + 1
        if stale:
            self.stale_steps += 1
        self._book(int(step))

    def _book(self, step: int) -> None:
        """Count the neighbours' gammas that exist for ``step`` (their link delay elapsed):
        received, or dropped by the link model. Counting by the step they belong to, not by
        the moment DDS delivers them, keeps the counters of a lockstep run reproducible: every
        one of them has arrived once the gamma the step waited for has (one writer delivers in
        order), and the dropped ones are known from the senders' tags and the link model."""
        t = step * self.dt
        for j in self.neighbors:
            link = self._link(j)
            # a received tag is counted once it has arrived by the link model (then it is held: the
            # step waited for the newest such one, and one writer delivers in order); a lost one
            # once its least delay has elapsed
            pending = self.unbooked.get(j, [])
            arrived = [tag for tag in pending
                       if arrival(self.comm.seed, j, self.uav_id, tag, link, self.dt) <= t + 1e-9]
            self.gammas_received += len(arrived)
            if arrived:
                self.unbooked[j] = [tag for tag in pending if tag not in set(arrived)]
            due = lambda tag: tag * self.dt + link.delay <= t + 1e-9  # noqa: E731
            tags = self.tags.get(j, [])              # sorted: only the ones not checked yet
            for tag in tags[bisect.bisect_right(tags, self.booked_lost.get(j, -1)):]:
                if not due(tag):
                    break
                self.gammas_dropped += lost(self.comm.seed, j, self.uav_id, tag, link, self.dt)
                self.booked_lost[j] = tag

    # ------------------------------------------------------------------ queries
    def check_gamma(self, j: int, uid: int, step: int, gamma: float, gamma_dot: float) -> str:
        """Why a gamma from neighbour j's topic cannot be used ('' if it can)."""
        if uid != j:
            return f'sender uav_id {uid} on the topic of UAV {j}'
        try:
            g, gd = float(gamma), float(gamma_dot)
        except (TypeError, ValueError):
            return 'not a number'
        if not (math.isfinite(g) and math.isfinite(gd)):
            return f'non-finite gamma {g} or gamma_dot {gd}'
        if abs(g) > GAMMA_LIMIT or abs(gd) > GAMMA_DOT_LIMIT:
            return f'implausible gamma {g:.6g} m or gamma_dot {gd:.6g} m/s'
        if self.newest_state >= 0:
            margin = FUTURE_MARGIN_REALTIME if self.realtime else FUTURE_MARGIN_LOCKSTEP
            if step > self.newest_state + margin:
                return f'step {step} cannot exist yet (newest state: step {self.newest_state})'
        return ''

    def _awaited(self, j: int, step: int) -> bool:
        """Whether neighbour j's gamma that exists for ``step`` (required_tag) is yet to come:
        not held, and newer than every one held (an older one may have left the history)."""
        tag = self.required_tag(j, step)
        held = self.buffers[j].by_step
        return tag is not None and tag not in held and (not held or tag > max(held))

    def _unknown(self, j: int, step: int) -> bool:
        """The gamma of j that exists for ``step`` is not held, or (realtime) not known yet."""
        return self._awaited(j, step) or (self.realtime and not self.realtime_decided(j, step))

    def missing(self, step: int) -> list:
        """Neighbours (not silent) whose gamma that exists for ``step`` has not arrived yet (in
        realtime: or is not known yet, realtime_decided)."""
        return [j for j in self.neighbors if j not in self.silent and self._unknown(j, step)]

    def lacking(self, step: int) -> tuple:
        """Neighbours, silent ones included, of which no gamma that exists for ``step`` is held:
        the newest one held stands in for it, and they are flagged stale for the step."""
        return tuple(j for j in self.neighbors if self._unknown(j, step))

    def sample_in_force(self, j: int, state) -> tuple[int, float, tuple | None] | None:
        """The broadcast (tag, gamma, load) of neighbour j that answers ``state``. Lockstep: the one that
        exists for the step (required_tag), else (it never came: a timeout) the newest held
        before it; before any of j's broadcasts can have arrived (the first steps of a delayed
        link), j's initial gamma from the mission, which is what j broadcasts at step 0.
        Realtime: the same (the state is answered once that broadcast is known and held:
        realtime_decided), so that a paced realtime run computes what lockstep does."""
        k = int(state.step)
        buf = self.buffers[j]
        buf.keep = self.history
        tag = self.required_tag(j, k)
        if tag is None and j in self.gamma0:
            return 0, self.gamma0[j], None
        nb = buf.by_step.get(tag) if tag is not None else None
        if nb is None:
            nb = buf.best_for(k if tag is None else tag)
        if nb is None:
            return (0, self.gamma0[j], None) if j in self.gamma0 and k * self.dt < self.comm.max_delay + 1e-9 else None
        return nb.step, nb.gamma, nb.load

    def hold_gamma(self, step: int) -> None:
        """Every agent's gamma is held up to ``step`` (a phase outside TRANSPORT, cpf_core.phases;
        every agent knows it from the same rule): a neighbour's broadcast tagged before it is
        carried along the speed profile from ``step`` on, not from its tag, and so is this agent's
        own last broadcast in its trigger (what the neighbours hold of it)."""
        self.held_until = int(step)
        tr = self.trigger
        if tr is not None and tr.track is not None and tr.track.tag < step:
            tr.track = NominalTrack(tr.speed, tr.dt, int(step), tr.track.gamma)

    def neighbor_gammas(self, state) -> dict:
        """The neighbours' gamma used to answer ``state``: per neighbour, the broadcast in force
        (sample_in_force) carried along the speed profile and filtered (cpf_agent.estimate), as
        a NeighborGamma at the state's own time. Called once per answered state: the filters
        advance with it."""
        k, t = int(state.step), float(state.stamp)
        out = {}
        for j in self.neighbors:
            sample = self.sample_in_force(j, state)
            if sample is None or self.speed is None:
                continue
            if self.held_until is not None and sample[0] < self.held_until:
                sample = (self.held_until, sample[1], sample[2])   # held until then (hold_gamma)
            T = self.filter_T if self._link(j).max_delay > 0.0 else 0.0    # filtered only over a delay
            est = self.estimates.get(j)
            if est is None or est.T != T:
                est = self.estimates[j] = NeighborEstimate(self.speed, self.dt, T)
            g, gd = est.at(k, *sample[:2])
            out[j] = NeighborGamma(g, gd, t, sample[0], sample[2])   # at the state's time; step: the broadcast's tag
        return out

    def rejoin_gamma(self, state) -> tuple[float, float] | None:
        """For an agent that (re)starts in the middle of a run (its first answered state is not
        step 0): the mean of its neighbours' newest fresh broadcasts (``_fresh``) carried to the state's step along
        the speed profile, and the profile's speed there, so that it joins the team where the
        team is instead of pulling it back to gamma0. None if the run is at its start.

        An agent that must answer its first state holding no neighbour gamma (JOIN_WAIT, or the
        lockstep startup_gamma_timeout, ran out: discovery of a new process can take seconds on
        a loaded machine) joins blind at where the profile has carried its neighbours' gamma0
        to the state's step (``blind_gamma``; None for a mission from the ground, whose gamma
        is held), and again at the first answer at which it holds a neighbour gamma
        (``join_blind``, ``join_late``). Repeated calls for the same state give the same result
        (the node calls it before republishing its re-tagged gamma, so that the neighbours get
        the team's gamma, not gamma0)."""
        k = int(state.step)
        if self.speed is None or (self.last_answered < 0 and k == 0):
            return None
        if self.last_answered >= 0:
            if self.join_blind is None:
                return None                          # joined at its first answer (or at the start)
            if self.join_late is not None and self.last_answered >= self.join_late:
                self.join_blind = self.join_late = None  # the late join is answered: done
                return None
        nbs = [self.buffers[j].newest for j in self.buffers if self._fresh(j, k)]
        if not nbs:
            if self.last_answered < 0:
                self.join_blind = k                  # answered blind: join when a neighbour is heard
                return self.blind_gamma(k)
            return None
        if self.last_answered >= 0:
            self.join_late = k
        else:
            self.join_blind = None                   # a blind state that was not answered after all
        g = sum(NominalTrack(self.speed, self.dt, nb.step, nb.gamma).value(k) for nb in nbs) / len(nbs)
        return g, float(self.speed(g))

    def blind_gamma(self, k: int) -> tuple[float, float] | None:
        """(gamma [m], gamma_dot [m/s]) at step k of a team that has followed the speed profile
        from its gamma0 since step 0: the mean over the neighbours of their gamma0 carried to k.
        None for a mission from the ground (``from_start`` False) or one without neighbours."""
        g0 = [self.gamma0[j] for j in self.neighbors if j in self.gamma0]
        if not self.from_start or not g0 or self.speed is None:
            return None
        g = sum(NominalTrack(self.speed, self.dt, 0, g).value(k) for g in g0) / len(g0)
        return g, float(self.speed(g))

    # ------------------------------------------------------------------ internals
    def _begin(self, state) -> Decision:
        k = int(state.step)
        self._note_tags(state)      # again: a state kept pending may have come before the graph named the neighbours
        self.realtime = bool(state.realtime)
        if self._join_waits(state):
            return Decision(IGNORE, state=state, joining=True)
        if state.realtime and state.finished and self.last_answered >= 0:
            # the run's last state: answered at once (hover); the states between the last one
            # answered and it were dropped (offer_state): no command for them could act. Not a
            # skip: its gamma is carried over them (answer) and tagged with this step
            self.end_gap, self.own_step = k - self.own_step, k
            return self._answer(state, self.lacking(k))
        retagged_from = -1
        if k != self.own_step:
            retagged_from = self.own_step
            if self.last_answered >= 0 and k > self.own_step:
                self.states_skipped += k - self.own_step
            self.own_step = k
        republish = retagged_from >= 0 or k == 0
        if state.realtime and self.last_answered < 0:
            # the first answer: at the start (every gamma is gamma0 then) or a mid-run join (_join_waits)
            stale = tuple(j for j in self.neighbors if self.buffers[j].newest is None)
            return replace(self._answer(state, stale), republish=republish, retagged_from=retagged_from)
        if not self.missing(k):
            return replace(self._answer(state, self.lacking(k)), republish=republish, retagged_from=retagged_from)
        self.pending = state
        self.waiting_for_gamma = True
        name = 'startup_gamma_timeout' if self.last_answered < 0 else 'gamma_timeout'
        return Decision(WAIT, state=state, timeout=name, republish=republish, retagged_from=retagged_from)

    def _fresh(self, j: int, k: int) -> bool:
        """j's newest gamma is fresh enough to join on at step k: at most 2 heartbeats and the longest delay
        old (older: its transient_local history, whose oldest, of minutes ago, may come first)."""
        nb = self.buffers[j].newest if j in self.buffers else None
        return nb is not None and (k - nb.step) * self.dt <= 2.0 * self.comm.heartbeat + self.comm.max_delay

    def _join_waits(self, state) -> bool:
        """Realtime: an agent that (re)starts in a run in progress holds its first answer, for at
        most JOIN_WAIT s of sim time, until a fresh gamma of a neighbour arrives, so that it can join at the
        team's gamma (rejoin_gamma). Lockstep needs no such wait: it waits for the gamma of the step."""
        if not state.realtime or self.last_answered >= 0 or int(state.step) == 0 or not self.neighbors:
            return False
        if any(self._fresh(j, int(state.step)) for j in self.neighbors):
            return False
        if self.join_wait_since is None:
            self.join_wait_since = float(state.stamp)
        return float(state.stamp) - self.join_wait_since < JOIN_WAIT

    def poll(self) -> Decision:
        """What to do now, without a new input: ANSWER the oldest state not answered yet if it
        can be (realtime: after an answer, the next queued state may be complete already),
        else IGNORE (or WAIT once). The node need not call it: every state and gamma that comes
        gives the next answer (the paced sim needs one answer per state it makes); a caller that
        answers as early as it can calls it after each answer until it is not ANSWER."""
        return self._next() if self.realtime else Decision(IGNORE)

    def _next(self) -> Decision:
        """Realtime: the oldest state not answered yet, answered if every gamma it needs is
        known and held; else it waits (WAIT once: the node arms the timeout)."""
        if self.pending is not None:
            if not self.waiting_for_gamma or self.missing(self.pending.step):
                return Decision(IGNORE)
            return self._answer(self.pending, self.lacking(self.pending.step))
        if not self.queue or not self.ready:
            return Decision(IGNORE)
        return self._begin(self.queue.pop(0))

    def _answer(self, state, stale) -> Decision:
        self.pending = None
        self.waiting_for_gamma = False
        return Decision(ANSWER, state=state, stale=tuple(sorted(set(stale) | self.held_by_sim(state))))

    def held_by_sim(self, state) -> set:
        """Neighbours whose command the sim holds (UavState.command_stale: a dead or silent
        agent): its gamma is no longer being broadcast, so it is stale too."""
        ids = state.ids
        return {int(ids[r]) for r in np.nonzero(state.stale)[0] if int(ids[r]) in self.neighbors}

"""Live progress and a one-screen summary of a running CPF system (used by scripts/launch.sh).

    monitor --uavs N [--summary FILE] [--quiet]        (or: ros2 run cpf_tools monitor --uavs N)

It listens (best effort, so it never slows the lockstep) to /cpf/state, /cpf/mission and every
/uav<i>/status, prints a progress line about once a second, and on SIGINT or SIGTERM writes the
summary to --summary (and stdout).

The coordination error is judged from the gammas in the agents' statuses, compared step by step
(the agents publish them every 0.1 s of sim time, at the same steps); the per-step gammas are
in /uav<i>/gamma and in a recorded bag (cpf_tools.bagmetrics judges from every step). The
state (one message per step) is taken raw and decoded with cpf_core.cdr, much cheaper than
rclpy's message objects (bench/profile_notes.md, 2026-12-13).

Losing a vehicle (docs/faults.md): the moment a state says a UAV's hook has released
(UavState.released) or its agent has been made to die (UavState.fault agent_dies), a warning
line says so, once per event, with --quiet too. From its release on a UAV is out of the team:
every number (coordination and path-following errors, the mean gamma, the mean wire tension, the
verdict) is the survivors'; an agent known dead (agent_dies) is left out of the gamma
comparisons from its death on, since it has no gamma any more. The late commands a lost
vehicle's held command made before its failsafe released it are the loss's, reported with it,
not the team's lateness. The summary's `vehicles lost` line lists the losses, the survivors and
the refused fault requests; a run without any of them prints what it always did.

From the ground and back (docs/pickup.md; Mission.ground): the live line
shows the team's phase and how long it has been in it (``LIFT 3.2 s``), a line is printed at each
phase change (not with --quiet), a HOLD is warned of with its reason at once (also with --quiet)
and is a problem of the verdict, and the summary has a ``phases`` line (each phase's duration) and
a ``ground contacts`` line. The errors, the coordination verdict and the slack transitions are
then judged in TRANSPORT only (from its start + 5 s, + 2 s for the slack): the other phases fly
no path, and their wires go taut and slack by design. The team's phase is the agents' (AgentStatus.phase; its start is
header.stamp - phase_time, the same for every agent): a status of a phase that started later than
the one in force is the change. A mission without a ground prints what it always did.

RunWatch is the bookkeeping and the text, without ROS (ros2_ws/src/cpf_tools/test/test_monitor.py
feeds it states and statuses); Monitor is the node around it.
"""
import argparse
import math
import signal
import sys
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpf_core import cdr
from cpf_core.faults import FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_RELEASE  # UavState.FAULT_*
from cpf_core.phases import DONE, HOLD, PHASE_NAMES, TRANSPORT  # AgentStatus.PHASE_*
from cpf_core.ros.spin import exit_with_parent, make_executor, spin, teardown
from cpf_msgs.msg import AgentStatus, Mission, SystemState
from cpf_tools import targets

SETTLE = targets.T_SETTLE  # [s] coordination/path errors are judged from this sim time on
SLACK_SETTLE = targets.SLACK_AFTER  # [s] slack transitions from this sim time on are flagged on the live line (the start transient may have some)
_EPS = 1e-6  # [s] a status stamped at a release or a death is already the team's without it


@dataclass
class Loss:
    """A UAV whose hook has released: out of the team from ``at`` on."""
    uid: int
    at: float            # [s sim] UavState.released_at
    fault: int           # UavState.fault at the release (FAULT_*)
    dies_at: float       # [s sim] when its agent was seen dead (agent_dies); nan if it was not
    held: int            # [steps] its command had been held (late) when its hook released
    dt: float            # [s] physics step

    def kind(self) -> str:
        """How it was lost (the summary's words)."""
        if self.fault == FAULT_RELEASE:
            return 'release'
        if self.fault == FAULT_FAILSAFE:
            if math.isfinite(self.dies_at):
                return f'failsafe after agent_dies at {self.dies_at:.2f} s'
            return f'failsafe after {self.held * self.dt:.2f} s of silence'
        return f'fault {self.fault}'

    def cause(self) -> str:
        """What released its hook (the warning's words)."""
        if self.fault == FAULT_RELEASE:
            return 'release fault'
        if self.fault == FAULT_FAILSAFE:
            why = 'agent_dies' if math.isfinite(self.dies_at) else 'silence'
            return f'failsafe after {why}, its command held {self.held * self.dt:.2f} s'
        return f'fault {self.fault}'


class RunWatch:
    """What the monitor knows of a run and what it prints, without ROS.

    n: UAVs listened to; quiet: no progress line (the warnings are still printed); emit(line):
    where the lines go (default: stdout, flushed). Feed it on_mission_end(gamma_end),
    on_state_raw(bytes, wall) or on_state(StateArrays, wall) and on_status(AgentStatus), in the
    order they arrive; progress() prints the live line, summary() returns the summary text."""

    def __init__(self, n, quiet, emit=None):
        self.emit = emit if emit is not None else (lambda line: print(line, flush=True))
        self.slack_at_settle = None   # slack_transitions when sim time reached SLACK_SETTLE
        self.warned = set()           # --quiet: the kinds of warning printed once (progress)
        self.n = n
        self.quiet = quiet
        self.codec = cdr.SystemStateCodec()
        self.gamma = {}          # id -> newest gamma
        self.by_step = {}        # step -> [t, {id: gamma}], until every member's gamma for it is in
        self.coord_now = math.nan
        self.path_err = {}
        self.last_status = {}    # id -> newest AgentStatus (its gamma counters)
        self.gamma_end = math.nan
        self.t_sim = 0.0
        self.t0_wall = None
        self.t0_sim = None
        self.t_last_wall = None
        self.last_state = None
        self.steps = 0
        self.worst_coord = 0.0
        self.worst_path = 0.0
        self.max_residual = 0.0
        self.tension_sum = 0.0
        self.tension_n = 0
        self.lost = {}           # id -> Loss, in the order lost
        self.dead = {}           # id -> [s sim] its agent was first seen dead (UavState.fault agent_dies)
        self.refused = 0         # fault requests refused (SystemState.rejected_faults) announced so far
        self.ground = False      # a mission from the ground and back (Mission.ground, or a status in a phase but TRANSPORT)
        self.phases = []         # the team's phases so far: [(t_start [s sim], phase, reason)]
        self.slack_ground = 0    # with a ground: slack transitions in TRANSPORT from its start + SLACK_SETTLE on
        self.slack_prev = None   # with a ground: slack_transitions of the previous state

    # ------------------------------------------------------------------ the team in force
    @property
    def faulted(self) -> bool:
        """Some UAV has been lost or its agent is dead."""
        return bool(self.lost or self.dead)

    def answering(self, uid, t) -> bool:
        """UAV uid is in the team at sim time t [s] and its agent has not died by then."""
        loss = self.lost.get(uid)
        if loss is not None and t >= loss.at - _EPS:
            return False
        d = self.dead.get(uid)
        return d is None or t < d - _EPS

    def _members(self, values: dict, t) -> list:
        """values of the members answering at t (all of them while nothing has failed)."""
        if not self.faulted:
            return list(values.values())
        return [v for uid, v in values.items() if self.answering(uid, t)]

    def team_size(self) -> int:
        """UAVs of the newest state whose hook holds."""
        s = self.last_state
        return (s.n if s is not None else self.n) - len(self.lost)

    # ------------------------------------------------------------------ inputs
    def on_mission_end(self, gamma_end):
        self.gamma_end = gamma_end

    def on_mission_ground(self, ground):
        """Mission.ground: the mission runs the phases from the ground and back."""
        self.ground = self.ground or bool(ground)

    # ------------------------------------------------------------------ the phases
    def _note_phase(self, msg, t) -> None:
        """The team's phase from an agent's status: a phase that started later than the one in
        force is the change (a lagging agent's status of the phase before is not)."""
        phase = int(getattr(msg, 'phase', 0))
        if phase not in PHASE_NAMES:
            return
        if phase != TRANSPORT:
            self.ground = True
        if not self.ground:
            return
        start = round(t - float(getattr(msg, 'phase_time', 0.0)), 9)
        if self.phases and start <= self.phases[-1][0] + _EPS:
            return
        reason = str(getattr(msg, 'phase_reason', '') or '')
        before = self.phases[-1] if self.phases else None
        self.phases.append((start, phase, reason))
        if phase == HOLD:
            self._warn(start, f'HOLD: {reason or "(no reason given)"}')
        elif not self.quiet:
            after = f' (after {PHASE_NAMES[before[1]]} {start - before[0]:.2f} s)' if before else ''
            self.emit(f'[monitor] t = {start:.2f} s: phase {PHASE_NAMES[phase]}{after}')

    def _phase_at(self, t):
        """(phase, t_start) of the team at sim time t [s] ((0, nan) before the first)."""
        for t0, phase, _ in reversed(self.phases):
            if t >= t0 - _EPS:
                return phase, t0
        return 0, math.nan

    def judged(self, t, settle=SETTLE) -> bool:
        """Sim time t [s] counts for the worst errors: from ``settle`` on; with a ground, in
        TRANSPORT from its start + ``settle`` on (the other phases fly no path: the issue-6 bounds
        are TRANSPORT's)."""
        if not self.ground:
            return t >= settle
        phase, t0 = self._phase_at(t)
        return phase == TRANSPORT and t >= t0 + settle - _EPS

    def _after(self, settle=SETTLE, spec='.0f') -> str:
        """'after 5 s', or with a ground 'in TRANSPORT after 5 s'."""
        return f'{"in TRANSPORT " if self.ground else ""}after {format(settle, spec)} s'

    def slack_after(self, s) -> int:
        """Slack transitions the live line and the verdict flag: from SLACK_SETTLE on; with a
        ground, in TRANSPORT only (the wires go taut and slack by design in the other phases)."""
        if self.ground:
            return self.slack_ground
        return s.counters[0] - self.slack_at_settle if self.slack_at_settle is not None else 0

    def phase_text(self) -> str:
        """The live line's phase ('' without a ground): '  LIFT 3.2 s'."""
        if not self.ground or not self.phases:
            return ''
        t0, phase, _ = self.phases[-1]
        return f'  {PHASE_NAMES[phase]} {max(0.0, self.t_sim - t0):.1f} s'

    def phases_text(self) -> str:
        """The summary's phases: each finished phase with its duration, the last one from its start
        ('TAKEOFF 6.0 s, PRETENSION 6.0 s, ..., DONE from 110.20 s')."""
        parts = []
        for k, (t0, phase, reason) in enumerate(self.phases):
            name = PHASE_NAMES[phase]
            if k + 1 < len(self.phases):
                parts.append(f'{name} {self.phases[k + 1][0] - t0:.1f} s')
            elif phase in (DONE, HOLD):
                parts.append(f'{name} from {t0:.2f} s' + (f': {reason}' if phase == HOLD and reason else ''))
            else:
                parts.append(f'{name} {max(0.0, self.t_sim - t0):.1f} s (not finished)')
        return ', '.join(parts) or 'none reported'

    def note_gamma(self, uid, step, t, gamma):
        """gamma [m] of UAV uid at step (sim time t [s])."""
        if not math.isfinite(gamma):
            return
        self.gamma[uid] = gamma
        entry = self.by_step.setdefault(step, [t, {}])
        entry[1][uid] = gamma
        self._judge(step)
        if len(self.by_step) > 1000:  # a silent UAV: do not grow without bound
            for k in sorted(self.by_step)[:500]:
                del self.by_step[k]

    def _judge(self, step) -> None:
        """Compare the gammas of one and the same step once every member's is in."""
        t, row = self.by_step[step]
        if not self.faulted:
            if len(row) != self.n:
                return
            g = row.values()
        else:
            expected = [uid for uid in range(1, self.n + 1) if self.answering(uid, t)]
            if not expected or any(uid not in row for uid in expected):
                return
            g = [row[uid] for uid in expected]
        self.coord_now = max(g) - min(g)
        if self.judged(t):
            self.worst_coord = max(self.worst_coord, self.coord_now)
        for k in [k for k in self.by_step if k <= step]:
            del self.by_step[k]

    def _judge_waiting(self) -> None:
        """The team changed: the steps that waited for a member it no longer expects."""
        for k in sorted(self.by_step):
            if k in self.by_step:
                self._judge(k)

    def on_status(self, msg):
        self.last_status[msg.uav_id] = msg
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self._note_phase(msg, t)
        if msg.state == AgentStatus.STATE_LEFT_TEAM or not self.answering(msg.uav_id, t):
            # its last word (gamma and status frozen): no longer one of the team's numbers
            self.path_err.pop(msg.uav_id, None)
            self.gamma.pop(msg.uav_id, None)
            return
        self.path_err[msg.uav_id] = msg.path_error
        if self.judged(t) and math.isfinite(msg.path_error):
            self.worst_path = max(self.worst_path, msg.path_error)
        self.note_gamma(msg.uav_id, msg.step, t, msg.gamma)

    def coord_error(self):
        return self.coord_now

    def on_state_raw(self, raw, now):
        """A serialised SystemState arrived at wall time now [s] (undecodable ones are ignored)."""
        try:
            msg = self.codec.decode(raw)
        except cdr.CdrError:
            return
        self.on_state(msg, now)

    def on_state(self, msg, now):
        """A decoded SystemState (cdr.StateArrays) arrived at wall time now [s]."""
        self.t_sim = msg.stamp
        if self.t0_wall is None and msg.step > 0:
            self.t0_wall, self.t0_sim = now, self.t_sim
        self.last_state = msg
        if self.slack_at_settle is None and msg.stamp >= SLACK_SETTLE:
            self.slack_at_settle = msg.counters[0]
        if self.ground:
            if self.slack_prev is not None and self.judged(msg.stamp, SLACK_SETTLE):
                self.slack_ground += max(0, msg.counters[0] - self.slack_prev)
            self.slack_prev = msg.counters[0]
        self.t_last_wall = now
        self.steps += 1
        self.max_residual = max(self.max_residual, msg.max_residual)
        released = msg.released
        if released is not None and released.any():
            attached = ~released          # a released wire is no wire: its zeros are not the team's
            self.tension_sum += float(msg.tension[attached].sum())
            self.tension_n += int(np.count_nonzero(attached))
        else:
            self.tension_sum += float(msg.tension.sum())
            self.tension_n += msg.n
        self._note_faults(msg)

    def _warn(self, t, text) -> None:
        self.emit(f'[monitor] WARNING at t = {t:.2f} s: {text}')

    def _note_faults(self, s) -> None:
        """Warn, at once and once each, of a death, a release and a refused fault request."""
        refused = s.counters[7] if len(s.counters) > 7 else 0
        if refused > self.refused:
            self._warn(s.stamp, f'REFUSED: {refused - self.refused} fault request(s) refused ({refused} so far; '
                                f'the sim log says why)')
            self.refused = refused
        if s.fault is None or not s.fault.any():
            return
        new, changed = [], False
        for i in np.nonzero(s.fault)[0]:
            uid, fault = int(s.ids[i]), int(s.fault[i])
            if fault == FAULT_AGENT_DIES and uid not in self.dead and uid not in self.lost:
                self.dead[uid] = s.stamp
                changed = True
                self._warn(s.stamp, f'UAV {uid}: agent not answering (agent_dies); the failsafe releases its hook '
                                    f'after uavs.failsafe_timeout of held commands (never if 0)')
            if s.released is not None and s.released[i] and uid not in self.lost:
                at = float(s.released_at[i]) if s.released_at is not None and s.released_at[i] >= 0 else s.stamp
                held = 0
                if s.age is not None and s.dt > 0:
                    # its command age grows by a step per step from the release on
                    since = max(0, s.step - int(round(at / s.dt)))
                    held = max(0, int(s.age[i]) - since - (int(s.latency[i]) if s.latency is not None else 0))
                loss = Loss(uid, at, fault, self.dead.get(uid, math.nan), held, s.dt)
                self.lost[uid] = loss
                new.append(loss)
        if new:
            for loss in sorted(new, key=lambda x: (x.at, x.uid)):
                self._warn(loss.at, f'LOST: UAV {loss.uid} (hook released: {loss.cause()}); the team re-plans for '
                                    f'{self.team_size()}')
            for uid in [uid for uid in self.gamma if uid in self.lost]:
                del self.gamma[uid]
                self.path_err.pop(uid, None)
        if new or changed:
            self._judge_waiting()

    def explained_late(self, s) -> int:
        """Late commands that are a failure's, not the team's lateness: what a lost vehicle's held
        command made until its hook released, and a dead agent's held command so far."""
        total = sum(loss.held for loss in self.lost.values())
        for uid in self.dead:
            i = s.index_of(uid) if uid not in self.lost else -1
            if i >= 0 and s.age is not None:
                total += max(0, int(s.age[i]) - (int(s.latency[i]) if s.latency is not None else 0))
        return min(total, s.counters[4])

    def rtf(self):
        if self.t0_wall is None:
            return math.nan
        # up to the arrival of the newest state, not to now: the summary is written after the end
        wall = self.t_last_wall - self.t0_wall
        return (self.t_sim - self.t0_sim) / wall if wall > 0 else math.nan

    # ------------------------------------------------------------------ text
    def progress(self):
        if self.last_state is None:
            return
        if self.quiet:
            # the progress line is off, but a run that falls behind or chatters says so, once each
            for kind in ('LATE', 'SLACK', 'DIVERGED'):
                part = next((p for p in self.lateness().split('  ') if p.startswith(kind)), '')
                if part and kind not in self.warned:
                    self.warned.add(kind)
                    self._warn(self.t_sim, part)
            return
        g = self._members(self.gamma, self.t_sim)
        gm = sum(g) / len(g) if g else math.nan
        pct = 100.0 * gm / self.gamma_end if self.gamma_end and math.isfinite(self.gamma_end) else math.nan
        pe = self._members(self.path_err, self.t_sim)
        pe = max(pe) if pe else math.nan
        self.emit(f'[monitor] t={self.t_sim:7.2f} s{self.phase_text()}  gamma={gm:7.2f}/{self.gamma_end:.2f} m ({pct:5.1f}%)  '
                  f'RTF={self.rtf():5.1f}x  coord err={self.coord_error():.2e} m (worst {self._after()} '
                  f'{self.worst_coord:.2e})  path err={pe:.3f} m{self.team_text()}{self.lateness()}')

    def team_text(self) -> str:
        """The live line's team in force ('' while nothing has failed)."""
        if not self.faulted:
            return ''
        s = self.last_state
        text = f'  team {self.team_size()}/{s.n}'
        silent = sorted(uid for uid in self.dead if uid not in self.lost)
        if silent:
            text += f', UAV {", ".join(map(str, silent))} not answering'
        moving = [getattr(m, 'transition', 1.0) for uid, m in self.last_status.items()
                  if self.answering(uid, self.t_sim)]
        moving = [x for x in moving if math.isfinite(x) and x < 1.0]
        if moving:
            text += f', re-forming {math.floor(100.0 * min(moving)):.0f}%'
        return text

    def verdict(self) -> str:
        """'ok' or the problems of the run so far (_problems), of the team in force."""
        s = self.last_state
        slack_after = self.slack_after(s)
        skipped = sum(m.states_skipped for m in self.last_status.values()) if self.last_status else 0
        coord = self.worst_coord if math.isfinite(self.worst_coord) else math.inf
        late = s.counters[4] - self.explained_late(s) if self.faulted else s.counters[4]
        found = _problems(slack_after, self.max_residual, coord, late, skipped, s.counters[6],
                          self._after(SLACK_SETTLE, 'g'), self._after(SETTLE, 'g'))
        found += [f'NOT ANSWERING: UAV {uid} since {t:.2f} s (agent_dies), its hook still attached'
                  for uid, t in sorted(self.dead.items()) if uid not in self.lost]
        if self.ground and self.phases and self.phases[-1][1] == HOLD:
            found.append(f'HOLD from {self.phases[-1][0]:.2f} s: {self.phases[-1][2] or "(no reason given)"}')
        if found:
            return '; '.join(found)
        if self.lost:
            return (f'ok for the {self.team_size()} survivors (no chatter, residual and coordination within '
                    f'bounds, no late command)')
        return 'ok (no chatter, residual and coordination within bounds, no late command)'

    def lateness(self) -> str:
        """The live warning part of the line: late commands, paced steps, skipped states, slack
        (empty while none of them has happened)."""
        s = self.last_state
        if s is None:
            return ''
        slack, late, paced = s.counters[0], s.counters[4], s.counters[5]
        skipped = sum(m.states_skipped for m in self.last_status.values()) if self.last_status else 0
        ages = s.age
        if self.faulted:
            late -= self.explained_late(s)
            if ages is not None:
                ages = ages[[self.answering(int(uid), s.stamp) for uid in s.ids]]
        parts = []
        if late or paced or skipped:
            age = int(ages.max()) if ages is not None and len(ages) else 0
            parts.append(f'LATE: {late} commands, {paced} paced steps, {skipped} states skipped, '
                         f'command age {age} steps')
        if self.ground:
            if self.slack_ground:
                parts.append(f'SLACK: {self.slack_ground} transitions {self._after(SLACK_SETTLE, "g")}')
        elif self.slack_at_settle is not None and slack > self.slack_at_settle:
            parts.append(f'SLACK: {slack - self.slack_at_settle} transitions after {SLACK_SETTLE:g} s')
        if _missed(self.max_residual, self.worst_coord):
            parts.append(f'DIVERGED: coordination error {self.worst_coord:.2g} m, wire residual '
                         f'{self.max_residual:.2g} m')
        return ('  ' + '  '.join(parts)) if parts else ''

    def losses_text(self, s) -> str:
        """The summary's `vehicles lost` line ('' if no vehicle failed and no request was refused)."""
        refused = s.counters[7] if len(s.counters) > 7 else 0
        if not self.faulted and not refused:
            return ''
        lost = sorted(self.lost.values(), key=lambda x: (x.at, x.uid))
        text = ', '.join(f'UAV {x.uid} at {x.at:.2f} s ({x.kind()})' for x in lost) or 'none'
        for uid, t in sorted(self.dead.items()):
            if uid not in self.lost:
                text += f'; UAV {uid} not answering since {t:.2f} s (agent_dies), its hook attached'
        return (f'vehicles lost            {text}; survivors {self.team_size()} of {s.n}; '
                f'fault requests refused {refused}')

    def summary(self):
        s = self.last_state
        lines = ['', '==== CPF run summary ====']
        if s is None:
            lines.append('no state received from /cpf/sim')
            return '\n'.join(lines) + '\n'
        g = self._members(self.gamma, self.t_sim)
        lost_line = self.losses_text(s)
        silent = any(uid not in self.lost for uid in self.dead)
        team = f' (mean of the {len(g)} {"answering" if silent else "in the team"})' if self.faulted else ''
        attached = ' (attached wires only)' if self.lost else ''
        explained = self.explained_late(s) if self.faulted else 0
        held_by = ''
        if explained:
            who = sorted(set(self.lost) | set(self.dead))
            held_by = (f' ({explained} of them held for the failed UAV{"s" if len(who) > 1 else ""} '
                       f'{", ".join(map(str, who))})')
        lines += [f'simulated time           {self.t_sim:.2f} s ({s.step} steps, {s.n} UAVs)']
        if self.ground:
            lines.append(f'phases                   {self.phases_text()}')
            events = s.counters[8] if len(s.counters) > 8 else 0
            lines.append(f'ground contacts          {events} events; the load '
                         f'{"on" if getattr(s, "load_on_ground", False) else "off"} the ground, '
                         f'{int(np.count_nonzero(s.on_ground)) if getattr(s, "on_ground", None) is not None else 0} '
                         f'of {s.n} UAVs on it (last state)')
        if lost_line:
            lines.append(lost_line)
        lines += [
            f'real-time factor         {self.rtf():.1f}x',
            f'mission progress (gamma) {sum(g) / max(len(g), 1):.2f} / {self.gamma_end:.2f} m{team}',
            f'coordination error       now {self.coord_error():.2e} m, worst {self._after()} {self.worst_coord:.2e} m',
            f'path-following error     worst {self._after()} {self.worst_path:.4f} m',
            f'load speed (last)        {math.sqrt(sum(float(c) ** 2 for c in s.load_v)):.3f} m/s',
            f'mean wire tension        {self.tension_sum / max(self.tension_n, 1):.3f} N{attached}',
            f'max wire residual        {self.max_residual:.2e} m',
            f'slack transitions        {s.counters[0]}' + (f' ({self.slack_ground} in TRANSPORT after {SLACK_SETTLE:g} s)'
                                                         if self.ground else ''),
            f'commands rejected/saturated/stale  {s.counters[1]} / {s.counters[2]} / {s.counters[3]}',
            f'latency                  {_latency_text(s)}; late commands {s.counters[4]}{held_by}, '
            f'paced steps {s.counters[5]}' + (' (realtime ran below 1x to keep every command on time)'
                                              if s.counters[5] else ''),
        ]
        lines.append(f'verdict                  {self.verdict()}')
        if self.last_status and self.t_sim > 0:
            st = [self.last_status[i] for i in sorted(self.last_status)]
            lines.append(f'agents behind            states skipped {sum(m.states_skipped for m in st)}; slowest '
                         f'answer {1e3 * max(m.compute_time for m in st):.1f} ms (of the last statuses)')
            rates = ', '.join(f'{m.uav_id}: {m.gammas_sent / self._active_time(m):.1f}' for m in st)
            lines += [f'gamma messages per s     sent per agent {rates}',
                      f'gamma received/dropped   {sum(m.gammas_received for m in st)} / '
                      f'{sum(m.gammas_dropped for m in st)} (dropped by the link model)']
        return '\n'.join(lines) + '\n'

    def _active_time(self, m) -> float:
        """[s sim] agent m.uav_id was in the team: the run's, or up to its last status if it failed."""
        if m.uav_id in self.lost or m.uav_id in self.dead:
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if t > 0:
                return t
        return self.t_sim


class Monitor(Node):
    """The node: subscriptions and the progress timer around a RunWatch."""

    def __init__(self, n, quiet):
        super().__init__('cpf_monitor')
        self.watch = RunWatch(n, quiet)
        be = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(SystemState, '/cpf/state', self.on_state, be, raw=True)
        self.create_subscription(Mission, '/cpf/mission', self.on_mission, latched)
        for i in range(1, n + 1):
            self.create_subscription(AgentStatus, f'/uav{i}/status', self.watch.on_status, be)
        self.create_timer(1.0, self.watch.progress, clock=rclpy.clock.Clock())  # wall clock

    def on_mission(self, msg):
        self.watch.on_mission_end(msg.gamma_end)
        self.watch.on_mission_ground(getattr(msg, 'ground', False))

    def on_state(self, raw):
        self.watch.on_state_raw(raw, time.monotonic())

    def summary(self):
        return self.watch.summary()


def _problems(slack_after: int, residual: float, coord: float, late: int, skipped: int, breaks: int,
              slack_when: str = f'after {SLACK_SETTLE:g} s', coord_when: str = f'after {SETTLE:g} s') -> list:
    """What a run's numbers say went wrong (empty: nothing); slack_when, coord_when: the windows
    they were judged in (the words)."""
    out = []
    missed = _missed(residual, coord)
    if breaks:
        out.append(f'OUTSIDE THE MODEL at {breaks} steps (the reasons are in the sim log)')
    if slack_after:
        out.append(f'WIRES CHATTERED: {slack_after} slack transitions {slack_when}')
    if targets.RESIDUAL.key in missed:
        out.append(f'PHYSICS LEFT ITS MODEL: wire residual {residual:.2g} m')
    if targets.COORDINATION.key in missed:
        out.append(f'DIVERGED: coordination error {coord:.2g} m {coord_when}')
    if late:
        out.append(f'LATE: {late} commands acted later than their latency')
    if skipped:
        out.append(f'BEHIND: the agents skipped {skipped} states')
    return out


def _missed(residual: float, coord: float) -> set:
    """The keys of the monitor's targets (targets.MONITOR: the wire residual, a larger one is not a
    state of the modelled system; the paper scenario's coordination bound) these numbers miss."""
    return {o.key for o in targets.evaluate({targets.RESIDUAL.key: residual, targets.COORDINATION.key: coord},
                                            targets.MONITOR) if not o.ok}


def _latency_text(s) -> str:
    lat = sorted(set(int(x) for x in s.latency)) if s.latency is not None and len(s.latency) else [0]
    return f'{lat[0]} steps' if len(lat) == 1 else f'{lat[0]}..{lat[-1]} steps'


def main(argv=None):
    ap = argparse.ArgumentParser(prog='monitor', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--uavs', type=int, required=True, help='number of UAVs to listen to')
    ap.add_argument('--summary', help='write the summary to this file at the end')
    ap.add_argument('--quiet', action='store_true', help='no progress lines (a run that falls behind or whose '
                                                             'wires chatter is still reported, once; a lost '
                                                             'vehicle and a HOLD of the phases at once)')
    args = ap.parse_args(argv)
    rclpy.init()
    node = Monitor(args.uavs, args.quiet)

    def finish(*_):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, finish)
    executor = make_executor()
    executor.add_node(node)
    try:
        exit_with_parent()  # SIGTERM, hence the summary, when launch.sh dies
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        text = node.summary()
        if args.summary:
            with open(args.summary, 'w') as f:
                f.write(text)
        teardown(executor, [node])


if __name__ == '__main__':
    sys.exit(main())

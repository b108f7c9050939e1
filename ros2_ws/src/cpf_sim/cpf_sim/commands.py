"""Validation and holding of the agents' commands (pure module, no rclpy).

``CommandGate`` sits between the ``/uav<i>/cmd`` subscriptions and ``Dynamics.step``. It keeps the
last accepted command of every UAV (the one that is integrated, held while a UAV is silent) and
the bookkeeping of the lockstep protocol (docs/architecture.md):

* a command is **rejected** (reason returned, counted, nothing changes) if
  - its force or yaw rate is NaN or inf (``non-finite``), or it is malformed (``malformed``);
  - its uav_id is not 1..N (``unknown uav_id``), or not the one of the topic it came on
    (``uav_id mismatch``, counted through ``reject``);
  - lockstep: it answers a step other than the one being waited for: an older step is a late
    duplicate (``late``), a newer one cannot exist yet (``future step``); a second command for the
    same step is a duplicate (``duplicate``), the first one stands;
  - realtime: it answers a step newer than the last published one (``future step``) or not newer
    than the UAV's last accepted command (``late``);
  - its UAV's hook has released (``released``: cpf_sim.faults; its agent has left the team);
  - its gamma_step (the tag of the newest gamma the agent has broadcast) is newer than the step
    after the one it answers, or older than the UAV's gamma_step in force (``bad gamma_step``);
* an accepted command whose force exceeds max_thrust is scaled down to max_thrust, one whose
  yaw rate exceeds max_yaw_rate is clipped; a force the tilt limit will cap (or that has no upward
  component) is also flagged. Each such command counts once in ``saturated``.

**Latency.** A UAV with a state-to-command latency of d steps (``latency``, scenario
``uavs.latency_steps``) integrates over step k -> k + 1 the newest accepted command that answered a
state <= k - d (``in_force``): the command computed for state k is applied from step k + d. Until a
UAV has one, its initial (hover) command is held. A UAV that skipped state k - d (realtime: it
was behind) but has answered a newer state has that command act instead, early rather than late,
so that ``due`` (it has answered a state >= k - d) means no command acts later than d. ``age``
is how many steps old the state was that the command in force answered (d when on time, more
while a command is held or late, less when it acts early).
"""
from __future__ import annotations

import math
from collections import Counter
from typing import NamedTuple

import numpy as np

__all__ = ['CommandGate', 'Verdict', 'REASONS']

REASONS = ('non-finite', 'malformed', 'unknown uav_id', 'uav_id mismatch', 'late', 'future step', 'duplicate',
           'bad gamma_step', 'released')


class Verdict(NamedTuple):
    accepted: bool
    reason: str            # '' if accepted
    saturated: bool        # magnitude, yaw-rate or tilt limit active (accepted commands only)


class CommandGate:
    """Holds the commands in force. ``force`` (N,3) [N, world NED] and ``yaw_rate`` (N,) [rad/s]
    are what the next step integrates.

    n: number of UAVs; max_thrust, max_tilt [rad], max_yaw_rate [rad/s]: scalars or (N,);
    initial_force (N,3): held until a UAV first answers (e.g. the hover forces);
    latency: the state-to-command latency [steps], a scalar or (N,) (module doc)."""

    def __init__(self, n: int, max_thrust, max_tilt, max_yaw_rate, initial_force=None,
                 realtime: bool = False, latency=0):
        self.n = int(n)
        self.max_thrust = np.broadcast_to(np.asarray(max_thrust, dtype=float), (self.n,)).copy()
        self.tan_tilt = np.tan(np.broadcast_to(np.asarray(max_tilt, dtype=float), (self.n,)))
        self.max_yaw_rate = np.broadcast_to(np.asarray(max_yaw_rate, dtype=float), (self.n,)).copy()
        self.force = np.zeros((self.n, 3)) if initial_force is None else \
            np.array(initial_force, dtype=float).reshape(self.n, 3)
        self.yaw_rate = np.zeros(self.n)
        self.saturated_now = np.zeros(self.n, dtype=bool)  # flag of the command in force
        self.realtime = bool(realtime)
        self.expected_step = 0
        self.answered = np.zeros(self.n, dtype=bool)       # answered the step being waited for
        self.ever = np.zeros(self.n, dtype=bool)           # answered at least once
        self.last_step = np.full(self.n, -1, dtype=np.int64)
        self.gamma_step = np.zeros(self.n, dtype=np.uint64)   # of the command in force
        self.rejected = 0
        self.saturated = 0
        self.by_reason = Counter()
        self.latency = np.broadcast_to(np.asarray(latency, dtype=np.int64), (self.n,)).copy()
        if np.any(self.latency < 0):
            raise ValueError(f'latency must be >= 0 steps, got {self.latency.tolist()}')
        self.applied_step = np.full(self.n, -1, dtype=np.int64)   # the state the command in force answered
        self.age = np.zeros(self.n, dtype=np.int64)               # [steps] of the command in force
        self.late = 0              # [count] UAV-steps integrated with a command older than its latency
        # hooks released (cpf_sim.faults): not waited for, never late; their commands are ignored
        self.released = np.zeros(self.n, dtype=bool)
        # accepted commands not yet in force, per UAV: [(step, force, yaw_rate, saturated)]
        self._pending = [[] for _ in range(self.n)]

    # ------------------------------------------------------------------ queries
    def all_answered(self) -> bool:
        """Every UAV still in the team (hook not released) has answered the step waited for."""
        return bool((self.answered | self.released).all())

    def all_ever(self) -> bool:
        """Every UAV still in the team has answered at least once."""
        return bool((self.ever | self.released).all())

    def missing(self) -> list:
        """Ids (1..N) that have not answered the step being waited for."""
        return [int(i) + 1 for i in np.nonzero(~(self.answered | self.released))[0]]

    def commands(self):
        """(force (N,3), yaw_rate (N,)) in force (copies)."""
        return self.force.copy(), self.yaw_rate.copy()

    def due(self, step: int) -> np.ndarray:
        """(N,) bool: the UAV has answered a state >= step - latency, the one whose command the
        step from ``step`` integrates (realtime pacing waits for it)."""
        return (self.last_step >= int(step) - self.latency) | self.released

    def in_force(self, step: int):
        """The commands (force (N,3), yaw_rate (N,)) to integrate over ``step`` -> ``step`` + 1: each
        UAV's newest accepted command for a state <= step - latency (module doc). Updates
        ``saturated_now``, ``applied_step``, ``age`` and ``late``."""
        k = int(step)
        for i in range(self.n):
            queue, last = self._pending[i], None
            while queue and queue[0][0] <= k - self.latency[i]:
                last = queue.pop(0)
            if last is not None:
                self.applied_step[i], self.force[i], self.yaw_rate[i], self.saturated_now[i] = last
            if self.applied_step[i] < k - self.latency[i] and queue:
                # the UAV skipped state k - d (realtime: it was behind) but answered a newer one:
                # that one acts now, a step or so early, rather than an older one late
                self.applied_step[i], self.force[i], self.yaw_rate[i], self.saturated_now[i] = queue.pop(0)
        self.age = np.where(self.applied_step >= 0, k - self.applied_step, self.latency)
        self.late += int(np.count_nonzero((self.age > self.latency) & ~self.released))
        return self.commands()

    # ------------------------------------------------------------------ protocol
    def advance(self, step: int) -> None:
        """The sim moved on: it now waits for commands answering ``step``."""
        self.expected_step = int(step)
        self.answered[:] = False

    def reject(self, reason: str) -> Verdict:
        """Count a command rejected before it reached ``offer`` (e.g. its uav_id does not match
        the topic it came on: ``uav_id mismatch``)."""
        return self._reject(reason)

    def _reject(self, reason: str) -> Verdict:
        self.rejected += 1
        self.by_reason[reason] += 1
        return Verdict(False, reason, False)

    def offer(self, uav_id, step, force, yaw_rate, gamma_step=None) -> Verdict:
        """Validate one command; if accepted it replaces that UAV's command in force.
        gamma_step: ForceCommand.gamma_step (None: step + 1, the tag an agent that broadcasts on
        every step has sent)."""
        try:
            f = np.array(force, dtype=float).reshape(3)
            r = float(yaw_rate)
            uid = int(uav_id)
            k = int(step)
            gs = k + 1 if gamma_step is None else int(gamma_step)
        except (TypeError, ValueError, OverflowError):
            return self._reject('malformed')
        if not (np.isfinite(f).all() and math.isfinite(r)):
            return self._reject('non-finite')
        if not 1 <= uid <= self.n:
            return self._reject('unknown uav_id')
        i = uid - 1
        if self.released[i]:
            return self._reject('released')       # its hook has released: it is out of the team
        if self.realtime:
            if k > self.expected_step:
                return self._reject('future step')
            if k <= self.last_step[i]:
                return self._reject('late')
        else:
            if k < self.expected_step:
                return self._reject('late')
            if k > self.expected_step:
                return self._reject('future step')
            if self.answered[i]:
                return self._reject('duplicate')
        if gs > k + 1 or (self.ever[i] and gs < int(self.gamma_step[i])):
            return self._reject('bad gamma_step')
        sat = False
        norm = math.hypot(f[0], f[1], f[2])               # no overflow for huge values
        if norm > self.max_thrust[i]:
            f *= self.max_thrust[i] / norm
            sat = True
        if abs(r) > self.max_yaw_rate[i]:
            r = math.copysign(self.max_yaw_rate[i], r)
            sat = True
        up = -f[2]
        if math.hypot(f[0], f[1]) > max(up, 0.0) * self.tan_tilt[i] + 1e-12:
            sat = True
        self._pending[i].append((k, f, r, sat))
        self.answered[i] = True
        self.ever[i] = True
        self.last_step[i] = k
        self.gamma_step[i] = gs
        if sat:
            self.saturated += 1
        return Verdict(True, '', sat)

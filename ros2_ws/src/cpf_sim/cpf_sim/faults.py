"""The sim's side of vehicle faults (pure module, no rclpy): when a hook releases, and what a
released vehicle flies.

``FaultKeeper`` holds the faults of a run: the scenario's ``faults:`` entries and the requests of
``/cpf/inject_fault`` (checked by cpf_core.faults.request_problem; a refused one is counted in
``rejected`` and ``SystemState.rejected_faults``). The node and the single-process loop call it at
the same points of every step, so that both give the same states:

1. ``note_stale(stale)`` with the UAVs whose command is held for the step (cpf_sim.protocol);
2. ``override(state, commands)`` before the physics step: a released vehicle flies its failsafe;
3. ``apply(dyn, state, info, commands, external)`` on every new state, at its time t:
   - a ``release`` fault with at <= t releases UAV k's hook (``Dynamics.release``);
   - an ``agent_dies`` fault with at <= t flags UAV k ``FAULT_AGENT_DIES`` in the state; its agent,
     reading that, stops answering for good (cpf_agent.protocol), as a crashed companion computer.
     Nothing else happens to the vehicle then: it holds its last command, as today, until
   - the failsafe: a vehicle whose command has been held (stale) for ``uavs.failsafe_timeout`` s of
     sim time releases its hook (``FAULT_FAILSAFE``), whatever silenced its agent (an injected
     death, a killed process, a cut link). A timeout of 0 turns it off: a silent vehicle then holds
     its last command for ever, and a restarted agent can rejoin (tests/test_rejoin.py).

A fault still scheduled for a vehicle that its failsafe has already released is dropped. A
released vehicle leaves the load for good, and flies clear: the sim commands it to hold the
point ``uavs.failsafe_climb`` above where it released (a PD on position, HOLD_KP and HOLD_KD, with
gravity compensated), so that the team flies on without it. It stays in the state (its row, flagged
``released``) and is integrated as before; a command its agent still sends is refused
(cpf_sim.commands, reason ``released``).
A real vehicle would then land; the ground is not modelled here.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from cpf_core.faults import FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_NONE, FAULT_RELEASE, Fault, request_problem

__all__ = ['FaultKeeper', 'FAULT_NONE', 'FAULT_RELEASE', 'FAULT_AGENT_DIES', 'FAULT_FAILSAFE', 'HOLD_KP', 'HOLD_KD']

HOLD_KP = 1.0       # [1/s^2] failsafe hold of a released vehicle: position gain (per kg)
HOLD_KD = 2.0       # [1/s]   ... and velocity gain: critically damped at 1 rad/s
_EPS = 1e-9         # [s] a fault at t is due on the state stamped t


class FaultKeeper:
    """Faults of one run. n UAVs, dt [s] the physics step; failsafe_timeout [s sim], climb [m],
    masses [kg]: per UAV (the scenario's uavs.*); gravity [m/s^2]; faults: the scenario's."""

    def __init__(self, n: int, dt: float, failsafe_timeout, climb, masses, gravity: float, faults=()):
        self.n, self.dt = int(n), float(dt)
        self.timeout = np.broadcast_to(np.asarray(failsafe_timeout, dtype=float), (self.n,)).copy()
        self.climb = np.broadcast_to(np.asarray(climb, dtype=float), (self.n,)).copy()
        self.mass = np.broadcast_to(np.asarray(masses, dtype=float), (self.n,)).copy()
        self.gravity = float(gravity)
        self.fault = np.zeros(self.n, dtype=np.uint8)          # FAULT_* in force
        self.released = np.zeros(self.n, dtype=bool)
        self.released_at = np.full(self.n, -1.0)                # [s sim]
        self.hold = np.zeros((self.n, 3))                       # [m, ned] failsafe hold points
        self.silent = np.zeros(self.n, dtype=np.int64)          # steps its command has been held in a row
        self.scheduled: list = sorted(faults, key=lambda f: (f.at, f.uav))
        self.rejected = 0
        self.by_reason = Counter()
        self.log: list = []                                     # lines for the node to log (taken by take_log)

    # ------------------------------------------------------------------ requests
    def faulted(self) -> set:
        """Ids with a fault scheduled or in force."""
        return {f.uav for f in self.scheduled} | {int(i) + 1 for i in np.nonzero(self.fault)[0]}

    def request(self, uav, kind: str, at: float, now: float) -> str:
        """A runtime fault request (at < 0: at the next step, ``now + dt``); '' if it is scheduled,
        else the reason (counted). ``now`` is the time of the state in force, already published:
        a fault at it or before is in the past."""
        try:
            at = float(at)
        except (TypeError, ValueError):
            pass
        if isinstance(at, float) and at < 0.0:
            at = now + self.dt
        why = request_problem(uav, kind, at, self.n, now, self.faulted())
        if why:
            self.rejected += 1
            self.by_reason[why.split(':')[0]] += 1
            return why
        self.scheduled.append(Fault(int(uav), float(at), str(kind)))
        self.scheduled.sort(key=lambda f: (f.at, f.uav))
        return ''

    # ------------------------------------------------------------------ per step
    def note_stale(self, stale) -> None:
        """The UAVs whose command is held (stale) for the step being integrated."""
        held = np.asarray(stale, dtype=bool) & ~self.released
        self.silent = np.where(held, self.silent + 1, 0)

    def override(self, state, commands):
        """The commands to integrate: a released vehicle's is its failsafe hold (module doc)."""
        if not self.released.any():
            return commands
        force, yaw_rate = commands
        force, yaw_rate = np.array(force, dtype=float), np.array(yaw_rate, dtype=float)
        r = self.released
        m = self.mass[r][:, None]
        f = m * (HOLD_KP * (self.hold[r] - state.p[r]) - HOLD_KD * state.v[r])
        f[:, 2] -= m[:, 0] * self.gravity
        force[r] = f
        yaw_rate[r] = 0.0
        return force, yaw_rate

    def apply(self, dyn, state, info, commands, external):
        """The faults due at the new ``state``'s time: returns (state, info), released hooks
        applied (info evaluated again at the released state, its events kept)."""
        t = state.step * self.dt                # [s sim] as the state's stamp (state.t sums the steps)
        rows, notes = [], []
        while self.scheduled and self.scheduled[0].at <= t + _EPS:
            f = self.scheduled.pop(0)
            i = f.uav - 1
            if self.released[i]:
                continue               # its failsafe released it first: the hook is gone already
            if f.kind == 'release':
                self.fault[i] = FAULT_RELEASE
                rows.append(i)
                notes.append(f'UAV {f.uav}: hook released at t = {t:.2f} s (fault release, at {f.at:g} s)')
            else:
                self.fault[i] = FAULT_AGENT_DIES
                notes.append(f'UAV {f.uav}: its agent is made to stop answering at t = {t:.2f} s (fault '
                             f'agent_dies, at {f.at:g} s); the failsafe releases the hook after '
                             f'{self.timeout[i]:g} s of held commands')
        due = (self.timeout > 0.0) & (self.silent * self.dt >= self.timeout - _EPS) & ~self.released
        due[rows] = False
        for i in np.nonzero(due)[0]:
            self.fault[i] = FAULT_FAILSAFE
            rows.append(int(i))
            notes.append(f'UAV {i + 1}: failsafe: its command has been held for {self.silent[i] * self.dt:.2f} s '
                         f'(failsafe_timeout {self.timeout[i]:g} s); hook released at t = {t:.2f} s')
        self.log.extend(notes)
        if not rows:
            return state, info
        rows = sorted(set(rows))
        self.released[rows] = True
        self.released_at[rows] = t
        self.hold[rows] = state.p[rows] - np.array([0.0, 0.0, 1.0]) * self.climb[rows][:, None]
        new = dyn.release(state, rows)
        again = dyn.evaluate(new, commands, external)
        again.transitions = info.transitions
        again.model_break = getattr(info, 'model_break', '')
        return new, again

    def take_log(self) -> list:
        """The lines to log since the last call."""
        out, self.log = self.log, []
        return out

    def fields(self):
        """(fault (N,) uint8, released (N,) bool, released_at (N,) [s sim]) for the state message."""
        return self.fault.copy(), self.released.copy(), self.released_at.copy()

"""What an agent holds of a neighbour's gamma, and when it broadcasts its own (pure module).

The coordination law (50) couples an agent to its neighbours' gamma_j. Over a network the agent
only holds the newest broadcast (tag b, gamma_b) that has reached it, and derives from it an
estimate gamma_hat_j of gamma_j now, in two stages (analysis/comm_theory.py derives the delay
margins; README.md, "Communication", sums them up):

1. **Nominal propagation** (``NominalTrack``): gamma_b is carried from its step to now along the
   mission's speed profile, r' = v_L(r), r(t_b) = gamma_b (RK4 on the step grid). It carries the
   broadcast with the *nominal* rate, not with the sender's gamma_dot_b, which contains the
   sender's own coordination correction: feeding that back over a delay tau is what destabilised
   the first-order prediction gamma_b + gamma_dot_b tau beyond tau = 0.05 s. Once the team is
   coordinated, gamma_dot_j = v_L(gamma_j), so r is exact and there is no gamma_dot tau lag.
2. **A first-order filter** (``NeighborEstimate``), on a link with a delay: zeta' = v_L(zeta) +
   (r - zeta) / T, with T = FILTER_FACTOR / (k_eta + K2). With T > 1 / (k_eta + K2) the delayed neighbours' term is
   smaller than the agent's own undelayed one at every frequency, on every graph and for every
   K1, so the loop is stable for every constant delay (the agents' common mode included, which
   nominal propagation alone leaves unstable from 0.145 s on with the paper's gains). It adds no
   steady-state lag: on the nominal motion r = zeta. On a link without delay there is no delayed
   loop to stabilise, and the filter is left out (T = 0: zeta = r): its lag would only take
   damping from the fastest disagreement modes, which on a ring of 12 made the wires chatter
   through the start transient.

The sender (``Trigger``) keeps the same NominalTrack of its own last broadcast, the estimate its
neighbours start from, and broadcasts again when its gamma has left it by more than
``threshold``, when ``heartbeat`` has passed, and, after a threshold event, ``repeat`` more times
``repeat_interval`` apart (a broadcast lost on a link is then not the last word for a heartbeat).

Every quantity lives on the step grid (integer steps of dt), so that a sender and its receivers,
and two runs of a lockstep, compute the same floats.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

SpeedFn = Callable[[float], float]      # gamma [m] -> v_L(gamma) [m/s]

FILTER_FACTOR = 2.0     # T = FILTER_FACTOR / (k_eta + K2); > 1 is delay-independent (see above)


def filter_time_constant(k_eta: float, k2: float, factor: float = FILTER_FACTOR) -> float:
    """[s] T of the neighbour filter for the gains k_eta, K2 [1/s]."""
    return float(factor) / (float(k_eta) + float(k2))


def nominal_step(speed: SpeedFn, gamma: float, h: float) -> float:
    """gamma advanced by h [s] (h < 0: backwards) along r' = v_L(r): one RK4 step."""
    k1 = speed(gamma)
    k2 = speed(gamma + 0.5 * h * k1)
    k3 = speed(gamma + 0.5 * h * k2)
    k4 = speed(gamma + h * k3)
    return gamma + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


class NominalTrack:
    """One broadcast (tag, gamma_b) carried along the speed profile: value(step) = r(step dt)."""

    __slots__ = ('speed', 'dt', 'tag', 'gamma', '_step', '_value')

    def __init__(self, speed: SpeedFn, dt: float, tag: int, gamma: float):
        self.speed, self.dt = speed, float(dt)
        self.tag, self.gamma = int(tag), float(gamma)
        self._step, self._value = self.tag, self.gamma

    def value(self, step: int) -> float:
        """r at ``step`` [m]: stepped from the broadcast one dt at a time (cached forwards)."""
        step = int(step)
        if step < self._step:
            if step >= self.tag:
                self._step, self._value = self.tag, self.gamma
            else:                                # before the broadcast (realtime: a gamma of a later step)
                g = self.gamma
                for _ in range(self.tag - step):
                    g = nominal_step(self.speed, g, -self.dt)
                return g
        while self._step < step:
            self._value = nominal_step(self.speed, self._value, self.dt)
            self._step += 1
        return self._value


class NeighborEstimate:
    """A receiver's estimate of one neighbour: the NominalTrack of the broadcast in force,
    filtered (zeta). ``at(step, tag, gamma)`` gives (gamma_hat, gamma_hat_dot) at ``step`` from
    the broadcast (tag, gamma) in force then; it must be called with non-decreasing steps (a
    repeated step returns the same values)."""

    __slots__ = ('speed', 'dt', 'T', 'track', 'step', 'zeta', 'rate')

    def __init__(self, speed: SpeedFn, dt: float, T: float):
        self.speed, self.dt, self.T = speed, float(dt), float(T)
        self.track: NominalTrack | None = None
        self.step = None
        self.zeta = 0.0
        self.rate = 0.0

    def _use(self, tag: int, gamma: float) -> NominalTrack:
        tr = self.track
        if tr is None or tr.tag != int(tag) or tr.gamma != float(gamma):
            tr = self.track = NominalTrack(self.speed, self.dt, tag, gamma)
        return tr

    def at(self, step: int, tag: int, gamma: float) -> tuple[float, float]:
        step = int(step)
        tr = self._use(tag, gamma)
        if self.T <= 0.0:                                # no filter: the broadcast carried nominally
            self.step, self.zeta = step, tr.value(step)
            self.rate = self.speed(self.zeta)
            return self.zeta, self.rate
        if self.step is None or step < self.step:        # the first one (or a step back): no filter history
            self.step, self.zeta = step, tr.value(step)
        elif step > self.step:
            alpha = 1.0 - math.exp(-self.dt / self.T)
            z = self.zeta
            for s in range(self.step + 1, step + 1):     # one filter step per sim step (skipped ones too)
                zp = nominal_step(self.speed, z, self.dt)
                z = zp + alpha * (tr.value(s) - zp)
            self.step, self.zeta = step, z
        self.rate = self.speed(self.zeta) + (tr.value(step) - self.zeta) / self.T
        return self.zeta, self.rate


@dataclass
class Trigger:
    """The sender's side: its neighbours' starting estimate of its gamma (the NominalTrack of its
    last broadcast), and when to broadcast again."""

    speed: SpeedFn
    dt: float
    threshold: float                # [m]; 0: every step
    heartbeat: float                # [s sim]
    repeat: int                     # fresh broadcasts after a threshold event
    repeat_interval: float          # [s sim] between them
    track: NominalTrack | None = None
    force: bool = True              # broadcast at the next chance (start, restart, graph change)
    repeats_left: int = 0
    next_repeat: int = 0            # step of the next repeat

    @property
    def tag(self) -> int:
        return -1 if self.track is None else self.track.tag

    def estimate(self, step: int) -> float:
        """gamma_hat at ``step``: the last broadcast carried nominally (what a neighbour that got it
        starts from)."""
        return self.track.value(step)

    def reason(self, step: int, gamma: float, held: bool = False) -> str:
        """Why to broadcast gamma at ``step`` ('': not now). ``held``: gamma is held (a phase
        outside TRANSPORT, cpf_core.phases: nobody uses it), so only the heartbeat is due."""
        if self.force or self.track is None:
            return 'forced'
        if self.threshold <= 0.0 and not held:
            return 'every step'
        if (step - self.track.tag) * self.dt >= self.heartbeat - 1e-9:
            return 'heartbeat'
        if held:
            return ''
        if abs(gamma - self.estimate(step)) > self.threshold:
            return 'threshold'
        if self.repeats_left > 0 and step >= self.next_repeat:
            return 'repeat'
        return ''

    def sent(self, step: int, gamma: float, reason: str = '') -> None:
        """gamma was broadcast, tagged ``step``, for ``reason``."""
        self.track = NominalTrack(self.speed, self.dt, step, gamma)
        self.force = False
        if reason == 'threshold':
            self.repeats_left = int(self.repeat)
        elif reason == 'repeat':
            self.repeats_left -= 1
        if self.repeats_left > 0:
            self.next_repeat = int(step) + max(1, int(round(self.repeat_interval / self.dt)))

"""One agent's per-step computation, independent of ROS (pure Python and numpy).

`AgentCore.step` is everything agent i does for one state step k:
  1. take each neighbour's gamma_j at the time of step k, as AgentProtocol.neighbor_gammas
     estimates it from the broadcasts that have reached the agent (cpf_agent.estimate);
  2. evaluate the formation reference at its own gamma_k, the coordination input v_tilde_i (50)
     and the path-following control law (39), (31), (44);
  3. propagate its own (gamma, gamma_dot) exactly over dt (coordination.propagate_gamma), so that
     it holds gamma_{k+1}, which the node publishes before the command.
With a state-to-command latency of d steps, step 2 is evaluated where the command will act: at the
UAV's state predicted d steps ahead under the commands already sent, and at gamma carried d steps
at its rate (cpf_agent.latency).
The node (agent_node.py) only converts messages and decides when to call `step`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np

from .controller import TENSION_YIELD, ControlOutput, Gains, PathFollower, xyz
from .coordination import propagate_gamma, v_tilde_row
from .latency import SelfPredictor

GAMMA_HISTORY = 16          # gammas kept per neighbour, at least (AgentProtocol keeps more for long delays)


@dataclass(frozen=True)
class NeighborGamma:
    """The last gamma received from a neighbour: value [m], rate [m/s], sim time t [s] it holds at, step,
    and the tilt law's shared estimate that rode on it (PathParameter.load_bias_*; None: none)."""

    gamma: float
    gamma_dot: float
    t: float
    step: int
    load: tuple | None = None        # [m, ned] (cpf_agent.load_law.TiltLaw.shared)


NO_LOAD = (math.nan, math.nan, math.nan)     # PathParameter.load_bias_* of an agent with nothing to share


def shared_load(load) -> tuple | None:
    """A received PathParameter's load_* as a 3-tuple of floats, or None (absent, or not finite)."""
    if load is None or len(load) != 3:
        return None
    v = tuple(float(x) for x in load)
    return v if all(math.isfinite(x) for x in v) else None


@dataclass
class NeighborBuffer:
    """gamma received from one neighbour, by step (the most recent ``keep``)."""
    by_step: dict = field(default_factory=dict)
    newest: NeighborGamma | None = None
    keep: int = GAMMA_HISTORY

    def add(self, nb: NeighborGamma) -> None:
        self.by_step[nb.step] = nb
        if len(self.by_step) > self.keep:
            for s in sorted(self.by_step)[:-self.keep]:
                del self.by_step[s]
        if self.newest is None or nb.step >= self.newest.step:
            self.newest = nb

    def best_for(self, step: int) -> NeighborGamma | None:
        """The newest gamma with a step <= `step`, else the newest of all."""
        older = [s for s in self.by_step if s <= step]
        if older:
            return self.by_step[max(older)]
        return self.newest


@dataclass(frozen=True)
class StepResult:
    output: ControlOutput
    v_tilde: float
    gamma: float          # gamma_k used for the command
    gamma_dot: float
    gamma_next: float     # gamma_{k+1}
    gamma_dot_next: float


def hover_force(mass: float, gravity: float, tau_L: Any) -> tuple:
    """The force [N, ned] that holds a UAV of ``mass`` [kg] still against gravity and the cable
    force tau_L [N, ned] acting on it: -m g e3 - tau_L (what an agent commands once the mission
    has ended)."""
    fx, fy, fz = xyz(tau_L)
    return (-fx, -fy, -float(mass) * float(gravity) - fz)


def _measured(p, v, tau_L, psi) -> tuple:
    """The UAV's measured position, velocity, cable force (3 floats each) and yaw (a float);
    ValueError if one is not finite."""
    p, v, tau_L, psi = xyz(p), xyz(v), xyz(tau_L), float(psi)
    if not all(map(math.isfinite, (*p, *v, *tau_L, psi))):
        raise ValueError('UAV state or cable force is not finite')
    return p, v, tau_L, psi


class AgentCore:
    """State and per-step logic of one agent.

    ref_fn(gamma) -> FormationRef of this UAV (fields p, dp, ddp, psi, dpsi, v, dv).
    gamma_dot0 defaults to v_L(gamma0), i.e. eta(0) = 0.
    """

    def __init__(self, ref_fn: Callable[[float], Any], mass: float, drag: Any, gains: Gains,
                 gravity: float, gamma0: float, gamma_dot0: float | None = None, load_law=None,
                 force_observer=None):
        if not math.isfinite(float(gamma0)):
            raise ValueError(f'gamma0 must be finite, got {gamma0!r}')
        self.ref_fn = ref_fn
        self.gains = gains
        self.follower = PathFollower(mass, drag, gains, gravity)
        self.gamma = float(gamma0)
        self.gamma_dot = float(ref_fn(self.gamma).v) if gamma_dot0 is None else float(gamma_dot0)
        if not math.isfinite(self.gamma_dot):
            raise ValueError(f'gamma_dot0 must be finite, got {self.gamma_dot!r}')
        self.predictor = SelfPredictor(mass, self.follower.drag, self.follower.gravity)
        self.compensate = True     # False: the law at the state as measured, whatever the latency (analysis only)
        self.load_law = load_law   # cpf_agent.load_law.TiltLaw, or None: the paper's law
        self.force_observer = force_observer   # cpf_agent.load_law.ForceObserver, or None

    def coast(self, duration: float) -> None:
        """Dead-reckon gamma over ``duration`` [s] of skipped steps: gamma += gamma_dot * duration."""
        self.gamma += self.gamma_dot * float(duration)

    def step(self, t: float, dt: float, p: Any, v: Any, psi: float, tau_L: Any,
             neighbors: Mapping[int, NeighborGamma], *, step: int, latency: int) -> StepResult:
        """Compute the command for the state ``step`` at time t and advance gamma by dt. ``neighbors``:
        each neighbour's (gamma, gamma_dot) at time t (AgentProtocol.neighbor_gammas), held to
        first order over the step. ``latency`` [steps] (the mission's uavs.latency_steps): the
        command acts from step + latency, and the law is evaluated there (module doc; the commands
        sent are ``record``-ed).

        Raises ValueError (leaving the state unchanged) if the inputs or the result are not finite.
        """
        p, v, tau_L, psi = _measured(p, v, tau_L, psi)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f'dt must be finite and > 0 s, got {dt!r}')
        ng = [nb.gamma for nb in neighbors.values()]
        ngd = [nb.gamma_dot for nb in neighbors.values()]
        gamma, gamma_dot = self.gamma, self.gamma_dot
        if self.load_law is not None:              # tilts the frame of ref_fn by the load's error
            self.load_law.update(t, p, tau_L, gamma, self.ref_fn, neighbors)
            ky = self.load_law.tension_yield
            self.follower.tension_yield = TENSION_YIELD if ky is None else ky
        shift = self.load_law.shift if self.load_law is not None else None
        ref = self.ref_fn(gamma)
        vl, dvl = float(ref.v), float(ref.dv)
        g = self.gains
        vt = v_tilde_row(gamma, gamma_dot, vl, ng, g.k1, g.k2)
        self.follower.observe_load(tau_L, self.ref_fn)
        if latency > 0 and self.compensate:
            p, v = self.predictor.predict(p, v, tau_L, dt, self.predictor.pending(step, latency))
            gamma_c = gamma + gamma_dot * latency * dt
            out = self.follower.compute(p, v, psi, tau_L, gamma_c, gamma_dot, self.ref_fn(gamma_c), vt, shift)
        else:
            out = self.follower.compute(p, v, psi, tau_L, gamma, gamma_dot, ref, vt, shift)
        if self.force_observer is not None:        # the outside force on this UAV, taken off its command
            d = self.force_observer.update(step, t, v, tau_L, latency)
            out = replace(out, force=out.force - np.asarray(d))
            self.force_observer.record(step, out.force)
        g_next, gd_next = propagate_gamma(gamma, gamma_dot, dt, vl, dvl, out.h3, ng, ngd, g)
        if not (all(map(math.isfinite, out.force.tolist())) and math.isfinite(out.yaw_rate)
                and math.isfinite(g_next) and math.isfinite(gd_next)):
            raise ValueError('control output is not finite (reference or state out of range)')
        res = StepResult(output=out, v_tilde=vt, gamma=gamma, gamma_dot=gamma_dot,
                         gamma_next=g_next, gamma_dot_next=gd_next)
        self.gamma, self.gamma_dot = g_next, gd_next
        return res

    def step_phase(self, t: float, dt: float, p: Any, v: Any, psi: float, tau_L: Any, ref_at: Callable, *,
                   step: int, latency: int) -> StepResult:
        """The command for the state at time t in a phase outside TRANSPORT (cpf_core.phases):
        the same law tracking ``ref_at(t)`` (a cpf_core.phases.PhaseRef: a reference in time,
        v = 1), with gamma held (no coordination: the phase rule keeps the team together). With a
        latency of d steps the law is evaluated at the state predicted d steps ahead and the
        reference there (as ``step``). Raises ValueError (state unchanged) if not finite."""
        if self.load_law is not None:              # outside TRANSPORT: the paper's frame and tension sharing
            self.load_law.off()
            self.follower.tension_yield = TENSION_YIELD
        p, v, tau_L, psi = _measured(p, v, tau_L, psi)
        self.follower.observe_load(tau_L, self.ref_fn)
        if latency > 0 and self.compensate:
            p, v = self.predictor.predict(p, v, tau_L, dt, self.predictor.pending(step, latency))
            t = t + latency * dt
        out = self.follower.compute(p, v, psi, tau_L, self.gamma, 1.0, ref_at(t), 0.0)
        if not (all(map(math.isfinite, out.force.tolist())) and math.isfinite(out.yaw_rate)):
            raise ValueError('control output is not finite (reference or state out of range)')
        g, gd = self.gamma, self.gamma_dot
        return StepResult(output=out, v_tilde=0.0, gamma=g, gamma_dot=gd, gamma_next=g, gamma_dot_next=gd)

    def record(self, step: int, force) -> None:
        """The command [N, ned] sent for state ``step`` (for the latency prediction)."""
        self.predictor.record(step, force)

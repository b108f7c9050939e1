"""The load-aware tilt law (issue 30; docs/load_control.md), pure: what one agent adds to the
paper's law when the scenario's ``load_control.law`` is ``tilt``.

It reads this UAV's own position p_i and its own wire's force tau_L,i (a load cell and a
cable-angle sensor on a real vehicle). While the wire is taut (|tau_L,i| >= min_tension) the load
is at p_i + L_i u_i, u_i = tau_L,i / |tau_L,i| (the wire pulls the UAV towards the load), and its
error from its path point is e = p_i + L_i u_i - p_L(gamma_i). The law forms

    b = kp e + kd de/dt + ki int e        [m/s^2, world]

(de/dt from a second-order observer of e, natural frequency 1 / ``filter``; with ``share`` > 0 the
slow part of b is agreed with the neighbours over the links: TiltLaw._slow; |b| <= max_bias, the integral
held while b is at the bound), faded in from ``delay`` to ``delay + rise`` seconds after the law's
first measurement (the paper's mission starts with the gammas 0.5 m apart: until the team agrees,
the load is far from every agent's path point, and the paper's law takes care of that) and tilts the agent's load frame by it
(cpf_core.formation.LoadFrame.set_bias): the formation leans so that the wires' resultant
balances the weight, the load's acceleration and the force m_l b together, with equal tensions.
A steady outside force F on the load is carried with e -> 0 and b -> F / m_l. Every agent
measures the same load through its own wire, so the agents form the same b without a message.
A slack wire measures nothing: b is held, and at the next measurement the error's rate observer
restarts at e and no integral counts the spell. While the agent's own |e| is beyond ``swing_limit``
(> 0), a swing outside the small angles the law is designed on, it applies no b and holds its
integral; the rate observer and the slow part go on (docs/load_control.md, "The swing limit").
Outside TRANSPORT (the phases) the frame is the paper's.
With ``shift_kp`` or ``shift_kd`` > 0 the law also moves the UAV's reference by
s = -fade (shift_kp e + shift_kd de/dt), e less its slow part with ``share`` > 0 (TiltLaw.shift):
the controller's force tracks p_d + s, gamma's dynamics do not. The load answers a shift at once,
through its wires, where the tilt acts through their angles (docs/load_control.md, "The shift").
After a loss (the re-planned reference has a frame of its own) the law hands over to the paper's for
good, unless two survive and ``pair_kp`` is not 0: it then restarts on the pair's frame as
b = pair_kp e, faded in from ``pair_delay`` after the re-plan over ``rise`` (no rate, no integral,
nothing shared). The pair's swing is a 2.6 m pendulum at 1.9 rad/s, where the UAVs' own position
loop lags the tilt by about a quarter period: a negative pair_kp then damps it (docs/load_control.md,
"Two after a loss").

A rigid load (the reference has ``attach_offset``: cpf_core.level_formation) is flown by that same
proportional law from the start, b = pair_kp e faded in from ``pair_delay``, and restarted on every
re-plan: the wire ends at its attachment point, so e is the attachment point's error,
e = p_i + L_i u_i - (p_L(gamma_i) + R_d(gamma_i) r_i). Wires at separate points of a body do not
hold it under fixed UAVs: it sways on them, as the load sways under a pair, and the negative gain
damps that sway (docs/rigid_load.md, "Damping the swing"). The team's PID on e would excite it.
With ``pair_ki`` > 0 a rigid load's law is b = pair_kp e + pair_ki int e, the integral grown from
the fade, held at max_bias, and not grown over a time the law measured nothing (slack, outside
TRANSPORT); it carries a steady outside force with e -> 0 (docs/rigid_load.md, "In the air").
"""
from __future__ import annotations

import math

from .agent_core import NO_LOAD
from .controller import TENSION_YIELD

RATE_DAMPING = 0.7                         # the rate observer's damping ratio
MAX_SHIFT = 1.0                            # [m] |s| is bounded by it, paper.yaml's swing_limit: beyond it the law's
#                                            small angles are gone (docs/load_control.md, "The shift")

__all__ = ['TiltLaw', 'ForceObserver', 'load_law_of', 'force_observer_of']


class TiltLaw:
    """One agent's tilt law (cpf_core.load_control.LoadControl ``gains``, its wire's ``length`` [m])."""

    def __init__(self, gains, length: float):
        self.g = gains
        self.length = float(length)
        self.integral = [0.0, 0.0, 0.0]       # [m s] int e dt
        self.rate = [0.0, 0.0, 0.0]           # [m/s] de/dt, observed (_observe)
        self.prev = None                      # (t [s], e [m]) of the last measurement
        self.est = None                       # [m] the rate observer's e
        self.slow = None                      # [m] the low-passed e (``share``)
        self.slow_bias = None                 # [m/s^2] s_i, what this agent shares (``shared``)
        self.bias = (0.0, 0.0, 0.0)           # [m/s^2] b in force
        self.frame = None
        self.t0 = None                        # [s] the first measurement
        self.handed_over = False              # after a loss: the paper's law for good
        self.pair = False                     # after a loss to two, or a rigid load: b = pair_kp e
        self.held = False                     # slack or off since the last measurement: the integrals skip the time, the rate observer restarts
        self.fade = 0.0                       # [-] the team's law's fade-in at the last measurement (0 .. 1)
        self.beyond = False                   # the own |e| beyond swing_limit at the last measurement: no b
        self._shift = None                    # [m] the reference's shift in force (``shift``), None: none

    @property
    def tension_yield(self):
        """The tension sharing's yield kappa [-] for the agent's controller while the team's law flies:
        ``tension_yield`` faded in from the sharing's own with b (from ``delay`` over ``rise``), else
        None, the sharing's own: before the first measurement, while the wire is slack or the law off
        (``held``), while the own |e| is beyond ``swing_limit`` (``beyond``: no b either), after a loss
        (handed over, or the pair's law) and on a rigid load (docs/load_control.md, "Stiff or
        yielding")."""
        k = self.g.tension_yield
        if k is None or self.t0 is None or self.held or self.beyond or self.handed_over or self.pair:
            return None
        return k if self.fade >= 1.0 else TENSION_YIELD + self.fade * (k - TENSION_YIELD)

    @property
    def shift(self):
        """[m, world] the move of the UAV's reference that the controller's force tracks (PathFollower.compute's
        ``shift``), or None: s = -fade (shift_kp e + shift_kd de/dt), in 3-D, with share > 0 on the fast part
        e - slow(e) (b's own part: an agent's steady sensor bias moves no reference), |s| <= MAX_SHIFT, formed
        with b and held with it while the wire is slack (after a spell, or outside TRANSPORT, formed again at
        the next measurement with the rate restarted at 0); None with shift_kp and shift_kd 0, at the law's
        first measurement, beyond ``swing_limit`` (dropped at once, as b is), outside TRANSPORT, after a loss
        (hand-over, the pair's law) and on a rigid load (docs/load_control.md, "The shift")."""
        return self._shift

    @property
    def shared(self) -> tuple:
        """[m/s^2] what this agent shares over its links (PathParameter.load_bias_*): its slow bias
        s_i = kp slow(e_i) + ki int e_i (NaN before its second measurement, or with ``share`` 0)."""
        return tuple(self.slow_bias) if self.slow_bias is not None and self.g.share > 0.0 else NO_LOAD

    def _slow(self, e: list, grow: float, dt: float, neighbors, fade: float) -> tuple:
        """(the slow bias the agent applies [m/s^2], the pull on its integral [m]) with ``share`` > 0.

        e's slow part is a low-pass of time constant ``share``; the agent's slow bias is
        s_i = kp slow(e_i) + ki int e_i, and it applies the mean of its own and its neighbours'
        (their newest broadcast's), S_i. Every agent sees the same load through its own sensors'
        biases: averaged, their slow biases agree and their tilts do not fight over the biases'
        difference. Its integral is pulled so that s_i follows S_i over ``share`` seconds, and the
        integrals of two agents cannot part (docs/load_control.md, "Sensing"). Until the law has
        faded in, the slow part is e itself and nothing is averaged: the agent's own PID, and the
        gammas' first spread (the load far from every agent's path point) is not remembered."""
        g = self.g
        a = dt / (g.share + dt)
        if self.slow is None or fade < 1.0:
            self.slow = list(e)
        else:
            self.slow = [x0 + a * (x - x0) for x0, x in zip(self.slow, e)]
        own = [g.kp * x0 + g.ki * (i + grow * x) for x0, i, x in zip(self.slow, self.integral, e)]
        self.slow_bias = own
        others = [nb.load for nb in (neighbors or {}).values() if getattr(nb, 'load', None) is not None] \
            if fade >= 1.0 else []
        mean = [(o + sum(v[j] for v in others)) / (len(others) + 1) for j, o in enumerate(own)]
        pull = [(m - o) / (g.ki * g.share) if g.ki > 0.0 else 0.0 for m, o in zip(mean, own)]
        return mean, pull

    def update(self, t: float, p, tau_L, gamma: float, ref_fn, neighbors=None) -> tuple:
        """b at time t [s] from the own position p [m] and wire force tau_L [N] at gamma [m], and the
        neighbours' shared estimates (NeighborGamma.load); sets it on the frame of ``ref_fn``
        (cpf_agent.agent_mission.agent_reference's ``frame``)."""
        frame = getattr(ref_fn, 'frame', None)
        if self.handed_over:
            return (0.0, 0.0, 0.0)
        attach = getattr(ref_fn, 'attach_offset', None)        # a rigid load's (else None)
        damper = attach is not None and self.g.pair_kp != 0.0  # a rigid load's law (check_rigid: pair_kp != 0)
        if frame is not self.frame:
            if self.frame is not None:                         # a re-planned reference
                self.off()
                if damper:
                    self._restart_pair(t)                      # a rigid load: the damper on the new frame
                elif _pair_after(ref_fn, self.g) and not self.pair:
                    self._restart_pair(t)                      # two survive: the pair's law
                else:                                          # else the paper's, for good
                    self.handed_over, self.bias = True, (0.0, 0.0, 0.0)
                    return self.bias
            self.frame = frame
        tx, ty, tz = (float(x) for x in tau_L)
        T = math.sqrt(tx * tx + ty * ty + tz * tz)
        if frame is None or not T >= self.g.min_tension:
            self.held = True
            return self._apply()                               # slack: b held
        k = self.length / T
        pl = frame.path.jet_list(float(gamma))[0]
        e = [float(p[j]) + k * (tx, ty, tz)[j] - pl[j] for j in range(3)]
        if attach is not None:                                 # a rigid load: the wire ends at its attachment
            a = attach(float(gamma))                           # point, which should be at p_L + R_d r_i
            e = [x - float(y) for x, y in zip(e, a)]
        if self.t0 is None:
            self.t0 = float(t)
            self.pair = self.pair or damper                    # a rigid load: the damper from the start
        self.beyond = not self.pair and self.g.swing_limit > 0.0 and math.sqrt(sum(x * x for x in e)) > self.g.swing_limit
        if self.beyond:
            self._shift = None                                 # beyond the small angles: no shift either
        delay = self.g.pair_delay if self.pair else self.g.delay
        fade = min(1.0, max(0.0, (float(t) - self.t0 - delay) / self.g.rise)) if self.g.rise > 0 else \
            float(float(t) - self.t0 >= delay)
        self.fade = fade
        if self.pair:                                          # the pair's law, a rigid load's: no rate
            ki = self.g.pair_ki if damper else 0.0             # the integral: a rigid load's only
            if ki == 0.0:
                self.bias = self._bounded([fade * self.g.pair_kp * x for x in e])[0]
            else:                                              # ... and an integral, grown with the fade
                grow = max(0.0, float(t) - self.prev[0]) if self.prev is not None and fade > 0.0 and not self.held else 0.0
                self.bias, at_bound = self._bounded([fade * (self.g.pair_kp * x + ki * (i + grow * x))
                                                     for x, i in zip(e, self.integral)])
                if not at_bound:                               # at the bound: the integral held
                    self.integral = [i + grow * x for i, x in zip(self.integral, e)]
        elif self.prev is not None and t > self.prev[0]:
            dt = t - self.prev[0]
            if self.held:                                      # nothing measured since prev (slack, off): the
                self.est, self.rate = list(e), [0.0, 0.0, 0.0]  # observer restarts at e, the integral waits
            else:
                self._observe(e, dt)
            g = self.g
            grow = dt if fade > 0.0 and not self.held else 0.0   # the integral starts with the fade
            if g.share > 0.0:                                  # the slow part agreed over the links
                slow, pull = self._slow(e, grow, dt, neighbors, fade)
                b = [fade * (g.kp * (x - x0) + g.kd * r + s0) for x, x0, r, s0 in zip(e, self.slow, self.rate, slow)]
            else:
                pull = (0.0, 0.0, 0.0)
                b = [fade * (g.kp * x + g.kd * r + g.ki * (i + grow * x)) for x, r, i in zip(e, self.rate, self.integral)]
            if self.beyond:
                self.bias, at_bound = (0.0, 0.0, 0.0), True    # beyond the small angles: no b, the integral held
            else:
                self.bias, at_bound = self._bounded(b)
            if g.shift_kp or g.shift_kd:                       # the shift: own, fast (e less its slow part)
                if not self.beyond:
                    fast = [x - x0 for x, x0 in zip(e, self.slow)] if g.share > 0.0 else e
                    s = [-fade * (g.shift_kp * x + g.shift_kd * r) for x, r in zip(fast, self.rate)]
                    n = math.sqrt(sum(x * x for x in s))
                    self._shift = tuple(x * MAX_SHIFT / n for x in s) if n > MAX_SHIFT else tuple(s)
            if not at_bound:                                   # at the bound: the integral held
                self.integral = [i + grow * (x + q) for i, x, q in zip(self.integral, e, pull)]
        if self.prev is None or t > self.prev[0]:              # a state back in time: not the last measurement,
            self.held = False                                  # and the spell is not over
            self.prev = (float(t), e)
        return self._apply()

    def _bounded(self, b: list) -> tuple:
        """(b scaled to |b| <= max_bias as a tuple, whether it was at the bound)."""
        n = math.sqrt(sum(x * x for x in b))
        if n > self.g.max_bias:
            return tuple(x * self.g.max_bias / n for x in b), True
        return tuple(b), False

    def _restart_pair(self, t: float) -> None:
        """The pair's law from the re-plan at time t [s] on: the state of the team's law is dropped."""
        self.integral, self.rate = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        self.prev = self.est = self.slow = self.slow_bias = None
        self.bias, self.t0, self.pair, self.beyond = (0.0, 0.0, 0.0), float(t), True, False

    def _observe(self, e, dt: float) -> None:
        """The error's rate from a second-order observer of e (natural frequency 1 / filter, damping
        RATE_DAMPING): e_hat' = r_hat + 2 zeta w (e - e_hat), r_hat' = w^2 (e - e_hat). Its rate
        passes the wire's white noise as w^1.5, a differentiating filter's as 1 / dt."""
        if self.est is None:
            self.est = list(self.prev[1])
        w = 1.0 / self.g.filter
        for j in range(3):
            inn = e[j] - self.est[j]
            self.est[j] += dt * (self.rate[j] + 2.0 * RATE_DAMPING * w * inn)
            self.rate[j] += dt * w * w * inn

    def _apply(self) -> tuple:
        if self.frame is not None:
            self.frame.set_bias(self.bias)
        return self.bias

    def off(self) -> None:
        """The paper's frame (outside TRANSPORT): no bias. The integral and the slow part are kept;
        the rate observer restarts at the next measurement, and the integral skips the time off."""
        self.held, self._shift = True, None
        if self.frame is not None:
            self.frame.set_bias(None)


def _pair_after(ref_fn, g) -> bool:
    """Whether a reference re-planned for losses leaves the pair's law (two survivors, and the
    gains ``g`` have a pair_kp), not the paper's for good."""
    return getattr(ref_fn, 'uav_count', None) == 2 and g.pair_kp != 0.0


def force_observer_of(model):
    """A fresh ForceObserver for an agent's model whose mission flies the tilt law with a ``dob``
    bandwidth > 0, else None."""
    lc = getattr(model.spec, 'load_control', None) if model.spec is not None else None
    if lc is None or not lc.tilt or not lc.dob > 0.0:
        return None
    return ForceObserver(lc.dob, model.mass, model.drag, model.gravity)


def load_law_of(model):
    """A fresh TiltLaw for an agent's model (cpf_agent.agent_mission.AgentMission) whose mission
    flies the tilt law, else None (the paper's law). A model already re-planned for losses (a
    mission changed after one: its reference's ``uav_count``) gets the law a re-plan leaves: the
    pair's for two survivors with pair_kp, else the paper's for good; a rigid load's damper starts
    on it as on any frame."""
    lc = getattr(model.spec, 'load_control', None) if model.spec is not None else None
    if lc is None or not lc.tilt:
        return None
    law = TiltLaw(lc, float(model.spec.wire_lengths[model.spec.index(model.uav_id)]))
    survivors = getattr(model.ref_fn, 'uav_count', None)
    if survivors is not None and getattr(model.ref_fn, 'attach_offset', None) is None:
        if _pair_after(model.ref_fn, lc):
            law.pair = True                   # its fade starts at the first measurement, as after a re-plan
        else:
            law.handed_over = True
    return law


class ForceObserver:
    """The tilt law's second part: the outside force on this UAV itself (its drag in the wind beyond
    the model's D v), from its own velocity, its own wire and its own commands, and taken off its
    command. The plant the controller is designed for is m dv/dt = tau + tau_L - D v + m g e3 + d;
    over each step the observer compares m dv/dt with the model's forces, the command that acted
    over the step included (the one sent ``latency`` states before), and filters the residual with
    the bandwidth ``dob`` [1/s]: d_hat' = dob (residual - d_hat)."""

    def __init__(self, bandwidth: float, mass: float, drag, gravity: float):
        self.k, self.m, self.g = float(bandwidth), float(mass), float(gravity)
        self.drag = tuple(float(x) for x in drag)
        self.d_hat = (0.0, 0.0, 0.0)          # [N, world]
        self.prev = None                      # (step, t, v, tau_L) of the last state
        self.sent = []                        # [(state step, force)] the commands sent, oldest first

    def update(self, step: int, t: float, v, tau_L, latency: int) -> tuple:
        """d_hat [N] at state ``step`` (time t [s]) from the own velocity v and wire force tau_L."""
        v, tau_L = tuple(float(x) for x in v), tuple(float(x) for x in tau_L)
        if self.prev is not None and step == self.prev[0] + 1 and t > self.prev[1]:
            k0, t0, v0, l0 = self.prev
            u = next((f for s, f in reversed(self.sent) if s <= k0 - latency), None)   # the newest acting
            if u is not None:
                dt = t - t0
                a = min(1.0, self.k * dt)
                res = [self.m * (v[j] - v0[j]) / dt - (u[j] + l0[j] - self.drag[j] * v0[j] + (self.m * self.g if j == 2 else 0.0))
                       for j in range(3)]
                self.d_hat = tuple(d + a * (r - d) for d, r in zip(self.d_hat, res))
        self.prev = (int(step), float(t), v, tau_L)
        return self.d_hat

    def record(self, step: int, force) -> None:
        """The command sent for state ``step`` (after the observer's correction)."""
        self.sent.append((int(step), tuple(float(x) for x in force)))
        if len(self.sent) > 64:
            del self.sent[:-32]

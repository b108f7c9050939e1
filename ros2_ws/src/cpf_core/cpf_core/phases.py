"""The mission from the ground and back (pure Python and numpy): the scenario's ``ground:`` and
``phases:`` sections, the poses of each phase, the reference every agent flies in it, and the
rule by which every agent, from the states alone, agrees on the phase.

Phases (AgentStatus.PHASE_*)
----------------------------
============  =======================================================  =============================
phase         what the team does                                        it ends when (gate)
============  =======================================================  =============================
TAKEOFF       climb from the pads to the pick-up pose, wires slack      ``takeoff_time`` has passed
              (``pickup_slack`` inside each wire's length)              and no UAV is on the ground
PRETENSION    first half: out to TIGHT_GAP inside the wires' length;    ``pretension_time`` has passed
              second half: the designed tensions ramp from 0 to the     and every wire is taut
              shares, pushing each UAV out until its wire is taut (load
              on the ground)
LIFT          the formation climbs until the load is at the start of    ``lift_time`` has passed, the
              the path (rest to rest)                                   load is off the ground and at
                                                                        rest (speed < ``rest_speed``)
TRANSPORT     the paper's path-following mission                        the profile's nominal time to
                                                                        fall below ``rest_speed`` has
                                                                        passed and the load is at rest
LOWER         descend to the set-down point: the formation's pose with  ``lower_time`` has passed, the
              the load on the ground there (TIGHT_GAP inside), rest     load is at rest, on the ground
              to rest
                                                                        or less than ``touch_depth``
                                                                        above it
RELEASE       first half: the designed tensions ramp to 0 (the load     ``release_time`` has passed and
              settles onto the ground as the UAVs yield); second half:  the load is on the ground
              in to ``pickup_slack`` inside the wires' length (slack)
LAND          fly to the pads beside the load, aiming ``touch_depth``   ``land_time`` has passed and
              below the ground so that the UAVs touch down              every UAV is on the ground
DONE          motors off (zero thrust)                                  (final)
HOLD          a gate stayed closed ``timeout`` s past its phase's       (final)
              nominal time, or the load is still on the ground once
              the formation has risen ``lift_check``: every agent
              holds its reference where it was; if the load is on the
              ground, the designed tensions ramp to 0 over
              ``release_time``, and if it never left (PRETENSION,
              LIFT) the team backs off to the pick-up pose, wires
              slack (``reason`` says why)
============  =======================================================  =============================

Which gates are measured, and who decides
-----------------------------------------
Every phase has a nominal duration (time, the same for all); the transitions that matter for
safety also need a measurement from the state: every UAV off its pad, every wire taut, the load
off the ground, the load at rest, the load and every UAV on the ground. No message carries the
phase: every agent runs the same ``PhaseMachine`` on the same states (SystemState: the contact
flags, the taut flags, the load's velocity, the sim time), so in lockstep they agree on every
step by construction, as they agree on a re-plan after a loss (docs/architecture.md). The sim only
does physics; the mission node only publishes the plan (``Mission.ground`` and the phase settings).

Setting down: from the second half of LOWER on, and in RELEASE, each agent's feed-forward of its
designed tension is capped by the tension its wire carries (``PhaseRef.capped``,
cpf_agent.controller). When the load touches the ground, its wires go slack; without the cap the
UAVs, still cancelling a tension that was no longer there, were flung out, snatched the wires taut
again and bounced the load for a second, at up to twice the shares (N = 3: 87 slack transitions
and 8 load contact events after the touchdown; with the cap 13 and 1).

Continuity: TRANSPORT starts from the pose LIFT ends in, which is the formation's first pose at
each agent's gamma0 (TRANSPORT's reference there), at rest, as the paper's mission starts: its
reference then moves off at v_L(gamma0) (0.5 m/s with the paper's profile), a step in the
reference's velocity. LOWER starts from each agent's own TRANSPORT reference where it stopped,
and HOLD from TRANSPORT holds it. Every move in the phases is a quintic rest-to-rest blend (C2).
In the phases the path parameter is held: gamma does not move before TRANSPORT, nor after it, and
every agent knows it, so it carries its neighbours' broadcasts along the speed profile only from
TRANSPORT's first step on (AgentProtocol.hold_gamma), and broadcasts only heartbeats meanwhile.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

TAKEOFF, PRETENSION, LIFT, TRANSPORT, LOWER, RELEASE, LAND, DONE, HOLD = range(1, 10)
PHASE_NAMES = {TAKEOFF: 'TAKEOFF', PRETENSION: 'PRETENSION', LIFT: 'LIFT', TRANSPORT: 'TRANSPORT',
               LOWER: 'LOWER', RELEASE: 'RELEASE', LAND: 'LAND', DONE: 'DONE', HOLD: 'HOLD'}
# the keys of the scenario's phases: section, in the order of Mission.msg (the times are > 0)
PHASE_KEYS = ('pad_radius', 'pickup_slack', 'takeoff_time', 'pretension_time', 'lift_time', 'lower_time',
              'release_time', 'land_time', 'rest_speed', 'touch_depth', 'lift_check', 'timeout')
_NONNEG = ('touch_depth',)
_EPS_T = 1e-9                     # [s] a nominal time has passed when t >= T - this
TIGHT_GAP = 0.001                 # [m] with the load on the ground (PRETENSION's and LOWER's end poses) each
                                  # UAV's reference is this far inside its wire's length: the wire goes taut
                                  # only when its designed tension pushes the UAV out (quasi-statically, at
                                  # under 1 cm/s, so the load is not jerked off the ground), and slack again
                                  # once the tension is ramped down, instead of chattering at zero tension


PAD_FRACTION = 0.2                # a pad is at least this fraction of the shortest wire from the load
PAD_CLEARANCE = 0.5               # [m] a pad is at least this far outside a rigid load's box (its corners' circle)
MIN_SLACK = 0.01                  # [m] pickup_slack at least (the slack pose is well inside TIGHT_GAP's)
MAX_MOVE_SPEED = 3.0              # [m/s] LIFT and LOWER move the load no faster than this (the paper's cruise)
BLEND_PEAK = 1.875                # the peak of blend'(tau): a move of d over T peaks at 1.875 d / T


class PhaseError(ValueError):
    """A bad ground: or phases: setting; the message names the key."""


@dataclass(frozen=True)
class Ground:
    """The ground plane (scenario ``ground:``): ``height`` [m] above the origin (the plane
    z = -height, ned), ``friction``: the Coulomb coefficient of every body on it [-]."""
    height: float
    friction: float

    @property
    def z(self) -> float:
        """[m, ned] z of the plane (down positive: a body is above the ground while z < this)."""
        return -self.height


@dataclass(frozen=True)
class PhaseSettings:
    """The scenario's ``phases:`` section (units in paper.yaml). ``set_down``: (x, y) [m, ned] or
    None (below the end of the path)."""
    pad_radius: float
    pickup_slack: float
    takeoff_time: float
    pretension_time: float
    lift_time: float
    lower_time: float
    release_time: float
    land_time: float
    rest_speed: float
    touch_depth: float
    lift_check: float
    timeout: float
    set_down: tuple | None = None


def _number(v, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise PhaseError(f'{key}: must be a number, got {v!r}')
    x = float(v)
    if not math.isfinite(x):
        raise PhaseError(f'{key}: must be finite, got {v!r}')
    return x


def ground_from_dict(d) -> Ground | None:
    """The ``ground:`` section: None (no ground, the paper's) or {height, friction}."""
    if d is None:
        return None
    if not isinstance(d, dict):
        raise PhaseError(f'ground: must be null (no ground) or a mapping {{height, friction}}, got {d!r}')
    for k in d:
        if k not in ('height', 'friction'):
            raise PhaseError(f'ground.{k}: unknown key (allowed here: friction, height)')
    for k in ('height', 'friction'):
        if d.get(k) is None:
            raise PhaseError(f'ground.{k}: is required (the ground has no default)')
    f = _number(d['friction'], 'ground.friction')
    if f < 0.0:
        raise PhaseError(f'ground.friction: must be >= 0, got {f:g}')
    return Ground(height=_number(d['height'], 'ground.height'), friction=f)


def phases_from_dict(d, wire_lengths=None) -> PhaseSettings:
    """The ``phases:`` section (merged over paper.yaml's, so every key is there); ``wire_lengths``
    (N,) [m] of a mission with a ground: the settings must fit them (None: not checked)."""
    if not isinstance(d, dict):
        raise PhaseError(f'phases: must be a mapping, got {d!r}')
    for k in d:
        if k not in PHASE_KEYS and k != 'set_down':
            raise PhaseError(f'phases.{k}: unknown key (allowed here: {", ".join(sorted(PHASE_KEYS + ("set_down",)))})')
    vals = {}
    for k in PHASE_KEYS:
        if d.get(k) is None:
            raise PhaseError(f'phases.{k}: is required')
        x = _number(d[k], f'phases.{k}')
        if k in _NONNEG and x < 0.0:
            raise PhaseError(f'phases.{k}: must be >= 0, got {x:g}')
        if k not in _NONNEG and not x > 0.0:
            raise PhaseError(f'phases.{k}: must be > 0, got {x:g}')
        vals[k] = x
    L = float(np.min(wire_lengths)) if wire_lengths is not None else math.inf
    if vals['pad_radius'] >= L:
        raise PhaseError(f'phases.pad_radius: {vals["pad_radius"]:g} m must be less than the shortest wire '
                         f'({L:g} m), so that the wires are slack on the pads')
    if vals['pickup_slack'] >= 0.5 * L:
        raise PhaseError(f'phases.pickup_slack: {vals["pickup_slack"]:g} m must be less than half the shortest '
                         f'wire ({L:g} m)')
    if vals['touch_depth'] > 0.5:
        raise PhaseError(f'phases.touch_depth: {vals["touch_depth"]:g} m is more than 0.5 m below the ground')
    sd = d.get('set_down')
    if sd is not None:
        if not isinstance(sd, (list, tuple)) or len(sd) != 2:
            raise PhaseError(f'phases.set_down: must be null (below the end of the path) or [x, y] [m, ned], got {sd!r}')
        sd = tuple(_number(x, f'phases.set_down[{k}]') for k, x in enumerate(sd))
    return PhaseSettings(**vals, set_down=sd)


# ---------------------------------------------------------------------------- the moves
def blend(tau: float) -> tuple[float, float, float]:
    """The quintic rest-to-rest blend b(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (clamped),
    and its first and second derivatives in tau."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - tau) ** 2,
            60.0 * tau - 180.0 * t2 + 120.0 * t2 * tau)


@dataclass(frozen=True)
class Move:
    """A straight rest-to-rest move from ``a`` to ``b`` (3,) [m, ned] over ``T`` [s], starting at
    ``t0`` [s] (``T`` may be inf: held at ``a``)."""
    a: tuple
    b: tuple
    t0: float
    T: float

    def at(self, t: float):
        """(p, dp/dt, d2p/dt2) at time t, as (3,) arrays."""
        a, d = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float) - np.asarray(self.a, dtype=float)
        if not math.isfinite(self.T):
            return a, np.zeros(3), np.zeros(3)
        s, ds, dds = blend((t - self.t0) / self.T)
        return a + s * d, d * (ds / self.T), d * (dds / self.T ** 2)


class PhaseRef:
    """What the controller needs of a reference (the fields of cpf_core.formation.FormationRef), in
    time instead of gamma: p [m], dp = dp/dt [m/s], ddp [m/s^2], with v = 1 and dv = 0, so that the
    backstepping law (cpf_agent.controller) tracks p(t) with its feed-forward of velocity and
    acceleration; psi [rad] held (dpsi = 0); the designed cable force ``tension_per_kg`` [N/kg]
    along ``wire_dir``, already scaled by the phase's tension factor."""
    __slots__ = ('p', 'dp', 'ddp', 'psi', 'dpsi', 'v', 'dv', 'wire_dir', 'tension_per_kg', 'factor', 'capped')

    def __init__(self, p, dp, ddp, psi, wire_dir, tension_per_kg, factor, capped=False):
        self.capped = bool(capped)
        self.p, self.dp, self.ddp, self.psi = p, dp, ddp, float(psi)
        self.dpsi, self.v, self.dv = 0.0, 1.0, 0.0
        self.wire_dir = wire_dir
        self.factor = float(factor)
        self.tension_per_kg = None if tension_per_kg is None else float(tension_per_kg) * self.factor


# ---------------------------------------------------------------------------- poses
@dataclass(frozen=True)
class Poses:
    """The poses of the phases before TRANSPORT, per UAV row (N, 3) [m, ned]: ``pads`` on the
    ground around the pick-up point, ``slack`` (TAKEOFF's end), ``taut`` (PRETENSION's end: the
    formation's first pose lowered until the load is on the ground, TIGHT_GAP inside each wire's
    length), ``start`` (LIFT's end: the
    first pose); ``pickup`` (3,): the load on the ground below the start of the path; ``yaw`` (N,)
    [rad]; ``wire_dir`` (N, 3) and ``tension_per_kg`` (N,) of the first pose's slots."""
    pickup: np.ndarray
    pads: np.ndarray
    slack: np.ndarray
    taut: np.ndarray
    start: np.ndarray
    yaw: np.ndarray
    wire_dir: np.ndarray
    tension_per_kg: np.ndarray


def pads_around(center, offsets, radius: float, ground_z: float) -> np.ndarray:
    """Pads on the ground (z = ground_z) at ``radius`` from ``center`` (3,), each in the horizontal
    direction of its slot's offset from the load (offsets (N, 3))."""
    out = np.empty((len(offsets), 3))
    for k, o in enumerate(np.asarray(offsets, dtype=float)):
        h = math.hypot(o[0], o[1])
        ux, uy = (o[0] / h, o[1] / h) if h > 1e-9 else (1.0, 0.0)
        out[k] = (center[0] + radius * ux, center[1] + radius * uy, ground_z)
    return out


def pickup_poses(spec, ground: Ground, settings: PhaseSettings) -> Poses:
    """The poses of a mission (a cpf_core.mission.MissionSpec or Scenario: what formation_paths
    takes) from the ground: the same for the sim (its initial state: the UAVs on the pads, the load
    at the pick-up point) and for every agent."""
    from .formation import formation_paths
    fps = formation_paths(spec)
    g0 = np.asarray(spec.gamma0, dtype=float)
    refs = [fp.eval(float(g)) for fp, g in zip(fps, g0)]
    start = np.array([np.asarray(r.p, dtype=float) for r in refs])
    load0 = np.asarray(fps[0].load_position(float(g0[0])), dtype=float)
    pickup = np.array([load0[0], load0[1], ground.z - rest_height(spec)])
    off = start - load0
    L = np.asarray(spec.wire_lengths, dtype=float)
    att = attach_offsets(fps, g0)
    if att is None:                                  # a point mass: the slot's offset is its wire
        taut = pickup + off * ((L - TIGHT_GAP) / L)[:, None]
        slack = pickup + off * ((L - settings.pickup_slack) / L)[:, None]
    else:                                            # a rigid load: its attachment point, then the wire
        taut = pickup + att + (off - att) * ((L - TIGHT_GAP) / L)[:, None]
        slack = pickup + att + (off - att) * ((L - settings.pickup_slack) / L)[:, None]
    pads = pads_around(pickup, off, settings.pad_radius, ground.z)
    wire = np.array([r.wire_dir if r.wire_dir is not None else (0.0, 0.0, -1.0) for r in refs], dtype=float)
    tpk = np.array([r.tension_per_kg if r.tension_per_kg is not None else 0.0 for r in refs], dtype=float)
    return Poses(pickup=pickup, pads=pads, slack=slack, taut=taut, start=start,
                 yaw=np.array([float(r.psi) for r in refs]), wire_dir=wire, tension_per_kg=tpk)


def rest_height(spec) -> float:
    """[m] the load's centre above the ground when it rests level on it: a MissionSpec's
    ``load_rest_height``, a Scenario's rigid load's half height, 0 for a point mass."""
    h = getattr(spec, 'load_rest_height', None)
    if h is not None:
        return float(h)
    body = getattr(spec, 'load_body', None)
    return 0.0 if body is None else 0.5 * float(body.sides[2])


def attach_offsets(fps, gammas):
    """(N, 3) [m, ned] each slot's attachment point from the load's centre, R_d(gamma) r_i, at the
    slots' gammas (cpf_core.level_formation's ``attach_offset``), or None for a point mass."""
    if not hasattr(fps[0], 'attach_offset'):
        return None
    return np.array([np.asarray(fp.attach_offset(float(g)), dtype=float) for fp, g in zip(fps, gammas)])


def ground_problem(scn) -> str:
    """'' if the scenario's ground mission can be flown, else why (naming the key)."""
    if scn.ground is None:
        return ''
    P = pickup_poses(scn, scn.ground, scn.phases)
    lowest = float(np.max(np.append(P.start[:, 2], _load_start_z(scn))))
    if lowest >= scn.ground.z:
        return (f'ground.height: the ground (z = {scn.ground.z:g} m, ned) is not below the formation\'s first pose '
                f'(its lowest body at z = {lowest:g} m)')
    if float(np.max(P.taut[:, 2])) >= scn.ground.z:
        return 'ground.height: a UAV slot is below the ground with the load on it (formation.mu)'
    if scn.faults:
        return 'faults: a vehicle loss with ground: is not supported yet (the re-plan covers TRANSPORT only)'
    for key in ('uav_positions', 'load_position', 'uav_velocities', 'load_velocity'):
        if getattr(scn, key, None) is not None:
            return (f'initial.{key}: not with ground: (the team starts at rest, the UAVs on their pads '
                    f'(phases.pad_radius) and the load below the start of the path)')
    s, L = scn.phases, float(np.min(scn.wire_lengths))
    body = getattr(scn, 'load_body', None)
    if body is not None and np.ptp(np.asarray(scn.gamma0, dtype=float)) > 0.0:
        return ('initial.gamma: a rigid load starts lying level on the ground with one heading, the first pose\'s '
                'at one gamma: every UAV must start at the same gamma')
    if body is not None and s.pad_radius <= 0.5 * math.hypot(float(body.sides[0]), float(body.sides[1])) + PAD_CLEARANCE:
        return (f'phases.pad_radius: {s.pad_radius:g} m puts a pad within {PAD_CLEARANCE:g} m of the load\'s box '
                f'(its corners are {0.5 * math.hypot(float(body.sides[0]), float(body.sides[1])):g} m from its centre)')
    if s.pad_radius < PAD_FRACTION * L:
        return (f'phases.pad_radius: {s.pad_radius:g} m puts each UAV closer to the load than {PAD_FRACTION:g} of its '
                f'wire ({PAD_FRACTION * L:g} m)')
    if s.pickup_slack < MIN_SLACK:
        return f'phases.pickup_slack: {s.pickup_slack:g} m is less than {MIN_SLACK:g} m: the wires would not be slack'
    climb = float(P.pickup[2]) - _load_start_z(scn)
    if s.lift_check >= climb:
        return (f'phases.lift_check: {s.lift_check:g} m is not less than LIFT\'s climb ({climb:g} m, from the ground '
                f'to the start of the path): a load too heavy to lift would not be caught')
    v_lift = BLEND_PEAK * climb / s.lift_time
    if v_lift > MAX_MOVE_SPEED:
        return (f'phases.lift_time: {s.lift_time:g} s lifts the load {climb:g} m at up to {v_lift:.3g} m/s '
                f'(more than {MAX_MOVE_SPEED:g} m/s)')
    from .formation import formation_paths
    end = np.asarray(formation_paths(scn)[0].load_position(_gamma_end(scn)), dtype=float)
    drop = float(np.linalg.norm(set_down_point(scn, scn.ground, s) - end))
    v_lower = BLEND_PEAK * drop / s.lower_time
    if v_lower > MAX_MOVE_SPEED:
        key = 'phases.set_down' if s.set_down is not None else 'phases.lower_time'
        return (f'{key}: LOWER would move the load {drop:.4g} m from the end of the path to the set-down point in '
                f'{s.lower_time:g} s, at up to {v_lower:.3g} m/s (more than {MAX_MOVE_SPEED:g} m/s)')
    return ''


def set_down_point(spec, ground: Ground, settings: PhaseSettings) -> np.ndarray:
    """(3,) [m, ned] where the load is set down: phases.set_down on the ground, or below the
    end of the path (gamma_end)."""
    if settings.set_down is not None:
        return np.array([float(settings.set_down[0]), float(settings.set_down[1]), ground.z])
    from .formation import formation_paths
    end = formation_paths(spec)[0].load_position(_gamma_end(spec))
    return np.array([float(end[0]), float(end[1]), ground.z])


def transport_time(speed, gamma0: float, gamma_end: float, rest_speed: float, samples: int = 20000) -> float:
    """[s] nominal time along the speed profile ``speed`` (gamma -> v [m/s]) from gamma0 to where
    the speed falls below rest_speed for good (the last gamma with v >= rest_speed): the time gate of
    TRANSPORT (the profile's last phase approaches gamma_end only asymptotically, so the end of the
    mission is when the load has slowed to rest, not when gamma reaches gamma_end). Trapezoids on
    1/v over ``samples`` intervals: the same number for every agent."""
    g = np.linspace(float(gamma0), float(gamma_end), samples + 1)
    v = np.array([float(speed(x)) for x in g])
    fast = np.nonzero(v >= rest_speed)[0]
    if len(fast) == 0:
        return 0.0
    last = int(fast[-1])
    if last == 0:
        return 0.0
    inv = 1.0 / np.maximum(v[:last + 1], rest_speed)
    return float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(g[:last + 1])))


# ---------------------------------------------------------------------------- the rule
@dataclass(frozen=True)
class Sample:
    """What the phase rule reads of one state: t [s sim], uav_on_ground (N,) bool, taut (N,) bool,
    load_on_ground, load_speed [m/s], load_height [m] above the ground."""
    t: float
    uav_on_ground: tuple
    taut: tuple
    load_on_ground: bool
    load_speed: float
    load_height: float = math.inf

    @classmethod
    def of_state(cls, state, ground_z: float, rest_height: float = 0.0) -> 'Sample':
        """From a cpf_core.cdr.StateArrays; ground_z [m, ned] of the plane; ``rest_height`` [m] the
        load's centre above the ground when it rests level on it (``load_rest_height``: a box's half
        height; 0 for a point mass): ``load_height`` is its bottom's."""
        v = state.load_v
        return cls(t=float(state.stamp), uav_on_ground=tuple(bool(x) for x in state.on_ground),
                   taut=tuple(bool(x) for x in state.taut), load_on_ground=bool(state.load_on_ground),
                   load_speed=math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2),
                   load_height=float(ground_z) - float(state.load_p[2]) - float(rest_height))


class PhaseMachine:
    """The phase of the team, from the states alone (module doc). ``update(sample)`` for every
    state in step order; ``phase``, ``since`` [s sim] (when it began), ``reason`` ('' unless HOLD),
    ``held_from`` (the phase that timed out), ``changes``: [(t, phase, reason)] in order.
    ``lift_height`` [m]: how far LIFT raises the formation; ``transport`` [s]: TRANSPORT's nominal
    time (transport_time)."""

    def __init__(self, settings: PhaseSettings, lift_height: float, transport: float, ids=None):
        self.s = settings
        self.lift_height = float(lift_height)
        self.transport = float(transport)
        self.ids = None if ids is None else tuple(int(i) for i in ids)
        self.phase = TAKEOFF
        self.since = 0.0
        self.reason = ''
        self.held_from = 0
        self.changes = [(0.0, TAKEOFF, '')]

    def nominal(self, phase: int) -> float:
        """[s] nominal duration of a phase (inf for DONE and HOLD)."""
        s = self.s
        return {TAKEOFF: s.takeoff_time, PRETENSION: s.pretension_time, LIFT: s.lift_time,
                TRANSPORT: self.transport, LOWER: s.lower_time, RELEASE: s.release_time,
                LAND: s.land_time}.get(phase, math.inf)

    def _uav(self, row: int) -> int:
        return self.ids[row] if self.ids is not None else row + 1

    def _go(self, t: float, phase: int, reason: str = '') -> None:
        if phase == HOLD:
            self.held_from = self.phase
        self.phase, self.since, self.reason = phase, float(t), reason
        self.changes.append((float(t), phase, reason))

    def _hold(self, t: float, why: str) -> None:
        self._go(t, HOLD, f'{PHASE_NAMES[self.phase]} timed out: {why}' if not why.startswith('LIFT')
                 else why)

    def update(self, x: Sample) -> int:
        """The phase in which the state ``x`` is answered (a transition takes effect on the state
        whose measurement opened the gate)."""
        s = self.s
        ph = self.phase
        if ph in (DONE, HOLD):
            return ph
        tau = x.t - self.since
        T = self.nominal(ph)
        due = tau >= T - _EPS_T
        late = tau >= T + s.timeout - _EPS_T
        rest = x.load_speed < s.rest_speed
        if ph == TAKEOFF:
            down = [self._uav(k) for k, g in enumerate(x.uav_on_ground) if g]
            if due and not down:
                self._go(x.t, PRETENSION)
            elif late:
                self._hold(x.t, f'UAV {down[0]} is still on its pad')
        elif ph == PRETENSION:
            slack = [self._uav(k) for k, g in enumerate(x.taut) if not g]
            if due and not slack:
                self._go(x.t, LIFT)
            elif late:
                self._hold(x.t, f'the wire of UAV {slack[0]} never went taut')
        elif ph == LIFT:
            risen = blend(tau / T)[0] * self.lift_height
            if x.load_on_ground and risen >= s.lift_check:
                self._go(x.t, HOLD, f'LIFT stopped: the load is still on the ground with the formation '
                         f'{risen:.2f} m up (heavier than the designed tensions carry?)')
            elif due and rest and not x.load_on_ground:
                self._go(x.t, TRANSPORT)
            elif late:
                self._hold(x.t, f'the load did not come to rest ({x.load_speed:.3f} m/s >= '
                           f'{s.rest_speed:g} m/s)')
        elif ph == TRANSPORT:
            if due and rest:
                self._go(x.t, LOWER)
            elif late:
                self._hold(x.t, f'the load did not come to rest at the end of the path '
                           f'({x.load_speed:.3f} m/s >= {s.rest_speed:g} m/s)')
        elif ph == LOWER:
            near = x.load_on_ground or x.load_height < s.touch_depth
            if due and rest and near:
                self._go(x.t, RELEASE)
            elif late:
                self._hold(x.t, 'the load did not come to rest' if near else
                           f'the load did not reach the ground ({x.load_height:.3f} m above it)')
        elif ph == RELEASE:
            if due and x.load_on_ground:
                self._go(x.t, LAND)
            elif late:
                self._hold(x.t, 'the load did not settle on the ground')
        elif ph == LAND:
            up = [self._uav(k) for k, g in enumerate(x.uav_on_ground) if not g]
            if due and not up:
                self._go(x.t, DONE)
            elif late:
                self._hold(x.t, f'UAV {up[0]} did not touch down')
        return self.phase


def machine_for(spec, ground: Ground, settings: PhaseSettings, speed) -> PhaseMachine:
    """The PhaseMachine of a mission (MissionSpec or Scenario, its speed profile ``speed``)."""
    P = pickup_poses(spec, ground, settings)
    lift = float(P.pickup[2]) - _load_start_z(spec)        # [m] the climb of LIFT (ned z: down)
    g0 = float(np.min(np.asarray(spec.gamma0, dtype=float)))
    return PhaseMachine(settings, lift, transport_time(speed, g0, _gamma_end(spec), settings.rest_speed),
                        ids=getattr(spec, 'ids', None))


def _gamma_end(spec) -> float:
    ge = getattr(spec, 'gamma_end', None)
    return float(ge if ge is not None else spec.profile[-1][1])


def _load_start_z(spec) -> float:
    from .formation import formation_paths
    return float(formation_paths(spec)[0].load_position(float(np.asarray(spec.gamma0, dtype=float)[0]))[2])


# ---------------------------------------------------------------------------- one agent
class PhaseRunner:
    """One agent's phases: the shared rule (PhaseMachine) and its own reference in each phase.

    ``update(state, transport_ref)`` once per answered state returns the phase; ``transport_ref``
    is a callable giving this agent's TRANSPORT reference where its gamma stands (needed when
    LOWER begins, to start from it). ``reference(t)`` is the PhaseRef to fly outside TRANSPORT."""

    def __init__(self, spec, uav_id: int, ground: Ground, settings: PhaseSettings, speed):
        self.s = settings
        self.ground = ground
        self.k = k = list(spec.ids).index(int(uav_id))
        self.P = P = pickup_poses(spec, ground, settings)
        self.rest = rest_height(spec)                # [m] the load's centre above the ground at rest
        self.machine = machine_for(spec, ground, settings, speed)
        self.yaw = float(P.yaw[k])
        self.wire = tuple(float(x) for x in P.wire_dir[k])
        self.tpk = float(P.tension_per_kg[k])
        self.set_down_xy = settings.set_down
        self.spec = spec
        self.checked = -1
        self.first = None                    # the first step this runner answered
        self.alias = None                    # a mission of the same content (or this one re-planned) it also serves
        self.uav_id = int(uav_id)
        self._load_on_ground = True
        self._gamma = None
        self.move = Move(tuple(P.pads[k]), tuple(P.slack[k]), 0.0, settings.takeoff_time)
        self.factor = (0.0, 0.0, 0.0, 1.0)    # tension factor: (from, to, t0, T)
        self._entered(TAKEOFF, 0.0, None)

    @property
    def phase(self) -> int:
        return self.machine.phase

    def _factor_at(self, t: float) -> float:
        a, b, t0, T = self.factor
        return a + (b - a) * blend((t - t0) / T)[0] if T > 0 else b

    def _entered(self, phase: int, t: float, transport_ref, before: int = 0) -> None:
        s, P, k = self.s, self.P, self.k
        ref_now = self.move.at(t)[0] if self.move is not None else None
        f_now = self._factor_at(t)
        if before == TRANSPORT and phase != LOWER:
            # HOLD from TRANSPORT: hold where TRANSPORT's reference is, with its slot
            r = transport_ref()
            ref_now = np.asarray(r.p, dtype=float)
            self.yaw = float(r.psi)
            if r.wire_dir is not None:
                self.wire = tuple(float(x) for x in r.wire_dir)
            if r.tension_per_kg is not None:
                self.tpk = float(r.tension_per_kg)
            f_now = 1.0
        if phase == TAKEOFF:
            self.move = Move(tuple(P.pads[k]), tuple(P.slack[k]), t, s.takeoff_time)
            self.factor = (0.0, 0.0, t, 0.0)
        elif phase == PRETENSION:
            half = 0.5 * s.pretension_time
            self.move = Move(tuple(P.slack[k]), tuple(P.taut[k]), t, half)
            self.factor = (0.0, 1.0, t + half, half)
        elif phase == LIFT:
            self.move = Move(tuple(P.taut[k]), tuple(P.start[k]), t, s.lift_time)
            self.factor = (1.0, 1.0, t, 0.0)
        elif phase == LOWER:
            r = transport_ref()
            p0 = np.asarray(r.p, dtype=float)
            load = self._transport_load()
            off = p0 - load
            sd = self._set_down(load)
            att = self._transport_attach()               # a rigid load's attachment point (None: a point mass)
            wire = off if att is None else off - att
            L = float(np.linalg.norm(wire))
            end = (sd if att is None else sd + att) + wire * ((L - TIGHT_GAP) / L)
            self.lower_offset = off
            self.lower_att, self.lower_wire = att, wire
            self.set_down = sd
            self.yaw = float(r.psi)
            if r.wire_dir is not None:
                self.wire = tuple(float(x) for x in r.wire_dir)
            if r.tension_per_kg is not None:
                self.tpk = float(r.tension_per_kg)
            self.move = Move(tuple(p0), tuple(end), t, s.lower_time)
            self.factor = (1.0, 1.0, t, 0.0)
        elif phase == RELEASE:
            half = 0.5 * s.release_time
            wire, att = self.lower_wire, self.lower_att
            L = float(np.linalg.norm(wire))
            inside = (self.set_down if att is None else self.set_down + att) + wire * ((L - s.pickup_slack) / L)
            self.move = Move(tuple(ref_now), tuple(inside), t + half, half)
            self.factor = (f_now, 0.0, t, half)
        elif phase == LAND:
            pad = pads_around(self.set_down, self.lower_offset[None, :], s.pad_radius, self.ground.z)[0]
            self.move = Move(tuple(ref_now), tuple(pad + np.array([0.0, 0.0, s.touch_depth])), t, s.land_time)
            self.factor = (0.0, 0.0, t, 0.0)
        elif phase == HOLD and self._load_on_ground and self.machine.held_from in (PRETENSION, LIFT):
            # the load never left: back off to the pick-up pose, wires slack, the tension ramped to 0
            self.move = Move(tuple(ref_now), tuple(P.slack[k]), t, s.release_time)
            self.factor = (f_now, 0.0, t, s.release_time)
        elif phase in (DONE, HOLD):
            self.move = Move(tuple(ref_now), tuple(ref_now), t, math.inf)
            if phase == HOLD and self._load_on_ground:
                self.factor = (f_now, 0.0, t, s.release_time)
            else:
                self.factor = (f_now, f_now, t, 0.0)

    def _set_down(self, load) -> np.ndarray:
        """Where the load's centre is set down: set_down_point, raised by its rest height."""
        sd = set_down_point(self.spec, self.ground, self.s)
        if self.rest:
            sd[2] = self.ground.z - self.rest
        return sd

    def update(self, state, transport_ref, gamma: float | None = None) -> int:
        """The phase of this state (a cpf_core.cdr.StateArrays), advancing the rule once per step;
        ``transport_ref()``: this agent's TRANSPORT reference at its gamma; ``gamma``: that gamma
        [m] (for the load's position on the path when LOWER begins)."""
        k = int(state.step)
        if k <= self.checked:
            return self.machine.phase
        self.checked = k
        x = Sample.of_state(state, self.ground.z, self.rest)
        self._load_on_ground = x.load_on_ground
        self._gamma = gamma
        if self.first is None:
            self.first = k
            if k > 0:           # started in the middle of the run: the team's phase is not known
                self.hold(state, 'this agent started in the middle of a mission from the ground: '
                          'its phase is unknown (a restart is not supported there)', transport_ref)
                return HOLD
        before = self.machine.phase
        after = self.machine.update(x)
        if after != before:
            self._entered(after, self.machine.since, transport_ref, before)
        return after

    def hold(self, state, reason: str, transport_ref=None) -> None:
        """Put this agent in HOLD at ``state`` for ``reason`` (a restart in the middle of the
        mission, a vehicle lost: what the phase rule cannot continue from). It holds its UAV's
        measured position, its designed tension ramped to 0 if the load is on the ground."""
        if self.machine.phase == HOLD:
            return
        me = state.index_of(self.uav_id)
        before = self.machine.phase
        self.machine._go(float(state.stamp), HOLD, reason)
        self._load_on_ground = bool(state.load_on_ground)
        self._entered(HOLD, float(state.stamp), transport_ref, before if transport_ref is not None else 0)
        if me >= 0:
            p = tuple(float(x) for x in state.p[me])
            self.move = Move(p, p, float(state.stamp), math.inf)

    def _transport_load(self) -> np.ndarray:
        """The load's reference at this agent's gamma (its formation path's load position)."""
        from .formation import formation_paths
        g = self._gamma if self._gamma is not None else float(self.spec.gamma0[self.k])
        return np.asarray(formation_paths(self.spec)[self.k].load_position(float(g)), dtype=float)

    def _transport_attach(self) -> np.ndarray:
        """This slot's attachment point from the load's centre at this agent's gamma (None: a point mass)."""
        from .formation import formation_paths
        g = self._gamma if self._gamma is not None else float(self.spec.gamma0[self.k])
        att = attach_offsets([formation_paths(self.spec)[self.k]], [g])
        return None if att is None else att[0]

    def reference(self, t: float) -> PhaseRef:
        """The reference [m, ned] to fly at sim time t outside TRANSPORT."""
        p, dp, ddp = self.move.at(t)
        ph = self.machine.phase
        capped = ph == RELEASE or (ph == LOWER and t >= self.move.t0 + 0.5 * self.move.T)
        return PhaseRef(p, dp, ddp, self.yaw, self.wire, self.tpk, self._factor_at(t), capped)

    @property
    def motors_off(self) -> bool:
        """DONE: landed, zero thrust."""
        return self.machine.phase == DONE

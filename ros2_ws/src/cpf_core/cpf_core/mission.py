"""MissionSpec: what an agent knows of the mission, as carried by cpf_msgs/Mission (pure module).

The agent only has the Mission message; ``cpf_core.ros.convert.mission_from_msg`` turns it
into a MissionSpec, from which ``cpf_core.formation.formation_paths(spec)`` builds the
formation paths exactly as the mission node does from the Scenario:

    spec = MissionSpec.from_scenario(load_scenario())
    fp = formation_paths(spec)[spec.index(uav_id)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .comm import CommError, CommSettings, apply_overrides, make_settings, outages_from_text

__all__ = ['MissionSpec', 'MissionSpecError']


class MissionSpecError(ValueError):
    """A mission (message) that cannot be flown; the message says why."""


def _ro(a, shape=None):
    a = np.array(a, dtype=float)
    if shape is not None:
        a = a.reshape(shape)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class MissionSpec:
    name: str
    path: dict                    # {'kind': ..., params in SI/rad}, as Scenario.path
    profile: tuple                # ((gamma_start, gamma_end, v_start, v_end), ...)
    gamma_end: float              # [m] the mission ends when gamma reaches this
    ids: tuple                    # UAV ids, ordered
    mu: np.ndarray                # (N,) [rad]
    l: np.ndarray                 # (N,) [rad]
    wire_lengths: np.ndarray      # (N,) [m]
    masses: np.ndarray            # (N,) [kg]
    drags: np.ndarray             # (N, 3) [N s/m]
    gamma0: np.ndarray            # (N,) [m]
    tilt: bool
    gravity: float
    gains: dict                   # kp, kd, k_psi, k_eta, k1, k2
    comm: CommSettings            # how gamma crosses the network (cpf_core.comm)
    transition_time: float        # [s] after a loss, the survivors move to their re-planned slots over this time
    load_mass: float = 0.0        # [kg] m_l; 0: not given (an agent then learns it)
    lost: tuple = ()              # ids of the UAVs lost so far, in the order lost (cpf_core.replan); () before any loss
    ground: Any = None            # cpf_core.phases.Ground, or None: the mission is in the air (the paper's)
    phases: Any = None            # cpf_core.phases.PhaseSettings (with a ground; set_down resolved to (x, y))
    load_control: Any = None      # cpf_core.load_control.LoadControl: the law the agents fly; None: the paper's
    sensors: Any = None           # cpf_core.sensors.Sensors: the agents' sensing; None: perfect
    attach: Any = None            # (N, 3) [m, load body frame] where each wire is attached to a rigid load; None: a point mass
    load_heading_fixed: bool = False  # a rigid load's desired heading: load_heading (True), or the path's tangent plus it
    load_heading: float = 0.0     # [rad] from north (fixed) or from the path's tangent (cpf_core.level_formation)
    load_rest_height: float = 0.0  # [m] a rigid load's centre above the ground when it rests level on it (half its box's height); 0: a point mass
    revision: int = field(default=0, compare=False)

    @property
    def n(self) -> int:
        return len(self.ids)

    def index(self, uav_id: int) -> int:
        try:
            return self.ids.index(int(uav_id))
        except ValueError:
            raise MissionSpecError(f'UAV id {uav_id} is not in the mission (ids: '
                                   f'{", ".join(map(str, self.ids))})') from None

    @classmethod
    def from_scenario(cls, scn, revision: int = 0) -> 'MissionSpec':
        from .phases import rest_height
        return cls.create(name=scn.name, path=dict(scn.path), profile=tuple(scn.profile),
                          gamma_end=float(scn.profile[-1][1]), ids=tuple(u.id for u in scn.uavs),
                          mu=scn.mu, l=scn.l, wire_lengths=scn.wire_lengths,
                          masses=[u.mass for u in scn.uavs], drags=[u.drag for u in scn.uavs],
                          gamma0=scn.gamma0, tilt=bool(scn.tilt), gravity=float(scn.gravity),
                          gains=dict(scn.gains), comm=scn.comm, load_mass=float(scn.load_mass),
                          transition_time=float(scn.transition_time), revision=revision,
                          load_control=getattr(scn, 'load_control', None), sensors=getattr(scn, 'sensors', None),
                          ground=scn.ground, phases=_resolved_phases(scn),
                          attach=None if getattr(scn, 'load_body', None) is None else scn.load_body.attach,
                          load_heading_fixed=scn.load_heading_fixed, load_heading=scn.load_heading,
                          load_rest_height=rest_height(scn))

    @classmethod
    def create(cls, **kw) -> 'MissionSpec':
        """Build and validate (raises MissionSpecError with the reason); every field but gamma_end
        (default: the profile's end), load_mass (0: not given), lost (none) and revision is required."""
        n = len(kw['ids'])
        if n == 0:
            raise MissionSpecError('the mission has no formation slots (no UAVs)')
        ids = tuple(int(i) for i in kw['ids'])
        if len(set(ids)) != n:
            raise MissionSpecError(f'the mission lists a UAV id twice: {list(ids)}')
        arrays = {}
        for key in ('mu', 'l', 'wire_lengths', 'masses', 'gamma0'):
            a = np.asarray(kw[key], dtype=float).reshape(-1)
            if a.shape != (n,):
                raise MissionSpecError(f'{key} must have {n} entries, got {a.shape[0]}')
            if not np.all(np.isfinite(a)):
                raise MissionSpecError(f'{key} has a non-finite value: {a.tolist()}')
            arrays[key] = _ro(a)
        drags = np.asarray(kw['drags'], dtype=float).reshape(-1, 3) if n else np.zeros((0, 3))
        if drags.shape != (n, 3) or not np.all(np.isfinite(drags)):
            raise MissionSpecError(f'drags must be {n} finite 3-vectors')
        if np.any(arrays['wire_lengths'] <= 0):
            raise MissionSpecError(f'wire lengths must be > 0, got {arrays["wire_lengths"].tolist()}')
        if np.any(arrays['masses'] <= 0):
            raise MissionSpecError(f'UAV masses must be > 0, got {arrays["masses"].tolist()}')
        g = float(kw['gravity'])
        if not (math.isfinite(g) and g > 0):
            raise MissionSpecError(f'gravity must be > 0, got {kw["gravity"]!r}')
        gains = {k: float(v) for k, v in dict(kw['gains']).items()}
        for k, v in gains.items():
            if not math.isfinite(v) or v < 0:
                raise MissionSpecError(f'gain {k} must be finite and >= 0, got {v!r}')
        # the path and profile must build
        from .paths import make_path
        from .profile import SpeedProfile
        try:
            make_path(kw['path'])
        except ValueError as e:
            raise MissionSpecError(f'bad load path: {e}') from None
        try:
            prof = SpeedProfile(kw['profile'])
        except ValueError as e:
            raise MissionSpecError(f'bad speed profile: {e}') from None
        gamma_end = float(kw.get('gamma_end', prof.gamma_end))
        if not math.isfinite(gamma_end):
            raise MissionSpecError(f'gamma_end must be finite, got {gamma_end!r}')
        load_mass = float(kw.get('load_mass', 0.0))
        if not (math.isfinite(load_mass) and load_mass >= 0.0):
            raise MissionSpecError(f'load_mass must be finite and >= 0 kg (0: not given), got {load_mass!r}')
        tt = float(kw['transition_time'])
        if not (math.isfinite(tt) and tt > 0.0):
            raise MissionSpecError(f'transition_time must be finite and > 0 s, got {kw["transition_time"]!r}')
        lost = tuple(int(i) for i in kw.get('lost', ()))
        if len(set(lost)) != len(lost) or any(i in ids or i < 1 for i in lost):
            raise MissionSpecError(f'lost must list distinct UAV ids >= 1 that are not in the mission, got {list(lost)}')
        comm = kw['comm']
        if not isinstance(comm, CommSettings):
            raise MissionSpecError(f'comm must be CommSettings, got {type(comm).__name__}')
        try:
            comm = make_settings(**comm.as_dict())
        except CommError as e:
            raise MissionSpecError(f'bad communication settings: {e}') from None
        if any(a not in ids or b not in ids for a, b, _ in comm.links):
            raise MissionSpecError(f'a comm link names a UAV that is not in the mission {list(ids)}')
        if any(u is not None and u not in ids for o in comm.outages for u in (o.uav, o.sender, o.receiver)):
            raise MissionSpecError(f'a comm outage names a UAV that is not in the mission {list(ids)}')
        attach = kw.get('attach')
        if attach is not None:
            attach = np.asarray(attach, dtype=float)
            if attach.shape != (n, 3) or not np.all(np.isfinite(attach)):
                raise MissionSpecError(f'attach must be {n} finite points [x, y, z] (a rigid load), got {attach.tolist()}')
            attach = _ro(attach)
        heading = float(kw.get('load_heading', 0.0))
        if not math.isfinite(heading):
            raise MissionSpecError(f'load_heading must be finite [rad], got {kw.get("load_heading")!r}')
        rest = float(kw.get('load_rest_height', 0.0))
        if not (math.isfinite(rest) and rest >= 0.0):
            raise MissionSpecError(f'load_rest_height must be finite and >= 0 [m], got {kw.get("load_rest_height")!r}')
        if rest > 0.0 and attach is None:
            raise MissionSpecError(f'load_rest_height {rest:g} m is a rigid load\'s, and the mission has a point mass '
                                   f'(no attachment points)')
        ground, phases = kw.get('ground'), kw.get('phases')
        if ground is not None and phases is None:
            raise MissionSpecError('a mission with a ground needs its phase settings')
        return cls(name=str(kw['name']), path=dict(kw['path']), profile=tuple(prof.phases),
                   gamma_end=gamma_end, ids=ids, mu=arrays['mu'], l=arrays['l'],
                   wire_lengths=arrays['wire_lengths'], masses=arrays['masses'],
                   drags=_ro(drags), gamma0=arrays['gamma0'], tilt=bool(kw['tilt']),
                   gravity=g, gains=gains, comm=comm, load_mass=load_mass, transition_time=tt, lost=lost,
                   revision=int(kw.get('revision', 0)), ground=ground, phases=phases if ground is not None else None,
                   load_control=kw.get('load_control'), sensors=kw.get('sensors'), attach=attach,
                   load_heading_fixed=bool(kw.get('load_heading_fixed', False)), load_heading=heading,
                   load_rest_height=rest)

    def same_content(self, other: 'MissionSpec') -> bool:
        """Equal up to the revision number (floating tolerance 1e-12)."""
        if not isinstance(other, MissionSpec):
            return False
        if (self.name, self.ids, self.tilt, self.path.get('kind')) != \
                (other.name, other.ids, other.tilt, other.path.get('kind')):
            return False
        for key in ('mu', 'l', 'wire_lengths', 'masses', 'drags', 'gamma0'):
            if not np.allclose(getattr(self, key), getattr(other, key), rtol=0, atol=1e-12):
                return False
        if not np.allclose(np.array(self.profile), np.array(other.profile), rtol=0, atol=1e-12):
            return False
        if set(self.gains) != set(other.gains) or any(
                abs(self.gains[k] - other.gains[k]) > 1e-12 for k in self.gains):
            return False
        if self.comm != other.comm or abs(self.load_mass - other.load_mass) > 1e-12 or self.lost != other.lost \
                or abs(self.transition_time - other.transition_time) > 1e-12 or self.load_control != other.load_control \
                or self.sensors != other.sensors:
            return False
        for k in set(self.path) | set(other.path):
            a, b = self.path.get(k), other.path.get(k)
            if k == 'kind':
                continue
            if a is None or b is None:
                return False
            if not np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=1e-12):
                return False
        if self.ground != other.ground or self.phases != other.phases:
            return False
        if (self.attach is None) != (other.attach is None) or (
                self.attach is not None and not np.allclose(self.attach, other.attach, rtol=0, atol=1e-12)):
            return False
        if self.load_heading_fixed != other.load_heading_fixed or abs(self.load_heading - other.load_heading) > 1e-12:
            return False
        if abs(self.load_rest_height - other.load_rest_height) > 1e-12:
            return False
        return abs(self.gravity - other.gravity) < 1e-12 and abs(self.gamma_end - other.gamma_end) < 1e-12


def _resolved_phases(scn):
    """The scenario's phase settings with set_down resolved to (x, y) (None without a ground)."""
    if scn.ground is None:
        return None
    from dataclasses import replace
    from .phases import set_down_point
    p = set_down_point(scn, scn.ground, scn.phases)
    return replace(scn.phases, set_down=(float(p[0]), float(p[1])))


def broadcast_mission(scn, comm_overrides: dict | None = None, outages: str = '', revision: int = 0,
                      law: str = '') -> MissionSpec:
    """The mission the mission node broadcasts for scenario ``scn``: its comm: with the nodes'
    ``comm_*`` overrides (cpf_core.comm.apply_overrides; launch.sh --comm-*) and ``outages`` (the
    text of --comm-outage; '' the scenario's), and its load_control.law replaced by ``law``
    (launch.sh --law; '' the scenario's). CommError, or LoadControlError, with the reason if they
    are invalid (a law that cannot fly a rigid load among them: load_control.check_rigid)."""
    from dataclasses import replace
    comm = apply_overrides(scn.comm, dict(comm_overrides or {}))
    if outages.strip():
        comm = comm.replace(outages=outages_from_text(outages, scn.ids))
    spec = replace(MissionSpec.from_scenario(scn, revision), comm=comm)
    if law.strip():
        from .load_control import load_control_from_dict
        spec = replace(spec, load_control=load_control_from_dict(dict(vars(scn.load_control), law=law.strip())))
    if spec.attach is not None:
        from .load_control import check_rigid
        check_rigid(spec.load_control)
    return spec

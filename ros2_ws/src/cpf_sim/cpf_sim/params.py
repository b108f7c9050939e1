"""The simulator's parameters, ``SimParams`` (pure numpy): built from the loaded scenario.

No field has a default of a physical value: ``SimParams.from_scenario(scenario)`` takes every
one from the scenario (``cpf_core.scenario``, whose base is ``config/paper.yaml``), and a direct
construction names them all. Only ``substeps`` (a numerical setting) defaults, to 0: automatic,
and the ground: ``ground_z`` None (no ground, free flight everywhere); ``friction`` is required
with a ground (the scenario's ground.friction) and unused without one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['SimParams', 'per_uav', 'MAX_STEP_PHASE']

# [rad] automatic sub-steps: enough that max(omega_n, omega_B) h <= MAX_STEP_PHASE (RK4 accuracy)
MAX_STEP_PHASE = 0.5

def per_uav(name, value, n, tail=()):
    """``value`` as a float array of shape (n,) + tail: a scalar or a ``tail`` is broadcast to
    every UAV. Raises ValueError naming ``name`` for another shape or a non-finite value."""
    arr = np.array(value, dtype=float)
    want = (n,) + tail
    if arr.shape == want:
        out = arr.copy()
    elif arr.ndim == 0:
        out = np.full(want, float(arr))
    elif tail and arr.shape == tail:
        out = np.broadcast_to(arr, want).copy()
    else:
        raise ValueError(f'{name}: expected a scalar, {list(tail) or ""} or shape {list(want)}, '
                         f'got shape {list(arr.shape)}')
    if not np.all(np.isfinite(out)):
        raise ValueError(f'{name}: must be finite, got {out.tolist()}')
    return out


def _positive(name, arr, allow_zero=False):
    bad = (arr < 0) if allow_zero else (arr <= 0)
    if np.any(bad):
        what = 'non-negative' if allow_zero else 'positive'
        raise ValueError(f'{name}: must be {what}, got {np.asarray(arr).tolist()}')


@dataclass(frozen=True, eq=False)
class SimParams:
    """Physical and numerical parameters (immutable). Per-UAV fields accept a scalar (all UAVs)
    or an array; they are stored as arrays of the shapes below.

    n_uav: N. mass (N,) [kg]. inertia (N,3) [kg m^2], diagonal of J_i in body FRD.
    drag (N,3) [N s/m], diagonal of D_i in world NED (may be 0). max_tilt (N,) [rad], roll/pitch
    limit of the low-level controller, in (0, pi/2). max_thrust (N,) [N].
    att_natural_frequency (N,) [rad/s] and att_damping_ratio (N,) [-] of the attitude loop.
    max_yaw_rate (N,) [rad/s]: commanded yaw rates are clipped to it (saturation).
    load_mass [kg]. wire_length (N,) [m]. gravity [m/s^2]. dt [s], physics step.
    baumgarte_omega [rad/s], baumgarte_zeta [-]: constraint drift stabilisation.
    substeps: RK4 sub-steps per step, 0 = automatic (MAX_STEP_PHASE).
    ground_z [m, world NED] or None: the horizontal ground plane z = ground_z (a body is above the
    ground while z < ground_z; docs/physics.md, "Ground"); None: no ground. friction [-]:
    Coulomb coefficient of the ground (static = kinetic), finite and >= 0; required with a ground.
    rigid_load: None (the point-mass load, the paper's) or a ``cpf_core.payload.RigidLoad`` with one
    attachment point per UAV, whose mass is load_mass (issue 32: in the air only, for now; the
    state then carries its attitude, ``cpf_sim.state.RIGID_BLOCKS``).
    """
    n_uav: int
    mass: np.ndarray
    inertia: np.ndarray
    drag: np.ndarray
    max_tilt: np.ndarray
    max_thrust: np.ndarray
    att_natural_frequency: np.ndarray
    att_damping_ratio: np.ndarray
    max_yaw_rate: np.ndarray
    load_mass: float
    wire_length: np.ndarray
    gravity: float
    dt: float
    baumgarte_omega: float
    baumgarte_zeta: float
    substeps: int = 0
    ground_z: float | None = None
    friction: float | None = None
    rigid_load: object = None

    def __post_init__(self):
        n = self.n_uav
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f'n_uav: must be an integer >= 1, got {n!r}')
        object.__setattr__(self, 'n_uav', int(n))
        s = object.__setattr__
        s(self, 'mass', per_uav('mass', self.mass, n))
        s(self, 'inertia', per_uav('inertia', self.inertia, n, (3,)))
        s(self, 'drag', per_uav('drag', self.drag, n, (3,)))
        s(self, 'max_tilt', per_uav('max_tilt', self.max_tilt, n))
        s(self, 'max_thrust', per_uav('max_thrust', self.max_thrust, n))
        s(self, 'att_natural_frequency', per_uav('att_natural_frequency', self.att_natural_frequency, n))
        s(self, 'att_damping_ratio', per_uav('att_damping_ratio', self.att_damping_ratio, n))
        s(self, 'wire_length', per_uav('wire_length', self.wire_length, n))
        s(self, 'max_yaw_rate', per_uav('max_yaw_rate', self.max_yaw_rate, n))
        _positive('max_yaw_rate', self.max_yaw_rate)
        _positive('mass', self.mass)
        _positive('inertia', self.inertia)
        _positive('drag', self.drag, allow_zero=True)
        _positive('max_thrust', self.max_thrust)
        _positive('att_natural_frequency', self.att_natural_frequency)
        _positive('att_damping_ratio', self.att_damping_ratio)
        _positive('wire_length', self.wire_length)
        if np.any(self.max_tilt <= 0) or np.any(self.max_tilt >= 0.5 * math.pi - 1e-6):
            raise ValueError(f'max_tilt: must be in (0, 90) deg, got {np.degrees(self.max_tilt).tolist()} deg')
        for name in ('load_mass', 'gravity', 'dt', 'baumgarte_omega', 'baumgarte_zeta'):
            val = getattr(self, name)
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ValueError(f'{name}: must be a number, got {val!r}') from None
            if not math.isfinite(val):
                raise ValueError(f'{name}: must be finite, got {val}')
            s(self, name, val)
        for name in ('load_mass', 'dt'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name}: must be positive, got {getattr(self, name)}')
        for name in ('gravity', 'baumgarte_omega', 'baumgarte_zeta'):
            if getattr(self, name) < 0:
                raise ValueError(f'{name}: must be non-negative, got {getattr(self, name)}')
        gz = self.ground_z
        if gz is not None:
            try:
                gz = float(gz)
            except (TypeError, ValueError):
                raise ValueError(f'ground_z: must be a number or None, got {gz!r}') from None
            if not math.isfinite(gz):
                raise ValueError(f'ground_z: must be finite or None, got {gz}')
            s(self, 'ground_z', gz)
        if self.friction is None and self.ground_z is not None:
            raise ValueError('friction: is required with a ground (ground_z)')
        if self.friction is not None:
            try:
                mu = float(self.friction)
            except (TypeError, ValueError):
                raise ValueError(f'friction: must be a number, got {self.friction!r}') from None
            if not (math.isfinite(mu) and mu >= 0.0):
                raise ValueError(f'friction: must be finite and non-negative, got {mu}')
            s(self, 'friction', mu)
        body = self.rigid_load
        if body is not None:
            from cpf_core.payload import RigidLoad
            if not isinstance(body, RigidLoad):
                raise ValueError(f'rigid_load: must be a cpf_core.payload.RigidLoad or None, got {type(body).__name__}')
            if body.n != n:
                raise ValueError(f'rigid_load: {body.n} attachment points for {n} UAVs ({body.key}.attach: one per wire)')
            if body.mass != self.load_mass:
                raise ValueError(f'rigid_load: its mass {body.mass:g} kg is not load_mass {self.load_mass:g} kg')
        sub = self.substeps
        if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 0:
            raise ValueError(f'substeps: must be an integer >= 0, got {sub!r}')
        if sub == 0:
            w = max(float(np.max(self.att_natural_frequency)), self.baumgarte_omega)
            sub = max(1, math.ceil(w * self.dt / MAX_STEP_PHASE - 1e-9))
        s(self, 'substeps', int(sub))
        s(self, '_tan_tilt', np.tan(self.max_tilt))
        s(self, '_tan_tilt2', np.tan(self.max_tilt) ** 2)
        s(self, '_max_thrust2', self.max_thrust ** 2)
        for name in ('mass', 'inertia', 'drag', 'max_tilt', 'max_thrust', 'att_natural_frequency',
                     'att_damping_ratio', 'wire_length', 'max_yaw_rate'):
            getattr(self, name).setflags(write=False)

    @classmethod
    def from_scenario(cls, scenario, **overrides) -> 'SimParams':
        """Build from a ``cpf_core.scenario.Scenario`` (duck-typed: uavs[i].mass, .inertia,
        .drag (zero in air: a ``wind`` not None), .max_tilt, .max_thrust, .att_natural_frequency, .att_damping_ratio,
        .max_yaw_rate; load_mass, wire_lengths, rate, gravity, baumgarte_omega, baumgarte_zeta;
        optional ``ground``: None or an object with .height [m above the world origin, so
        ground_z = -height] and .friction [-]). ``overrides``: fields to replace (e.g.
        ``mass=5.0`` in a test)."""
        uavs = list(scenario.uavs)
        kw = dict(
            n_uav=len(uavs),
            mass=[u.mass for u in uavs],
            inertia=[list(u.inertia) for u in uavs],
            # the plant's linear D v: the paper's in calm air; in air (wind:) the quadratic drag of
            # cpf_sim.outside takes its place
            drag=[list(u.drag) if getattr(scenario, 'wind', None) is None else [0.0] * 3 for u in uavs],
            max_tilt=[u.max_tilt for u in uavs],
            max_thrust=[u.max_thrust for u in uavs],
            att_natural_frequency=[u.att_natural_frequency for u in uavs],
            att_damping_ratio=[u.att_damping_ratio for u in uavs],
            max_yaw_rate=[u.max_yaw_rate for u in uavs],
            load_mass=scenario.load_mass,
            wire_length=list(scenario.wire_lengths),
            gravity=scenario.gravity,
            dt=1.0 / float(scenario.rate),
            baumgarte_omega=scenario.baumgarte_omega,
            baumgarte_zeta=scenario.baumgarte_zeta,
            rigid_load=getattr(scenario, 'load_body', None),
        )
        ground = getattr(scenario, 'ground', None)
        if ground is not None:
            kw['ground_z'] = 0.0 - float(ground.height)      # (not -0.0 for a height of 0)
            kw['friction'] = ground.friction
        kw.update(overrides)
        return cls(**kw)

"""Pushes: outside forces stated in newtons, the scenario's ``disturbance:`` section (pure module).

The air is not here: wind, turbulence and gusts are velocities of the air, the ``wind:`` section
(cpf_core.wind), and act through each body's drag. This section holds what is not air: a push on
a body, such as a hand, a tether or a test rig would give, stated in newtons.

    disturbance:
      pushes:
        - target: load               # load | uavs | all, or a list of UAV ids
          shape: one_minus_cos       # one_minus_cos | constant
          amplitude: 2.0             # [N] peak force (constant: the force)
          direction: [0.0, 1.0, 0.0] # [ned], normalised
          start: 20.0                # [s]
          duration: 2.0              # [s]

A push adds F(t) = A/2 (1 - cos(2 pi (t - t0) / T)) d (one_minus_cos; its peak A is at t0 + T/2)
or F(t) = A d (constant) for t0 <= t <= t0 + T, and zero outside. The simulator holds the forces over each step from its start
(cpf_sim.outside) and publishes them in ``UavState.external_force`` and
``LoadState.external_force``; the controller does not know them.

``disturbance_from_dict(d, n)`` validates the section (None: no push) and raises DisturbanceError
naming the key; ``Disturbance.forces(t)`` returns (uav_forces (N,3), load_force (3,)) [N, ned].
The section's old ``wind`` (constant forces) and ``turbulence`` (forces of sinusoids) keys are
retired: they are refused with the ``wind:`` section named (docs/wind.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['Disturbance', 'Push', 'DisturbanceError', 'disturbance_from_dict', 'no_disturbance']

_TOP = {'pushes'}
_RETIRED = {'wind': 'wind is air now: the scenario\'s wind: section, in m/s, acting through drag (docs/wind.md)',
            'turbulence': 'turbulence is air now: wind.turbulence, Dryden, in m/s (docs/wind.md)',
            'gusts': 'a gust is air now: wind.gusts, in m/s; a push stated in newtons is disturbance.pushes'}
_PUSH = {'target', 'shape', 'amplitude', 'direction', 'start', 'duration'}
SHAPES = ('one_minus_cos', 'constant')


class DisturbanceError(ValueError):
    """Invalid disturbance section: the message names the key and the reason."""


def _err(key: str, msg: str, error=DisturbanceError) -> ValueError:
    return error(f'{key}: {msg}')


def _mapping(v, key: str, allowed: set, error=DisturbanceError) -> dict:
    """v as a mapping of ``allowed`` keys ({} for None), else ``error`` naming the key (cpf_core.wind's too)."""
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _err(key, f'must be a mapping, got {v!r}', error)
    unknown = sorted(set(v) - allowed)
    if unknown:
        raise _err(f'{key}.{unknown[0]}', f'unknown key (allowed: {", ".join(sorted(allowed))})', error)
    return v


def _number(v, key: str, positive=False, nonneg=False, error=DisturbanceError) -> float:
    """v as a finite float (> 0, >= 0 if asked), else ``error`` naming the key (cpf_core.wind's too)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(key, f'must be a number, got {v!r}', error)
    x = float(v)
    if not math.isfinite(x):
        raise _err(key, f'must be finite, got {v!r}', error)
    if positive and not x > 0:
        raise _err(key, f'must be > 0, got {v!r}', error)
    if nonneg and x < 0:
        raise _err(key, f'must be >= 0, got {v!r}', error)
    return x


def _vec3(v, key: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise _err(key, f'must be a list of 3 numbers, got {v!r}')
    return np.array([_number(x, f'{key}[{j}]') for j, x in enumerate(v)])


def _targets(v, key: str, n: int, allow_ids: bool) -> tuple:
    """(on_load, uav mask (N,) bool) of a target: load | uavs | all | [ids]."""
    if isinstance(v, str) and v in ('load', 'uavs', 'all'):
        return v in ('load', 'all'), np.full(n, v in ('uavs', 'all'))
    if allow_ids and isinstance(v, (list, tuple)) and v:
        mask = np.zeros(n, bool)
        for j, i in enumerate(v):
            if isinstance(i, bool) or not isinstance(i, int) or not 1 <= i <= n:
                raise _err(f'{key}[{j}]', f'must be a UAV id in 1..{n}, got {i!r}')
            mask[i - 1] = True
        return False, mask
    what = 'load, uavs, all or a list of UAV ids' if allow_ids else 'load, uavs or all'
    raise _err(key, f'must be {what}, got {v!r}')


@dataclass(frozen=True, eq=False)
class Push:
    """A push of ``shape`` (SHAPES): peak ``amplitude`` [N] along the unit ``direction`` [ned], from
    ``start`` [s] for ``duration`` [s], on the load (``on_load``) and/or the UAVs of ``uav_mask`` (N,) bool."""
    amplitude: float
    direction: np.ndarray
    start: float
    duration: float
    on_load: bool
    uav_mask: np.ndarray
    shape: str = 'one_minus_cos'

    def magnitude(self, t: float) -> float:
        """The push's force magnitude [N] at time t [s]."""
        s = (float(t) - self.start) / self.duration
        if not 0.0 <= s <= 1.0:
            return 0.0
        if self.shape == 'constant':
            return self.amplitude
        return 0.5 * self.amplitude * (1.0 - math.cos(2.0 * math.pi * s))

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True, eq=False)
class Disturbance:
    """The pushes of a scenario on a team of ``n``; ``forces(t)`` is pure."""
    n: int
    pushes: tuple = ()

    @property
    def active(self) -> bool:
        """False if every force is zero at all times."""
        return bool(self.pushes)

    def forces(self, t: float) -> tuple:
        """(uav_forces (N,3), load_force (3,)) [N, ned] acting at time t [s] (new arrays)."""
        fu = np.zeros((self.n, 3))
        fl = np.zeros(3)
        for g in self.pushes:
            m = g.magnitude(t)
            if m:
                f = m * g.direction
                if g.on_load:
                    fl += f
                fu[g.uav_mask] += f
        return fu, fl


def no_disturbance(n: int) -> Disturbance:
    """No push, for n UAVs."""
    return Disturbance(n=n)


def disturbance_from_dict(d, n: int) -> Disturbance:
    """Validate a ``disturbance:`` mapping (None: no push) for a team of n UAVs."""
    if isinstance(d, dict):
        for k in sorted(set(d) & set(_RETIRED)):
            if d[k] not in (None, [], {}):
                raise _err(f'disturbance.{k}', f'is retired: {_RETIRED[k]}')
        d = {k: v for k, v in d.items() if k not in _RETIRED}
    d = _mapping(d, 'disturbance', _TOP)
    gl = d.get('pushes')
    if gl is None:
        gl = []
    if not isinstance(gl, (list, tuple)):
        raise _err('disturbance.pushes', f'must be a list of pushes, got {gl!r}')
    pushes = []
    for j, g in enumerate(gl):
        key = f'disturbance.pushes[{j}]'
        g = _mapping(g, key, _PUSH)
        for req in ('shape', 'amplitude', 'direction', 'start', 'duration'):     # target: after the values
            if req not in g:
                raise _err(f'{key}.{req}', 'is required')
        if g['shape'] not in SHAPES:
            raise _err(f'{key}.shape', f'must be one of {", ".join(SHAPES)}, got {g["shape"]!r}')
        amp = _number(g['amplitude'], f'{key}.amplitude', nonneg=True)
        dv = _vec3(g['direction'], f'{key}.direction')
        nd = float(np.linalg.norm(dv))
        if nd < 1e-12:
            raise _err(f'{key}.direction', 'must not be zero')
        start = _number(g['start'], f'{key}.start', nonneg=True)
        duration = _number(g['duration'], f'{key}.duration', positive=True)
        if 'target' not in g:
            raise _err(f'{key}.target', 'is required (load, uavs, all or a list of UAV ids)')
        on_load, mask = _targets(g['target'], f'{key}.target', n, True)
        pushes.append(Push(amplitude=amp, direction=dv / nd, start=start, duration=duration,
                           on_load=on_load, uav_mask=mask, shape=g['shape']))
    return Disturbance(n=n, pushes=tuple(pushes))

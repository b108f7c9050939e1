"""The payload as a rigid body (issue 32; docs/rigid_load.md), pure numpy: its parameters, checked
with the scenario key named (``RigidLoad``), and a solid box's inertia. The physics of it is
``cpf_sim.rigid``; the tensions a formation asks of it, ``cpf_core.wrench``. Frames: body axes x
forward, y right, z down, the centre of mass at the origin."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['RigidLoad', 'RigidLoadError', 'box_inertia', 'ATTACH_TOL']

ATTACH_TOL = 1e-9           # [m] an attachment point may lie this far outside the box (on its surface)


class RigidLoadError(ValueError):
    """A rigid load's setting that cannot be simulated; the message names its scenario key."""


def box_inertia(mass: float, sides) -> np.ndarray:
    """(3,3) [kg m^2] of a solid box of uniform density about its centre, body axes along its sides."""
    a, b, c = (float(x) for x in sides)
    return float(mass) / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True, eq=False)
class RigidLoad:
    """The load as a rigid body: ``mass`` [kg]; ``inertia`` (3,3) [kg m^2] about its centre of mass,
    body frame; ``sides`` (3,) [m] of the box that is its shape (contact and drag), centred on the
    centre of mass; ``attach`` (N,3) [m] each wire's attachment point, body frame. ``key`` is the
    scenario section the values came from, for the error messages."""
    mass: float
    inertia: np.ndarray
    sides: np.ndarray
    attach: np.ndarray
    key: str = 'load'

    def __post_init__(self):
        k = self.key
        m = float(self.mass)
        if not (math.isfinite(m) and m > 0.0):
            raise RigidLoadError(f'{k}.mass: must be a finite mass > 0 kg, got {self.mass!r}')
        sides = np.asarray(self.sides, dtype=float)
        if sides.shape != (3,) or not np.all(np.isfinite(sides)) or not np.all(sides > 0.0):
            raise RigidLoadError(f'{k}.sides: must be 3 finite lengths > 0 m, got {self.sides!r}')
        J = np.asarray(self.inertia, dtype=float)
        if J.shape == (3,):
            J = np.diag(J)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise RigidLoadError(f'{k}.inertia: must be 3 principal moments or a 3 x 3 matrix [kg m^2], '
                                 f'got {self.inertia!r}')
        if not np.allclose(J, J.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.max(np.abs(J))))):
            raise RigidLoadError(f'{k}.inertia: must be symmetric, got {J.tolist()}')
        J = 0.5 * (J + J.T)
        eig = np.linalg.eigvalsh(J)
        if not eig[0] > 0.0:
            raise RigidLoadError(f'{k}.inertia: must be positive definite (its eigenvalues are '
                                 f'{", ".join(f"{e:.6g}" for e in eig)} kg m^2)')
        # a body's principal moments obey the triangle inequality (each <= the sum of the others)
        if eig[2] > eig[0] + eig[1] + 1e-12 * eig[2]:
            raise RigidLoadError(f'{k}.inertia: no body has these principal moments ({", ".join(f"{e:.6g}" for e in eig)}'
                                 f' kg m^2): the largest exceeds the sum of the other two')
        att = np.asarray(self.attach, dtype=float)
        if att.ndim != 2 or att.shape[1] != 3 or att.shape[0] < 1 or not np.all(np.isfinite(att)):
            raise RigidLoadError(f'{k}.attach: must be one point [x, y, z] (m, body frame) per wire, '
                                 f'got {self.attach!r}')
        half = 0.5 * sides
        for i, r in enumerate(att):
            if np.any(np.abs(r) > half + ATTACH_TOL):
                raise RigidLoadError(f'{k}.attach[{i}]: {r.tolist()} m is outside the box of sides '
                                     f'{sides.tolist()} m (its centre at the centre of mass)')
        object.__setattr__(self, 'mass', m)
        object.__setattr__(self, 'sides', sides)
        object.__setattr__(self, 'inertia', J)
        object.__setattr__(self, 'attach', att)
        object.__setattr__(self, '_inv_inertia', np.linalg.inv(J))

    @classmethod
    def box(cls, mass: float, sides, attach, key: str = 'load') -> 'RigidLoad':
        """A solid box of uniform density (``box_inertia``)."""
        sides = np.asarray(sides, dtype=float)
        if sides.shape != (3,):
            raise RigidLoadError(f'{key}.sides: must be 3 lengths [m], got {sides.tolist()!r}')
        return cls(mass, box_inertia(mass, sides), sides, attach, key)

    @property
    def n(self) -> int:
        return self.attach.shape[0]

    @property
    def inv_inertia(self) -> np.ndarray:
        return self._inv_inertia

    def face_areas(self) -> np.ndarray:
        """(3,) [m^2] the area of the box's faces normal to its body x, y and z: (b c, a c, a b)."""
        a, b, c = self.sides
        return np.array([b * c, a * c, a * b])

    def corners(self) -> np.ndarray:
        """(8,3) [m] the box's corners, body frame."""
        h = 0.5 * self.sides
        return np.array([[sx * h[0], sy * h[1], sz * h[2]]
                         for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])

    def top_corners(self) -> np.ndarray:
        """(4,3) [m] the corners of its top face (z = -c/2: NED, z down), counter-clockwise seen
        from above from the front-left: (+, -), (+, +), (-, +), (-, -) in (x, y)."""
        a, b, c = 0.5 * self.sides
        return np.array([[a, -b, -c], [a, b, -c], [-a, b, -c], [-a, -b, -c]])

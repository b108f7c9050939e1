"""Shared geometry helpers, one definition each (pure module: numpy only, no rclpy).

Conventions (docs/interfaces.md): world NED, body FRD, ZYX Euler angles, quaternions body ->
world in geometry_msgs order (x, y, z, w).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['yaw_from_quaternion', 'yaw_from_rotation', 'formation_offsets']


def yaw_from_quaternion(q) -> float:
    """Yaw [rad] of a body->world quaternion (x, y, z, w), ZYX convention."""
    x, y, z, w = (float(c) for c in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_from_rotation(R: np.ndarray) -> np.ndarray:
    """Yaw [rad] of body->world rotation matrices, (3,3) or (N,3,3), ZYX convention."""
    R = np.asarray(R, dtype=float)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def formation_offsets(mu, l, lengths) -> np.ndarray:
    """Paper eq. (51): the offsets rho_i = Rz(l_i) Ry(mu_i) [L_i, 0, 0]
    = L_i [cos mu_i cos l_i, cos mu_i sin l_i, -sin mu_i] [m] of the UAVs from the load, in the
    load frame (NED when untilted). mu_i [rad] elevation, l_i [rad] azimuth, L_i [m] wire
    length; scalars or (N,) arrays; returns (N, 3)."""
    mu, l, lengths = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in (mu, l, lengths)))
    cm = np.cos(mu)
    return np.stack([lengths * cm * np.cos(l), lengths * cm * np.sin(l), -lengths * np.sin(mu)], axis=1)

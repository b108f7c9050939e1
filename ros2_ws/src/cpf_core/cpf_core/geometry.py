"""Shared geometry helpers, one definition each (pure module: numpy only, no rclpy).

Conventions (docs/interfaces.md): world NED, body FRD, ZYX Euler angles, quaternions body ->
world in geometry_msgs order (x, y, z, w).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['yaw_from_quaternion', 'yaw_from_rotation']


def yaw_from_quaternion(q) -> float:
    """Yaw [rad] of a body->world quaternion (x, y, z, w), ZYX convention."""
    x, y, z, w = (float(c) for c in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_from_rotation(R: np.ndarray) -> np.ndarray:
    """Yaw [rad] of body->world rotation matrices, (3,3) or (N,3,3), ZYX convention."""
    R = np.asarray(R, dtype=float)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])

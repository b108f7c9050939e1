"""Geometry for the RViz markers (pure numpy, no rclpy).

The simulator works in NED (x north, y east, z down). RViz users expect ENU (x east, y north,
z up), so the markers are published in frame ``enu`` with

    x_enu = y_ned,   y_enu = x_ned,   z_enu = -z_ned.

The map (a swap of x and y and a flip of z) is a proper rotation, det = +1: 180 deg about the
horizontal axis half-way between north and east. Only points are published (no orientations),
so nothing else changes. In RViz set the Fixed Frame to ``enu`` (no TF is published).
"""
from __future__ import annotations

import numpy as np

__all__ = ['ned_to_enu', 'NED_TO_ENU', 'tension_colors']

NED_TO_ENU = np.array([[0.0, 1.0, 0.0],
                       [1.0, 0.0, 0.0],
                       [0.0, 0.0, -1.0]])


def ned_to_enu(p) -> np.ndarray:
    """Points (..., 3) in NED -> ENU (x_enu = y_ned, y_enu = x_ned, z_enu = -z_ned)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def tension_colors(tension, taut, nominal) -> np.ndarray:
    """RGBA (N, 4) per wire: blue at 0 N through green at ``nominal`` to red at 2 x nominal and
    above; slack wires grey."""
    t = np.asarray(tension, dtype=float)
    x = np.clip(t / max(float(nominal), 1e-9), 0.0, 2.0) / 2.0        # 0 .. 1
    rgba = np.empty((t.size, 4))
    rgba[:, 0] = np.clip(2.0 * x - 1.0, 0.0, 1.0)
    rgba[:, 1] = 1.0 - np.abs(2.0 * x - 1.0)
    rgba[:, 2] = np.clip(1.0 - 2.0 * x, 0.0, 1.0)
    rgba[:, 3] = 1.0
    slack = ~np.asarray(taut, dtype=bool)
    rgba[slack] = (0.6, 0.6, 0.6, 0.6)
    return rgba

"""The metrics of a run with a rigid-body load (issue 32; docs/rigid_load.md), from its data alone:
a bag's (cpf_tools.bagmetrics.load_bag) or the in-process loop's (cpf_tools.loop_data.run), which
are the same dict.

``rigid_metrics(data)`` returns, over the cruise (series.phase_masks: the constant-speed phases,
trimmed by CRUISE_TRIM at both ends):

- ``attitude_error_rms_deg``, ``attitude_error_max_deg``: the angle of the rotation between the
  load's attitude (``load_quat``) and its desired one, level with the mission's heading
  R_d(gamma_bar) = Rz(psi_h) (cpf_core.level_formation: the path's tangent plus load_heading, or
  load_heading fixed), gamma_bar the team's mean gamma;
- ``tilt_rms_deg``, ``tilt_max_deg``: the angle between the load's body z axis and the vertical
  (its tilt from level, whatever its heading);
- ``cruise_samples``.

A run is one with a rigid load (``has_rigid``) when its Mission's slots carry attachment points.
"""
from __future__ import annotations

import math

import numpy as np

from .series import load_gamma, phase_masks
from .targets import CRUISE_TRIM

__all__ = ['has_rigid', 'load_attitude_errors', 'rigid_metrics', 'tilt_deg']


def has_rigid(data) -> bool:
    """The mission's load is a rigid body: some slot's attachment point is not the centre."""
    mi = data.get('mission')
    return bool(mi) and any(any(c != 0.0 for c in f.get('attach', (0.0, 0.0, 0.0))) for f in mi['formation'])


def _quat_matrix(q) -> np.ndarray:
    """(K,3,3) of (K,4) unit quaternions (x, y, z, w), body -> world: cpf_sim.rigid.quat_to_matrix
    vectorised over the samples (a bag tool does not import the simulator and its compiled kernels)."""
    x, y, z, w = np.asarray(q, dtype=float).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def _angle(Ra, Rb) -> np.ndarray:
    """[deg] the rotation angle between attitudes (K,3,3) pairwise."""
    c = (np.einsum('kji,kji->k', Ra, Rb) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def tilt_deg(q) -> np.ndarray:
    """[deg] (K,) the tilt from level of (K,4) attitudes (x, y, z, w): the angle between the body z
    axis and the vertical, arccos of R_zz = 1 - 2 (x^2 + y^2)."""
    return np.degrees(np.arccos(np.clip(_quat_matrix(q)[:, 2, 2], -1.0, 1.0)))


def load_attitude_errors(data):
    """((K,) attitude error against R_d(gamma_bar), (K,) tilt from level) [deg]; the error is NaN
    where the team has no gamma."""
    from cpf_core.level_formation import desired_heading
    from cpf_core.paths import make_path
    from .bag_read import load_path_spec
    mi = data['mission']
    path = make_path(load_path_spec(mi))
    fixed, angle = bool(mi.get('load_heading_fixed', False)), float(mi.get('load_heading', 0.0))
    R = _quat_matrix(data['load_quat'])
    k = len(data['t'])
    desired = np.full((k, 3, 3), np.nan)
    for j, g in enumerate(load_gamma(data)):
        if np.isfinite(g):
            psi = desired_heading(path.jet_list_third_order(float(g))[1], fixed, angle)
            c, s = math.cos(psi), math.sin(psi)
            desired[j] = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
    return _angle(desired, R), tilt_deg(data['load_quat'])


def rigid_metrics(data, trim: float = CRUISE_TRIM) -> dict:
    """The module doc's metrics of one run."""
    cruise = phase_masks(data, trim)['cruise']
    att, tilt = load_attitude_errors(data)
    att, tilt = att[cruise], tilt[cruise]

    def rms(x):
        x = x[np.isfinite(x)]
        return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan

    def top(x):
        x = x[np.isfinite(x)]
        return float(x.max()) if x.size else math.nan
    return {'attitude_error_rms_deg': rms(att), 'attitude_error_max_deg': top(att),
            'tilt_rms_deg': rms(tilt), 'tilt_max_deg': top(tilt), 'cruise_samples': int(cruise.sum())}

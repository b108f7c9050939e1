"""The metrics of a run in wind (issue 29), from its data alone: a bag's (cpf_tools.bagmetrics.load_bag)
or the in-process loop's (cpf_tools.loop_data.run), which are the same dict.

``wind_metrics(data)`` returns, over the cruise (series.phase_masks: the constant-speed phases,
trimmed by CRUISE_TRIM at both ends):

- ``load_error_rmse``, ``load_error_max`` [m]: the load's distance from the load path at the
  team's mean gamma, ||p_load - p_L(gamma_bar)|| (series.load_path_error);
- ``path_error_rmse``, ``path_error_max`` [m]: the UAVs' path error (each agent's status; the rms
  and the max over every UAV's samples);
- ``tension_spread_mean``, ``tension_spread_max`` [-]: (max - min) / mean of the tensions;
- over the whole run: ``slack_transitions`` [count]; ``limit_time`` [s]: the longest time any one
  UAV's command was at a limit (command_saturated: the tilt limit, or the thrust limit);
  ``tilt_max_deg``: the largest commanded tilt [deg], the angle of the commanded force from the
  vertical (at the tilt limit it is that limit);
- the air: ``load_wind_rms`` [m/s] the rms speed of the wind at the load in cruise,
  ``load_drag_max``, ``uav_drag_max`` [N] the largest drag on the load and on any UAV;
- ``cruise_window`` [s, s] and ``cruise_samples``.
"""
from __future__ import annotations

import math

import numpy as np

from .series import finite_max as _max, finite_mean, load_path_error, phase_masks, tension_spread
from .targets import CRUISE_TRIM

__all__ = ['wind_metrics', 'load_error', 'has_wind']


def _rms(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan


def has_wind(data) -> bool:
    """The run was in air (scenario wind:): the wind at the load or at any UAV is nonzero somewhere
    (calm air, and an older bag without the fields, give zeros)."""
    return any(np.any(np.asarray(data[k]) != 0) for k in ('load_wind', 'uav_wind') if data.get(k) is not None)


def load_error(data) -> np.ndarray:
    """(K,) [m] ||p_load - p_L(gamma_bar)|| at every state sample (series.load_path_error)."""
    return load_path_error(data)


def wind_metrics(data, trim: float = CRUISE_TRIM) -> dict:
    """The module doc's metrics of one run."""
    t = data['t']
    cruise = phase_masks(data, trim)['cruise']
    m = {'cruise_window': [float(t[cruise][0]), float(t[cruise][-1])] if cruise.any() else None,
         'cruise_samples': int(cruise.sum())}
    err = load_error(data)
    m['load_error_rmse'], m['load_error_max'] = _rms(err[cruise]), _max(err[cruise])
    pe = []
    if cruise.any():
        for s in (data.get('status') or {}).values():
            inside = (s['t'] >= m['cruise_window'][0]) & (s['t'] <= m['cruise_window'][1])
            pe.append(np.asarray(s['path_error'])[inside])
    pe = np.concatenate(pe) if pe else np.zeros(0)
    m['path_error_rmse'], m['path_error_max'] = _rms(pe), _max(pe)
    spread = tension_spread(data)[cruise]
    m['tension_spread_mean'], m['tension_spread_max'] = finite_mean(spread), _max(spread)
    m['slack_transitions'] = int(data['slack_transitions'][-1])
    dt = float(data['dt'])
    m['limit_time'] = float(np.asarray(data['command_saturated']).sum(axis=0).max() * dt)
    f = np.asarray(data['commanded_force'])
    m['tilt_max_deg'] = float(np.degrees(np.arctan2(np.hypot(f[..., 0], f[..., 1]), -f[..., 2])).max())
    wl = np.linalg.norm(data['load_wind'], axis=-1)
    m['load_wind_rms'] = _rms(wl[cruise])
    m['load_drag_max'] = _max(np.linalg.norm(data['load_drag'], axis=-1))
    m['uav_drag_max'] = _max(np.linalg.norm(data['uav_drag'], axis=-1))
    return m

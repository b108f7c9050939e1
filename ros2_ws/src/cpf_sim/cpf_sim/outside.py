"""The outside forces on the bodies, one model for both of their sources (pure: no rclpy).

* **Pushes** [N]: the scenario's ``disturbance:`` (cpf_core.disturbance), functions of time.
* **The air**: in the scenario's ``wind:`` (cpf_core.wind), each body meets the drag
  F = 1/2 rho C_dA |w - v| (w - v), with w the wind at the body and v its velocity, C_dA per
  world axis (``uavs.drag_area``, ``load.drag_area``) and rho ``sim.air_density``. The quadratic
  law then takes the place of the UAVs' linear D v in the plant (SimParams.from_scenario sets the
  plant's D to zero); the controller keeps the paper's D v, so the difference is a model error
  it meets (docs/wind.md). A rigid load's C_dA is per body axis (its box's faces, load.drag_coefficient),
  turned with it: ``cpf_core.wind.body_drag`` at the state's attitude, acting at its centre of
  mass (no moment: docs/rigid_load.md, "In the air").

``OutsideForces.at(state)`` evaluates both at the start of a step; the physics holds the sum over
the step (cpf_sim.dynamics' external force, as the pushes always were). Holding the drag is an
error of order dt / tau, tau = m / (rho C_dA |w - v|): over 2 s for these bodies, so under 0.5 %
of the drag's change per step (docs/wind.md).

Without a ``wind:`` section the air is the paper's: no wind, and the UAVs' drag is the linear
-D v inside the physics, which ``Outside.uav_drag`` reports (at the state, not held); the held
forces are the pushes alone, the same arrays as before the air existed (the digests hold it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpf_core.disturbance import no_disturbance
from cpf_core.wind import body_drag, drag

from .rigid import quat_to_matrix

__all__ = ['Outside', 'OutsideForces']


@dataclass(frozen=True, eq=False)
class Outside:
    """The outside forces at one state, world frame (NED)."""
    forces: tuple            # (uav (N,3), load (3,)) [N]: held over the step from this state (pushes + drag in air)
    pushes: tuple            # (uav (N,3), load (3,)) [N]: the disturbance: section's share
    uav_wind: np.ndarray     # (N,3) [m/s] the air's velocity at each UAV (0 in calm air)
    load_wind: np.ndarray    # (3,) [m/s] ... at the load
    uav_drag: np.ndarray     # (N,3) [N] the air's force on each UAV (calm air: the plant's -D v)
    load_drag: np.ndarray    # (3,) [N] ... on the load (calm air: 0)


class OutsideForces:
    """The outside forces of a scenario (cpf_core.scenario.Scenario) on the sim of ``params``
    (cpf_sim.params.SimParams, whose ``drag`` is the plant's linear D: zero in air)."""

    def __init__(self, scn, params):
        n = params.n_uav
        self.pushes = scn.disturbance if scn.disturbance is not None else no_disturbance(n)
        self.wind = getattr(scn, 'wind', None)
        self.linear = np.asarray(params.drag, dtype=float)                 # (N,3) [N s/m]
        self.rigid = getattr(scn, 'load_body', None) is not None      # the load's areas: per body axis
        if self.wind is not None:
            self.areas = np.vstack([[u.drag_area for u in scn.uavs], [scn.load_drag_area]])   # (N+1,3) [m^2]
        self._zero_u, self._zero_l = np.zeros((n, 3)), np.zeros(3)

    @property
    def air(self) -> bool:
        """True in a wind: section (quadratic drag on every body)."""
        return self.wind is not None

    def at(self, state) -> Outside:
        """The forces at ``state`` (cpf_sim.state.SimState: p, v, pl, vl [m, m/s], t [s])."""
        fu, fl = self.pushes.forces(state.t)
        if self.wind is None:
            return Outside((fu, fl), (fu, fl), self._zero_u, self._zero_l, -self.linear * state.v, self._zero_l)
        w = self.wind.at(np.vstack([state.p, state.pl]), state.t)
        d = drag(self.wind.density, self.areas, w, np.vstack([state.v, state.vl]))
        if self.rigid:
            d[-1] = body_drag(self.wind.density, self.areas[-1], quat_to_matrix(state.ql), w[-1], state.vl)
        return Outside((fu + d[:-1], fl + d[-1]), (fu, fl), w[:-1], w[-1], d[:-1], d[-1])

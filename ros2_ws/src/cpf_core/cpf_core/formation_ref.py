"""FormationRef: what a UAV's formation path gives at gamma (cpf_core.formation's and
cpf_core.level_formation's paths; pure)."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ['FormationRef']


class FormationRef(NamedTuple):
    p: np.ndarray        # p_d,i(gamma) [m, ned]
    dp: np.ndarray       # p_d,i'(gamma)
    ddp: np.ndarray      # p_d,i''(gamma)
    psi: float           # psi_d(gamma) [rad], in (-pi, pi]
    dpsi: float          # psi_d'(gamma) [rad/m]
    v: float             # v_L(gamma) [m/s]
    dv: float            # v_L'(gamma) [1/s]
    ddpsi: float = 0.0   # psi_d''(gamma)
    ddv: float = 0.0     # v_L''(gamma)
    # the designed wire of this slot (formation_paths sets the shares; None for a lone path):
    wire_dir: tuple | None = None          # u_i, unit vector from the load to UAV i at p_d,i [ned]
    tension_per_kg: float | None = None    # designed tension T_i / m_l [N/kg] (docs/tension_sharing.md)

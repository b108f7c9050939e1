"""The simulator's initial state for a scenario (pure numpy, no rclpy): shared by the /cpf/sim
node and by the single-process baseline in bench/."""
import numpy as np

from cpf_core.formation import formation_paths
from cpf_core.scenario import ScenarioError

from .dynamics import SimParams, hover_state, make_state, tensions_at_rest

MAX_IMBALANCE = 0.02          # [fraction of m_l g] unbalanced start accepted (see initial_state)


class SetupError(ValueError):
    """The scenario cannot be simulated (reason in the message)."""


def initial_state(scn):
    """(SimParams, SimState, hover forces (N,3), imbalance [N]) for a Scenario: at rest in the
    formation's first pose (or the scenario's uav_positions/load_position), wires at their static
    tensions, each UAV's thrust axis along its hover force, yaw = the formation's psi_d(0).
    Where the wires cannot balance the load exactly at rest (e.g. two UAVs whose wires are not
    in a vertical plane because the first pose is tilted for the start of the path), the
    least-squares tensions are used if the unbalanced force is below MAX_IMBALANCE m_l g, and
    ``imbalance`` says how much is left."""
    try:
        params = SimParams.from_scenario(scn)
        paths = formation_paths(scn)
        refs = [fp.eval(0.0) for fp in paths]
        yaw = np.array([r.psi for r in refs])
        if scn.uav_positions is not None:
            p = np.asarray(scn.uav_positions, dtype=float)
            pl = np.asarray(scn.load_position, dtype=float)
            make_state(params, p, pl, tol=1e-3)        # > 1 mm off a wire constraint: reject
        else:
            p = np.array([r.p for r in refs])
            pl = paths[0].load_position(0.0)
        _, imbalance = tensions_at_rest(params, p, pl, max_imbalance=MAX_IMBALANCE, return_residual=True)
        state, hover = hover_state(params, p, pl, yaw=yaw, max_imbalance=MAX_IMBALANCE)
    except ScenarioError:
        raise
    except ValueError as e:
        raise SetupError(str(e)) from None
    return params, state, hover, imbalance

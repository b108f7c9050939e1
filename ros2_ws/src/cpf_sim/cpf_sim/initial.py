"""The simulator's initial state for a scenario (pure numpy, no rclpy): shared by the /cpf/sim
node and by the single-process baseline in bench/."""
import numpy as np

from cpf_core.formation import formation_paths
from cpf_core.scenario import ScenarioError

from .dynamics import (Dynamics, E3, SimParams, desired_attitude, hover_state, limit_forces,
                       make_state, tensions_at_rest)

MAX_IMBALANCE = 0.02          # [fraction of m_l g] unbalanced start accepted (see initial_state)
WIRE_TOL = 1e-3               # [m] a wire longer than its length by more than this cannot exist


class SetupError(ValueError):
    """The scenario cannot be simulated (reason in the message)."""


def initial_state(scn):
    """(SimParams, SimState, hover forces (N,3), imbalance [N]) for a Scenario.

    Without initial.uav_positions: at rest in the formation's first pose, wires at their static
    tensions, each UAV's thrust axis along its hover force, yaw = the formation's psi_d(0). Where
    the wires cannot balance the load exactly at rest (e.g. two UAVs whose wires are not in a
    vertical plane because the first pose is tilted for the start of the path), the least-squares
    tensions are used if the unbalanced force is below MAX_IMBALANCE m_l g, and ``imbalance`` says
    how much is left.

    With initial.uav_positions / load_position (and optionally uav_velocities / load_velocity):
    any state the wires allow (free_state). Only what cannot exist is rejected: a non-finite
    value, or a wire longer than its length by more than WIRE_TOL."""
    try:
        params = SimParams.from_scenario(scn)
        paths = formation_paths(scn)
        refs = [fp.eval(0.0) for fp in paths]
        yaw = np.array([r.psi for r in refs])
        if scn.uav_positions is None:
            p = np.array([r.p for r in refs])
            pl = paths[0].load_position(0.0)
            _, imbalance = tensions_at_rest(params, p, pl, max_imbalance=MAX_IMBALANCE, return_residual=True)
            state, hover = hover_state(params, p, pl, yaw=yaw, max_imbalance=MAX_IMBALANCE)
            return params, state, hover, imbalance
        v = getattr(scn, 'uav_velocities', None)
        vl = getattr(scn, 'load_velocity', None)
        state, hover, imbalance = free_state(params, scn.uav_positions, scn.load_position, v, vl, yaw)
    except ScenarioError:
        raise
    except ValueError as e:
        raise SetupError(str(e)) from None
    return params, state, hover, imbalance


def free_state(params: SimParams, uav_positions, load_position, uav_velocities=None,
               load_velocity=None, yaw=0.0):
    """(state, hover forces (N,3) [N], imbalance [N]) for any positions and velocities [m, m/s,
    ned] the wires allow, taut or slack.

    A wire within WIRE_TOL of its length is taut: the positions are projected onto its length and
    the velocities made consistent with it by the inelastic, momentum-conserving impulse of the
    simulator's re-tightening (a taut wire whose ends approach each other goes slack instead). Each
    UAV's initial command and thrust axis is its hover force -m_i g e3 + T_i u_i, with T_i the
    least-squares tensions that would hold the load at rest (>= 0; 0 on a slack wire), limited
    as the low-level controller limits it; ``imbalance`` is the force those tensions leave on the
    load (the load starts to move). Raises ValueError for a non-finite value or a wire longer than
    its length by more than WIRE_TOL."""
    n = params.n_uav
    p = np.array(uav_positions, dtype=float).reshape(n, 3)
    pl = np.array(load_position, dtype=float).reshape(3)
    v = np.zeros((n, 3)) if uav_velocities is None else np.array(uav_velocities, dtype=float).reshape(n, 3)
    vl = np.zeros(3) if load_velocity is None else np.array(load_velocity, dtype=float).reshape(3)
    for name, a in (('uav_positions', p), ('load_position', pl), ('uav_velocities', v), ('load_velocity', vl)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f'initial state: {name} is not finite: {a.tolist()}')
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (n,)).copy()
    st = make_state(params, p, pl, uav_velocities=v, load_velocity=vl, yaw_sp=yaw, tol=WIRE_TOL,
                    allow_slack=True)
    d = st.distances()
    if np.any(d < 1e-6):
        raise ValueError('initial state: a UAV sits on the load')
    taut = Dynamics(params)._retighten(st.x, st.taut)       # projection and consistent velocities
    p, pl = st.p.copy(), st.pl.copy()
    L = p - pl
    u = L / np.linalg.norm(L, axis=1, keepdims=True)
    weight = params.load_mass * params.gravity
    T = np.zeros(n)
    if taut.any():
        Tt, *_ = np.linalg.lstsq(u[taut].T, -weight * E3, rcond=None)
        T[taut] = np.maximum(Tt, 0.0)
    imbalance = float(np.linalg.norm(u.T @ T + weight * E3))
    hover = -params.mass[:, None] * params.gravity * E3 + T[:, None] * u
    fl, b3d, _, _ = limit_forces(params, hover)
    R = desired_attitude(b3d, yaw)
    state = make_state(params, p, pl, uav_velocities=st.v, load_velocity=st.vl, rotations=R, yaw_sp=yaw,
                       tol=WIRE_TOL, allow_slack=True)
    state.taut = taut.copy()
    return state, fl, imbalance

"""The simulator's initial and rest states (pure numpy, no rclpy): shared by the /cpf/sim node and
by the single-process baseline in bench/.

``initial_state(scenario)``: the parameters, the first state and the hover commands of a scenario
(at rest in the formation's first pose, or any state the wires allow: ``free_state``).
``make_state`` assembles and checks a state, ``hover_state`` is the state at rest with the load
hanging under static thrust, and ``tensions_at_rest`` its static wire tensions.
``ground_state`` is the state at rest on the ground (``SimParams.ground_z``): bodies on the plane
in contact, wires taut only where they are at their length. ``rigid_hover_state`` is the state
at rest of a rigid-body load (``SimParams.rigid_load``), its tensions from the wrench allocation.
"""
import numpy as np

from cpf_core.formation import formation_paths
from cpf_core.scenario import ScenarioError

from .attitude import desired_attitude, limit_forces
from .dynamics import Dynamics
from .params import SimParams, per_uav
from .rigid import RigidWires
from .state import E3, SimState, layout

MAX_IMBALANCE = 0.02          # [fraction of m_l g] unbalanced start accepted (see initial_state)
WIRE_TOL = 1e-3               # [m] a wire longer than its length by more than this cannot exist
GROUND_TOL = 1e-9             # [m] ground_state: a body this close to the plane is on it, a wire
                              # this close to its length is taut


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

    With a ground (scenario ``ground:``): the UAVs at rest on their pads and the load on the ground
    below the start of the path (cpf_core.phases.pickup_poses), the wires slack, hover forces zero.

    With initial.uav_positions / load_position (and optionally uav_velocities / load_velocity):
    any state the wires allow (free_state). Only what cannot exist is rejected: a non-finite
    value, or a wire longer than its length by more than WIRE_TOL."""
    try:
        params = SimParams.from_scenario(scn)
        if getattr(scn, 'ground', None) is not None:
            # from the ground (cpf_core.phases): the UAVs on their pads, the load at the pick-up
            # point, all at rest, motors idle (a zero command) until the agents take off
            from cpf_core.phases import pickup_poses
            P = pickup_poses(scn, scn.ground, scn.phases)
            if params.rigid_load is not None:        # the box level with the first pose's heading
                from .state import rotation_to_quaternion
                R0 = formation_paths(scn)[0].load_attitude(float(scn.gamma0[0]))
                state = rigid_ground_state(params, P.pads, P.pickup, rotation_to_quaternion(R0), yaw=P.yaw)
                return params, state, np.zeros((params.n_uav, 3)), 0.0
            return params, ground_state(params, P.pads, P.pickup, yaw=P.yaw), np.zeros((params.n_uav, 3)), 0.0
        paths = formation_paths(scn)
        refs = [fp.eval(0.0) for fp in paths]
        yaw = np.array([r.psi for r in refs])
        if params.rigid_load is not None:
            return (params,) + _rigid_start(params, paths, scn, yaw)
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


def _rigid_start(params, paths, scn, yaw):
    """(state, hover forces, imbalance [N]) of a rigid load at rest in the formation's first pose:
    the load level with its heading, R_d(0), and each wire along its slot's u_i(0)
    (cpf_core.level_formation; the tensions of rigid_hover_state, the least-squares ones if the first pose leaves less than
    MAX_IMBALANCE m_l g unbalanced; the imbalance returned is the force they leave)."""
    from .state import rotation_to_quaternion
    if scn.uav_positions is not None:
        raise SetupError('initial.uav_positions: not with a rigid load yet (issue 32); it starts in the formation\'s pose')
    R0 = paths[0].load_attitude(0.0)
    u = np.array([fp.eval(0.0).wire_dir for fp in paths])
    pl = paths[0].load_position(0.0)
    q0 = rotation_to_quaternion(R0)
    state, hover, T = rigid_hover_state(params, u, pl, q0, yaw=yaw, max_imbalance=MAX_IMBALANCE)
    miss = (T[:, None] * u).sum(axis=0) + params.load_mass * params.gravity * E3   # the force left [N]
    return state, hover, float(np.linalg.norm(miss))


def free_state(params: SimParams, uav_positions, load_position, uav_velocities=None,
               load_velocity=None, yaw=0.0):
    """(state, hover forces (N,3) [N], imbalance [N]) for any positions and velocities [m, m/s,
    ned] the wires allow, taut or slack.

    A wire within WIRE_TOL of its length is taut: the positions are projected onto its length and
    the velocities made consistent with it by the inelastic, momentum-conserving impulse of the
    simulator's re-tightening (a taut wire whose ends approach each other faster than
    wires.REST_SPEED, 1 mm/s, goes slack instead). Each UAV's initial command and thrust axis is its hover force -m_i g e3 + T_i u_i, with T_i the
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
    taut = Dynamics(params).retighten(st.x, st.taut)       # projection and consistent velocities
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


def tensions_at_rest(params: SimParams, uav_positions, load_position, max_imbalance=1e-9,
                    return_residual=False):
    """Wire tensions [N] holding the load at rest (min-norm least squares for N != 3).

    Raises ValueError if a wire would have to push, or if the force balance on the load cannot
    be met within ``max_imbalance`` [fraction of m_l g] (e.g. two wires not in a vertical plane).
    ``return_residual``: also return the unbalanced force [N] on the load."""
    p = np.asarray(uav_positions, dtype=float).reshape(params.n_uav, 3)
    pl = np.asarray(load_position, dtype=float).reshape(3)
    L = p - pl
    d = np.linalg.norm(L, axis=1)
    if np.any(d < 1e-6):
        raise ValueError('tensions_at_rest: a UAV sits on the load')
    U = (L / d[:, None]).T                       # (3, N) unit vectors load -> UAV
    weight = params.load_mass * params.gravity
    target = -weight * E3
    T, *_ = np.linalg.lstsq(U, target, rcond=None)
    res = float(np.linalg.norm(U @ T - target))
    if res > max(max_imbalance, 1e-12) * weight:
        raise ValueError(f'tensions_at_rest: the wires cannot hold the load at rest in this '
                         f'formation (force balance residual {res:.3g} N)')
    if np.any(T < -1e-9):
        bad = [int(i) + 1 for i in np.nonzero(T < -1e-9)[0]]
        raise ValueError(f'tensions_at_rest: wire(s) of UAV {bad} would have to push to hold '
                         f'the load at rest (tensions {np.round(T, 4).tolist()} N)')
    T = np.maximum(T, 0.0)
    return (T, res) if return_residual else T


def make_state(params: SimParams, uav_positions, load_position, *, uav_velocities=None,
               load_velocity=None, rotations=None, body_rates=None, yaw_sp=None, t=0.0,
               tol=1e-3, allow_slack=False) -> SimState:
    """Assemble a state. Wire i is taut if | ||p_i - p_l|| - L_i | <= tol. A wire longer than
    L_i + tol is always an error; a shorter one is an error unless ``allow_slack`` (then slack).
    rotations default to level with yaw_sp (default 0). A point-mass load's (a rigid load:
    rigid_hover_state)."""
    _point_only(params, 'make_state')
    n = params.n_uav
    p = per_uav('uav_positions', uav_positions, n, (3,))
    pl = np.array(load_position, dtype=float).reshape(-1)
    if pl.shape != (3,) or not np.all(np.isfinite(pl)):
        raise ValueError(f'load_position: expected 3 finite numbers, got {pl.tolist()}')
    v = np.zeros((n, 3)) if uav_velocities is None else per_uav('uav_velocities', uav_velocities, n, (3,))
    vl = np.zeros(3) if load_velocity is None else np.array(load_velocity, dtype=float).reshape(3)
    w = np.zeros((n, 3)) if body_rates is None else per_uav('body_rates', body_rates, n, (3,))
    yaw = np.zeros(n) if yaw_sp is None else per_uav('yaw_sp', yaw_sp, n)
    if rotations is None:
        R = desired_attitude(np.broadcast_to(E3, (n, 3)), yaw)
    else:
        R = np.array(rotations, dtype=float).reshape(n, 3, 3)
        err = np.max(np.abs(np.einsum('nji,njk->nik', R, R) - np.eye(3)))
        if err > 1e-6 or np.any(np.linalg.det(R) < 0):
            raise ValueError(f'rotations: not rotation matrices (orthogonality error {err:.3g})')
    d = np.linalg.norm(p - pl, axis=1)
    err = d - params.wire_length
    if np.any(err > tol):
        i = int(np.argmax(err))
        raise ValueError(f'initial state: wire of UAV {i + 1} is stretched by {err[i]:.6g} m '
                         f'(distance {d[i]:.6g} m, length {params.wire_length[i]:.6g} m, tolerance {tol} m)')
    if not allow_slack and np.any(err < -tol):
        i = int(np.argmin(err))
        raise ValueError(f'initial state: wire of UAV {i + 1} violates its constraint by {-err[i]:.6g} m '
                         f'(distance {d[i]:.6g} m, length {params.wire_length[i]:.6g} m, tolerance {tol} m)')
    x = layout(n).pack(p=p, pl=pl, v=v, vl=vl, R=R, w=w)
    return SimState(x=x, yaw_sp=yaw.copy(), taut=np.abs(err) <= tol, t=float(t))


def hover_state(params: SimParams, uav_positions, load_position, yaw=0.0, max_imbalance=1e-9):
    """State at rest with the load hanging under static thrust, and the hover commands.

    Returns (state, hover_forces (N,3) [N, world]): f_i = -m_i g e3 + T_i u_i with the static
    tensions T_i and u_i the unit vector load -> UAV i; each UAV's thrust axis is aligned with f_i
    (so the thrust reproduces f_i exactly) and its yaw is ``yaw``. Raises ValueError if the
    formation cannot hold the load (within ``max_imbalance`` of m_l g, see tensions_at_rest; the
    least-squares tensions are used, so the load may start with a small acceleration), or if
    hovering exceeds max_thrust or max_tilt. A point-mass load's (a rigid load: rigid_hover_state)."""
    _point_only(params, 'hover_state')
    n = params.n_uav
    p = per_uav('uav_positions', uav_positions, n, (3,))
    pl = np.asarray(load_position, dtype=float).reshape(3)
    yaw = per_uav('yaw', yaw, n)
    T = tensions_at_rest(params, p, pl, max_imbalance=max_imbalance)
    L = p - pl
    u = L / np.linalg.norm(L, axis=1, keepdims=True)
    f, R = _hover_forces(params, T, u, yaw)
    state = make_state(params, p, pl, rotations=R, yaw_sp=yaw)
    return state, f


def _point_only(params, what):
    if params.rigid_load is not None:
        raise SetupError(f'{what}: the parameters have a rigid load, whose wires end at its attachment '
                         f'points; its state at rest is rigid_hover_state\'s')


def _hover_forces(params, T, u, yaw):
    """(f (N,3) [N], R (N,3,3)): the hover forces f_i = -m_i g e3 + T_i u_i of wires pulling the
    UAVs with the tensions T (N,) along -u (N,3), and the attitudes whose thrust axes give them
    (yaw ``yaw`` (N,)). Raises SetupError if one exceeds max_thrust or max_tilt."""
    f = -params.mass[:, None] * params.gravity * E3 + T[:, None] * u
    fl, b3d, mag, tilt = limit_forces(params, f)
    if np.any(mag | tilt):
        i = int(np.nonzero(mag | tilt)[0][0])
        raise SetupError(f'initial state: UAV {i + 1} cannot hover here: hover force '
                         f'{np.round(f[i], 4).tolist()} N exceeds max_thrust or max_tilt')
    return f, desired_attitude(b3d, yaw)


def ground_state(params: SimParams, uav_positions, load_position, yaw=0.0) -> SimState:
    """State at rest with a ground (``params.ground_z``): every body at rest (zero velocities and
    body rates), each UAV level with yaw ``yaw`` [rad] (scalar or (N,)), the bodies at the plane
    (|z - ground_z| <= GROUND_TOL, snapped onto it) in contact (``SimState.contact``; rows 0..N-1
    the UAVs, row N the load), the others in the air; a wire is taut if its length is within
    GROUND_TOL of L_i, else slack. Positions [m, world NED]. Raises SetupError if the params have
    no ground, a value is not finite, a body is below the ground, or a wire is stretched beyond
    its length."""
    gz = params.ground_z
    if gz is None:
        raise SetupError('ground_state: the parameters have no ground (ground_z is None)')
    n = params.n_uav
    try:
        p = per_uav('uav_positions', uav_positions, n, (3,))
        pl = np.array(load_position, dtype=float).reshape(-1)
        yaw = per_uav('yaw', yaw, n)
    except ValueError as e:
        raise SetupError(f'ground_state: {e}') from None
    if pl.shape != (3,) or not np.all(np.isfinite(pl)):
        raise SetupError(f'ground_state: load_position must be 3 finite numbers, got {pl.tolist()}')
    z = np.append(p[:, 2], pl[2])
    below = z > gz + GROUND_TOL
    if np.any(below):
        k = int(np.argmax(z - gz))
        who = 'the load' if k == n else f'UAV {k + 1}'
        raise SetupError(f'ground_state: {who} is {z[k] - gz:.6g} m below the ground '
                         f'(z = {z[k]:.6g} m, ground_z = {gz:.6g} m, NED: z down)')
    on = np.abs(z - gz) <= GROUND_TOL
    p[on[:n], 2] = gz
    if on[n]:
        pl[2] = gz
    try:
        state = make_state(params, p, pl, yaw_sp=yaw, tol=GROUND_TOL, allow_slack=True)
    except ValueError as e:
        raise SetupError(f'ground_state: {e}') from None
    state.contact = on
    return state


def rigid_ground_state(params: SimParams, uav_positions, load_position, load_attitude=(0.0, 0.0, 0.0, 1.0),
                       yaw=0.0) -> SimState:
    """``ground_state`` for a rigid load (``params.rigid_load``): every body at rest, each UAV level
    with yaw ``yaw``, the load's centre at ``load_position`` with attitude ``load_attitude`` (x, y,
    z, w); the UAVs and the box's corners at the plane (within GROUND_TOL) in contact
    (``SimState.contact``'s rows N.. are the corners: cpf_sim.rigid_ground), a wire taut if its
    length to its attachment point is within GROUND_TOL of L_i. Raises SetupError if the params
    have no ground or no rigid load, a value is not finite, a UAV or a corner is below the ground,
    or a wire is stretched beyond its length."""
    from .rigid_ground import RigidGround
    gz = params.ground_z
    if gz is None or params.rigid_load is None:
        raise SetupError('rigid_ground_state: the parameters need a ground (ground_z) and a rigid load (rigid_load)')
    n = params.n_uav
    try:
        p = per_uav('uav_positions', uav_positions, n, (3,))
        yaw = per_uav('yaw', yaw, n)
    except ValueError as e:
        raise SetupError(f'rigid_ground_state: {e}') from None
    pl = np.array(load_position, dtype=float).reshape(-1)
    q = np.array(load_attitude, dtype=float).reshape(-1)
    if pl.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(pl)) and np.all(np.isfinite(q))):
        raise SetupError(f'rigid_ground_state: load_position must be 3 and load_attitude 4 finite numbers, '
                         f'got {pl.tolist()} and {q.tolist()}')
    if not np.linalg.norm(q) > 0.0:
        raise SetupError(f'rigid_ground_state: load_attitude must be a quaternion of non-zero length, got {q.tolist()}')
    q = q / np.linalg.norm(q)
    on = np.abs(p[:, 2] - gz) <= GROUND_TOL
    p[on, 2] = gz
    R = desired_attitude(np.broadcast_to(E3, (n, 3)), yaw)
    lay = layout(n, True)
    x = lay.pack(p=p, pl=pl, v=np.zeros((n, 3)), vl=np.zeros(3), R=R, w=np.zeros((n, 3)), ql=q, wl=np.zeros(3))
    ground = RigidGround(params)
    z = ground.heights(x)
    low = float(np.max(z[n:]))                           # the box's lowest corner
    if abs(low - gz) <= GROUND_TOL:                      # at the plane: snapped onto it
        x[lay.pl.start + 2] -= low - gz
        z = ground.heights(x)
    if np.any(z > gz + GROUND_TOL):
        k = int(np.argmax(z - gz))
        who = f'corner {k - n} of the load\'s box' if k >= n else f'UAV {k + 1}'
        raise SetupError(f'rigid_ground_state: {who} is {z[k] - gz:.6g} m below the ground (ground_z = {gz:.6g} m, '
                         f'NED: z down)')
    d = RigidWires(params).distances(x)
    err = d - params.wire_length
    if np.any(err > GROUND_TOL):
        i = int(np.argmax(err))
        raise SetupError(f'rigid_ground_state: wire {i + 1} is {err[i]:.6g} m longer than its {params.wire_length[i]:g} m')
    return SimState(x=x, yaw_sp=yaw.copy(), taut=np.abs(err) <= GROUND_TOL, contact=np.abs(z - gz) <= GROUND_TOL)


def rigid_hover_state(params: SimParams, directions, load_position, load_attitude=(0.0, 0.0, 0.0, 1.0), yaw=0.0,
                      max_imbalance: float = 1e-9):
    """State at rest with a rigid load (``params.rigid_load``) hanging from its wires, and the hover
    commands (issue 32; docs/rigid_load.md). ``directions`` (N,3): each wire's direction from its
    attachment point up to its UAV, world (normalised here); UAV i sits at p_l + R r_i + L_i u_i.
    The tensions hold the load's weight with no moment about its centre of mass, the minimum-norm
    share (``cpf_core.wrench.allocate``; SetupError naming ``load.attach`` if the wires cannot carry
    it: the nearest tensions leave more than ``max_imbalance`` of m_l g unbalanced, force and
    moment); f_i = -m_i g e3 + T_i u_i and each UAV's thrust axis along f_i, yaw ``yaw``. Returns
    (state, hover_forces (N,3) [N, world], tensions (N,) [N])."""
    from cpf_core.wrench import WrenchError, allocate
    from .rigid import quat_to_matrix
    body = params.rigid_load
    if body is None:
        raise SetupError('rigid_hover_state: the parameters have a point-mass load (rigid_load is None)')
    n = params.n_uav
    u = per_uav('directions', directions, n, (3,))
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    pl = np.array(load_position, dtype=float).reshape(3)
    q = np.array(load_attitude, dtype=float).reshape(4)
    q = q / np.linalg.norm(q)
    s = body.attach @ quat_to_matrix(q).T
    try:
        T = allocate(u, s, -params.load_mass * params.gravity * E3, key=f'{body.key}.attach', min_tension=1e-9,
                     tol=max(float(max_imbalance), 1e-9))
    except WrenchError as e:
        raise SetupError(str(e)) from None
    p = pl + s + params.wire_length[:, None] * u
    yaw = per_uav('yaw', yaw, n)
    f, R = _hover_forces(params, T, u, yaw)
    x = layout(n, True).pack(p=p, pl=pl, v=np.zeros((n, 3)), vl=np.zeros(3), R=R, w=np.zeros((n, 3)),
                             ql=q, wl=np.zeros(3))
    return SimState(x=x, yaw_sp=yaw.copy(), taut=np.ones(n, dtype=bool)), f, T

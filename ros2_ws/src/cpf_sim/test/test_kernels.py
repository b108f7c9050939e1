"""The compiled kernels of the physics (cpf_sim.kernels) against the numpy code they replace, on
seeded random states: to 1e-12 relative where a sum is reordered, bit for bit where it is not."""
import numpy as np
import pytest

from cpf_sim import kernels
from cpf_sim.attitude import limit_forces
from cpf_sim.dynamics import _Held
from sim_testutil import flown_state, paper_params, random_params

TOL = 1e-12                      # relative to max(1, |value|)


def _same_bits(a, b):
    """Equal bit for bit: the sign of a zero counts, NaN where the other has NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    nan = np.isnan(a)
    return (a.shape == b.shape and np.array_equal(nan, np.isnan(b))
            and np.array_equal(a[~nan].view(np.int64), b[~nan].view(np.int64)))


def _rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))) if a.size else 0.0


def _case(n, seed):
    """(Dynamics, a state flown off the hover, limited forces, thrust axes, yaw rates, external
    accelerations) of n UAVs with seeded random parameters."""
    rng = np.random.default_rng(seed)
    P = random_params(n, rng, wire_length=rng.uniform(1.5, 2.5, n))
    dyn, s, f = flown_state(P, rng, 30, 0.3)
    fl, b3d, _, _ = limit_forces(P, f + rng.normal(0, 0.3, (n, 3)))
    ext = (rng.normal(0, 0.2, (n, 3)), rng.normal(0, 0.3, 3))
    return dyn, s, fl, b3d, rng.normal(0, 0.5, n), ext, rng


CASES = [(1, 0), (3, 1), (3, 2), (5, 3), (12, 4), (24, 5)]


@pytest.mark.parametrize('n,seed', CASES)
@pytest.mark.parametrize('wind', [False, True])
def test_the_compiled_rk4_step_equals_the_numpy_stages(n, seed, wind):
    dyn, s, fl, b3d, r, (eu, el), rng = _case(n, seed)
    fl = fl.copy()
    fl[0] *= -1.0                                                  # UAV 1: f . b3 > 0, its thrust clipped to 0
    held = _Held(fl, b3d, r, eu if wind else None, el if wind else None)
    for k in range(4):
        act = rng.random(n) > (0.0 if k == 0 else 0.3)          # all taut, then some slack
        h = (0.01, 0.005, 0.0025, 1e-4)[k]
        x_fast, mu_fast, gf_fast = dyn._rk4(s.x, act, s.yaw_sp, h, None, held)
        x_ref, mu_ref, gf_ref = dyn._rk4_numpy(s.x, act, s.yaw_sp, h, None, held)
        assert gf_fast is None and gf_ref is None
        assert _rel(x_fast, x_ref) < TOL
        assert _rel(mu_fast, mu_ref) < TOL and mu_fast.shape == mu_ref.shape == (n, 1)
        assert np.all(mu_fast[~act] == 0.0)
        assert mu_fast.base is None                                     # not the kernel's buffer


@pytest.mark.parametrize('n,seed', CASES)
def test_the_compiled_wires_equal_targets_and_woodbury(n, seed):
    dyn, s, fl, b3d, r, (eu, el), rng = _case(n, seed)
    flm = fl * dyn._inv_m_col
    for ext in (None, (eu, el)):
        act = rng.random(n) > 0.3
        mact = dyn._m_col * act[:, None]
        X = dyn._XE
        np.copyto(X.a, s.x)
        a_c, Lv, L2, rhs, Tm = dyn.wires.targets(X, flm, *(ext or (None, None)))
        mu = dyn.wires.woodbury(Lv, L2, rhs, mact)
        got = [np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n)]   # Lv, ac, mu, L2, tm
        kernels.wires_free(s.x, flm, mact[:, 0], dyn._U, dyn._S, *(ext or (dyn._no_ext_u, dyn._no_ext_l)),
                           ext is not None, *got)
        assert _same_bits(got[0], Lv) and _same_bits(got[3], L2[:, 0])  # no sum reordered: the same bits
        for g, want in ((got[1], a_c), (got[2], mu[:, 0]), (got[4], Tm[:, 0])):
            assert _rel(g, want) < TOL


def _outputs_numpy(mu, Lv, L2, Lw, taut, released):
    """StepInfo's wire fields as the numpy code computed them (before cpf_sim.kernels.wire_outputs)."""
    tau = mu[:, None] * Lv
    d = np.sqrt(L2)
    tension = np.maximum(-mu * d, 0.0)
    tau[released] = 0.0
    tension[released] = 0.0
    off = d - Lw
    residual = np.where(taut, np.abs(off), np.maximum(off, 0.0))
    slack = np.where(taut, 0.0, np.maximum(-off, 0.0))
    residual[released] = 0.0
    slack[released] = 0.0
    return tau, tension, residual, slack, -tau.sum(axis=0)


@pytest.mark.parametrize('seed', range(6))
def test_the_compiled_wire_outputs_are_the_numpy_formulas_bit_for_bit(seed):
    """Elementwise, and the load force a sum in numpy's order: the same bits, the signs of zeros
    and NaN included. A slack wire's multiplier is +-0 (its mact is 0), one UAV's position NaN."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(2, 30))
    mu, Lv, Lw = rng.normal(0, 5, n), rng.normal(0, 1.5, (n, 3)), rng.uniform(1.0, 3.0, n)
    taut, released = rng.random(n) > 0.3, rng.random(n) > 0.8
    taut &= ~released
    mu[~taut] = np.where(rng.random(np.count_nonzero(~taut)) > 0.5, 0.0, -0.0)
    Lv[~taut] *= 0.9                                                # slack: shorter than its wire
    if seed % 2:
        Lv[int(np.flatnonzero(~taut)[0]) if (~taut).any() else 0] = np.nan
    L2 = np.einsum('ij,ij->i', Lv, Lv)
    out = [np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n), np.empty(3)]
    kernels.wire_outputs(mu, Lv, L2, Lw, taut, released, bool(released.any()), *out)
    want = _outputs_numpy(mu, Lv, L2, Lw, taut, released)
    for g, w in zip(out, want):
        assert _same_bits(g, w)
    assert np.all(np.signbit(out[1]) == False)                     # noqa: E712 (no tension of -0.0)


@pytest.mark.parametrize('seed', range(4))
def test_the_compiled_force_limits_are_the_numpy_ones_bit_for_bit(seed):
    """Feasible forces: the fast path gives the same bits as the numpy expression; any limit
    active: the kernel declines and limit_forces takes the numpy path."""
    rng = np.random.default_rng(200 + seed)
    n = 7
    P = paper_params(n)
    f = np.column_stack([rng.normal(0, 5, n), rng.normal(0, 5, n), -rng.uniform(20, 50, n)])
    sq = f * f
    n2 = (sq[:, 0] + sq[:, 1]) + sq[:, 2]
    got = [np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.ones(n, bool), np.ones(n, bool)]
    assert kernels.feasible_forces(f, P._max_thrust2, P._tan_tilt2, *got)
    assert _same_bits(got[0], f) and _same_bits(got[1], f / -np.sqrt(n2)[:, None])
    assert not got[2].any() and not got[3].any()
    fl, b3d, mag, tilt = limit_forces(P, f)                         # through limit_forces: the same
    assert _same_bits(fl, got[0]) and _same_bits(b3d, got[1]) and not mag.any() and not tilt.any()
    g = f.copy()
    g[2] = [40.0, 0.0, -10.0]                                           # beyond the tilt limit
    g[4] = [0.0, 0.0, -10.0 * P.max_thrust[4]]                          # beyond the thrust
    out = [np.empty((n, 3)), np.empty((n, 3)), np.empty(n, bool), np.empty(n, bool)]
    assert not kernels.feasible_forces(g, P._max_thrust2, P._tan_tilt2, *out)
    assert out[2].tolist() == [i == 4 for i in range(n)] and out[3].tolist() == [i == 2 for i in range(n)]
    fl, b3d, mag, tilt = limit_forces(P, g)
    assert mag[4] and tilt[2] and np.linalg.norm(fl[4]) == pytest.approx(P.max_thrust[4], rel=1e-12)


def test_the_compiled_distances_are_the_norms():
    rng = np.random.default_rng(7)
    dyn, s, *_ = _case(5, 7)
    x = s.x + rng.normal(0, 0.1, s.x.size)
    L = x[:15].reshape(5, 3) - x[15:18]
    assert _same_bits(dyn.wires.distances(x), np.sqrt((L * L).sum(axis=1)))
    with pytest.raises(ValueError):
        dyn.wires.distances(x[:6])                                  # too short: refused, not read past


def test_each_kernel_has_its_one_signature_and_refuses_another_layout():
    """Compiled once (explicit signatures, cached on disk): an argument of another layout is a
    TypeError, never a second compilation at run time."""
    for k in (kernels.rk4_free, kernels.wires_free, kernels.wire_outputs, kernels.feasible_forces, kernels.distances):
        assert len(k.signatures) == 1, k
    x = np.zeros(2 * 3 * 2)
    with pytest.raises(TypeError):
        kernels.distances(x[::2], np.empty(2))                          # a strided view
    assert len(kernels.distances.signatures) == 1


def test_the_step_takes_read_only_and_other_dtype_inputs_as_the_numpy_code_did():
    """Read-only arrays, an int yaw setpoint, a strided taut mask: the kernels' inputs are
    read-only and converted, so what the numpy code took, the step takes."""
    dyn, s, fl, b3d, r, _, rng = _case(3, 11)
    f = -dyn.params.mass[:, None] * 9.81 * np.array([0.0, 0.0, 1.0]) / 1.2
    want, _ = dyn.step(s, (f, np.zeros(3)))
    ro = s.copy()
    for a in (ro.x, ro.yaw_sp):
        a.flags.writeable = False
    fr, yr = f.copy(), np.zeros(3)
    fr.flags.writeable = yr.flags.writeable = False
    got, info = dyn.step(ro, (fr, yr))
    assert _same_bits(got.x, want.x)
    s_int = s.copy()
    s_int.yaw_sp = np.round(s.yaw_sp).astype(int)
    dyn.step(s_int, (f, np.zeros(3)))
    strided = s.copy()
    strided.taut = np.repeat(s.taut, 2)[::2]
    assert not strided.taut.flags.c_contiguous
    assert _same_bits(dyn.evaluate(strided, (f, np.zeros(3))).tension, dyn.evaluate(s, (f, np.zeros(3))).tension)
    with pytest.raises(ValueError):
        dyn._rk4(s.x[:-1], s.taut, s.yaw_sp, 0.01, None, _Held(fl, b3d, r, None, None))


def _rigid_case(n, seed):
    """(Dynamics, a state flown off the hover, limited forces, thrust axes, yaw rates, external
    accelerations, rng) of n UAVs with seeded random masses carrying a rigid box (0.8 x 0.6 x 0.3 m,
    seeded random mass) on wires at n points of a circle on its top face, 60 deg up and out."""
    from cpf_core.payload import RigidLoad
    from cpf_sim.dynamics import Dynamics
    from cpf_sim.initial import rigid_hover_state
    rng = np.random.default_rng(seed)
    ang = 2.0 * np.pi * np.arange(n) / n + rng.uniform(0.0, 1.0)
    attach = np.stack((0.35 * np.cos(ang), 0.25 * np.sin(ang), np.full(n, -0.15)), axis=1)
    mass = rng.uniform(1.0, 3.0)
    P = paper_params(n, mass=rng.uniform(3.0, 5.0, n), drag=rng.uniform(0.0, 0.5, (n, 3)), load_mass=mass,
                     rigid_load=RigidLoad.box(mass, (0.8, 0.6, 0.3), attach))
    up = np.stack((np.cos(ang) * 0.5, np.sin(ang) * 0.5, np.full(n, -np.sqrt(0.75))), axis=1)
    s, f, _ = rigid_hover_state(P, up, [0.0, 0.0, -10.0], yaw=rng.uniform(-3, 3, n))
    dyn = Dynamics(P)
    for _ in range(30):
        s, _ = dyn.step(s, (f + rng.normal(0, 1.0, (n, 3)), rng.normal(0, 0.5, n)))
    fl, b3d, _, _ = limit_forces(P, f + rng.normal(0, 0.3, (n, 3)))
    ext = (rng.normal(0, 0.2, (n, 3)), rng.normal(0, 0.3, 3))
    return dyn, s, fl, b3d, rng.normal(0, 0.5, n), ext, rng


RIGID_CASES = [(3, 11), (4, 12), (6, 13)]


@pytest.mark.parametrize('n,seed', RIGID_CASES)
@pytest.mark.parametrize('wind', [False, True])
def test_the_compiled_rigid_rk4_step_equals_the_numpy_stages(n, seed, wind):
    """kernels.rk4_rigid against Dynamics._rk4_numpy's stages (cpf_sim.rigid.solve, numpy) on a flown
    rigid box: every wire taut, then seeded slack sets, four step lengths."""
    dyn, s, fl, b3d, r, (eu, el), rng = _rigid_case(n, seed)
    assert s.taut.all() and np.linalg.norm(s.wl) > 1e-3          # the box turns: its terms are exercised
    held = _Held(fl, b3d, r, eu if wind else None, el if wind else None)
    for k in range(4):
        act = rng.random(n) > (0.0 if k == 0 else 0.3)
        h = (0.01, 0.005, 0.0025, 1e-4)[k]
        x_fast, mu_fast, _ = dyn._rk4(s.x, act, s.yaw_sp, h, None, held)
        x_ref, mu_ref, _ = dyn._rk4_numpy(s.x, act, s.yaw_sp, h, None, held)
        assert _rel(x_fast, x_ref) < TOL
        assert _rel(mu_fast, mu_ref) < TOL and mu_fast.shape == (n, 1)
        assert np.all(mu_fast[~act] == 0.0) and np.all(mu_fast[act] < 0.0)      # taut wires pull
        q = dyn._lay.view(x_fast, 'ql')
        assert abs(q @ q - 1.0) < 1e-15


@pytest.mark.parametrize('n,seed', RIGID_CASES)
def test_the_compiled_rigid_wires_equal_the_numpy_solve(n, seed):
    """kernels.rigid_wires against RigidWires.solve_at (cpf_sim.rigid.solve): the wire vectors,
    the UAVs' own accelerations, the multipliers and the load's angular acceleration."""
    dyn, s, fl, b3d, r, (eu, el), rng = _rigid_case(n, seed)
    flm = fl * dyn._inv_m_col
    for ext in (None, (eu, el)):
        act = rng.random(n) > 0.3
        X = dyn._XE
        np.copyto(X.a, s.x)
        a_c, Tm, acc = dyn.wires.solve_at(X, flm, act, *(ext or (None, None)))
        got = [np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n), np.empty(3)]
        kernels.rigid_wires(s.x, flm, dyn._m * act, dyn._U, dyn._S, *(ext or (dyn._no_ext_u, dyn._no_ext_l)),
                            ext is not None, *dyn._body, *got)
        Lv, ac, mu, L2, tm, wdot = got
        for g, want in ((Lv, acc.L), (ac, a_c), (mu, acc.mu), (L2, np.einsum('ij,ij->i', acc.L, acc.L)),
                        (tm, Tm[:, 0]), (wdot, acc.omega_dot)):
            assert _rel(g, want) < TOL
        assert np.all(mu[~act] == 0.0)


@pytest.mark.parametrize('n,seed', RIGID_CASES)
def test_the_compiled_rigid_geometry_equals_the_numpy_distances_and_box_test(n, seed):
    """kernels.rigid_geometry (RigidWires.distances, inside_box) against their numpy references on a
    flown box, and with UAV 1 moved into the box (inside), then just outside one face (not)."""
    dyn, s, *_ = _rigid_case(n, seed)
    w = dyn.wires
    x = s.x.copy()
    assert _rel(w.distances(x), w.distances_numpy(x)) < TOL
    assert not w.inside_box(x).any() and np.array_equal(w.inside_box(x), w.inside_box_numpy(x))
    lay = dyn._lay
    R = lay.view(x, 'ql')
    from cpf_sim.rigid import quat_to_matrix
    Rm = quat_to_matrix(R)
    for local, inside in (((0.3, 0.2, 0.1), True), ((0.3, 0.31, 0.1), False)):    # the box's half sides 0.4, 0.3, 0.15
        lay.view(x, 'p')[0] = x[lay.pl] + Rm @ np.array(local)
        got = w.inside_box(x)
        assert got[0] == inside and np.array_equal(got, w.inside_box_numpy(x))
        assert _rel(w.distances(x), w.distances_numpy(x)) < TOL


@pytest.mark.parametrize('n,seed', RIGID_CASES)
def test_the_compiled_wire_through_the_box_test_equals_the_sampled_one(n, seed):
    """kernels.rigid_geometry's through (RigidWires.through_box) against a sampled numpy reference
    (20000 points along each wire): none on a flown box; UAV 1 moved under the box (its wire from
    the top face through the middle), down and out (through a part of it), up and out, and across
    just over the top face (not)."""
    dyn, s, *_ = _rigid_case(n, seed)
    w = dyn.wires
    x = s.x.copy()
    assert not w.through_box(x).any() and np.array_equal(w.through_box(x), w.through_box_numpy(x))
    lay = dyn._lay
    from cpf_sim.rigid import quat_to_matrix
    Rm = quat_to_matrix(lay.view(x, 'ql'))
    r0 = w.body.attach[0]
    for local, through in (((0.0, 0.0, 2.5), True),                       # under the box: through its middle
                           ((r0[0] * 3.0, r0[1] * 3.0, 2.5), True),       # down and out: through a part of it
                           ((r0[0] * 3.0, r0[1] * 3.0, -1.0), False),     # up and out: the hanging wire
                           ((-r0[0], -r0[1], r0[2] - 0.01), False)):      # across, 1 cm over the top face
        lay.view(x, 'p')[0] = x[lay.pl] + Rm @ np.array(local)
        got = w.through_box(x)
        assert got[0] == through and np.array_equal(got, w.through_box_numpy(x)), local
        assert np.array_equal(w.box_contacts(x)[1], got)


"""A rigid-body load in cpf_sim.dynamics.Dynamics (issue 32; docs/rigid_load.md, "In the
simulator"): the issue's box on four UAVs held at rest, the residual under seeded random commands
with 6-DoF UAVs and their attitude loops, a wire that goes slack and comes taut again through
the impact, determinism, the point-mass limit against the point-mass Dynamics, and the settings
refused."""
import math

import numpy as np
import pytest

from sim_testutil import paper_params
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import SetupError, rigid_hover_state
from cpf_core.payload import RigidLoad
from cpf_sim.rigid import quat_to_matrix
from cpf_sim.state import SimState, layout

E3 = np.array([0.0, 0.0, 1.0])
BOX = (0.8, 0.6, 0.3)        # [m] the box, 2 kg


def _box_params(n=4, mass=2.0, **kw):
    corners = RigidLoad.box(mass, BOX, np.zeros((1, 3))).top_corners()
    return paper_params(n, load_mass=mass, rigid_load=RigidLoad.box(mass, BOX, corners), **kw)


def _diagonal_directions(elevation_deg=60.0):
    """Up and out along the box's diagonals, ``elevation_deg`` above the horizontal."""
    out = RigidLoad.box(2.0, BOX, np.zeros((1, 3))).top_corners() * np.array([1.0, 1.0, 0.0])
    out /= np.linalg.norm(out, axis=1)[:, None]
    el = math.radians(elevation_deg)
    return out * math.cos(el) - E3 * math.sin(el)


def _hover(P, elevation_deg=60.0, q=(0.0, 0.0, 0.0, 1.0)):
    return rigid_hover_state(P, _diagonal_directions(elevation_deg), [0.0, 0.0, -10.0], q, yaw=0.3)


def test_the_box_hangs_still_under_the_hover_commands_with_the_even_share():
    """The issue's box at the top corners of four UAVs, wires 60 deg up along the diagonals, each
    UAV commanding its weight and an even share: T = m g / (4 sin 60) from the first evaluation,
    and 2 s later nothing has moved by more than 1e-6 m or turned by more than 1e-6 rad."""
    P = _box_params()
    dyn = Dynamics(P)
    s0, f, T = _hover(P)
    share = 2.0 * P.gravity / (4 * math.sin(math.radians(60.0)))
    np.testing.assert_allclose(T, share, rtol=1e-12)
    info = dyn.evaluate(s0, (f, np.zeros(4)))
    np.testing.assert_allclose(info.tension, share, rtol=1e-9)
    np.testing.assert_allclose(info.load_acceleration, 0.0, atol=1e-9)
    s = s0
    for _ in range(200):
        s, info = dyn.step(s, (f, np.zeros(4)))
        assert not info.model_break
    assert np.max(np.abs(s.x[layout(4).pos] - s0.x[layout(4).pos])) < 1e-6     # the UAVs and the load
    assert np.max(np.abs(s.wl)) < 1e-6
    assert info.max_residual < 1e-9 and s.taut.all()


def test_seeded_random_commands_keep_every_wire_within_1e_6_m_and_turn_the_box():
    """Hover commands plus seeded noise (1.5 N sigma per axis, new each step) and yaw rates, 5 s:
    the residual stays < 1e-6 m on every step, the wires taut, no model break, and the box does
    tilt and spin (its rotation is exercised)."""
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    rng = np.random.default_rng(3232)
    worst = 0.0
    for _ in range(500):
        s, info = dyn.step(s, (f + rng.normal(0.0, 1.5, (4, 3)), rng.normal(0.0, 0.3, 4)))
        worst = max(worst, info.max_residual)
        assert not info.model_break
    tilt = math.degrees(math.acos(min(1.0, quat_to_matrix(s.ql)[2, 2])))
    print(f'rigid, random commands: residual <= {worst:.2e} m, tilt {tilt:.3f} deg, '
          f'|w_l| {np.linalg.norm(s.wl):.4f} rad/s')
    assert worst < 1e-6
    assert s.taut.all()
    assert tilt > 0.01 and np.linalg.norm(s.wl) > 1e-3
    assert abs(np.linalg.norm(s.ql) - 1.0) < 1e-12


def test_a_wire_that_goes_slack_comes_taut_again_through_the_impact_and_the_box_settles():
    """UAV 1 at half its thrust for 0.1 s: its wire goes slack, and comes taut again in a snatch.
    The snatch turns the box, and its neighbours' wires go slack and taut in turn (a rigid body
    rocking on rigid wires: a run of inelastic impacts that dies out). Every taut wire's
    residual stays < 1e-6 m through it, and at the end (3 s) every wire is taut with no
    transition in the last second."""
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    transitions = []
    worst = 0.0
    for k in range(300):
        g = f.copy()
        if k < 10:
            g[0] = f[0] * 0.5
        s, info = dyn.step(s, (g, np.zeros(4)))
        transitions += [(float(t), i, after) for t, i, after in info.transitions]
        worst = max(worst, float(np.max(np.where(info.taut, info.residual, 0.0))))
        assert not info.model_break
    print(f'rigid, slack and back: {len(transitions)} transitions, the last at {transitions[-1][0]:.3f} s; '
          f'taut residual <= {worst:.2e} m')
    assert [(i, after) for _, i, after in transitions][:2] == [(0, False), (0, True)]
    assert s.slack_transitions == len(transitions) and s.taut.all()
    assert transitions[-1][0] < s.t - 1.0
    assert worst < 1e-6


def test_two_runs_are_equal_bit_for_bit():
    P = _box_params()
    out = []
    for _ in range(2):
        dyn = Dynamics(P)
        s, f, _ = _hover(P)
        rng = np.random.default_rng(9)
        for _ in range(100):
            s, _ = dyn.step(s, (f + rng.normal(0.0, 1.0, (4, 3)), np.zeros(4)))
        out.append(s.x.copy())
    assert np.array_equal(out[0], out[1])


def test_with_its_attachments_at_the_centre_the_rigid_load_flies_as_the_point_mass():
    """r_i = 0: the load's rotation is decoupled and its centre moves as the point mass does in the
    point-mass Dynamics (its compiled step), under the same seeded commands: the positions agree
    to 1e-9 m after 1 s (the two sum in different orders)."""
    from sim_testutil import flown_state
    rng = np.random.default_rng(4)
    Pp = paper_params(3)
    dyn_p, sp, f = flown_state(Pp, rng, 10, 2.0)
    Pr = paper_params(3, rigid_load=RigidLoad(Pp.load_mass, [0.02, 0.03, 0.04], (0.3, 0.3, 0.3), np.zeros((3, 3))))
    dyn_r = Dynamics(Pr)
    x = np.concatenate([sp.x, [0.1, -0.2, 0.3, 0.9], [0.5, -0.4, 0.2]])
    x[-7:-3] /= np.linalg.norm(x[-7:-3])
    sr = SimState(x=x, yaw_sp=sp.yaw_sp.copy(), taut=sp.taut.copy())
    for _ in range(100):
        cmd = (f + rng.normal(0.0, 2.0, (3, 3)), rng.normal(0.0, 0.3, 3))
        sp, ip = dyn_p.step(sp, cmd)
        sr, ir = dyn_r.step(sr, cmd)
    n = layout(3).size
    np.testing.assert_allclose(sr.x[:n], sp.x, atol=1e-9)
    np.testing.assert_allclose(ir.tension, ip.tension, rtol=1e-8)
    assert sr.slack_transitions == sp.slack_transitions


def test_settings_it_cannot_simulate_are_refused():
    corners = RigidLoad.box(2.0, BOX, np.zeros((1, 3))).top_corners()
    with pytest.raises(ValueError, match='rigid_load: 4 attachment points for 3 UAVs'):
        paper_params(3, load_mass=2.0, rigid_load=RigidLoad.box(2.0, BOX, corners))
    with pytest.raises(ValueError, match='rigid_load: its mass 2 kg is not load_mass 1 kg'):
        paper_params(4, load_mass=1.0, rigid_load=RigidLoad.box(2.0, BOX, corners))
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    point = SimState(x=s.x[:layout(4).size].copy(), yaw_sp=s.yaw_sp, taut=s.taut)
    with pytest.raises(ValueError, match=r'78 values, the dynamics\' layout has 85 \(a rigid load\)'):
        dyn.step(point, (f, np.zeros(4)))
    # wires that all lean the same way: their pull has a sideways part that nothing balances
    with pytest.raises(SetupError, match=r'^load\.attach: the 4 wires cannot carry the load'):
        rigid_hover_state(P, [[0.3, 0.0, -1.0]] * 4, [0.0, 0.0, -10.0])
    # vertical wires all on one side of the centre: only a pushing wire would balance the moment
    one_side = np.array([[0.4, -0.3, -0.15], [0.4, 0.3, -0.15], [0.1, 0.3, -0.15], [0.1, -0.3, -0.15]])
    lop = paper_params(4, load_mass=2.0, rigid_load=RigidLoad.box(2.0, BOX, one_side))
    with pytest.raises(SetupError, match=r'^load\.attach: no tensions of at least 1e-09 N carry the load'):
        rigid_hover_state(lop, [[0.0, 0.0, -1.0]] * 4, [0.0, 0.0, -10.0])
    # a point-mass helper with a rigid load's parameters says which to use
    from cpf_sim.initial import hover_state
    with pytest.raises(SetupError, match='rigid_hover_state'):
        hover_state(P, s.p, s.pl)


def test_the_error_control_halves_the_sub_steps_of_a_violent_run_and_holds_the_wires():
    """Hover commands plus 25 N sigma of seeded noise per axis and 1 rad/s of yaw rate, 3 s: the
    wires slacken, snatch and turn fast enough for
    the error control to halve sub-steps (counted), and every taut wire's residual stays < 1e-6 m
    with no model break."""
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    depths = []
    advance = dyn._advance

    def counted(*a, **k):                              # depth: the 11th argument (the halves pass it so)
        depths.append(a[10] if len(a) > 10 else k.get('depth', 0))
        return advance(*a, **k)
    dyn._advance = counted
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(300):
        s, info = dyn.step(s, (f + rng.normal(0.0, 25.0, (4, 3)), rng.normal(0.0, 1.0, 4)))
        worst = max(worst, float(np.max(np.where(info.taut, info.residual, 0.0))))
        assert not info.model_break
    print(f'rigid, violent: {sum(d > 0 for d in depths)} halved sub-steps (deepest {max(depths)}), '
          f'taut residual <= {worst:.2e} m, {s.slack_transitions} slack transitions')
    assert max(depths) >= 1
    assert worst < 1e-6


def test_a_uav_inside_the_box_is_a_model_break():
    """The bodies do not collide: a UAV inside the load's box is outside the model, and the step
    says so (a point-mass load's check, the distance to the load, misses it)."""
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    x = s.x.copy()
    x[3:6] = s.pl + [0.1, 0.0, 0.0]                      # UAV 2 in the box, its wire slack
    inside = SimState(x=x, yaw_sp=s.yaw_sp, taut=np.array([True, False, True, True]))
    _, info = dyn.step(inside, (f, np.zeros(4)))
    assert "contact: UAV 2 is inside the load's box" in info.model_break


def test_a_taut_wire_through_the_box_is_a_model_break_and_a_slack_one_is_not():
    """UAV 1 put under the box with its wire at its length from its top corner, taut: its wire
    passes through the box, a model break naming it; the same wire slack (its shape not modelled)
    is none."""
    P = _box_params()
    dyn = Dynamics(P)
    s, f, _ = _hover(P)
    lay = layout(4, True)
    R = quat_to_matrix(s.ql)
    corner = s.pl + R @ P.rigid_load.attach[0]
    r0 = P.rigid_load.attach[0]
    down = R @ np.array([-r0[0], -r0[1], 0.3])             # from the corner through the box, out below it
    s.x[lay.p.start:lay.p.start + 3] = corner + P.wire_length[0] * down / np.linalg.norm(down)
    assert dyn.wires.through_box(s.x)[0] and not dyn.wires.through_box(s.x)[1:].any()
    assert 'contact: the wire of UAV 1 passes through the load\'s box' in dyn._model_break(s.x, s.taut, None, False)
    slack = s.taut.copy()
    slack[0] = False
    assert 'passes through' not in dyn._model_break(s.x, slack, None, False)

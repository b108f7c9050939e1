"""The tilt law (cpf_agent.load_law, issue 30): its measurement of the load through the own wire,
its PID against analytic answers, and what it reads: nothing but the UAV's own position and wire."""
import math
import tempfile

import numpy as np
import pytest

from cpf_core import cdr
from cpf_core.formation import LoadFrame
from cpf_core.load_control import load_control_from_dict
from cpf_agent.load_law import TiltLaw

GAINS = load_control_from_dict({'law': 'tilt', 'kp': 2.0, 'kd': 3.0, 'ki': 0.5, 'filter': 0.05, 'max_bias': 4.0,
                                'min_tension': 0.5, 'delay': 0.0, 'rise': 0.0, 'dob': 0.0, 'share': 0.0,
                                'pair_kp': 0.0, 'pair_delay': 0.0, 'pair_ki': 0.0, 'swing_limit': 0.0,
                                'tension_yield': None, 'shift_kp': 0.0, 'shift_kd': 0.0})
PATH = {'kind': 'line', 'start': [0.0, 0.0, -10.0], 'heading': 0.0, 'length': 100.0}


def _ref(frame, uav_count=None):
    def ref(gamma):
        return None
    ref.frame = frame
    ref.uav_count = uav_count               # a re-planned transition's survivors (agent_reference's)
    return ref


def _law(**kw):
    g = GAINS if not kw else load_control_from_dict(dict(GAINS.__dict__, **kw))
    frame = LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81)
    return TiltLaw(g, 3.0), frame, _ref(frame)


def _wire(load, uav):
    """The wire force on a UAV at ``uav`` [m] from a load at ``load`` [m], 4 N."""
    d = np.asarray(load, float) - np.asarray(uav, float)
    return 4.0 * d / np.linalg.norm(d)


def test_the_load_is_measured_through_the_own_wire_and_a_steady_error_is_integrated():
    """The load 5 cm east of its path point p_L(gamma) = (gamma, 0, -10), the wire taut: e = 0.05 m
    east; the filtered rate decays, so b -> kp e + ki e t (no bound reached), east."""
    law, frame, ref = _law()
    load = np.array([2.0, 0.05, -10.0])
    uav = load + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])      # 3 m up the wire, west
    for k in range(201):                                                   # 2 s at 100 Hz
        b = law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    assert b[1] == pytest.approx(2.0 * 0.05 + 0.5 * 0.05 * 2.0, rel=1e-9)   # kp e + ki e t
    assert abs(b[0]) < 1e-12 and abs(b[2]) < 1e-12
    assert frame.bias == pytest.approx(b)                                   # the frame is tilted by it


def test_the_rate_term_is_kd_times_the_observed_speed_of_the_load():
    """The load moving east at 0.2 m/s from its path point: after many of the rate observer's time
    constants the rate term is kd 0.2 m/s (a second-order observer follows a ramp without error),
    plus kp e."""
    law, frame, ref = _law(ki=0.0)
    for k in range(101):
        t = 0.01 * k
        load = np.array([2.0, 0.2 * t, -10.0])
        uav = load + [0.0, 0.0, -3.0]
        b = law.update(t, uav, _wire(load, uav), 2.0, ref)
    assert b[1] == pytest.approx(2.0 * 0.2 + 3.0 * 0.2, rel=1e-5)       # kp e(1 s) + kd v


def test_the_law_fades_in_from_delay_over_rise():
    law, frame, ref = _law(ki=0.0, kd=0.0, delay=1.0, rise=2.0)
    load = np.array([2.0, 0.1, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    got = {k: law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)[1] for k in range(0, 401)}
    assert got[50] == 0.0 and got[100] == 0.0                                # before the delay
    assert got[200] == pytest.approx(0.5 * 2.0 * 0.1, rel=1e-9)              # half way: kp e / 2
    assert got[300] == got[400] == pytest.approx(2.0 * 0.1, rel=1e-9)        # faded in


@pytest.mark.parametrize('share', [0.0, 2.0])
def test_after_a_slack_spell_the_rate_observer_restarts_and_the_integral_skips_the_spell(share):
    """The point mass's law: the load 5 cm east of its path point for 1 s, the wire slack for 1 s
    (b held), then taut with the load 6 cm east. The first taut step restarts the rate observer at
    e with no rate and grows no integral: b = kp e + ki int e of the first second, exactly. Before,
    the observer's step spanned the whole spell (dt w = 20: its rate jumped to metres a second)
    and b went to max_bias. A taut state older than the last measurement, in the spell, does not end
    it. With ``share`` and no neighbours the slow part adds back what it takes: the same b."""
    law, frame, ref = _law(share=share)
    uav_at = lambda load: load + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
    load = np.array([2.0, 0.05, -10.0])
    for k in range(101):
        law.update(0.01 * k, uav_at(load), _wire(load, uav_at(load)), 2.0, ref)
    integral = law.integral[1]
    assert integral == pytest.approx(0.05 * 1.0, rel=1e-9)
    for k in range(101, 201):
        law.update(0.01 * k, uav_at(load), 0.1 * _wire(load, uav_at(load)) / 4.0, 2.0, ref)   # 0.1 N: slack
    law.update(0.995, uav_at(load), _wire(load, uav_at(load)), 2.0, ref)          # back in time: still held
    load = np.array([2.0, 0.06, -10.0])
    b = law.update(2.01, uav_at(load), _wire(load, uav_at(load)), 2.0, ref)
    assert law.integral[1] == integral and law.rate == [0.0, 0.0, 0.0]
    assert b[1] == pytest.approx(2.0 * 0.06 + 0.5 * integral, rel=1e-9)        # kp e + ki int e, no rate
    b = law.update(2.02, uav_at(load), _wire(load, uav_at(load)), 2.0, ref)
    assert law.integral[1] == pytest.approx(integral + 0.06 * 0.01, rel=1e-9)  # then it grows again
    assert abs(b[1]) < 1.0                                                     # max_bias 4: far from it


def test_a_state_back_in_time_does_not_move_the_last_measurement():
    """The load 5 cm east for 1 s, then a taut state stamped 0.5 s (older than the last, 1 s), then
    one at 1.01 s: the integral grows by e over 0.01 s, not over the 0.51 s since the older stamp."""
    law, frame, ref = _law()
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    for k in range(101):
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    law.update(0.5, uav, _wire(load, uav), 2.0, ref)
    assert law.prev[0] == 1.0
    law.update(1.01, uav, _wire(load, uav), 2.0, ref)
    assert law.integral[1] == pytest.approx(0.05 * 1.01, rel=1e-9)


def test_a_slack_wire_measures_nothing_and_the_bias_is_bounded():
    law, frame, ref = _law(ki=100.0, max_bias=1.0)
    load, uav = np.array([2.0, 0.5, -10.0]), np.array([2.0, 0.5, -13.0])
    for k in range(50):
        b = law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    assert math.hypot(*b) == pytest.approx(1.0, rel=1e-12)                  # at the bound
    integral = list(law.integral)
    held = law.update(0.6, uav, (0.0, 0.0, 0.1), 2.0, ref)                   # 0.1 N: slack
    assert held == b and law.integral == integral
    law.off()
    assert frame.bias is None


def test_the_law_reads_no_other_uavs_state_and_no_load_state():
    """Agent 1's command for a state (tilt law on) is the same when every other UAV's row and the
    load's fields of that state are poisoned with NaN: the law sees only its own row."""
    from cpf_tools.single_process import ClosedLoop
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write('load_control: {law: tilt}\n')
    loop, twin = ClosedLoop(scenario=f.name), ClosedLoop(scenario=f.name)     # deterministic: the same runs
    for _ in range(120):
        loop.step()
        twin.step()
    raw = loop.state_bytes()
    assert raw == twin.state_bytes()
    codec = cdr.SystemStateCodec()
    s = codec._decode(raw)
    kw = {k: getattr(s, k) for k in ('ids', 'p', 'q', 'v', 'w', 'cable_force', 'tension', 'residual', 'thrust',
                                     'commanded_force', 'taut', 'stale', 'saturated', 'counters', 'max_residual',
                                     'external_force', 'gamma_step', 'latency', 'age', 'fault', 'released',
                                     'released_at', 'finished', 'on_ground', 'normal_force', 'contact_events')}
    kw = {k: (np.array(v, copy=True) if isinstance(v, np.ndarray) else v) for k, v in kw.items()}
    for k in ('p', 'q', 'v', 'w', 'cable_force', 'tension', 'thrust', 'commanded_force'):
        kw[k][1:] = np.nan                                                 # every other UAV
    poisoned = codec.encode(stamp_ns=s.stamp_ns, step=s.step, dt=s.dt, mode=s.mode, load_p=[np.nan] * 3,
                            load_v=[np.nan] * 3, load_a=[np.nan] * 3, **kw)
    a, b = loop.agents[0], twin.agents[0]
    assert a.uid == b.uid == 1
    out_a, out_b = a.on_state(raw), b.on_state(poisoned)
    assert out_a.cmd and out_a.cmd == out_b.cmd                            # the same command, byte for byte
    assert a.core.load_law.bias == b.core.load_law.bias and any(a.core.load_law.bias)


def test_the_force_observer_finds_a_steady_outside_force_with_its_bandwidth():
    """A 4 kg UAV with D = 0.3 N s/m under a steady unknown 1.2 N east: its velocity, stepped with
    the model (Euler, 10 ms) and the commands the observer records, gives d_hat_k = d (1 - (1 - k dt)^k)."""
    from cpf_agent.load_law import ForceObserver
    m, D, g, dt, bw = 4.0, 0.3, 9.81, 0.01, 2.0
    obs = ForceObserver(bw, m, (D, D, D), g)
    d = np.array([0.0, 1.2, 0.0])
    tau_L = np.array([0.0, 0.0, 10.0])
    v = np.zeros(3)
    for k in range(300):
        est = obs.update(k, k * dt, v, tau_L, latency=0)
        if k:
            assert est[1] == pytest.approx(1.2 * (1.0 - (1.0 - bw * dt) ** k), rel=1e-9)
        u = np.array([0.5, -0.2, -m * g - 10.0])               # whatever the law commands
        obs.record(k, u)
        v = v + dt * (u + tau_L - D * v + [0.0, 0.0, m * g] + d) / m
    assert est[1] == pytest.approx(1.2, rel=3e-3) and abs(est[0]) < 1e-9 and abs(est[2]) < 1e-9


def test_after_a_loss_the_law_hands_over_to_the_papers_for_good():
    law, frame, ref = _law()
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    for k in range(20):
        b = law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    assert any(b) and frame.bias is not None
    replanned = _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81))   # a reference with a frame of its own
    assert law.update(0.2, uav, _wire(load, uav), 2.0, replanned) == (0.0, 0.0, 0.0)
    assert frame.bias is None and replanned.frame.bias is None
    assert law.update(0.3, uav, _wire(load, uav), 2.0, ref) == (0.0, 0.0, 0.0) and frame.bias is None


@pytest.mark.parametrize('pair_kp, survivors', [(0.0, 2), (-2.5, 3)])
def test_after_a_loss_to_more_than_two_or_without_pair_gain_the_papers_law_takes_over(pair_kp, survivors):
    law, frame, ref = _law(pair_kp=pair_kp)
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    for k in range(20):
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    replanned = _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count=survivors)
    for k in range(20, 400):
        assert law.update(0.01 * k, uav, _wire(load, uav), 2.0, replanned) == (0.0, 0.0, 0.0)
    assert replanned.frame.bias is None and law.handed_over


def test_after_a_loss_to_two_the_pair_law_is_pair_kp_e_faded_in_after_pair_delay():
    """Two survive: the team's law (its integral, its rate) is dropped, the old frame untilted, and on
    the pair's frame b = pair_kp e, 0 until pair_delay after the re-plan, then faded in over rise."""
    law, frame, ref = _law(pair_kp=-2.5, pair_delay=0.5, rise=1.0)
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    for k in range(100):
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    assert law.integral[1] > 0.0 and frame.bias is not None
    pair = _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count=2)
    got = {k: law.update(1.0 + 0.01 * k, uav, _wire(load, uav), 2.0, pair) for k in range(0, 301)}
    assert frame.bias is None and not law.handed_over and law.integral == [0.0, 0.0, 0.0]
    assert got[0] == got[50] == (0.0, 0.0, 0.0)                               # until pair_delay
    assert got[100][1] == pytest.approx(0.5 * -2.5 * 0.05, rel=1e-9)          # half faded in
    for k in (150, 300):                                                       # pair_kp e, no rate, no integral
        assert got[k] == pytest.approx((0.0, -2.5 * 0.05, 0.0), abs=1e-12)
    assert pair.frame.bias == pytest.approx(got[300])
    assert law.shared == (law.shared[0],) * 3 and math.isnan(law.shared[0])  # nothing shared


def _pair(bias_of_two, share=2.0, steps=2000):
    """Two agents under the same load, 5 cm east of its path point, the second measuring it
    ``bias_of_two`` [m] further east (its sensors' bias); each hears the other's shared slow bias
    of the step before. Returns their biases b over the steps."""
    from cpf_agent.agent_core import NeighborGamma, shared_load
    laws = [_law(share=share), _law(share=share)]
    load = np.array([2.0, 0.05, -10.0])
    out = []
    for k in range(steps):
        said = [shared_load(law.shared) for law, _, _ in laws]
        bs = []
        for i, (law, frame, ref) in enumerate(laws):
            seen = load + [0.0, bias_of_two if i else 0.0, 0.0]
            uav = seen + [0.0, 0.0, -3.0]
            nb = {2 - i: NeighborGamma(2.0, 0.0, 0.01 * k, k, said[1 - i])}
            bs.append(law.update(0.01 * k, uav, _wire(seen, uav), 2.0, ref, nb))
        out.append(bs)
    return np.array(out)


def test_agreeing_agents_sharing_their_slow_bias_fly_the_unshared_law():
    """Two agents that measure the same load apply kp e + kd de/dt + ki int e with or without the
    sharing, up to what the neighbour's value lags: one step here, so while the integral grows
    (a steady 5 cm) the mean lags the own value by ki e dt / 2, the pull takes that off the integral
    over ``share``, and the integral grows at 1 - dt / (4 share) of its rate, 0.9988."""
    shared, alone = _pair(0.0), _pair(0.0, share=0.0)
    assert np.array_equal(shared[:, 0], shared[:, 1])                      # the two agree exactly
    t = 0.01 * np.arange(2000)
    lag = 0.5 * 0.05 * 0.01 * (0.5 + t / 4.0)                              # ki e dt (1/2 + t / (2 share))
    np.testing.assert_allclose(alone[:, 0, 1] - shared[:, 0, 1], np.where(t > 0.015, lag, 0.0), atol=2e-5)
    assert alone[-1, 0, 1] == pytest.approx(2.0 * 0.05 + 0.5 * 0.05 * 19.99, rel=1e-9)


def test_sharing_keeps_biased_agents_from_parting():
    """A 2 cm bias between two agents: unshared, each integrates its own error and their tilts part
    by ki 0.02 m t (0.2 m/s^2 after 20 s) on top of kp 0.02 m; shared, their slow biases agree and
    only the fast part of the difference is left (kp times the bias, high-passed over ``share``)."""
    alone, shared = _pair(0.02, share=0.0), _pair(0.02)
    apart = alone[:, 1, 1] - alone[:, 0, 1]
    assert apart[-1] == pytest.approx(2.0 * 0.02 + 0.5 * 0.02 * 19.99, rel=1e-9)
    gap = np.abs(shared[:, 1, 1] - shared[:, 0, 1])
    assert gap[-1] < 1e-3 and gap[1000:].max() < 0.01 * apart[-1]            # agreed
    mean = shared[-1, :, 1].mean()                                             # the team carries the mean error
    assert mean == pytest.approx(2.0 * 0.06 + 0.5 * 0.06 * 19.99, rel=0.05)


def _rigid_ref(frame, attach):
    """A rigid load's reference (agent_reference's): its attachment point at ``attach`` [m] from p_L."""
    ref = _ref(frame)
    ref.attach_offset = lambda gamma: np.asarray(attach, float)
    return ref


def test_on_a_rigid_load_the_error_is_the_attachment_points_and_the_law_is_pair_kp_e_from_the_start():
    """A rigid load: the wire ends at the attachment point, wanted at p_L(gamma) + R_d r_i = (2, 0, -10)
    + (0.4, 0.3, -0.15); it is 3 cm south of there. From the first measurement the law is the
    proportional damper b = pair_kp e (no rate, no integral, nothing shared), 0 until pair_delay,
    then faded in over rise; the team's gains play no part."""
    law, frame, _ = _law(pair_kp=-2.5, pair_delay=0.5, rise=1.0)
    attach = np.array([0.4, 0.3, -0.15])
    ref = _rigid_ref(frame, attach)
    point = np.array([2.0, 0.0, -10.0]) + attach + [-0.03, 0.0, 0.0]       # the wire's end
    uav = point + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
    got = {k: law.update(0.01 * k, uav, _wire(point, uav), 2.0, ref) for k in range(301)}
    assert got[0] == got[50] == (0.0, 0.0, 0.0)                               # until pair_delay
    assert got[100][0] == pytest.approx(0.5 * -2.5 * -0.03, rel=1e-9)         # half faded in
    for k in (150, 300):
        assert got[k] == pytest.approx((-2.5 * -0.03, 0.0, 0.0), abs=1e-12)
    assert law.integral == [0.0, 0.0, 0.0] and frame.bias == pytest.approx(got[300])
    assert math.isnan(law.shared[0])                                           # nothing shared
    plain, _, plain_ref = _law(pair_kp=-2.5, pair_delay=0.5, rise=1.0)         # the same wire on a point mass:
    assert plain.update(0.0, uav, _wire(point, uav), 2.0, plain_ref) == (0.0, 0.0, 0.0)   # the team's law,
    assert plain.update(0.01, uav, _wire(point, uav), 2.0, plain_ref)[1] == pytest.approx(   # its error the
        0.01 * (2.0 * 0.3 + 0.5 * 0.3 * 0.01), rel=1e-6)                       # wire's end against p_L, 1 % faded in


def test_on_a_rigid_load_the_damper_restarts_on_every_replan_whatever_the_survivors():
    """After a loss on a rigid load (three survive) the damper restarts on the survivors' frame, faded
    in again from pair_delay after the re-plan; the old frame is untilted."""
    law, frame, _ = _law(pair_kp=-2.5, pair_delay=0.5, rise=1.0)
    attach = np.array([0.4, 0.3, -0.15])
    point = np.array([2.0, 0.0, -10.0]) + attach + [0.0, 0.02, 0.0]
    uav = point + [0.0, 0.0, -3.0]
    for k in range(300):
        b = law.update(0.01 * k, uav, _wire(point, uav), 2.0, _rigid_ref(frame, attach))
    assert b == pytest.approx((0.0, -0.05, 0.0), abs=1e-12)
    after = _rigid_ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), attach)
    after.uav_count = 3
    got = {k: law.update(3.0 + 0.01 * k, uav, _wire(point, uav), 2.0, after) for k in range(201)}
    assert frame.bias is None and not law.handed_over
    assert got[0] == got[50] == (0.0, 0.0, 0.0) and got[200] == pytest.approx((0.0, -0.05, 0.0), abs=1e-12)


def test_on_a_rigid_load_pair_ki_adds_the_integral_of_the_error_grown_with_the_fade():
    """pair_ki > 0 on a rigid load: b = fade (pair_kp e + pair_ki int e), the integral growing by e dt
    from the step the fade starts. A constant error of 3 cm south (e = -0.03 m on x), pair_delay 0.5 s,
    rise 1 s, steps of 10 ms: the integral at step k >= 51 is -0.03 (k - 50) 0.01 m s, and once faded
    in b = pair_kp e + pair_ki int e, exactly. Held at the bound, and none on the point mass's pair."""
    law, frame, _ = _law(pair_kp=-2.5, pair_delay=0.5, rise=1.0, pair_ki=3.0)
    attach = np.array([0.4, 0.3, -0.15])
    ref = _rigid_ref(frame, attach)
    point = np.array([2.0, 0.0, -10.0]) + attach + [-0.03, 0.0, 0.0]
    uav = point + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
    got = {k: law.update(0.01 * k, uav, _wire(point, uav), 2.0, ref) for k in range(301)}
    assert got[0] == got[50] == (0.0, 0.0, 0.0)                               # until pair_delay
    for k in (150, 300):                                                       # faded in: kp e + ki int e
        want = -2.5 * -0.03 + 3.0 * -0.03 * (k - 50) * 0.01
        assert got[k] == pytest.approx((want, 0.0, 0.0), abs=1e-9)
    assert law.integral[0] == pytest.approx(-0.03 * 250 * 0.01, rel=1e-9)
    bounded, bframe, _ = _law(pair_kp=-2.5, pair_delay=0.0, rise=0.0, pair_ki=3.0, max_bias=0.1)
    ref_b = _rigid_ref(bframe, attach)
    for k in range(2000):                                                      # 20 s: |b| reaches 0.1
        b = bounded.update(0.01 * k, uav, _wire(point, uav), 2.0, ref_b)
    assert math.hypot(*b) == pytest.approx(0.1, rel=1e-12)
    held = bounded.integral[0]
    bounded.update(20.0, uav, _wire(point, uav), 2.0, ref_b)
    assert bounded.integral[0] == held                                         # held at the bound
    pair, pframe, _ = _law(pair_kp=-2.5, pair_delay=0.0, rise=0.0, pair_ki=3.0)     # a point mass's pair
    law_ref = _ref(pframe)
    pair.update(0.0, uav, _wire(point, uav), 2.0, law_ref)
    after = _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count=2)
    for k in range(100):
        b = pair.update(1.0 + 0.01 * k, uav, _wire(point, uav), 2.0, after)
    e = point - np.array([2.0, 0.0, -10.0])                                    # the wire's end against p_L
    assert pair.integral == [0.0, 0.0, 0.0] and pair.pair                    # no integral: pair_kp e alone
    assert b == pytest.approx(tuple(-2.5 * e), abs=1e-12)


def test_the_rigid_integral_does_not_grow_over_a_slack_spell():
    """A rigid load with pair_ki 3: 1 s taut, 1 s slack (the wire below min_tension: b held), then
    taut again. The integral is the same after the spell as before it (the first taut step grows
    nothing), then grows by e dt again: the spell's second is not counted."""
    law, frame, _ = _law(pair_kp=-2.5, pair_delay=0.0, rise=0.0, pair_ki=3.0)
    attach = np.array([0.4, 0.3, -0.15])
    ref = _rigid_ref(frame, attach)
    point = np.array([2.0, 0.0, -10.0]) + attach + [-0.03, 0.0, 0.0]
    uav = point + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
    taut, slack = _wire(point, uav), 0.1 * _wire(point, uav) / 4.0        # 4 N and 0.1 N (below 0.5 N)
    for k in range(101):
        law.update(0.01 * k, uav, taut, 2.0, ref)
    before = law.integral[0]
    assert before == pytest.approx(-0.03 * 1.0, rel=1e-9)
    held = [law.update(0.01 * k, uav, slack, 2.0, ref) for k in range(101, 201)]
    assert law.integral[0] == before and all(b == held[0] for b in held)
    law.update(2.01, uav, taut, 2.0, ref)
    assert law.integral[0] == before                                           # no jump for the spell
    for k in range(202, 302):
        b = law.update(0.01 * k, uav, taut, 2.0, ref)
    assert law.integral[0] == pytest.approx(before - 0.03 * 1.0, rel=1e-9)
    assert b[0] == pytest.approx(-2.5 * -0.03 + 3.0 * law.integral[0], rel=1e-12)


def test_the_rigid_integral_does_not_grow_outside_transport_nor_backwards_in_time():
    """pair_ki 3: 1 s taut, then off() (outside TRANSPORT: the frame untilted) for 1 s of no
    measurement, then taut again: the first step after grows nothing, the next grow by e dt. A
    state older than the last one (time going back) grows nothing either."""
    law, frame, _ = _law(pair_kp=-2.5, pair_delay=0.0, rise=0.0, pair_ki=3.0)
    attach = np.array([0.4, 0.3, -0.15])
    ref = _rigid_ref(frame, attach)
    point = np.array([2.0, 0.0, -10.0]) + attach + [-0.03, 0.0, 0.0]
    uav = point + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
    taut = _wire(point, uav)
    for k in range(101):
        law.update(0.01 * k, uav, taut, 2.0, ref)
    before = law.integral[0]
    assert before == pytest.approx(-0.03 * 1.0, rel=1e-9)
    law.off()
    assert frame.bias is None and law.integral[0] == before
    law.update(2.01, uav, taut, 2.0, ref)
    assert law.integral[0] == before                                           # the second off not counted
    law.update(2.02, uav, taut, 2.0, ref)
    assert law.integral[0] == pytest.approx(before - 0.03 * 0.01, rel=1e-9)
    now = law.integral[0]
    law.update(1.50, uav, taut, 2.0, ref)                                      # back in time
    assert law.integral[0] == now


def test_a_rigid_load_with_the_tilt_law_and_no_pair_gain_is_refused():
    from cpf_core.load_control import LoadControlError, check_rigid
    check_rigid(load_control_from_dict(dict(GAINS.__dict__, pair_kp=-2.5)))
    check_rigid(load_control_from_dict(dict(GAINS.__dict__, law='paper')))
    with pytest.raises(LoadControlError, match=r'^load_control\.pair_kp: must not be 0 with a rigid load'):
        check_rigid(GAINS)


@pytest.mark.parametrize('share', [0.0, 2.0])          # 2: paper.yaml's, with no neighbour the same b
def test_beyond_the_swing_limit_the_law_applies_no_b_and_its_integral_waits(share):
    """swing_limit 1 m, no rate term: 1 s with the load 5 cm east of its path point (b = kp e + ki e t),
    1 s with it 1.2 m east (beyond the limit: b = 0, the integral held), then back at 5 cm: b is
    kp e + ki int e with the integral of the first second and one step, exactly. Without the limit
    the same 1.2 m gives the PID's b, its integral growing."""
    def fly(limit):
        law, frame, ref = _law(kd=0.0, swing_limit=limit, share=share)
        out = []
        for k in range(301):
            t = 0.01 * k
            east = 1.2 if 100 < k <= 200 else 0.05
            load = np.array([2.0, east, -10.0])
            uav = load + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
            out.append(law.update(t, uav, _wire(load, uav), 2.0, ref))
        return out, frame
    b, frame = fly(1.0)
    assert b[100][1] == pytest.approx(2.0 * 0.05 + 0.5 * 0.05 * 1.0, rel=1e-9)
    assert all(x == (0.0, 0.0, 0.0) for x in b[101:201])
    assert b[201][1] == pytest.approx(2.0 * 0.05 + 0.5 * 0.05 * 1.01, rel=1e-9)    # the integral waited
    assert abs(b[201][0]) < 1e-12 and abs(b[201][2]) < 1e-12
    assert frame.bias == pytest.approx(b[300])
    free, _ = fly(0.0)
    assert free[100] == b[100]
    assert free[150][1] == pytest.approx(2.0 * 1.2 + 0.5 * (0.05 + 1.2 * 0.5), rel=1e-9)   # its PID at 1.2 m


@pytest.mark.parametrize('share', [0.0, 2.0])
def test_the_swing_limit_leaves_the_law_alone_within_it(share):
    """A limit above every error the run reaches changes nothing, bit for bit."""
    def fly(limit):
        law, _, ref = _law(swing_limit=limit, share=share)
        out = []
        for k in range(201):
            t = 0.01 * k
            load = np.array([2.0, 0.05 + 0.3 * math.sin(3.0 * t), -10.0 + 0.1 * t])
            uav = load + 3.0 * np.array([0.0, -math.sin(0.3), -math.cos(0.3)])
            out.append(law.update(t, uav, _wire(load, uav), 2.0, ref))
        return out
    assert fly(1.0) == fly(0.0)


def test_the_tension_yield_is_the_teams_from_the_first_measurement_until_a_loss():
    """tension_yield: None (the sharing's own) before the first measurement, the gains' kappa while the
    team's law flies (no delay, no rise here), None while the law is off (outside TRANSPORT), after a
    hand-over, under the pair's law, and on a rigid load; a section without it gives None."""
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    for replan, survivors in (('handed over', 3), ('pair', 2)):
        law, _, ref = _law(tension_yield=-0.5, pair_kp=-2.5)
        assert law.tension_yield is None
        law.update(0.0, uav, _wire(load, uav), 2.0, ref)
        assert law.tension_yield == -0.5
        law.off()
        assert law.tension_yield is None
        law.update(0.01, uav, _wire(load, uav), 2.0, ref)
        assert law.tension_yield == -0.5
        law.update(0.02, uav, _wire(load, uav), 2.0, _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81),
                                                          uav_count=survivors))
        assert law.tension_yield is None and (law.handed_over, law.pair) == (survivors == 3, survivors == 2), replan
    law, frame, _ = _law(tension_yield=-0.5, pair_kp=-2.5)
    point = np.array([2.0, 0.0, -10.0])
    law.update(0.0, point + [0.0, 0.0, -3.0], _wire(point, point + [0.0, 0.0, -3.0]), 2.0,
               _rigid_ref(frame, np.zeros(3)))
    assert law.pair and law.tension_yield is None                           # a rigid load: the damper's
    plain, _, plain_ref = _law()
    plain.update(0.0, uav, _wire(load, uav), 2.0, plain_ref)
    assert plain.tension_yield is None                                      # GAINS has none: the sharing's


def test_the_tension_yield_fades_in_with_b_and_is_the_sharings_own_while_the_wire_is_slack():
    """delay 1 s, rise 2 s: kappa = 0.5 + fade (-0.5 - 0.5), fade = (t - t0 - 1) / 2 in [0, 1], as b's;
    a slack wire (below min_tension) gives None for that step, and the next taut one kappa again."""
    from cpf_agent.controller import TENSION_YIELD
    law, _, ref = _law(tension_yield=-0.5, delay=1.0, rise=2.0)
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    got = {}
    for k in range(0, 401):
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
        got[k] = law.tension_yield
    assert got[0] == got[100] == TENSION_YIELD
    assert got[200] == pytest.approx(TENSION_YIELD + 0.5 * (-0.5 - TENSION_YIELD), rel=1e-12)
    assert got[300] == got[400] == -0.5
    law.update(4.01, uav, 0.1 * _wire(load, uav), 2.0, ref)                 # 0.4 N < min_tension 0.5 N
    assert law.held and law.tension_yield is None
    law.update(4.02, uav, _wire(load, uav), 2.0, ref)
    assert law.tension_yield == -0.5


def test_the_tension_yields_fade_is_bs():
    """kappa's fade is the one b is scaled by: with kp only (no rate, no integral), b = fade kp e, so
    kappa - 0.5 = (b / (kp e)) (kappa_team - 0.5) at every step of the rise; at the full fade kappa is
    the team's exactly (-0.3, not 0.5 + 1.0 (-0.3 - 0.5))."""
    from cpf_agent.controller import TENSION_YIELD
    law, _, ref = _law(tension_yield=-0.3, kd=0.0, ki=0.0, delay=0.5, rise=1.0)
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    seen = 0
    for k in range(0, 201):
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
        if k > 0:
            fade_b = law.bias[1] / (2.0 * 0.05)                          # kp 2, e_y 0.05 m
            assert law.tension_yield - TENSION_YIELD == pytest.approx(fade_b * (-0.3 - TENSION_YIELD), abs=1e-12), k
            seen += 0.0 < fade_b < 1.0
    assert seen == 99 and law.tension_yield == -0.3


def test_the_tension_yield_is_the_sharings_own_beyond_the_swing_limit():
    """Where the own |e| passes swing_limit the team's law applies no b, and kappa is the sharing's
    own (None) with it; back within the limit both return."""
    law, _, ref = _law(tension_yield=-0.5, swing_limit=0.5, kd=0.0, ki=0.0)
    uav = np.array([2.0, 0.0, -13.0])
    near, far = np.array([2.0, 0.1, -10.0]), np.array([2.0, 0.8, -10.0])
    law.update(0.0, uav, _wire(near, uav), 2.0, ref)
    law.update(0.01, uav, _wire(near, uav), 2.0, ref)
    assert law.bias != (0.0, 0.0, 0.0) and law.tension_yield == -0.5
    law.update(0.02, uav, _wire(far, uav), 2.0, ref)                       # |e| about 0.8 m > 0.5 m
    assert law.beyond and law.bias == (0.0, 0.0, 0.0) and law.tension_yield is None
    law.update(0.03, uav, _wire(near, uav), 2.0, ref)
    assert not law.beyond and law.bias != (0.0, 0.0, 0.0) and law.tension_yield == -0.5


def test_a_mission_changed_after_a_loss_starts_the_law_a_replan_leaves():
    """load_law_of on a model already re-planned for losses (its reference's uav_count): the pair's law
    for two survivors with pair_kp, else the paper's (handed over); a rigid load's damper as on any
    frame; an unplanned model the team's law."""
    from types import SimpleNamespace
    from cpf_agent.load_law import load_law_of

    def model(uav_count, pair_kp=-2.5, attach=None):
        lc = load_control_from_dict(dict(GAINS.__dict__, pair_kp=pair_kp, tension_yield=-0.5))
        ref = _ref(None, uav_count)
        ref.attach_offset = attach
        spec = SimpleNamespace(load_control=lc, wire_lengths=(3.0, 3.0, 3.0), index=lambda i: i - 1)
        return SimpleNamespace(spec=spec, uav_id=1, ref_fn=ref)
    fresh = load_law_of(model(None))
    assert not (fresh.pair or fresh.handed_over)
    assert load_law_of(model(2)).pair and not load_law_of(model(2)).handed_over
    assert load_law_of(model(2, pair_kp=0.0)).handed_over and load_law_of(model(3)).handed_over
    rigid = load_law_of(model(3, attach=lambda gamma: np.zeros(3)))
    assert not (rigid.pair or rigid.handed_over)                            # its first update starts the damper
    frame = LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81)
    point = np.array([2.0, 0.0, -10.0])
    rigid.update(0.0, point + [0.0, 0.0, -3.0], _wire(point, point + [0.0, 0.0, -3.0]), 2.0,
                 _rigid_ref(frame, np.zeros(3)))
    assert rigid.pair and rigid.tension_yield is None
    load = np.array([2.0, 0.05, -10.0])
    uav = load + [0.0, 0.0, -3.0]
    pair, paper = load_law_of(model(2)), load_law_of(model(3))
    for law in (pair, paper, fresh):
        law.update(0.0, uav, _wire(load, uav), 2.0, _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81)))
    assert fresh.tension_yield == -0.5                                      # the team's law: its kappa
    assert pair.tension_yield is None and paper.tension_yield is None       # the law a re-plan leaves: the sharing's


def test_kappa_crosses_the_mission_to_the_agents_law():
    """scenario -> Mission -> MissionSpec -> the agent's model -> load_law_of: the law's kappa is the
    scenario's."""
    from cpf_agent.agent_mission import agent_mission_from_spec
    from cpf_agent.load_law import load_law_of
    from cpf_core.ros.convert import mission_from_msg, mission_to_msg
    from cpf_core.scenario import scenario_from_dict
    spec = mission_from_msg(mission_to_msg(scenario_from_dict({'load_control': {'law': 'tilt', 'tension_yield': -0.3}})))
    for uid in spec.ids:
        assert load_law_of(agent_mission_from_spec(spec, int(uid))).g.tension_yield == -0.3


def test_the_agent_hands_the_teams_tension_yield_to_its_controller_and_restores_it_outside_transport():
    """AgentCore.step sets the follower's kappa from the law's tension_yield (TENSION_YIELD for None);
    step_phase restores TENSION_YIELD."""
    from agent_refs import circle_ref, paper_gains
    from cpf_agent.agent_core import AgentCore

    from cpf_agent.controller import TENSION_YIELD

    class Law:                                   # the law's interface as AgentCore uses it
        tension_yield = -0.8
        shift = None
        def update(self, *a):
            return (0.0, 0.0, 0.0)
        def off(self):
            pass
    law = Law()
    ref = circle_ref(speed=2.0)
    core = AgentCore(ref, 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, gamma0=1.0, load_law=law)
    r = ref(1.0)
    assert core.follower.tension_yield == TENSION_YIELD
    core.step(0.0, 0.01, r.p, r.dp * r.v, r.psi, [0.0, 0.0, 3.8], {}, step=0, latency=0)
    assert core.follower.tension_yield == -0.8
    core.step_phase(0.01, 0.01, r.p, r.dp * r.v, r.psi, [0.0, 0.0, 3.8], lambda t: r, step=1, latency=0)
    assert core.follower.tension_yield == TENSION_YIELD
    law.tension_yield = 0.0                      # 0 is a value (pure feed-forward), not None
    core.step(0.02, 0.01, r.p, r.dp * r.v, r.psi, [0.0, 0.0, 3.8], {}, step=2, latency=0)
    assert core.follower.tension_yield == 0.0
    law.tension_yield = None
    core.step(0.03, 0.01, r.p, r.dp * r.v, r.psi, [0.0, 0.0, 3.8], {}, step=3, latency=0)
    assert core.follower.tension_yield == TENSION_YIELD


def test_at_a_replan_the_controller_has_the_sharings_yield_in_the_same_step():
    """A real TiltLaw in AgentCore: kappa from the first step; at a re-plan to three survivors the law
    hands over in that step's update, and the controller has TENSION_YIELD in that same step."""
    from agent_refs import circle_ref, paper_gains
    from cpf_agent.agent_core import AgentCore
    from cpf_agent.controller import TENSION_YIELD

    def with_frame(ref, uav_count=None):
        def f(gamma):
            return ref(gamma)
        f.frame, f.uav_count = LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count
        return f
    law = _law(tension_yield=-0.5)[0]
    circle = circle_ref(speed=2.0)
    core = AgentCore(with_frame(circle), 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, gamma0=1.0, load_law=law)
    r = circle(1.0)
    wire = [0.0, 0.0, 3.8]
    core.step(0.0, 0.01, r.p, r.dp * r.v, r.psi, wire, {}, step=0, latency=0)
    assert core.follower.tension_yield == -0.5
    core.ref_fn = with_frame(circle, uav_count=3)
    core.step(0.01, 0.01, r.p, r.dp * r.v, r.psi, wire, {}, step=1, latency=0)
    assert law.handed_over and core.follower.tension_yield == TENSION_YIELD


def test_the_shift_is_minus_kp_e_minus_kd_rate_in_3d_and_held_while_slack():
    """shift_kp 3 m/m, shift_kd 0.5 s, the load moving east at 0.2 m/s from 5 cm east of its path point
    and 1 cm below it: after the rate observer has settled the shift is -(3 e + 0.5 de/dt) east, 0 north
    and -3 cm down (no share here: the whole e), while b is the law's as without the shift; a slack step holds it; none
    without its gains, and none after the law is switched off (outside TRANSPORT)."""
    def fly(**kw):
        law, frame, ref = _law(ki=0.0, **kw)
        out = []
        for k in range(101):
            t = 0.01 * k
            load = np.array([2.0, 0.05 + 0.2 * t, -9.99])
            uav = load + [0.0, 0.0, -3.0]
            out.append((law.update(t, uav, _wire(load, uav), 2.0, ref), law.shift))
        return law, ref, out
    law, ref, out = fly(shift_kp=3.0, shift_kd=0.5)
    assert out[0][1] is None                                            # the first measurement: no rate yet
    b, s = out[-1]
    assert s[1] == pytest.approx(-(3.0 * 0.25 + 0.5 * 0.2), rel=1e-5) and abs(s[0]) < 1e-15
    assert s[2] == pytest.approx(-3.0 * 0.01, rel=1e-9)
    _, _, plain = fly()
    assert [x[0] for x in plain] == [x[0] for x in out]                   # b is the same, bit for bit
    assert all(x[1] is None for x in plain)                              # no gains: no shift
    law.update(1.01, [2.0, 0.0, -13.0], [0.0, 0.0, 0.1], 2.0, ref)        # a slack wire: held
    assert law.shift == s
    law.off()
    assert law.shift is None


def test_beyond_the_swing_limit_and_after_a_loss_there_is_no_shift():
    """None at the first measurement and beyond the swing limit (also for a state back in time), none after
    a hand-over to the paper's law, none from the pair's law after a loss to two, none on a rigid load."""
    def at(law, ref, t, east):
        load = np.array([2.0, east, -10.0])
        uav = load + [0.0, 0.0, -3.0]
        law.update(t, uav, _wire(load, uav), 2.0, ref)
        return law.shift
    law, frame, ref = _law(shift_kp=3.0, shift_kd=0.5, swing_limit=1.0)
    for k, east in enumerate((0.05, 0.05, 1.2, 0.05, 0.05)):
        assert (at(law, ref, 0.01 * k, east) is None) == (k == 0 or east > 1.0)
    assert at(law, ref, 0.02, 1.2) is None                                # a state back in time, beyond: none
    at(law, _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count=3), 0.06, 0.05)
    assert law.handed_over and law.shift is None                          # the paper's law after a loss
    pair, frame, ref = _law(shift_kp=3.0, shift_kd=0.5, pair_kp=-2.5)
    for k in range(3):
        at(pair, ref, 0.01 * k, 0.05)
    assert pair.shift is not None
    two = _ref(LoadFrame(PATH, [(0.0, 100.0, 1.0, 1.0)], 9.81), uav_count=2)
    assert all(at(pair, two, 0.03 + 0.01 * k, 0.05) is None for k in range(200)) and pair.pair
    rigid, frame, _ = _law(shift_kp=3.0, shift_kd=0.5, pair_kp=-2.5)
    ref = _rigid_ref(frame, [0.0, 0.0, 0.0])
    assert all(at(rigid, ref, 0.01 * k, 0.05) is None for k in range(200)) and rigid.pair


def test_the_shift_is_bounded_by_max_shift_in_its_direction():
    """The load 2 m off (no swing limit): the shift, -3 x 2 m, is MAX_SHIFT long, pointing against e."""
    from cpf_agent.load_law import MAX_SHIFT
    law, frame, ref = _law(shift_kp=3.0, shift_kd=0.0)
    for k in range(3):
        load = np.array([2.0, 1.2, -10.0 + 1.6])
        uav = load + [0.0, 0.0, -3.0]
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
    s = np.array(law.shift)
    assert np.linalg.norm(s) == pytest.approx(MAX_SHIFT, rel=1e-12)
    np.testing.assert_allclose(s / MAX_SHIFT, -np.array([0.0, 1.2, 1.6]) / 2.0, atol=1e-12)


def test_the_controller_tracks_the_shifted_reference_and_gamma_does_not():
    """PathFollower.compute with a shift s: the force is the one for the reference p_d + s (within
    rounding: z1 - s against p - (p_d + s)); gamma_ddot, h3 and the reported z1 are the unshifted law's."""
    from cpf_agent.controller import Gains, PathFollower
    from cpf_core.scenario import load_scenario
    from cpf_core.formation_ref import FormationRef
    rng = np.random.default_rng(7)
    f = PathFollower(4.0, (0.3, 0.3, 0.3), Gains.from_scenario(load_scenario(None)), 9.81)
    for _ in range(20):
        ref = FormationRef(p=rng.normal(size=3), dp=rng.normal(size=3), ddp=rng.normal(size=3), psi=0.3,
                           dpsi=0.01, v=2.0, dv=0.1)
        args = (rng.normal(size=3), rng.normal(size=3), 0.2, rng.normal(size=3), 5.0, 1.9)
        s = tuple(rng.normal(scale=0.2, size=3))
        shifted, plain = f.compute(*args, ref, 0.05, s), f.compute(*args, ref, 0.05)
        moved = f.compute(*args, ref._replace(p=ref.p + np.array(s)), 0.05)
        np.testing.assert_allclose(shifted.force, moved.force, rtol=0, atol=1e-12)
        assert not np.allclose(shifted.force, plain.force)
        assert (shifted.gamma_ddot, shifted.h3, tuple(shifted.z1)) == (plain.gamma_ddot, plain.h3, tuple(plain.z1))


def test_with_share_the_shifts_p_acts_on_the_error_less_its_slow_part():
    """share 2 s (paper.yaml's), no rate gain: a steady 5 cm east gives no shift (e less its low-pass is 0
    from the start), and a step to 6 cm a shift of -3 x 1 cm that decays with the low-pass,
    (1 - dt / (share + dt))^k after k steps: an agent's steady bias moves no reference."""
    law, frame, ref = _law(share=2.0, shift_kp=3.0, shift_kd=0.0)
    out = []
    for k in range(401):
        east = 0.05 if k <= 100 else 0.06
        load = np.array([2.0, east, -10.0])
        uav = load + [0.0, 0.0, -3.0]
        law.update(0.01 * k, uav, _wire(load, uav), 2.0, ref)
        out.append(law.shift)
    assert out[0] is None and all(abs(s[1]) < 1e-15 for s in out[1:101])
    a = 0.01 / 2.01
    for k in (101, 201, 400):
        assert out[k][1] == pytest.approx(-3.0 * 0.01 * (1.0 - a) ** (k - 100), rel=1e-6)

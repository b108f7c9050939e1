"""Re-planning for the survivors of a loss (cpf_core.replan; pure, no rclpy)."""
import dataclasses
import math
import random

import numpy as np
import pytest

from cpf_core.comm import Link, Outage
from cpf_core.formation import (FormationPath, LoadFrame, formation_paths, set_tension_shares,
                                tensions_along_path)
from cpf_core.graph import CommGraph, preset
from cpf_core.mission import MissionSpec, MissionSpecError
from cpf_core.replan import (Replan, TransitionPath, replan, replan_graph, replan_slots, replan_spec,
                             transition_paths, wrap_angle)
from cpf_core.scenario import load_scenario

TWO_PI = 2.0 * math.pi


def _spec(n):
    return MissionSpec.from_scenario(load_scenario(uav_count=n))


def _move_cost(l_old, l_new):
    return float(np.sum(wrap_angle(np.asarray(l_new) - np.asarray(l_old)) ** 2))


def _brute_force_rotation(l_old, ranks):
    """The rotation theta of theta + 2 pi r / M that minimises the squared moves: a grid over the
    circle, then two finer grids around its best point."""
    m = len(l_old)
    spread = TWO_PI * np.asarray(ranks) / m

    def cost(th):
        return np.sum(wrap_angle(th[:, None] + spread[None, :] - np.asarray(l_old)[None, :]) ** 2, axis=1)

    th = np.linspace(-math.pi, math.pi, 200001)
    best = th[np.argmin(cost(th))]
    for width in (1e-4, 1e-7):
        th = np.linspace(best - width, best + width, 20001)
        best = th[np.argmin(cost(th))]
    return best


def _ranks(l_old):
    order = sorted(range(len(l_old)), key=lambda k: (l_old[k] % TWO_PI, k))
    r = np.empty(len(l_old), dtype=int)
    r[order] = np.arange(len(l_old))
    return r


# ------------------------------------------------------------------------------ slots
def test_wrap_angle_is_in_minus_pi_pi():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2, abs=1e-15)
    x = np.linspace(-20, 20, 1001)
    w = wrap_angle(x)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    assert np.allclose(np.cos(w), np.cos(x)) and np.allclose(np.sin(w), np.sin(x))


def test_ring_of_6_losing_3_spreads_5_with_the_least_move():
    spec = _spec(6)                                   # l = 0, 60, ..., 300 deg, mu = 60 deg
    keep = [0, 1, 3, 4, 5]
    mu, l = replan_slots(spec.mu, spec.l, keep)
    assert np.array_equal(mu, spec.mu[keep])
    # d_k = l_k - 72 r_k = 0, -12, 36, 24, 12 deg: the least-squares rotation is their mean, 12 deg
    assert np.allclose(np.degrees(l), [12.0, 84.0, 156.0, -132.0, -60.0], atol=1e-12)
    assert np.all(l > -math.pi) and np.all(l <= math.pi)
    theta = _brute_force_rotation(spec.l[keep], _ranks(spec.l[keep]))
    assert wrap_angle(theta - l[0]) == pytest.approx(0.0, abs=1e-6)
    assert _move_cost(spec.l[keep], l) <= _move_cost(spec.l[keep], wrap_angle(theta + TWO_PI * np.arange(5) / 5)) + 1e-12


def test_complete_4_losing_2_is_a_rotation_of_0_120_240_with_the_least_move():
    spec = _spec(4)                                   # l = 0, 90, 180, 270 deg
    keep = [0, 2, 3]
    mu, l = replan_slots(spec.mu, spec.l, keep)
    rel = np.degrees(wrap_angle(l - l[0]))
    assert np.allclose(np.sort(np.mod(rel, 360.0)), [0.0, 120.0, 240.0], atol=1e-12)
    # survivors at 0, 180, 270: d = 0, 60, 30 -> rotation 30 deg, moves 30, -30, 0
    assert np.allclose(np.degrees(l), [30.0, 150.0, -90.0], atol=1e-12)
    theta = _brute_force_rotation(spec.l[keep], _ranks(spec.l[keep]))
    assert wrap_angle(theta - l[0]) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize('seed', range(12))
def test_random_slots_are_evenly_spread_in_order_and_minimal(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 10))
    mu = rng.uniform(0.3, 1.3, n)
    l = rng.uniform(-math.pi, math.pi, n)
    keep = sorted(rng.choice(n, size=int(rng.integers(2, n)), replace=False).tolist())
    m = len(keep)
    mu_new, l_new = replan_slots(mu, l, keep)
    assert np.array_equal(mu_new, mu[keep])
    assert np.all(l_new > -math.pi) and np.all(l_new <= math.pi)
    # evenly spread, in the survivors' old cyclic order
    r = _ranks(l[keep])
    assert np.allclose(wrap_angle(l_new - l_new[r == 0][0] - TWO_PI * r / m), 0.0, atol=1e-12)
    # the least squared move (a brute-force search over the rotations)
    theta = _brute_force_rotation(l[keep], r)
    best = _move_cost(l[keep], wrap_angle(theta + TWO_PI * r / m))
    ours = _move_cost(l[keep], l_new)
    assert ours <= best + 1e-12
    assert ours == pytest.approx(best, abs=1e-9)
    # no worse than the circular mean of d
    d = wrap_angle(l[keep] - TWO_PI * r / m)
    circ = math.atan2(np.sin(d).sum(), np.cos(d).sum())
    assert ours <= _move_cost(l[keep], wrap_angle(circ + TWO_PI * r / m)) + 1e-12
    # the rule is rotation-equivariant: turning every old slot turns the new ones alike
    alpha = float(rng.uniform(-math.pi, math.pi))
    _, l_rot = replan_slots(mu, l + alpha, keep)
    assert np.allclose(wrap_angle(l_rot - l_new - alpha), 0.0, atol=1e-9)


def test_slots_are_deterministic_and_tie_broken_by_index():
    mu, l = np.full(5, 1.0), np.array([0.0, 0.0, 1.0, 2.0, 2.0])     # two pairs on one azimuth
    a = replan_slots(mu, l, [0, 1, 2, 3, 4])
    b = replan_slots(mu.copy(), l.copy(), [0, 1, 2, 3, 4])
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    r = _ranks(l)
    assert list(r) == [0, 1, 2, 3, 4]
    assert np.allclose(wrap_angle(a[1] - a[1][0] - TWO_PI * r / 5), 0.0, atol=1e-12)


def test_one_and_two_survivors():
    mu, l = np.radians([60.0, 50.0, 40.0]), np.radians([0.0, 120.0, -120.0])
    m1, l1 = replan_slots(mu, l, [1])
    assert m1.tolist() == [mu[1]] and l1.tolist() == [l[1]]
    m2, l2 = replan_slots(mu, l, [1, 2])                # 120 and 240 deg -> opposite, moved 30 deg each
    assert np.allclose(np.degrees(l2), [90.0, -90.0], atol=1e-12)


@pytest.mark.parametrize('keep', [[], [1, 0], [0, 0], [0, 3], [-1, 1]])
def test_bad_keep_is_rejected(keep):
    with pytest.raises(ValueError):
        replan_slots(np.ones(3), np.zeros(3), keep)


def test_the_new_formation_shares_the_load_equally():
    for n, lost in ((6, [3]), (4, [2]), (5, [1, 4])):
        spec = _spec(n)
        new = replan_spec(spec, lost)
        m = new.n
        fps = formation_paths(new)
        mu = float(new.mu[0])
        g = spec.gravity
        # at rest (the load hangs, w = g e3), evenly spread slots of one elevation and length
        # share it equally: T_i / m_l = g / (M sin mu), and sum_i T_i u_i = -m_l g e3
        frame = LoadFrame(new.path, new.profile, g, tilt=False)
        rest = [FormationPath(None, None, f.mu, f.l, f.wire_length, frame=frame) for f in fps]
        set_tension_shares(rest)
        for f in rest:
            assert f.rest_tension_per_kg(10.0) == pytest.approx(g / (m * math.sin(mu)), rel=1e-12)
        U = np.array([f.eval(10.0).wire_dir for f in rest])
        T = np.array([f.rest_tension_per_kg(10.0) for f in rest]) * spec.load_mass
        assert np.allclose(T @ U, [0.0, 0.0, -spec.load_mass * g], atol=1e-12)
        # along the (tilted) mission each wire carries |w| / (M sin mu)
        for gamma in (0.0, 10.0, 30.0, 50.0):
            w = np.array([0.0, 0.0, g]) - fps[0].load_acceleration(gamma)
            for f in fps:
                assert f.eval(gamma).tension_per_kg == pytest.approx(np.linalg.norm(w) / (m * math.sin(mu)), rel=1e-12)


# ------------------------------------------------------------------------------ graph
def _degrees(g: CommGraph):
    return {v: len(g.neighbors(v)) for v in g.ids}


def _is_ring(g):
    return g.n >= 3 and set(_degrees(g).values()) == {2} and len(g.edges) == g.n and g.is_connected


def _is_line(g):
    d = sorted(_degrees(g).values())
    return g.is_connected and len(g.edges) == g.n - 1 and d == [1, 1] + [2] * (g.n - 2)


def test_ring_of_6_losing_3_is_a_ring_of_5():
    g = replan_graph(preset('ring', [1, 2, 3, 4, 5, 6]), [3])
    assert g.ids == (1, 2, 4, 5, 6)
    assert (2, 4) in g.edges and _is_ring(g)
    assert g.name == 'ring - lost 3'


def test_line_losing_a_middle_vertex_is_reconnected():
    g = replan_graph(preset('line', [1, 2, 3, 4, 5]), 3)
    assert (2, 4) in g.edges and _is_line(g)
    g = replan_graph(preset('line', [1, 2, 3, 4, 5]), [5])       # an end: nothing to join
    assert set(g.edges) == {(1, 2), (2, 3), (3, 4)} and _is_line(g)


def test_star_losing_its_centre_becomes_the_path_of_its_leaves():
    g = replan_graph(preset('star', [1, 2, 3, 4, 5, 6]), [1])
    assert set(g.edges) == {(2, 3), (3, 4), (4, 5), (5, 6)} and _is_line(g)
    g = replan_graph(preset('star', [1, 2, 3, 4, 5, 6]), [4])    # a leaf: still a star
    assert set(g.edges) == {(1, 2), (1, 3), (1, 5), (1, 6)}


def test_complete_stays_complete():
    for n, lost in ((4, [2]), (6, [1, 6]), (5, [2, 3, 4])):
        ids = list(range(1, n + 1))
        g = replan_graph(preset('complete', ids), lost)
        left = [v for v in ids if v not in lost]
        assert g == preset('complete', left)
        assert len(g.edges) == len(left) * (len(left) - 1) // 2


def test_two_losses_on_a_ring_of_12():
    ids = list(range(1, 13))
    g = replan_graph(preset('ring', ids), [9, 4])
    assert g.ids == tuple(v for v in ids if v not in (4, 9))
    assert (3, 5) in g.edges and (8, 10) in g.edges and _is_ring(g)
    assert g.name == 'ring - lost 4, 9'
    # adjacent losses: the bypass of 4 joins 3 and 5, then that of 5 joins 3 and 6
    g = replan_graph(preset('ring', ids), [4, 5])
    assert (3, 6) in g.edges and _is_ring(g)


def test_down_to_one_vertex_and_errors():
    g = replan_graph(preset('ring', [1, 2, 3]), [1, 3])
    assert g.ids == (2,) and g.edges == ()
    with pytest.raises(ValueError, match='no UAV survives'):
        replan_graph(preset('ring', [1, 2, 3]), [1, 2, 3])
    with pytest.raises(ValueError, match='not vertices'):
        replan_graph(preset('ring', [1, 2, 3]), [7])


@pytest.mark.parametrize('seed', range(40))
def test_random_graphs_stay_connected(seed):
    rnd = random.Random(seed)
    n = rnd.randint(2, 14)
    ids = rnd.sample(range(1, 40), n)
    edges = set()
    for k in range(1, n):                                      # a random spanning tree ...
        a, b = ids[k], ids[rnd.randrange(k)]
        edges.add((min(a, b), max(a, b)))
    for _ in range(rnd.randint(0, n)):                         # ... and some chords
        a, b = rnd.sample(ids, 2)
        edges.add((min(a, b), max(a, b)))
    g = CommGraph(ids, sorted(edges), name='random')
    lost = rnd.sample(ids, rnd.randint(1, n - 1))
    h = replan_graph(g, lost)                                  # CommGraph raises if disconnected
    assert h.is_connected
    assert set(h.ids) == set(ids) - set(lost)
    assert [v for v in ids if v not in lost] == list(h.ids)
    assert {e for e in g.edges if not set(e) & set(lost)} <= set(h.edges)
    assert replan_graph(g, sorted(lost, reverse=True)) == h     # the order given does not matter


# ------------------------------------------------------------------------------ mission
def test_replan_spec_keeps_the_survivors_rows():
    spec = _spec(6)
    new = replan_spec(spec, [3])
    keep = [0, 1, 3, 4, 5]
    assert new.ids == (1, 2, 4, 5, 6)
    assert new.revision == spec.revision + 1
    for key in ('wire_lengths', 'masses', 'drags', 'gamma0'):
        assert np.array_equal(getattr(new, key), getattr(spec, key)[keep]), key
    mu, l = replan_slots(spec.mu, spec.l, keep)
    assert np.array_equal(new.mu, mu) and np.array_equal(new.l, l)
    changed = {'ids', 'mu', 'l', 'wire_lengths', 'masses', 'drags', 'gamma0', 'revision', 'lost'}
    for f in dataclasses.fields(spec):
        if f.name not in changed:
            assert getattr(new, f.name) == getattr(spec, f.name), f.name
    if hasattr(spec, 'lost'):
        assert new.lost == (3,)
        assert replan_spec(new, [6, 1]).lost == (3, 1, 6)
    assert new.comm == spec.comm


def test_comm_entries_naming_a_lost_uav_are_dropped():
    spec = _spec(4)
    lk = Link(0.1, 0.2, 0.01, 0.0)
    links = ((1, 2, lk), (2, 3, lk), (3, 4, lk), (4, 1, lk))
    outages = (Outage(1.0, 2.0, uav=3), Outage(2.0, 3.0, uav=1), Outage(3.0, 4.0, sender=1, receiver=3),
               Outage(4.0, 5.0, sender=2, receiver=4), Outage(5.0, 6.0, sender=3, receiver=2))
    spec = dataclasses.replace(spec, comm=spec.comm.replace(links=links, outages=outages))
    new = replan_spec(spec, [3])
    assert new.comm.links == ((1, 2, lk), (4, 1, lk))
    assert new.comm.outages == (Outage(2.0, 3.0, uav=1), Outage(4.0, 5.0, sender=2, receiver=4))
    assert new.comm.threshold == spec.comm.threshold and new.comm.seed == spec.comm.seed


def test_replan_spec_errors():
    spec = _spec(3)
    with pytest.raises(MissionSpecError, match='not in the mission'):
        replan_spec(spec, [9])
    with pytest.raises(MissionSpecError, match='no UAV survives'):
        replan_spec(spec, [1, 2, 3])
    one = replan_spec(spec, [1, 3])
    assert one.ids == (2,) and one.mu[0] == spec.mu[1] and one.l[0] == spec.l[1]


def test_replan_bundles_spec_graph_and_old_slots():
    spec = _spec(6)
    g = preset('ring', spec.ids)
    rp = replan(spec, g, [5, 3])
    assert isinstance(rp, Replan)
    assert rp.lost == (3, 5)
    assert rp.spec.ids == rp.graph.ids == (1, 2, 4, 6)
    assert np.array_equal(rp.old_mu, spec.mu[[0, 1, 3, 5]]) and np.array_equal(rp.old_l, spec.l[[0, 1, 3, 5]])
    again = replan(spec, g, (3, 5))                            # deterministic
    assert again.spec.same_content(rp.spec) and np.array_equal(again.spec.l, rp.spec.l) and again.graph == rp.graph
    ps = rp.paths(30.0, 12.0)
    assert [p.index for p in ps] == [0, 1, 2, 3]
    assert all(p.frame is ps[0].frame for p in ps)
    with pytest.raises(ValueError):
        replan(spec, preset('ring', [1, 2, 3]), [3])


# ------------------------------------------------------------------------------ transition
def _same_ref(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y)
        else:
            assert x == y


def _close_ref(a, b, tol, tol_ddp=None):
    for name in ('p', 'dp', 'ddp', 'wire_dir'):
        t = tol_ddp if name == 'ddp' and tol_ddp is not None else tol
        assert np.allclose(getattr(a, name), getattr(b, name), rtol=0, atol=t), name
    for name in ('psi', 'dpsi', 'v', 'dv', 'ddpsi', 'ddv', 'tension_per_kg'):
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=tol), name


CASES = [(6, [3], 'ring', 25.0, 10.0),      # in cruise
         (4, [2], 'complete', 5.0, 20.0),   # across the end of the acceleration (gamma 20.94)
         (6, [2, 5], 'line', 40.0, 8.0),    # into the deceleration (gamma 41.89)
         (3, [1], 'complete', 30.0, 6.0)]   # M = 2


def _case(n, lost, graph, g0, gl):
    spec = _spec(n)
    rp = replan(spec, preset(graph, spec.ids), lost)
    return spec, rp, rp.paths(g0, gl)


def test_a_transition_to_the_same_slots_is_the_formation_path():
    spec = _spec(5)
    fps = formation_paths(spec)
    frame = LoadFrame(spec.path, spec.profile, spec.gravity, spec.tilt)
    slots = (spec.mu, spec.l)
    tps = transition_paths(frame, slots, slots, spec.wire_lengths, 10.0, 30.0)
    for gamma in np.linspace(0.0, 60.0, 31):
        for tp, fp in zip(tps, fps):
            _close_ref(tp.eval(gamma), fp.eval(gamma), 1e-12)
            assert tp.rest_tension_per_kg(gamma) == pytest.approx(fp.rest_tension_per_kg(gamma), abs=1e-12)


@pytest.mark.parametrize('case', CASES)
def test_derivatives_match_finite_differences(case):
    spec, rp, tps = _case(*case)
    g0, gl = case[3], case[4]
    h = 1e-5
    for gamma in np.linspace(g0 - 0.5, g0 + gl + 0.5, 23):
        for tp in tps:
            r, a, b = tp.eval(gamma), tp.eval(gamma - h), tp.eval(gamma + h)
            assert np.allclose((b.p - a.p) / (2 * h), r.dp, rtol=0, atol=1e-6)
            assert np.allclose((b.dp - a.dp) / (2 * h), r.ddp, rtol=0, atol=1e-6)
            assert np.allclose(tp.eval_dp(gamma), r.dp, rtol=0, atol=1e-15)


@pytest.mark.parametrize('case', CASES)
def test_the_end_of_the_transition_is_the_new_formation_path(case):
    spec, rp, tps = _case(*case)
    end = case[3] + case[4]
    fps = formation_paths(rp.spec)
    for gamma in (end, end + 1e-9, end + 3.0, rp.spec.gamma_end):
        for tp, fp in zip(tps, fps):
            _same_ref(tp.eval(gamma), fp.eval(gamma))
            assert tp.eval_dp(gamma) == fp.eval_dp(gamma)
            assert tp.rest_tension_per_kg(gamma) == fp.rest_tension_per_kg(gamma)
            assert tp.share(gamma) == fp.share
    # and it is reached smoothly (C2): 1e-6 m before the end p and p' are the new path's to
    # O(1e-6^3), O(1e-6^2) and p'' to O(1e-6)
    for tp, fp in zip(tps, fps):
        _close_ref(tp.eval(end - 1e-6), fp.eval(end - 1e-6), 1e-9, tol_ddp=1e-5)


@pytest.mark.parametrize('case', CASES)
def test_before_the_transition_the_old_slot_with_the_survivors_shares(case):
    spec, rp, tps = _case(*case)
    g0 = case[3]
    old = formation_paths(spec)
    keep = [spec.index(v) for v in rp.spec.ids]
    survivors = formation_paths({'path': spec.path, 'profile': spec.profile, 'mu': rp.old_mu, 'l': rp.old_l,
                                 'wire_lengths': rp.spec.wire_lengths, 'gravity': spec.gravity, 'tilt': spec.tilt})
    for gamma in (g0 - 5.0, g0 - 1e-9, g0):
        for tp, k, fs in zip(tps, keep, survivors):
            r = tp.eval(gamma)
            for name in ('p', 'dp', 'ddp'):
                assert np.allclose(getattr(r, name), getattr(old[k].eval(gamma), name), rtol=0, atol=1e-12)
            _close_ref(r, fs.eval(gamma), 1e-12)
            assert tp.blend(gamma) == (0.0, 0.0, 0.0)
    for tp, fs in zip(tps, survivors):                          # C2 at the start
        _close_ref(tp.eval(g0 + 1e-6), fs.eval(g0 + 1e-6), 1e-9, tol_ddp=1e-5)


@pytest.mark.parametrize('case', CASES[:3])
def test_designed_tensions_balance_the_load_during_the_transition(case):
    spec, rp, tps = _case(*case)
    g0, gl = case[3], case[4]
    ml, g = spec.load_mass, spec.gravity
    for frac in (0.1, 0.3, 0.5, 0.7, 0.9):
        gamma = g0 + frac * gl
        refs = [tp.eval(gamma) for tp in tps]
        T = np.array([ml * r.tension_per_kg for r in refs])
        U = np.array([r.wire_dir for r in refs])
        w = np.array([0.0, 0.0, g]) - tps[0].frame.load_acceleration(gamma)
        # the wires hold the load on its path: sum_i T_i u_i = -m_l w = m_l (a_load - g e3)
        assert np.allclose(T @ U, -ml * w, rtol=0, atol=1e-9)
        assert np.all(T > 0)
        # the minimum-norm tensions of the UAVs at these positions (formation.tensions_along_path)
        assert np.allclose(T, tensions_along_path(tps, gamma, ml, positions=[r.p for r in refs]), rtol=0, atol=1e-9)
        # and the wire directions are the UAVs' offsets from the load
        pL = np.array(tps[0].path.jet_list(gamma)[0])
        for r, tp in zip(refs, tps):
            assert np.allclose(r.p - pL, tp.wire_length * np.array(r.wire_dir), rtol=0, atol=1e-12)


def test_the_blend_and_the_shortest_way_round():
    spec = _spec(3)
    frame = LoadFrame(spec.path, spec.profile, spec.gravity, spec.tilt)
    mu = np.radians([60.0, 60.0, 60.0])
    la = np.radians([170.0, 50.0, -70.0])
    lb = np.radians([-170.0, 70.0, -50.0])
    tps = transition_paths(frame, (mu, la), (mu, lb), spec.wire_lengths, 20.0, 10.0)
    assert tps[0].blend(20.0)[0] == 0.0 and tps[0].blend(25.0)[0] == pytest.approx(0.5, abs=1e-15)
    assert tps[0].blend(30.0)[:2] == (1.0, 0.0)
    s, s1, s2 = tps[0].blend(25.0)
    assert s1 == pytest.approx(30.0 / 16.0 / 10.0) and s2 == pytest.approx(0.0, abs=1e-15)
    mid_mu, mid_l = tps[0].slot(25.0)                 # through 180 deg, not through 0
    assert math.degrees(wrap_angle(mid_l)) == pytest.approx(180.0, abs=1e-9)
    assert mid_mu == pytest.approx(mu[0])
    one = TransitionPath(frame, mu, la, mu, lb, spec.wire_lengths, 0, 20.0, 10.0)
    _same_ref(one.eval(23.0), tps[0].eval(23.0))
    assert one.wire_length == 3.0 and one.profile is frame.profile and one.gamma_end == 30.0


def test_transition_errors():
    spec = _spec(3)
    frame = LoadFrame(spec.path, spec.profile, spec.gravity, spec.tilt)
    s = (spec.mu, spec.l)
    with pytest.raises(ValueError, match='gamma_length'):
        transition_paths(frame, s, s, spec.wire_lengths, 0.0, 0.0)
    with pytest.raises(ValueError, match='index'):
        TransitionPath(frame, spec.mu, spec.l, spec.mu, spec.l, spec.wire_lengths, 3, 0.0, 1.0)
    with pytest.raises(ValueError):
        transition_paths(frame, s, (spec.mu[:2], spec.l[:2]), spec.wire_lengths, 0.0, 1.0)

"""Speed profile of Sec. VII: eqs. (57)-(60), phases, continuity (pure, no rclpy)."""
import math

import numpy as np
import pytest

from cpf_core.profile import SpeedProfile, bernstein
from cpf_core.scenario import load_scenario

FIG4 = [(0.0, 3.0, 1.0, 4.0), (3.0, 7.0, 4.0, 4.0), (7.0, 10.0, 4.0, 0.0)]
R = 10.0
SEC8 = [(0.0, 2 * math.pi * R / 3, 0.5, 3.0), (2 * math.pi * R / 3, 4 * math.pi * R / 3, 3.0, 3.0),
        (4 * math.pi * R / 3, 2 * math.pi * R, 3.0, 0.0)]
GAPPED = [(1.0, 2.0, 0.5, 2.0), (3.5, 5.0, 2.0, 1.0), (5.0, 9.0, 1.0, 0.0)]
PROFILES = {'fig4': FIG4, 'sec8': SEC8, 'gapped': GAPPED}


def test_fig4_example():
    p = SpeedProfile(FIG4)
    assert p.eval(0.0)[0] == pytest.approx(1.0, abs=1e-15)
    assert p.eval(3.0)[0] == pytest.approx(4.0, abs=1e-15)
    for g in (3.0, 4.5, 7.0):                          # cruise
        assert p.eval(g) == pytest.approx((4.0, 0.0, 0.0), abs=1e-12)
    assert p.eval(10.0)[0] == pytest.approx(0.0, abs=1e-15)
    assert p.eval(12.0) == (0.0, 0.0, 0.0)             # stop phase
    assert p.eval(-1.0) == (1.0, 0.0, 0.0)             # before the first phase
    # the blend's midpoint is the mean speed, with slope 15/8 dV/T (eq. 59 at tau = 1/2)
    assert p.eval(1.5)[0] == pytest.approx(2.5, abs=1e-14)
    assert p.eval(1.5)[1] == pytest.approx(15 / 8 * 3.0 / 3.0, abs=1e-14)
    assert p.eval(8.5)[0] == pytest.approx(2.0, abs=1e-14)
    # monotonic in acceleration and deceleration
    g = np.linspace(0, 3, 301)
    assert np.all(np.diff(p.eval_array(g)[0]) > 0)
    g = np.linspace(7, 10, 301)
    assert np.all(np.diff(p.eval_array(g)[0]) < 0)


def test_sec8_profile_from_scenario():
    scn = load_scenario()
    p = SpeedProfile(scn.profile)
    assert p.eval(0.0)[0] == pytest.approx(0.5)
    assert p.eval(2 * math.pi * R / 3)[0] == pytest.approx(3.0, abs=1e-6)
    assert p.eval(2 * math.pi * R)[0] == pytest.approx(0.0, abs=1e-6)
    v = p.eval_array(np.linspace(0, 2 * math.pi * R, 2001))[0]
    assert v.max() == pytest.approx(3.0, abs=1e-9)
    assert v.min() >= 0.0
    # the scenario's phases are those of the paper up to the 6 decimals in the file
    assert np.allclose(np.array(scn.profile), np.array(SEC8), atol=1e-6)


def test_bernstein_partition_of_unity():
    tau = np.linspace(0, 1, 11)
    assert np.allclose(sum(bernstein(k, 5, tau) for k in range(6)), 1.0)


@pytest.mark.parametrize('name', sorted(PROFILES))
def test_continuous_across_boundaries(name):
    p = SpeedProfile(PROFILES[name])
    bounds = sorted({b for ph in PROFILES[name] for b in ph[:2]})
    eps = 1e-9
    for b in bounds:
        lo, hi = p.eval_third_order(b - eps), p.eval_third_order(b + eps)
        for k in range(3):                                  # v, v', v''
            assert hi[k] == pytest.approx(lo[k], abs=1e-6), (b, k)
        # and the derivatives vanish there: C^2 joins
        assert p.eval(b)[1] == pytest.approx(0.0, abs=1e-12)
        assert p.eval(b)[2] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize('name', sorted(PROFILES))
def test_derivatives_match_finite_differences(name):
    p = SpeedProfile(PROFILES[name])
    gmax = PROFILES[name][-1][1] + 1.0
    rng = np.random.default_rng(4)
    h = 1e-5
    for g in rng.uniform(-0.5, gmax, 200):
        v, v1, v2, v3 = p.eval_third_order(g)
        fp, fm = p.eval_third_order(g + h), p.eval_third_order(g - h)
        assert (fp[0] - fm[0]) / (2 * h) == pytest.approx(v1, abs=1e-6)     # (59)
        assert (fp[1] - fm[1]) / (2 * h) == pytest.approx(v2, abs=1e-6)     # (60)
        assert (fp[2] - fm[2]) / (2 * h) == pytest.approx(v3, abs=1e-4 * max(1, abs(v3)))


def test_eval_array_matches_eval():
    p = SpeedProfile(GAPPED)
    g = np.linspace(-1, 11, 777)
    v, v1, v2 = p.eval_array(g)
    ref = np.array([p.eval(x) for x in g])
    assert np.allclose(v, ref[:, 0], atol=1e-12)
    assert np.allclose(v1, ref[:, 1], atol=1e-12)
    assert np.allclose(v2, ref[:, 2], atol=1e-12)


def test_gap_holds_previous_speed():
    p = SpeedProfile(GAPPED)
    assert p.eval(0.0) == (0.5, 0.0, 0.0)
    assert p.eval(2.7) == (2.0, 0.0, 0.0)
    assert p.eval(20.0) == (0.0, 0.0, 0.0)


def test_accepts_dicts_and_objects():
    class Ph:
        def __init__(self, a, b, c, d):
            self.gamma_start, self.gamma_end, self.v_start, self.v_end = a, b, c, d
    a = SpeedProfile([dict(gamma_start=0, gamma_end=3, v_start=1, v_end=4)])
    b = SpeedProfile([Ph(0, 3, 1, 4)])
    assert a.phases == b.phases == ((0.0, 3.0, 1.0, 4.0),)


@pytest.mark.parametrize('phases, match', [
    ([], 'at least one phase'),
    ([(0, 0, 1, 2)], 'must be > gamma_start'),
    ([(0, 2, 1, 2), (1, 3, 2, 2)], 'phases must be increasing'),
    ([(0, 2, 1, 2), (2, 3, 1.5, 2)], 'continuous'),
    ([(0, 2, -1, 2)], '>= 0'),
    ([(0, 2, 1)], 'gamma_start, gamma_end'),
    ([(0, float('nan'), 1, 2)], 'non-finite'),
])
def test_rejects_bad_profiles(phases, match):
    with pytest.raises(ValueError, match=match):
        SpeedProfile(phases)

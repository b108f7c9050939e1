"""The air (cpf_core.wind, issue 29) against analytic answers: the Dryden spectra and variances
over a long seeded sample, the low-altitude parameters, frozen turbulence on one streamline, the
drag of a 1 - cos gust given in m/s, a body released in a steady wind, the shear laws, and every
bad setting refused with its key."""
import math

import numpy as np
import pytest

from cpf_core import wind
from cpf_core.wind import WindError, wind_from_dict

RHO = 1.225                 # [kg/m^3] ISA sea level
EAST = [0.0, 1.0, 0.0]      # a wind from the west blows east


def _field(**sections):
    return wind_from_dict(sections, duration=60.0, density=1.225)


def test_calm_air_is_no_field():
    assert wind_from_dict(None, 60.0, density=1.225) is None
    assert wind_from_dict({}, 60.0, density=1.225).at([[0, 0, -5]], 3.0).tolist() == [[0, 0, 0]]


def test_the_low_altitude_parameters_at_20_ft():
    """MIL-F-8785C at h = 20 ft: L_w = 20 ft, L_u = L_v = 20 / c^1.2 ft, sigma_w = 0.1 W20 and
    sigma_u = sigma_v = sigma_w / c^0.4, with c = 0.177 + 0.000823 * 20."""
    p = wind.dryden_low_altitude(20 * wind.FT, 10.0)
    c = 0.177 + 0.000823 * 20
    assert p.scale == pytest.approx((20 / c ** 1.2 * wind.FT, 20 / c ** 1.2 * wind.FT, 20 * wind.FT), rel=1e-12)
    assert p.scale[0] == pytest.approx(43.77, abs=0.01)                    # [m] 143.6 ft
    assert p.sigma == pytest.approx((1.0 / c ** 0.4, 1.0 / c ** 0.4, 1.0), rel=1e-12)
    # below 10 ft the model's 10 ft values, above 1000 ft its 1000 ft ones
    assert wind.dryden_low_altitude(1.0, 10.0) == wind.dryden_low_altitude(10 * wind.FT, 10.0)
    assert wind.dryden_low_altitude(400.0, 10.0) == wind.dryden_low_altitude(1000 * wind.FT, 10.0)


def test_each_dryden_spectrum_integrates_to_its_variance():
    om = np.linspace(0.0, 2000.0, 2_000_001)
    for c in range(3):
        assert np.trapezoid(wind.dryden_psd(c, om, 1.5, 2.0), om) == pytest.approx(1.5 ** 2, rel=2e-3)


SIGMA, SCALE, STEP = (1.5, 1.0, 0.7), (2.0, 2.0, 1.0), 0.2       # [m/s], [m], [m]


@pytest.fixture(scope='module')
def sample():
    """400 000 samples (80 km, 40 000 scale lengths) of the pattern, seed 7."""
    ft = wind.FrozenTurbulence(wind.DrydenParams(SIGMA, SCALE), 7, STEP, 0.0)
    return ft.at(np.arange(400_000) * STEP)


def test_the_turbulence_has_the_dryden_variances(sample):
    """Each component's variance is sigma^2 within 3 % (the estimate's spread over 40 000 scale
    lengths is about 1 %), and its mean is 0 within 0.05 sigma."""
    assert sample.var(axis=0) / np.array(SIGMA) ** 2 == pytest.approx([1.0, 1.0, 1.0], abs=0.03)
    assert np.all(np.abs(sample.mean(axis=0)) < 0.05 * np.array(SIGMA))


@pytest.mark.parametrize('component', [0, 1, 2])
def test_the_turbulence_has_the_dryden_spectra(sample, component):
    """The power in bands of Omega L (Welch, 8192-sample segments) is the Dryden form's within 5 %
    up to Omega L = 2, and within 8 % from 2 to 5 (where the sampling folds some power back)."""
    from scipy.signal import welch
    c, L = component, SCALE[component]
    f, psd = welch(sample[:, c], fs=1.0 / STEP, nperseg=8192)
    om, psd = 2.0 * math.pi * f, psd / (2.0 * math.pi)      # [rad/m], [(m/s)^2 / (rad/m)]
    for lo, hi, tol in ((0.0, 0.5, 0.05), (0.5, 1.0, 0.05), (1.0, 2.0, 0.05), (2.0, 5.0, 0.08)):
        band = (om >= lo / L) & (om < hi / L)
        fine = np.linspace(om[band][0], om[band][-1], 4001)
        want = np.trapezoid(wind.dryden_psd(c, fine, SIGMA[c], L), fine)
        assert np.trapezoid(psd[band], om[band]) / want == pytest.approx(1.0, abs=tol), (lo, hi)


def test_one_seed_gives_the_same_pattern_however_it_is_asked_for():
    params = wind.DrydenParams(SIGMA, SCALE)
    a = wind.FrozenTurbulence(params, 3, STEP, -10.0)
    b = wind.FrozenTurbulence(params, 3, STEP, -10.0)
    far = a.at([20_000.0])                                  # a far point first: many chunks at once
    near = a.at(np.arange(0.0, 50.0, 0.37))
    assert np.array_equal(b.at(np.arange(0.0, 50.0, 0.37)), near) and np.array_equal(b.at([20_000.0]), far)
    other = wind.FrozenTurbulence(params, 4, STEP, -10.0).at(np.arange(0.0, 50.0, 0.37))
    assert not np.allclose(other, near)
    with pytest.raises(ValueError, match='before the pattern'):
        a.at([-10.5])


def test_two_bodies_on_one_streamline_see_the_same_wind_d_over_u_apart():
    """Taylor's frozen turbulence: B, d = 7.3 m downwind of A, meets at t + d / U what A met at t
    (turbulence and gust); a body beside A (across the wind) meets it at the same time."""
    f = _field(mean={'speed': 5.0, 'direction': EAST, 'height': 6.0},
               turbulence={'sigma': 1.5, 'seed': 1, 'scale': [20.0, 20.0, 6.0]},
               gusts=[{'amplitude': 4.0, 'direction': [0.0, 1.0, 0.0], 'start': 1.0, 'duration': 2.0}])
    d, U = 7.3, 5.0
    pa = np.array([[2.0, -3.0, -6.0]])
    pb, beside = pa + [0.0, d, 0.0], pa + [4.0, 0.0, 0.0]
    t = np.linspace(0.0, 5.0, 101)
    wa = np.array([f.at(pa, k)[0] for k in t])
    wb = np.array([f.at(pb, k + d / U)[0] for k in t])
    assert np.allclose(wa, wb, rtol=0, atol=1e-9)
    assert np.allclose(wa, [f.at(beside, k)[0] for k in t], rtol=0, atol=1e-12)
    assert np.ptp(wa[:, 1]) > 1.0                         # the wind did vary: the comparison means something


def test_a_gust_in_metres_per_second_gives_the_drag_its_speed_implies():
    """A body at rest in still air but for a 4 m/s 1 - cos gust of 2 s from t = 1 s: the wind is
    A/2 (1 - cos(2 pi (t - 1) / 2)) and the drag 1/2 rho C_dA w^2 along the gust."""
    f = _field(gusts=[{'amplitude': 4.0, 'direction': [3.0, 4.0, 0.0], 'start': 1.0, 'duration': 2.0}])
    e = np.array([0.6, 0.8, 0.0])
    cda = wind.drag_area(0.0945, 'load.drag_area')           # a 0.3 m cube: C_d 1.05 x 0.09 m^2
    for t, speed in ((0.5, 0.0), (1.5, 2.0), (2.0, 4.0), (2.5, 2.0), (3.5, 0.0)):
        w = f.at([[0.0, 0.0, -2.0]], t)[0]
        assert w == pytest.approx(speed * e, abs=1e-12)
        assert wind.drag(RHO, cda, w, np.zeros(3)) == pytest.approx(0.5 * RHO * 0.0945 * speed ** 2 * e, abs=1e-12)


def test_a_body_released_in_a_steady_wind_reaches_its_speed_with_the_drag_laws_time_constant():
    """m v' = 1/2 rho C_dA |U - v| (U - v) from rest: v(t) = U t / (tau + t), tau = m / (1/2 rho C_dA U):
    half the wind's speed at t = tau (RK4 at 10 ms against the closed form)."""
    m, cda, U = 1.0, 0.0945, 5.0
    f = _field(mean={'speed': U, 'direction': EAST, 'height': 6.0})
    tau = m / (0.5 * RHO * cda * U)
    p, v, dt = np.array([[0.0, 0.0, -6.0]]), np.zeros(3), 0.01

    def acc(v):
        return wind.drag(RHO, [cda] * 3, f.at(p, 0.0)[0], v) / m
    for k in range(int(round(tau / dt))):
        k1 = acc(v)
        k2 = acc(v + 0.5 * dt * k1)
        k3 = acc(v + 0.5 * dt * k2)
        k4 = acc(v + dt * k3)
        v = v + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = round(tau / dt) * dt
    assert v == pytest.approx([0.0, U * t / (tau + t), 0.0], abs=1e-9)
    assert U * t / (tau + t) == pytest.approx(U / 2, rel=2e-3)


def test_the_shear_laws():
    """Power law U_ref (h / h_ref)^alpha; log law U_ref ln(h / z0) / ln(h_ref / z0), 0 at and below z0."""
    pw = _field(mean={'speed': 5.0, 'direction': EAST, 'height': 10.0, 'shear': 'power', 'exponent': 1 / 7})
    assert pw.at([[0.0, 0.0, -2.0], [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]], 0.0)[:, 1] == \
        pytest.approx([5.0 * 0.2 ** (1 / 7), 5.0, 0.0], rel=1e-12)
    lg = _field(mean={'speed': 5.0, 'direction': EAST, 'height': 6.096, 'shear': 'log', 'roughness': 0.0457})
    h = np.array([3.0, 6.096, 0.04, 0.0])
    want = 5.0 * np.log(np.maximum(h, 0.0457) / 0.0457) / math.log(6.096 / 0.0457)
    assert lg.at(np.c_[np.zeros((4, 2)), -h], 0.0)[:, 1] == pytest.approx(want, rel=1e-12)
    assert want[2] == want[3] == 0.0


@pytest.mark.parametrize('section, key', [
    ({'turbulence': {'sigma': -1.0, 'seed': 1}, 'mean': {'speed': 5.0, 'direction': EAST, 'height': 6.0}},
     'wind.turbulence.sigma'),
    ({'mean': {'speed': 5.0, 'direction': [0.0, 0.0, 0.0], 'height': 6.0}}, 'wind.mean.direction'),
    ({'mean': {'speed': 5.0, 'direction': [0.0, 1.0, 0.5], 'height': 6.0}}, 'wind.mean.direction'),
    ({'gusts': [{'amplitude': 4.0, 'direction': [0.0, 0.0, 0.0], 'start': 1.0, 'duration': 2.0}]},
     r'wind.gusts\[0\].direction'),
    ({'gusts': [{'amplitude': 4.0, 'direction': EAST, 'start': 60.0, 'duration': 2.0}]}, r'wind.gusts\[0\].start'),
    ({'gusts': [{'amplitude': 4.0, 'direction': EAST, 'start': 1.0}]}, r'wind.gusts\[0\]: give one of'),
    ({'gusts': [{'amplitude': 4.0, 'direction': EAST, 'start': 1.0, 'length': 10.0}]}, r'wind.gusts\[0\].length'),
    ({'turbulence': {'sigma': 1.0, 'seed': 1}}, 'wind.turbulence: needs a mean wind'),
    ({'turbulence': {'sigma': 1.0, 'w20': 5.0, 'seed': 1}, 'mean': {'speed': 5.0, 'direction': EAST, 'height': 6.0}},
     'wind.turbulence: give one of'),
    ({'turbulence': {'sigma': 1.0}, 'mean': {'speed': 5.0, 'direction': EAST, 'height': 6.0}}, 'wind.turbulence.seed'),
    ({'mean': {'speed': 5.0, 'direction': EAST, 'height': 6.0, 'shear': 'log'}}, 'wind.mean.roughness'),
    ({'mean': {'speed': 5.0, 'direction': EAST, 'height': 6.0, 'shear': 'cubic'}}, 'wind.mean.shear'),
    ({'_density': 0.0}, 'sim.air_density'),
    ({'breeze': 1.0}, 'wind.breeze: unknown key'),
])
def test_a_bad_setting_is_refused_with_its_key(section, key):
    with pytest.raises(WindError, match=key):
        wind_from_dict(section, duration=60.0, density=section.pop('_density', 1.225))


def test_a_negative_drag_area_is_refused_with_its_key():
    with pytest.raises(WindError, match=r'uavs.drag_area\[2\]: must be >= 0'):
        wind.drag_area([0.1, 0.1, -0.2], 'uavs.drag_area')
    with pytest.raises(WindError, match='load.drag_area: must be >= 0'):
        wind.drag_area(-0.1, 'load.drag_area')
    assert wind.drag_area(0.2, 'x').tolist() == [0.2, 0.2, 0.2]


def test_the_low_altitude_turbulence_of_a_scenario():
    """``w20`` gives MIL-F-8785C's intensities and scale lengths at the turbulence's height (by
    default the mean wind's reference height); ``scale`` overrides the lengths."""
    f = _field(mean={'speed': 5.0, 'direction': EAST, 'height': 6.096}, turbulence={'w20': 5.0, 'seed': 2})
    assert f.turbulence.params == wind.dryden_low_altitude(6.096, 5.0)
    assert f.turbulence.step == pytest.approx(0.05)         # U dt: one sample per 10 ms of the mean wind
    g = _field(mean={'speed': 5.0, 'direction': EAST, 'height': 6.096},
               turbulence={'sigma': 1.5, 'seed': 2, 'height': 10.0, 'scale': [30.0, 30.0, 10.0]})
    assert g.turbulence.params == wind.DrydenParams((1.5, 1.5, 1.5), (30.0, 30.0, 10.0))

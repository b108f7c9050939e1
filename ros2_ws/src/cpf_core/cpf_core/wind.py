"""The air (issue 29): a wind velocity field, and the drag it puts on a body (pure module). The
model, its sources and its assumptions are in docs/wind.md; in short, in m/s, world frame (NED):

* a mean wind U(h) e, horizontal, with the ``none``, ``power`` or ``log`` shear law over the
  height h = -z (``MeanWind``);
* Dryden turbulence, low altitude (MIL-F-8785C): u along e, v across, w up, with its intensities
  and scale lengths given or from the height and W20 (``dryden_low_altitude``), sampled every
  ``step`` metres by the exact discretisation of each forming filter, seeded (``FrozenTurbulence``);
* 1 - cos gusts in m/s (``Gust``);
* frozen in the mean wind (Taylor): a body at p at time t meets the pattern of turbulence and
  gusts at xi = U t - e . p (``WindField.at``);
* the drag 1/2 rho C_dA |w - v| (w - v), C_dA per world axis (``drag``, ``drag_area``).

``wind_from_dict(d, duration, density=rho)`` validates a ``wind:`` section (None: calm air, returns
None; {}: still air, which drags) and
raises WindError naming the key; ``WindField.at(p, t)`` gives the wind [m/s] at positions p (M, 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import disturbance

__all__ = ['WindError', 'MeanWind', 'DrydenParams', 'Gust', 'FrozenTurbulence', 'WindField', 'drag',
           'dryden_low_altitude', 'dryden_psd', 'drag_area', 'body_drag', 'wind_from_dict', 'FT']

FT = 0.3048                      # [m] a foot
_H_MIN_FT, _H_MAX_FT = 10.0, 1000.0     # the low-altitude model's range of heights [ft]
_TOP = {'mean', 'turbulence', 'gusts'}
_MEAN = {'speed', 'direction', 'height', 'shear', 'exponent', 'roughness'}
_TURB = {'seed', 'height', 'w20', 'sigma', 'scale', 'step'}
_GUST = {'amplitude', 'direction', 'start', 'duration', 'length'}


class WindError(ValueError):
    """An invalid ``wind:`` section: the message names the key and the reason."""


def _err(key: str, msg: str) -> WindError:
    return WindError(f'{key}: {msg}')


def _mapping(v, key: str, allowed: set) -> dict:
    return disturbance._mapping(v, key, allowed, error=WindError)


def _number(v, key: str, *, positive=False, nonneg=False) -> float:
    return disturbance._number(v, key, positive=positive, nonneg=nonneg, error=WindError)


def _unit(v, key: str, horizontal=False) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise _err(key, f'must be a list of 3 numbers [ned], got {v!r}')
    d = np.array([_number(x, f'{key}[{j}]') for j, x in enumerate(v)])
    if horizontal and d[2] != 0.0:
        raise _err(key, f'must be horizontal (its down component 0: the mean wind blows level), got {v!r}')
    n = float(np.linalg.norm(d))
    if n == 0.0:
        raise _err(key, f'must not be of zero length, got {v!r}')
    return d / n


def drag_area(v, key: str) -> np.ndarray:
    """C_dA [m^2] per world axis (3,) from a number (every axis) or 3 numbers, each >= 0."""
    vals = v if isinstance(v, (list, tuple)) else [v] * 3
    if len(vals) != 3:
        raise _err(key, f'must be a number or a list of 3 numbers [m^2], got {v!r}')
    return np.array([_number(x, f'{key}[{j}]' if isinstance(v, (list, tuple)) else key, nonneg=True)
                     for j, x in enumerate(vals)])


def drag(rho: float, cda, w, v) -> np.ndarray:
    """[N] 1/2 rho C_dA |w - v| (w - v) on bodies at velocity v in air at w ((M, 3) or (3,), m/s);
    ``cda`` [m^2] per axis, (3,) or (M, 3); ``rho`` [kg/m^3]."""
    rel = np.asarray(w, dtype=float) - np.asarray(v, dtype=float)
    speed = np.linalg.norm(rel, axis=-1, keepdims=True)
    return 0.5 * rho * np.asarray(cda, dtype=float) * speed * rel


def body_drag(rho: float, cda_body, R, w, v) -> np.ndarray:
    """[N, world] the drag 1/2 rho |w - v| R (C_dA * R^T (w - v)) on a body whose C_dA [m^2] is
    per BODY axis (3,) (a rigid load's box: C_d times the face normal to each axis), at attitude
    R (3,3, body to world), velocity v (3,) in air at w (3,) [m/s]: each face meets the component
    of the relative air normal to it. With R = I it is ``drag``; it never adds energy, since
    (w - v) . F = 1/2 rho |w - v| sum_k C_dA_k u_k^2 >= 0 (u = R^T (w - v))."""
    R = np.asarray(R, dtype=float)
    rel = np.asarray(w, dtype=float) - np.asarray(v, dtype=float)
    return 0.5 * rho * float(np.linalg.norm(rel)) * (R @ (np.asarray(cda_body, dtype=float) * (R.T @ rel)))


# ------------------------------------------------------------------ the mean wind
@dataclass(frozen=True, eq=False)
class MeanWind:
    """``speed`` [m/s] at ``height`` [m] along the unit horizontal ``direction`` [ned] (where the air
    goes), with ``shear`` 'none' | 'power' (``exponent``) | 'log' (``roughness`` z0 [m])."""
    speed: float
    direction: np.ndarray
    height: float
    shear: str = 'none'
    exponent: float = 0.0
    roughness: float = 0.0

    def speed_at(self, h) -> np.ndarray:
        """[m/s] the mean wind's speed at heights h [m] above the ground (array)."""
        h = np.asarray(h, dtype=float)
        if self.shear == 'none':
            return np.full(h.shape, self.speed)
        if self.shear == 'power':
            return self.speed * np.power(np.maximum(h, 0.0) / self.height, self.exponent)
        z0 = self.roughness
        ratio = np.log(np.maximum(h, z0) / z0) / math.log(self.height / z0)
        return self.speed * ratio

    def at(self, p) -> np.ndarray:
        """(M, 3) [m/s] the mean wind at positions p (M, 3) [m, ned]."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        return self.speed_at(-p[:, 2])[:, None] * self.direction


# ------------------------------------------------------------------ turbulence
@dataclass(frozen=True)
class DrydenParams:
    """Intensities sigma_u, sigma_v, sigma_w [m/s] and scale lengths L_u, L_v, L_w [m]."""
    sigma: tuple
    scale: tuple


def dryden_low_altitude(height: float, w20: float) -> DrydenParams:
    """MIL-F-8785C's low-altitude intensities and scale lengths at ``height`` [m] (clamped to
    10..1000 ft) for the wind ``w20`` [m/s] at 20 ft."""
    h = min(max(height / FT, _H_MIN_FT), _H_MAX_FT)               # [ft]
    c = 0.177 + 0.000823 * h
    lu = h / c ** 1.2 * FT
    sw = 0.1 * w20
    su = sw / c ** 0.4
    return DrydenParams((su, su, sw), (lu, lu, h * FT))


def dryden_psd(component: int, omega, sigma: float, scale: float) -> np.ndarray:
    """The Dryden spatial spectrum of component 0 (u), 1 (v) or 2 (w) at Omega [rad/m], one-sided:
    its integral over [0, inf) is sigma^2 [(m/s)^2 / (rad/m)]."""
    x = scale * np.asarray(omega, dtype=float)
    if component == 0:
        return sigma ** 2 * (2.0 * scale / math.pi) / (1.0 + x ** 2)
    return sigma ** 2 * (scale / math.pi) * (1.0 + 3.0 * x ** 2) / (1.0 + x ** 2) ** 2


def _forming_filter(component: int, scale: float, step: float) -> tuple:
    """(a, [b_0, b_1]) of the exact discretisation over ``step`` [m] of the forming filter of one
    component of unit variance, as two lfilter transfer functions from two standard normal
    sequences to its samples: y_k = C x_k, x_{k+1} = Ad x_k + S n_k, where Ad = e^{A step} and
    S S^T = P - Ad P Ad^T (what a step adds to the stationary covariance P: exact). So
    Y(z) = C adj(zI - Ad) S N(z) / det(zI - Ad), and for 2 x 2, adj(zI - Ad) = zI + Ad - tr(Ad) I."""
    if component == 0:                         # 1 / (1 + L s): an Ornstein-Uhlenbeck process
        a = math.exp(-step / scale)
        return np.array([1.0, -a]), [np.array([0.0, math.sqrt(1.0 - a * a)]), np.zeros(2)]
    # (1 + sqrt(3) L s) / (1 + L s)^2 from x = [y0, y0'], y0'' = 2 lam y0' - lam^2 y0 + n, lam = -1/L
    lam = -1.0 / scale
    A = np.array([[0.0, 1.0], [-lam * lam, 2.0 * lam]])
    C = np.array([1.0, math.sqrt(3.0) * scale])
    # the stationary covariance of x (A P + P A^T + B B^T = 0, B = [0, 1]) for a double pole at lam
    P = np.diag([1.0 / (4.0 * (-lam) ** 3), 1.0 / (4.0 * (-lam))])
    Ad = math.exp(lam * step) * (np.eye(2) + (A - lam * np.eye(2)) * step)    # exact: (A - lam I)^2 = 0
    S = _sqrt_psd(P - Ad @ P @ Ad.T)
    C = C / math.sqrt(float(C @ P @ C))        # unit variance at the output
    tr, det = float(np.trace(Ad)), float(np.linalg.det(Ad))
    lead, tail = C @ S, C @ (Ad - tr * np.eye(2)) @ S
    return np.array([1.0, -tr, det]), [np.array([0.0, lead[j], tail[j]]) for j in range(2)]


def _sqrt_psd(Q: np.ndarray) -> np.ndarray:
    """S with S S^T = Q for a symmetric positive semi-definite Q (eigenvalues below 0 by rounding: 0)."""
    vals, vecs = np.linalg.eigh(0.5 * (Q + Q.T))
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


class FrozenTurbulence:
    """The Dryden u, v, w components [m/s] as a frozen pattern sampled every ``step`` [m] of xi,
    from ``xi0`` [m] on. It is made CHUNK samples at a time, as far as it is asked for, after a
    discarded run-in of 20 scale lengths (the filters start at rest): one seed gives the same
    samples however the pattern is asked for."""
    CHUNK = 4096

    def __init__(self, params: DrydenParams, seed: int, step: float, xi0: float):
        self.params, self.seed, self.step, self.xi0 = params, int(seed), float(step), float(xi0)
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._filters = [_forming_filter(c, params.scale[c], self.step) for c in range(3)]
        self._zi = [[np.zeros(len(a) - 1) for _ in bs] for a, bs in self._filters]
        for _ in range(int(math.ceil(20.0 * max(params.scale) / self.step / self.CHUNK))):
            self._chunk()
        self.samples = np.zeros((0, 3))       # (K, 3) [m/s] u, v, w at xi0 + k step

    def _chunk(self) -> np.ndarray:
        from scipy.signal import lfilter
        noise = self._rng.standard_normal((self.CHUNK, 3, 2))
        out = np.zeros((self.CHUNK, 3))
        for c, (a, bs) in enumerate(self._filters):
            for j, b in enumerate(bs):
                y, self._zi[c][j] = lfilter(b, a, noise[:, c, j], zi=self._zi[c][j])
                out[:, c] += y
            out[:, c] *= self.params.sigma[c]
        return out

    def at(self, xi) -> np.ndarray:
        """(M, 3) [m/s] u, v, w at pattern coordinates xi (M,) [m] >= xi0, linear in between samples."""
        s = (np.atleast_1d(np.asarray(xi, dtype=float)) - self.xi0) / self.step
        if np.any(s < 0):
            raise ValueError(f'xi {float(np.min(xi)):.3f} m is before the pattern\'s start {self.xi0:.3f} m')
        k = np.floor(s).astype(int)
        while len(self.samples) < int(k.max()) + 2:
            self.samples = np.concatenate([self.samples, self._chunk()])
        f = (s - k)[:, None]
        return (1.0 - f) * self.samples[k] + f * self.samples[k + 1]


# ------------------------------------------------------------------ gusts
@dataclass(frozen=True, eq=False)
class Gust:
    """A 1 - cos gust: peak ``amplitude`` [m/s] along the unit ``direction`` [ned], at the reference
    point from ``start`` for ``duration`` [s]."""
    amplitude: float
    direction: np.ndarray
    start: float
    duration: float

    def speed(self, t) -> np.ndarray:
        """[m/s] the gust's speed at the reference point at times t [s] (array)."""
        s = (np.asarray(t, dtype=float) - self.start) / self.duration
        inside = (s >= 0.0) & (s <= 1.0)
        return np.where(inside, 0.5 * self.amplitude * (1.0 - np.cos(2.0 * math.pi * s)), 0.0)

    @property
    def end(self) -> float:
        return self.start + self.duration


# ------------------------------------------------------------------ the field
@dataclass(frozen=True, eq=False)
class WindField:
    """The wind of a scenario: ``mean`` (MeanWind or None), ``turbulence`` (FrozenTurbulence or
    None), ``gusts``, the air's ``density`` [kg/m^3]."""
    mean: MeanWind | None
    turbulence: FrozenTurbulence | None
    gusts: tuple
    density: float

    @property
    def carrier(self) -> float:
        """[m/s] the speed that carries the frozen pattern: the mean wind's at its reference height."""
        return self.mean.speed if self.mean is not None else 0.0

    def delay(self, p) -> np.ndarray:
        """[s] how much later than at the origin a body at p (M, 3) meets the frozen pattern: e . p / U
        (0 without a mean wind)."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        if self.carrier == 0.0:
            return np.zeros(len(p))
        return p @ self.mean.direction / self.carrier

    def at(self, p, t: float) -> np.ndarray:
        """(M, 3) [m/s, ned] the wind at positions p (M, 3) [m, ned] at time t [s]."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        w = self.mean.at(p) if self.mean is not None else np.zeros((len(p), 3))
        if self.turbulence is None and not self.gusts:
            return w
        local_t = float(t) - self.delay(p)                     # when the pattern here left the origin
        if self.turbulence is not None:
            e = self.mean.direction
            lateral = np.array([-e[1], e[0], 0.0])             # e rotated +90 deg about down
            uvw = self.turbulence.at(self.carrier * local_t)
            w = w + uvw[:, :1] * e + uvw[:, 1:2] * lateral + uvw[:, 2:3] * np.array([0.0, 0.0, -1.0])
        for g in self.gusts:
            w = w + g.speed(local_t)[:, None] * g.direction
        return w


# ------------------------------------------------------------------ the scenario section
def wind_from_dict(d, duration: float, *, density: float, extent: float = 200.0,
                   dt: float = 0.01) -> WindField | None:
    """Validate a ``wind:`` mapping (None: calm air, None; {}: still air) for a mission of
    ``duration`` [s] in air of ``density`` [kg/m^3] (the scenario's sim.air_density). ``extent``
    [m]: how far upwind of the origin a body may be (the pattern starts there); ``dt`` [s]: the
    default sampling of the pattern (every U dt metres)."""
    if d is None:
        return None
    d = _mapping(d, 'wind', _TOP)
    rho = _number(density, 'sim.air_density', positive=True)
    mean = None
    if d.get('mean') is not None:
        m = _mapping(d['mean'], 'wind.mean', _MEAN)
        for req in ('speed', 'direction', 'height'):
            if req not in m:
                raise _err(f'wind.mean.{req}', 'is required')
        shear = m.get('shear', 'none')
        if shear not in ('none', 'power', 'log'):
            raise _err('wind.mean.shear', f"must be none, power or log, got {shear!r}")
        exponent = _number(m['exponent'], 'wind.mean.exponent', nonneg=True) if shear == 'power' else 0.0
        if shear == 'power' and 'exponent' not in m:
            raise _err('wind.mean.exponent', 'is required with shear: power')
        roughness = 0.0
        if shear == 'log':
            if 'roughness' not in m:
                raise _err('wind.mean.roughness', 'is required with shear: log')
            roughness = _number(m['roughness'], 'wind.mean.roughness', positive=True)
        height = _number(m['height'], 'wind.mean.height', positive=True)
        if shear == 'log' and not height > roughness:
            raise _err('wind.mean.height', f'must be above the roughness length {roughness:g} m, got {height:g}')
        mean = MeanWind(_number(m['speed'], 'wind.mean.speed', nonneg=True),
                        _unit(m['direction'], 'wind.mean.direction', horizontal=True), height, shear,
                        exponent, roughness)
    carrier = mean.speed if mean is not None else 0.0
    turb = None
    if d.get('turbulence') is not None:
        tb = _mapping(d['turbulence'], 'wind.turbulence', _TURB)
        if 'seed' not in tb:
            raise _err('wind.turbulence.seed', 'is required (the same samples in every run of one seed)')
        seed = tb['seed']
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise _err('wind.turbulence.seed', f'must be an integer >= 0, got {seed!r}')
        if not carrier > 0:
            raise _err('wind.turbulence', 'needs a mean wind of speed > 0 (wind.mean): the frozen pattern is '
                                          'carried by it')
        if ('sigma' in tb) == ('w20' in tb):
            raise _err('wind.turbulence', 'give one of sigma (the intensity [m/s] of every component) or w20 '
                                          '(the wind at 20 ft [m/s], for the low-altitude intensities)')
        height = _number(tb.get('height', mean.height), 'wind.turbulence.height', positive=True)
        low = dryden_low_altitude(height, _number(tb['w20'], 'wind.turbulence.w20', nonneg=True)
                                  if 'w20' in tb else 0.0)
        sigma = (_number(tb['sigma'], 'wind.turbulence.sigma', nonneg=True),) * 3 if 'sigma' in tb else low.sigma
        scale = low.scale
        if 'scale' in tb:
            s = tb['scale']
            if not isinstance(s, (list, tuple)) or len(s) != 3:
                raise _err('wind.turbulence.scale', f'must be [L_u, L_v, L_w] in metres, got {s!r}')
            scale = tuple(_number(x, f'wind.turbulence.scale[{j}]', positive=True) for j, x in enumerate(s))
        step = _number(tb.get('step', carrier * dt), 'wind.turbulence.step', positive=True)
        turb = FrozenTurbulence(DrydenParams(tuple(sigma), tuple(scale)), seed, step, -float(extent))
    gusts = []
    gl = d.get('gusts') or []
    if not isinstance(gl, list):
        raise _err('wind.gusts', f'must be a list of gusts, got {gl!r}')
    for j, g in enumerate(gl):
        key = f'wind.gusts[{j}]'
        g = _mapping(g, key, _GUST)
        for req in ('amplitude', 'direction', 'start'):
            if req not in g:
                raise _err(f'{key}.{req}', 'is required')
        if ('duration' in g) == ('length' in g):
            raise _err(key, 'give one of duration [s] or length [m]')
        if 'length' in g:
            if not carrier > 0:
                raise _err(f'{key}.length', 'needs a mean wind of speed > 0 to carry it (or give a duration)')
            dur = _number(g['length'], f'{key}.length', positive=True) / carrier
        else:
            dur = _number(g['duration'], f'{key}.duration', positive=True)
        start = _number(g['start'], f'{key}.start', nonneg=True)
        if start >= duration:
            raise _err(f'{key}.start', f'{start:g} s is not before the end of the mission ({duration:g} s)')
        gusts.append(Gust(_number(g['amplitude'], f'{key}.amplitude'), _unit(g['direction'], f'{key}.direction'),
                          start, dur))
    return WindField(mean, turb, tuple(gusts), rho)

"""Load paths p_L(s) parameterised by arc length s [m] (pure module, no rclpy).

Every path gives p_L and its derivatives with respect to s up to the fourth (the tilted
formation path of Sec. VI needs p_L'''' for its own second derivative):

    path = make_path({'kind': 'circle', 'center': [0, 0, -10], 'radius': 10.0,
                      'start_angle': 0.0, 'direction': 1})
    p, dp, ddp = path.eval(s)      # ||dp|| = 1
    path.d3(s), path.d4(s), path.jet(s)  # jet: (5, 3) array [p, p', p'', p''', p'''']
    path.jet_list(s), path.jet_list_third_order(s)  # the same as lists of floats (fast); jet3: up to p'''
    path.curvature(s)              # signed horizontal curvature [1/m]
    path.tangent_angle(s)          # atan2(p'_y, p'_x) [rad]

Frame NED. ``curvature`` is > 0 when the centre of curvature lies on the +y side of the path
tangent frame Rz(tangent_angle), i.e. when the path turns right (clockwise seen from above).

Kinds: :class:`Circle`, :class:`Line`, :class:`Lemniscate` (Bernoulli, numerically re-parameterised
by arc length), :class:`Spline` (quintic interpolating spline through waypoints, C^4, so C^2 as
asked and smooth enough for the tilted formation; re-parameterised by arc length).
A new kind is one small class: either a closed form in s (subclass :class:`Path`, implement
``jet_list``) or any regular curve r(t) (subclass :class:`ReparamCurve`, implement ``_rjet`` and
``_rt``) and register it in :data:`PATH_CLASSES`.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ['Path', 'Circle', 'Line', 'Lemniscate', 'Spline', 'ReparamCurve', 'make_path',
           'PATH_CLASSES']

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


class Path:
    """Base class: subclasses implement ``jet_list(s)`` and set ``length`` and ``periodic``."""

    length: float = math.inf
    periodic: bool = False
    kind: str = ''

    def jet_list(self, s: float) -> list:  # pragma: no cover - abstract
        """p_L(s) and its first four s-derivatives as 5 lists [x, y, z] of floats (fast path)."""
        raise NotImplementedError

    def jet_list_third_order(self, s: float) -> list:
        """p_L(s) and at least its first three s-derivatives (the first 4 lists of jet_list, same
        numbers); a kind whose fourth derivative is costly skips it here."""
        return self.jet_list(s)

    def jet(self, s: float) -> np.ndarray:
        """(5, 3) array: p_L(s) and its first four derivatives with respect to s."""
        return np.array(self.jet_list(s))

    def eval(self, s: float):
        j = self.jet(s)
        return j[0].copy(), j[1].copy(), j[2].copy()

    def position(self, s: float) -> np.ndarray:
        return self.jet(s)[0].copy()

    def d3(self, s: float) -> np.ndarray:
        return self.jet(s)[3].copy()

    def d4(self, s: float) -> np.ndarray:
        return self.jet(s)[4].copy()

    def curvature(self, s: float) -> float:
        j = self.jet(s)
        x1, y1 = j[1, 0], j[1, 1]
        x2, y2 = j[2, 0], j[2, 1]
        h2 = x1 * x1 + y1 * y1
        if h2 < 1e-18:
            return 0.0
        return float((x1 * y2 - y1 * x2) / h2 ** 1.5)

    def tangent_angle(self, s: float) -> float:
        j = self.jet(s)
        return float(math.atan2(j[1, 1], j[1, 0]))

    def sample(self, s_values) -> np.ndarray:
        """(M, 3) positions at the given arc lengths (for plotting)."""
        return np.array([self.jet(float(s))[0] for s in np.asarray(s_values, dtype=float).ravel()])


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _vec3(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f'{what} must be 3 finite numbers, got {v!r}')
    return a


def _pos(x, what: str) -> float:
    x = float(x)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f'{what} must be a finite number > 0, got {x!r}')
    return x


class Circle(Path):
    """Horizontal circle: p = c + R [cos th, sin th, 0], th = start_angle + direction s / R.

    direction +1 runs north -> east (clockwise seen from above in NED), -1 the other way.
    ``length`` is one lap; s beyond it keeps going round (periodic).
    """

    kind = 'circle'
    periodic = True

    def __init__(self, center, radius: float, start_angle: float, direction: int):
        self.center = _vec3(center, 'circle center')
        self._c = self.center.tolist()
        self.radius = _pos(radius, 'circle radius')
        if direction not in (1, -1):
            raise ValueError(f'circle direction must be +1 or -1, got {direction!r}')
        self.direction = int(direction)
        self.start_angle = float(start_angle)
        if not math.isfinite(self.start_angle):
            raise ValueError('circle start_angle must be finite')
        self.length = 2.0 * math.pi * self.radius

    def jet_list(self, s: float) -> list:
        R, d = self.radius, self.direction
        th = self.start_angle + d * float(s) / R
        # p^(k) = R (d/R)^k [cos(th + k pi/2), sin(th + k pi/2), 0]
        c, sn = math.cos(th), math.sin(th)
        q = d / R
        f1 = R * q
        f2 = f1 * q
        f3 = f2 * q
        f4 = f3 * q
        cx, cy, cz = self._c
        return [[R * c + cx, R * sn + cy, cz], [f1 * -sn, f1 * c, 0.0], [f2 * -c, f2 * -sn, 0.0],
                [f3 * sn, f3 * -c, 0.0], [f4 * c, f4 * sn, 0.0]]


class Line(Path):
    """Straight horizontal line from ``start`` along ``heading`` [rad from north] for ``length``.

    ``length`` inf (default) is unbounded. Outside [0, length] it is extended straight.
    """

    kind = 'line'

    def __init__(self, start, heading: float, length: float = math.inf):
        self.start = _vec3(start, 'line start')
        self.heading = float(heading)
        if not math.isfinite(self.heading):
            raise ValueError('line heading must be finite')
        length = float(length)
        if math.isnan(length) or not length > 0:
            raise ValueError(f'line length must be > 0 (or inf), got {length!r}')
        self.length = length
        self._t = np.array([math.cos(self.heading), math.sin(self.heading), 0.0])
        self._sl, self._tl = self.start.tolist(), self._t.tolist()

    def jet_list(self, s: float) -> list:
        s = float(s)
        (x, y, z), (tx, ty, tz) = self._sl, self._tl
        return [[x + s * tx, y + s * ty, z + s * tz], [tx, ty, tz],
                [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]


# --------------------------------------------------------------------- re-parameterised curves
def _smul(a: list, b: list) -> list:
    """Product of two truncated Taylor series (coefficient lists of equal length)."""
    out = []
    for k in range(len(a)):
        acc = 0.0
        for j in range(k + 1):
            acc += a[j] * b[k - j]
        out.append(acc)
    return out


def _sdiv(a: list, b: list) -> list:
    n = len(a)
    q = [0.0] * n
    for k in range(n):
        acc = a[k]
        for j in range(1, k + 1):
            acc -= b[j] * q[k - j]
        q[k] = acc / b[0]
    return q


_FACT = (1.0, 1.0, 2.0, 6.0, 24.0)


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class ReparamCurve(Path):
    """A regular curve r(t), re-parameterised by arc length numerically.

    Subclasses give ``_rjet(t)`` (r and its first four t-derivatives, 5 lists [x, y, z]; optionally
    ``_rjet3(t)``, the first four of them only, when that is cheaper) and a
    vectorised ``_rt(ts)`` ((M, 3) first derivatives), then call ``_build(t_nodes)`` with table
    nodes that include every point where r is not smooth. s(t) is tabulated with 8-point
    Gauss-Legendre per table segment; t(s) is a cubic Hermite interpolant (slopes 1/|r'|), the
    table being refined until its error is below ``tol`` m of arc length (Newton corrects it
    otherwise). The s-derivatives follow exactly from the t-derivatives by the chain rule.
    """

    tol = 1e-10

    def _table(self, t: np.ndarray):
        a, b = t[:-1], t[1:]
        half = 0.5 * (b - a)
        pts = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
        sp = np.linalg.norm(self._rt(pts.ravel()), axis=1).reshape(pts.shape)
        if np.any(sp < 1e-9):
            raise ValueError(f'{self.kind} path is not regular (zero speed somewhere)')
        S = np.concatenate([[0.0], np.cumsum(half * (sp @ _GL_W))])
        sig = np.linalg.norm(self._rt(t), axis=1)
        return S, sig

    def _build(self, t_nodes, max_nodes: int = 1 << 17) -> None:
        t = np.asarray(t_nodes, dtype=float)
        while True:
            S, sig = self._table(t)
            # error of the Hermite interpolant t(s) at the segment midpoints, in arc length
            hs = np.diff(S)
            tm = 0.5 * (t[:-1] + t[1:]) + 0.125 * hs * (1.0 / sig[:-1] - 1.0 / sig[1:])
            half = 0.5 * (tm - t[:-1])
            pts = (t[:-1] + half)[:, None] + half[:, None] * _GL_X[None, :]
            sp = np.linalg.norm(self._rt(pts.ravel()), axis=1).reshape(pts.shape)
            err = np.abs(S[:-1] + half * (sp @ _GL_W) - 0.5 * (S[:-1] + S[1:]))
            worst = float(err.max())
            if worst < self.tol or 2 * len(t) > max_nodes:
                break
            t = np.sort(np.concatenate([t, 0.5 * (t[:-1] + t[1:])]))
        self._newton = worst >= self.tol
        self._tn = t
        self._tl = t.tolist()
        self._S = S
        self._Slist = S.tolist()
        self._sig = sig
        self._isl = (1.0 / sig).tolist()
        self.length = float(S[-1])

    def _arc(self, k: int, t: float) -> float:
        """s(t) for t in table segment k."""
        ta = self._tl[k]
        half = 0.5 * (t - ta)
        x = ta + half + half * _GL_X
        sp = np.linalg.norm(self._rt(x), axis=1)
        return float(self._S[k] + half * (sp @ _GL_W))

    def t_of_s(self, s: float) -> float:
        """Curve parameter t at arc length s, with s in [0, length]."""
        S = self._Slist
        k = bisect.bisect_right(S, s) - 1
        if k < 0:
            k = 0
        elif k > len(S) - 2:
            k = len(S) - 2
        s0 = S[k]
        t0, t1 = self._tl[k], self._tl[k + 1]
        hs = S[k + 1] - s0
        u = (s - s0) / hs
        u2 = u * u
        u3 = u2 * u
        t = ((2 * u3 - 3 * u2 + 1) * t0 + (u3 - 2 * u2 + u) * hs * self._isl[k]
             + (-2 * u3 + 3 * u2) * t1 + (u3 - u2) * hs * self._isl[k + 1])
        t = min(max(t, t0), t1)
        if self._newton:
            for _ in range(8):
                f = self._arc(k, t) - s
                if abs(f) < self.tol:
                    break
                r1 = self._rjet(t)[1]
                t = min(max(t - f / math.sqrt(_dot(r1, r1)), t0), t1)
        return t

    def _rjet3(self, t: float) -> list:
        """r(t) and (at least) its first three t-derivatives; default: _rjet."""
        return self._rjet(t)

    def _jet_at_t(self, t: float, fourth: bool = True) -> list:
        """p_L and its s-derivatives at curve parameter t (the fourth only if ``fourth``)."""
        r = self._rjet(t) if fourth else self._rjet3(t)
        r0, r1, r2, r3 = r[0], r[1], r[2], r[3]
        q = _dot(r1, r1)
        q1 = 2.0 * _dot(r1, r2)
        q2 = 2.0 * (_dot(r2, r2) + _dot(r1, r3))
        # f = 1/sigma = q^-1/2 and its t-derivatives
        f = 1.0 / math.sqrt(q)
        f3q = f / q                      # q^-3/2
        f5q = f3q / q                    # q^-5/2
        f1 = -0.5 * f3q * q1
        f2 = 0.75 * f5q * q1 * q1 - 0.5 * f3q * q2
        # derivatives of t(s): t' = f, t'' = f1 f, ...
        T1 = f
        T2 = f1 * f
        T3 = f2 * f * f + f1 * f1 * f
        T11 = T1 * T1
        a3, b3 = T11 * T1, 3.0 * T1 * T2
        x1, y1, z1 = r1
        x2, y2, z2 = r2
        x3, y3, z3 = r3
        out = [list(r0),
               [x1 * T1, y1 * T1, z1 * T1],
               [x2 * T11 + x1 * T2, y2 * T11 + y1 * T2, z2 * T11 + z1 * T2],
               [x3 * a3 + x2 * b3 + x1 * T3, y3 * a3 + y2 * b3 + y1 * T3, z3 * a3 + z2 * b3 + z1 * T3]]
        if fourth:
            r4 = r[4]
            q3 = 2.0 * (3.0 * _dot(r2, r3) + _dot(r1, r4))
            f3 = -1.875 * f5q / q * q1 ** 3 + 2.25 * f5q * q1 * q2 - 0.5 * f3q * q3
            T4 = f3 * f ** 3 + 4.0 * f2 * f1 * f * f + f1 ** 3 * f
            a4, b4, c4 = T11 * T11, 6.0 * T11 * T2, 3.0 * T2 * T2 + 4.0 * T1 * T3
            x4, y4, z4 = r4
            out.append([x4 * a4 + x3 * b4 + x2 * c4 + x1 * T4, y4 * a4 + y3 * b4 + y2 * c4 + y1 * T4,
                        z4 * a4 + z3 * b4 + z2 * c4 + z1 * T4])
        return out

    def _straight(self, t_end: float, ds: float) -> list:
        j = self._jet_at_t(t_end)
        return [[j[0][i] + ds * j[1][i] for i in range(3)], j[1],
                [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]

    def _jet_s(self, s: float, fourth: bool) -> list:
        s = float(s)
        L = self.length
        if self.periodic:
            s_in = s - L * math.floor(s / L)
            if s_in >= L:
                s_in = 0.0
            return self._jet_at_t(self.t_of_s(s_in), fourth)
        if s < 0.0:
            return self._straight(self._tl[0], s)
        if s > L:
            return self._straight(self._tl[-1], s - L)
        return self._jet_at_t(self.t_of_s(s), fourth)

    def jet_list(self, s: float) -> list:
        return self._jet_s(s, True)

    def jet_list_third_order(self, s: float) -> list:
        return self._jet_s(s, False)


class Lemniscate(ReparamCurve):
    """Lemniscate of Bernoulli (figure eight) of half-width ``a``, rotated by ``heading`` about z.

    r(t) = center + Rz(heading) a [cos t, sin t cos t, 0] / (1 + sin^2 t); it starts at the tip
    center + Rz(heading) [a, 0, 0], heading along +y of the rotated frame (turning right first).
    Periodic; one loop is about 5.2441 a long.
    """

    kind = 'lemniscate'
    periodic = True

    def __init__(self, center, a: float, heading: float):
        self.center = _vec3(center, 'lemniscate center')
        self.a = _pos(a, 'lemniscate a (half-width)')
        self.heading = float(heading)
        if not math.isfinite(self.heading):
            raise ValueError('lemniscate heading must be finite')
        self._R = _rz(self.heading)
        self._ch, self._sh = math.cos(self.heading), math.sin(self.heading)
        self._cl = self.center.tolist()
        self._build(np.linspace(0.0, 2.0 * math.pi, 257))

    def _rt(self, ts) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        s = np.sin(ts)
        D = 1.0 + s * s
        a = self.a
        x1 = -a * s * (3.0 - s * s) / (D * D)
        y1 = a * (np.cos(2 * ts) * D - 0.5 * np.sin(2 * ts) ** 2) / (D * D)
        local = np.stack([x1, y1, np.zeros_like(x1)], axis=-1)
        return local @ self._R.T

    def _rjet(self, t: float) -> list:
        return self._rjet_n(t, 5)

    def _rjet3(self, t: float) -> list:
        return self._rjet_n(t, 4)

    def _rjet_n(self, t: float, n: int) -> list:
        """r(t) and its first n - 1 t-derivatives, from Taylor series truncated to n terms (the
        first coefficients of a truncated product or quotient do not depend on the truncation)."""
        st, ct = math.sin(t), math.cos(t)
        S = [st, ct, -st / 2.0, -ct / 6.0, st / 24.0][:n]     # Taylor coefficients of sin(t + e)
        C = [ct, -st, -ct / 2.0, st / 6.0, ct / 24.0][:n]     # and of cos(t + e)
        D = _smul(S, S)
        D[0] += 1.0
        a = self.a
        X = _sdiv([a * x for x in C], D)
        Y = _sdiv([a * x for x in _smul(S, C)], D)
        ch, sh = self._ch, self._sh
        out = []
        for k in range(n):
            x, y = X[k] * _FACT[k], Y[k] * _FACT[k]
            out.append([ch * x - sh * y, sh * x + ch * y, 0.0])
        c = self._cl
        out[0] = [out[0][0] + c[0], out[0][1] + c[1], c[2]]
        return out


class Spline(ReparamCurve):
    """Interpolating spline through 3-D ``waypoints`` (at least 3), re-parameterised by arc length.

    Quintic B-spline on chord-length knots with zero 2nd and 3rd derivatives at both ends (it
    starts and ends straight): C^4, so the formation path built on it with the load-frame tilt
    is C^2. Outside [0, length] it is extended straight along the end tangents.
    """

    kind = 'spline'

    def __init__(self, waypoints):
        try:
            pts = np.asarray(waypoints, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f'spline waypoints must be a list of [x, y, z] points, got {waypoints!r}') from None
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
            raise ValueError(f'spline needs at least 3 waypoints [x, y, z], got shape {pts.shape}')
        if not np.all(np.isfinite(pts)):
            raise ValueError('spline waypoints must be finite')
        d = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(d < 1e-6):
            k = int(np.argmin(d)) + 1
            raise ValueError(f'spline waypoint {k} repeats the previous one')
        # scipy only for a valid spline: its first import is slow, and an agent that rejects a
        # bad Mission must not stop answering states meanwhile (realtime)
        from scipy.interpolate import make_interp_spline
        self.waypoints = pts
        knots = np.concatenate([[0.0], np.cumsum(d)])
        z = np.zeros(3)
        bs = make_interp_spline(knots, pts, k=5, bc_type=([(2, z), (3, z)], [(2, z), (3, z)]))
        # local polynomial coefficients per knot interval: r = sum_m c[m] x^m, x = t - knot
        self._knots = knots
        self._klist = knots.tolist()
        coef = np.empty((len(knots) - 1, 6, 3))
        for m in range(6):
            coef[:, m, :] = bs(knots[:-1], nu=m) / math.factorial(m)
        self._coef = coef
        self._cl = coef.tolist()
        sub = 16
        nodes = [knots[0]]
        for i in range(len(knots) - 1):
            nodes.extend(np.linspace(knots[i], knots[i + 1], sub + 1)[1:].tolist())
        self._build(np.array(nodes))
        tn = self._tn
        self.waypoint_s = np.array([self._S[int(np.argmin(np.abs(tn - kn)))] for kn in knots])

    def _rt(self, ts) -> np.ndarray:
        ts = np.asarray(ts, dtype=float).ravel()
        idx = np.clip(np.searchsorted(self._knots, ts, side='right') - 1, 0, len(self._knots) - 2)
        x = (ts - self._knots[idx])[:, None]
        c = self._coef[idx]
        return (c[:, 1] + x * (2 * c[:, 2] + x * (3 * c[:, 3] + x * (4 * c[:, 4] + x * 5 * c[:, 5]))))

    def _rjet(self, t: float) -> list:
        kl = self._klist
        i = bisect.bisect_right(kl, t) - 1
        if i < 0:
            i = 0
        elif i > len(kl) - 2:
            i = len(kl) - 2
        x = t - kl[i]
        c0, c1, c2, c3, c4, c5 = self._cl[i]
        out = []
        for (a0, a1, a2, a3, a4, a5) in zip(c0, c1, c2, c3, c4, c5):
            out.append((a0 + x * (a1 + x * (a2 + x * (a3 + x * (a4 + x * a5)))),
                        a1 + x * (2 * a2 + x * (3 * a3 + x * (4 * a4 + x * 5 * a5))),
                        2 * a2 + x * (6 * a3 + x * (12 * a4 + x * 20 * a5)),
                        6 * a3 + x * (24 * a4 + x * 60 * a5),
                        24 * a4 + x * 120 * a5))
        return [[out[0][k], out[1][k], out[2][k]] for k in range(5)]


# ----------------------------------------------------------------------------- factory
PATH_CLASSES = {'circle': Circle, 'line': Line, 'lemniscate': Lemniscate, 'spline': Spline}


def make_path(spec: dict) -> Path:
    """Build a Path from the scenario's path dict (angles in radians)::

        {'kind': 'circle', 'center', 'radius', 'start_angle', 'direction'}
        {'kind': 'line', 'start', 'heading', 'length' (inf or absent: unbounded)}
        {'kind': 'lemniscate', 'center', 'a', 'heading'}
        {'kind': 'spline', 'waypoints': [[x, y, z], ...]}
    """
    if isinstance(spec, Path):
        return spec
    if not isinstance(spec, dict) or 'kind' not in spec:
        raise ValueError(f'path spec must be a mapping with a "kind", got {spec!r}')
    kind = spec['kind']
    cls = PATH_CLASSES.get(kind)
    if cls is None:
        raise ValueError(f'unknown path kind {kind!r} (use one of {", ".join(PATH_CLASSES)})')
    kw = {k: v for k, v in spec.items() if k != 'kind'}
    if kind == 'line' and kw.get('length', None) is None:
        kw.pop('length', None)
    try:
        return cls(**kw)
    except TypeError as e:
        raise ValueError(f'bad parameters for a {kind} path: {e}') from None

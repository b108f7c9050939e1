"""Re-planning the formation for the survivors when UAVs are lost in flight (pure module, no rclpy).

When a UAV is lost, each survivor computes the mission for the M = N - 1 (or fewer) survivors
from what it already holds: the mission (MissionSpec), the communication graph (CommGraph) and
the ids lost. Every survivor must reach the same plan without a negotiation, so everything here
is a deterministic function of its inputs (no randomness, no clock, ties broken by index):

    rp = replan(spec, graph, lost=[3])
    rp.spec, rp.graph                          # the mission and graph of the survivors
    paths = rp.paths(gamma_start, gamma_length)  # one TransitionPath per survivor, in rp.spec.ids order

- ``replan_slots``: the survivors keep their elevation mu and spread their azimuths l evenly,
  in their old cyclic order, rotated as little as possible (least squares).
- ``replan_graph``: each lost vertex is removed and bypassed (its neighbours joined in a path).
- ``replan_spec``: the MissionSpec of the survivors (revision + 1).
- ``TransitionPath``: one survivor's path p_d(gamma) from its old slot to its new one, blended
  over [gamma_start, gamma_start + gamma_length] [m] of the path parameter, with exact first and
  second gamma-derivatives and the designed tension of the formation as it is at that gamma, so
  the backstepping controller follows it exactly as it follows a FormationPath; from the end of
  the transition on it *is* the survivor's FormationPath of the new mission.

The transition is parametrised by gamma, not time: a caller with a transition time T [s] (the
scenario's formation.transition_time) converts it to gamma_length = v_L(gamma at the loss) T.

Units: angles [rad], lengths and gamma [m], tensions per load mass [N/kg].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .comm import CommSettings
from .formation import FormationPath, FormationRef, LoadFrame, set_tension_shares
from .geometry import formation_offsets
from .graph import CommGraph
from .mission import MissionSpec, MissionSpecError

__all__ = ['wrap_angle', 'replan_slots', 'replan_graph', 'replan_spec', 'TransitionPath',
           'transition_paths', 'Replan', 'replan']

TWO_PI = 2.0 * math.pi


def wrap_angle(x):
    """x [rad] wrapped to (-pi, pi] (scalars or arrays)."""
    if np.ndim(x) == 0:
        return math.pi - ((math.pi - float(x)) % TWO_PI)
    return math.pi - np.mod(math.pi - np.asarray(x, dtype=float), TWO_PI)


def _lost_ids(lost) -> tuple:
    """The lost ids as a sorted tuple of distinct ints (an int or an iterable of them)."""
    if isinstance(lost, (int, np.integer)) and not isinstance(lost, bool):
        lost = (lost,)
    out = set()
    for v in lost:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f'lost UAV ids must be integers, got {v!r}')
        out.add(int(v))
    return tuple(sorted(out))


# ---------------------------------------------------------------------------------- slots
def replan_slots(mu, l, keep) -> tuple[np.ndarray, np.ndarray]:
    """The survivors' new slots: (mu_new, l_new), each (M,) [rad], M = len(keep).

    mu, l: (N,) [rad] the old elevations and azimuths; keep: the 0-based indices of the
    survivors, strictly increasing (the outputs are in this order).

    The rule (every survivor applies it to the same numbers, so they agree):

    - each survivor keeps its elevation: mu_new_k = mu_k;
    - the survivors keep their cyclic order by old azimuth: r_k, the rank of survivor k when
      sorted by l_k mod 2 pi (ties: by index), and the new azimuths are evenly spread,
      l_new_k = theta + 2 pi r_k / M (wrapped to (-pi, pi]);
    - the common rotation theta minimises the sum of the squared azimuth moves,
      sum_k wrap(l_new_k - l_k)^2. With d_k = wrap(l_k - 2 pi r_k / M) this is the intrinsic
      (least-squares) mean of the d_k on the circle, which is one of the M candidates
      mean(d) + 2 pi j / M, j = 0 .. M - 1 (each arc between the cost's breakpoints
      d_k + pi has its minimum at the arithmetic mean of the unwrapped d_k, and those means are
      the candidates); theta is the candidate of least cost, the first in j of those within
      1e-12 of it. (The circular mean atan2(sum sin d, sum cos d) minimises sum (1 - cos) instead,
      and differs from it by up to a few tenths of a degree.) Where the first survivor in the
      ranking starts does not matter: shifting every r_k by c shifts theta by -2 pi c / M.

    M = 1: the slot is kept, mu_new = mu_k and l_new = l_k (no spread exists). One wire can only
    hang the load straight below its UAV, so the designed (minimum-norm) share of a lone UAV
    carries only the part of the load's effective gravity along its wire; it balances the load
    exactly only for mu = pi/2.
    """
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    l = np.atleast_1d(np.asarray(l, dtype=float))
    if mu.ndim != 1 or mu.shape != l.shape:
        raise ValueError(f'mu and l must be (N,) arrays of one shape, got {mu.shape} and {l.shape}')
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(l))):
        raise ValueError('mu and l must be finite')
    n = len(mu)
    keep = [int(k) for k in np.atleast_1d(np.asarray(keep))]
    if not keep:
        raise ValueError('no survivor: keep is empty')
    if any(k < 0 or k >= n for k in keep) or any(b <= a for a, b in zip(keep, keep[1:])):
        raise ValueError(f'keep must be strictly increasing indices in [0, {n}), got {keep}')
    m = len(keep)
    mu_new = mu[keep].copy()
    lk = l[keep]
    if m == 1:
        return mu_new, lk.copy()
    order = sorted(range(m), key=lambda k: (float(lk[k]) % TWO_PI, k))
    rank = np.empty(m)
    for r, k in enumerate(order):
        rank[k] = r
    spread = TWO_PI * rank / m
    d = wrap_angle(lk - spread)
    base = float(np.mean(d))
    costs = [float(np.sum(wrap_angle(base + TWO_PI * j / m - d) ** 2)) for j in range(m)]
    least = min(costs)
    best_j = next(j for j, c in enumerate(costs) if c <= least + 1e-12)   # ties: the first j
    theta = base + TWO_PI * best_j / m
    return mu_new, wrap_angle(theta + spread)


# ---------------------------------------------------------------------------------- graph
def replan_graph(graph: CommGraph, lost) -> CommGraph:
    """The communication graph of the survivors: each lost vertex is removed and bypassed.

    The lost ids (an int or an iterable) are taken in increasing order, one at a time, on the
    current graph: the vertex and its edges are removed, and its surviving neighbours, sorted by
    id, are joined in a path (a_1 - a_2 - ... - a_k; an edge that already exists is kept once).
    A ring stays a ring, a line a line (a middle vertex lost: its two neighbours are joined), a
    complete graph complete, and a star that loses its centre becomes the path of its leaves.

    The result is connected: any path between two survivors that went through the removed vertex
    v entered and left it through two of its neighbours, which the new path among v's neighbours
    joins, so every step keeps every pair of remaining vertices connected (and the input is).

    Vertices keep their order, old edges theirs, new edges follow; the name is
    f'{graph.name} - lost {ids}'. ValueError if a lost id is not a vertex or no vertex survives.
    """
    lost = _lost_ids(lost)
    ids = list(graph.ids)
    unknown = [v for v in lost if v not in ids]
    if unknown:
        raise ValueError(f'lost UAV id(s) {unknown} are not vertices of the graph (ids: {ids})')
    if len(lost) >= len(ids):
        raise ValueError(f'no UAV survives: the graph {ids} loses {list(lost)}')
    edges = list(graph.edges)
    for v in lost:
        nbrs = sorted({b if a == v else a for a, b in edges if v in (a, b)})
        ids.remove(v)
        edges = [e for e in edges if v not in e]
        have = set(edges)
        for a, b in zip(nbrs, nbrs[1:]):
            if (a, b) not in have:
                edges.append((a, b))
                have.add((a, b))
    return CommGraph(ids, edges, name=f'{graph.name} - lost {", ".join(map(str, lost))}')


# ---------------------------------------------------------------------------------- mission
def _comm_without(comm: CommSettings, lost: tuple) -> CommSettings:
    """comm with every per-link entry and outage that names a lost UAV removed."""
    gone = set(lost)
    links = tuple(e for e in comm.links if e[0] not in gone and e[1] not in gone)
    outages = tuple(o for o in comm.outages if not ({o.uav, o.sender, o.receiver} & gone))
    if links == comm.links and outages == comm.outages:
        return comm
    return comm.replace(links=links, outages=outages)


def replan_spec(spec: MissionSpec, lost) -> MissionSpec:
    """The MissionSpec of the survivors (MissionSpec.create validates it).

    ids: spec.ids without the lost ones (in their order); mu, l: replan_slots (on a rigid load the
    survivors' own, with their attachment points: cpf_core.level_formation); wire_lengths,
    masses, drags, gamma0: the survivors' rows; comm: without the per-link settings and outages
    that name a lost UAV; revision: spec.revision + 1; if the spec records the ids lost so far
    (a ``lost`` field), the new ones (sorted) are appended to it. Every other field is copied.
    MissionSpecError (a ValueError) if a lost id is not in the mission or no UAV survives."""
    lost = _lost_ids(lost)
    unknown = [v for v in lost if v not in spec.ids]
    if unknown:
        raise MissionSpecError(f'lost UAV id(s) {unknown} are not in the mission (ids: {list(spec.ids)})')
    keep = [k for k, v in enumerate(spec.ids) if v not in lost]
    if not keep:
        raise MissionSpecError(f'no UAV survives: the mission {list(spec.ids)} loses {list(lost)}')
    kw = {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)}
    if spec.attach is None:
        mu, l = replan_slots(spec.mu, spec.l, keep)
    else:                   # a rigid load: each wire stays at its attachment point, and its slot
        mu, l = spec.mu[keep], spec.l[keep]          # (cpf_core.level_formation allocates anew)
        kw['attach'] = spec.attach[keep]
    kw.update(ids=tuple(spec.ids[k] for k in keep), mu=mu, l=l,
              wire_lengths=spec.wire_lengths[keep], masses=spec.masses[keep],
              drags=spec.drags[keep], gamma0=spec.gamma0[keep],
              comm=_comm_without(spec.comm, lost), revision=spec.revision + 1)
    if 'lost' in kw:
        kw['lost'] = tuple(kw['lost']) + lost
    return MissionSpec.create(**kw)


# ---------------------------------------------------------------------------------- transition
def _rz(c, s):
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


def _rx(c, s):
    return np.array(((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c)))


def _ry(c, s):
    return np.array(((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c)))


_KZ = np.array(((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
_KX = np.array(((0.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)))
_KY = np.array(((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))


def _axis_jet(rot, K, a):
    """[R, R', (R'')] of R = rot(a) = exp(a K) about one axis, a = (angle, angle'[, angle'']):
    R' = a' R K, R'' = a'' R K + a'^2 R K K."""
    R = rot(math.cos(a[0]), math.sin(a[0]))
    RK = R @ K
    out = [R, a[1] * RK]
    if len(a) > 2:
        out.append(a[2] * RK + (a[1] * a[1]) * (RK @ K))
    return out


def _rotation_jet(psi, phi, th):
    """[R_l^n, R', (R'')] of R_l^n = Rz(psi) Rx(phi) Ry(theta) (formation eq. 52) from the angles
    with their gamma-derivatives, as LoadFrame.state (three terms each) or LoadFrame.first_order_state (two)."""
    A, B, C = _axis_jet(_rz, _KZ, psi), _axis_jet(_rx, _KX, phi), _axis_jet(_ry, _KY, th)
    BC = B[0] @ C[0]
    out = [A[0] @ BC, A[1] @ BC + A[0] @ (B[1] @ C[0]) + A[0] @ (B[0] @ C[1])]
    if len(A) > 2:
        out.append(A[2] @ BC + A[0] @ (B[2] @ C[0]) + A[0] @ (B[0] @ C[2])
                   + 2.0 * (A[1] @ (B[1] @ C[0]) + A[1] @ (B[0] @ C[1]) + A[0] @ (B[1] @ C[1])))
    return out


def _smoothstep(x: float):
    """The quintic smoothstep s = 10 x^3 - 15 x^4 + 6 x^5 and ds/dx, d2s/dx2 on x in [0, 1]
    (s' = s'' = 0 at both ends); clipped outside."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    y = 1.0 - x
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * y * y, 60.0 * x * y * (1.0 - 2.0 * x)


class _Transition:
    """What the M survivors' TransitionPaths share: the slots, the blend s(gamma), the shares of
    the blended formation (cached per s) and the new formation's FormationPaths."""

    def __init__(self, frame: LoadFrame, mu_a, l_a, mu_b, l_b, lengths, gamma_start, gamma_length,
                 start_shares=None):
        arrs = [np.atleast_1d(np.asarray(a, dtype=float)) for a in (mu_a, l_a, mu_b, l_b, lengths)]
        m = len(arrs[0])
        if m == 0 or any(a.shape != (m,) for a in arrs):
            raise ValueError('mu_a, l_a, mu_b, l_b and wire_lengths must be (M,) arrays, M >= 1, of one length')
        if not all(np.all(np.isfinite(a)) for a in arrs):
            raise ValueError('the slots and wire lengths must be finite')
        if np.any(arrs[4] <= 0):
            raise ValueError(f'wire lengths must be > 0 m, got {arrs[4].tolist()}')
        self.gamma_start, self.gamma_length = float(gamma_start), float(gamma_length)
        if not math.isfinite(self.gamma_start):
            raise ValueError(f'gamma_start must be finite, got {gamma_start!r}')
        if not (math.isfinite(self.gamma_length) and self.gamma_length > 0):
            raise ValueError(f'gamma_length must be finite and > 0 m, got {gamma_length!r}')
        self.gamma_end = self.gamma_start + self.gamma_length
        self.frame = frame
        self.mu_a, self.l_a, self.mu_b, self.l_b, self.lengths = arrs
        self.dmu = self.mu_b - self.mu_a                     # [rad]
        self.dl = wrap_angle(self.l_b - self.l_a)             # [rad] the shortest way round
        self.targets = [FormationPath(None, None, self.mu_b[k], self.l_b[k], self.lengths[k], frame=frame)
                        for k in range(m)]
        set_tension_shares(self.targets)
        self.start_shares = None if start_shares is None else np.asarray(start_shares, dtype=float).reshape(m, 3)
        self._s = None
        self._K = None

    def blend(self, gamma: float):
        """(s, s', s'') at gamma, ' = d/dgamma [1/m]."""
        s, s1, s2 = _smoothstep((float(gamma) - self.gamma_start) / self.gamma_length)
        return s, s1 / self.gamma_length, s2 / (self.gamma_length * self.gamma_length)

    def shares(self, s: float) -> np.ndarray:
        """(M, 3): k_j = -(C(s)^+)_j, C(s) the 3 x M unit wire directions of the slots blended with s;
        with ``start_shares`` (the survivors' shares in the formation before the loss),
        (1 - s) start_shares + s k_j(s): each survivor's designed tension is blended from the one it
        had to the one of its new slot."""
        if s != self._s:
            rho = formation_offsets(self.mu_a + s * self.dmu, self.l_a + s * self.dl, self.lengths)
            self._K = -np.linalg.pinv((rho / self.lengths[:, None]).T)
            if self.start_shares is not None:
                self._K = (1.0 - s) * self.start_shares + s * self._K
            self._s = s
        return self._K


class TransitionPath:
    """The path of survivor ``index`` while the formation moves from its old slots (mu_a, l_a) to
    its new ones (mu_b, l_b), a function of gamma only.

    mu_a, l_a, mu_b, l_b, wire_lengths: (M,) [rad], [m] every survivor's (the designed tension
    depends on all of them); gamma_start, gamma_length [m]. With
    s(gamma) = smoothstep((gamma - gamma_start) / gamma_length) (quintic, clipped to [0, 1],
    s' = s'' = 0 at both ends, so p_d is C2 in gamma):

        mu(s) = mu_a + s (mu_b - mu_a),   l(s) = l_a + s wrap(l_b - l_a)   (the shortest way)
        rho(gamma) = formation_offsets(mu(s), l(s), L),   p_d = p_L + R_l^n rho

    with p_d' = p_L' + R' rho + R rho' and p_d'' = p_L'' + R'' rho + 2 R' rho' + R rho'' exact.
    The designed tension is the minimum-norm share of the formation as it is at that gamma (every
    survivor's slot blended with the same s), k_i = -(C(s)^+)_i, tension_per_kg = k_i . (R^T w),
    w = g e3 - a_load, wire_dir = R rho_i / L_i, as FormationPath.eval computes them. Before
    gamma_start s = 0 (the old slot, with the shares of the M survivors); from
    gamma_end = gamma_start + gamma_length on, eval, eval_dp and rest_tension_per_kg are those of
    ``target``, the survivor's FormationPath of the new formation (== formation_paths(new_spec)[index]).

    Build the M paths of a formation with ``transition_paths`` (they share the blend and its cache).
    """

    def __init__(self, frame: LoadFrame, mu_a, l_a, mu_b, l_b, wire_lengths, index: int,
                 gamma_start: float, gamma_length: float):
        self._init(_Transition(frame, mu_a, l_a, mu_b, l_b, wire_lengths, gamma_start, gamma_length), index)

    @classmethod
    def _of(cls, tr: _Transition, index: int) -> 'TransitionPath':
        self = cls.__new__(cls)
        self._init(tr, index)
        return self

    def _init(self, tr: _Transition, index: int):
        m = len(tr.targets)
        if isinstance(index, bool) or not 0 <= int(index) < m or int(index) != index:
            raise ValueError(f'index must be an integer in [0, {m}), got {index!r}')
        self._tr = tr
        self.index = int(index)
        i = self.index
        self.mu_a, self.l_a = float(tr.mu_a[i]), float(tr.l_a[i])      # [rad]
        self.mu_b, self.l_b = float(tr.mu_b[i]), float(tr.l_b[i])      # [rad]
        self._dmu, self._dl = float(tr.dmu[i]), float(tr.dl[i])
        self.wire_length = float(tr.lengths[i])                        # [m]
        self.target: FormationPath = tr.targets[i]

    @property
    def uav_count(self) -> int:
        """M, the survivors that fly this transition."""
        return len(self._tr.targets)

    # the FormationPath interface
    @property
    def frame(self) -> LoadFrame:
        return self._tr.frame

    @property
    def path(self):
        return self._tr.frame.path

    @property
    def profile(self):
        return self._tr.frame.profile

    @property
    def gravity(self) -> float:
        return self._tr.frame.gravity

    @property
    def tilt(self) -> bool:
        return self._tr.frame.tilt

    @property
    def gamma_start(self) -> float:
        return self._tr.gamma_start

    @property
    def gamma_length(self) -> float:
        return self._tr.gamma_length

    @property
    def gamma_end(self) -> float:
        """[m] gamma_start + gamma_length: from here on the path is ``target``."""
        return self._tr.gamma_end

    def blend(self, gamma: float):
        """(s, s', s'') of the transition at gamma [-, 1/m, 1/m^2]."""
        return self._tr.blend(gamma)

    def slot(self, gamma: float) -> tuple[float, float]:
        """(mu(s), l(s)) [rad] at gamma (l not wrapped)."""
        s = self._tr.blend(gamma)[0]
        return self.mu_a + s * self._dmu, self.l_a + s * self._dl

    def share(self, gamma: float) -> tuple:
        """k_i of the formation as it is at gamma (T_i / m_l = k_i . R_l^n^T w)."""
        if gamma >= self._tr.gamma_end:
            return self.target.share
        return tuple(float(x) for x in self._tr.shares(self._tr.blend(gamma)[0])[self.index])

    def _rho_jet(self, s: float, s1: float, s2: float):
        """rho, rho', rho'' [m, m/m, m/m^2] of this slot at blend (s, s', s'')."""
        L, dmu, dl = self.wire_length, self._dmu, self._dl
        mu, l = self.mu_a + s * dmu, self.l_a + s * dl
        cm, sm, cl, sl = math.cos(mu), math.sin(mu), math.cos(l), math.sin(l)
        rho = formation_offsets(mu, l, L)[0]
        r_mu = L * np.array((-sm * cl, -sm * sl, -cm))
        r_l = L * np.array((-cm * sl, cm * cl, 0.0))
        r_ml = L * np.array((sm * sl, -sm * cl, 0.0))
        r_ll = L * np.array((-cm * cl, -cm * sl, 0.0))
        rs = r_mu * dmu + r_l * dl                                    # d rho / ds
        rss = -rho * (dmu * dmu) + 2.0 * dmu * dl * r_ml + r_ll * (dl * dl)   # d2 rho / ds2
        return rho, rs * s1, rss * (s1 * s1) + rs * s2

    def eval(self, gamma: float) -> FormationRef:
        """p_d, p_d', p_d'' [m], psi_d, v_L (and derivatives), wire_dir and tension_per_kg at gamma."""
        tr = self._tr
        if gamma >= tr.gamma_end:
            return self.target.eval(gamma)
        s, s1, s2 = tr.blend(gamma)
        P, (v, v1, v2, _), psi, phi, th = tr.frame.state(gamma)
        R, R1, R2 = _rotation_jet(psi, phi, th)
        rho, rho1, rho2 = self._rho_jet(s, s1, s2)
        P0, P1, P2 = (np.array(P[k]) for k in range(3))
        o = R @ rho
        p = P0 + o
        dp = P1 + R1 @ rho + R @ rho1
        ddp = P2 + R2 @ rho + 2.0 * (R1 @ rho1) + R @ rho2
        # designed tension T_i / m_l = k_i . (R_l^n^T w), w = g e3 - a_load (as FormationPath.eval)
        vv, vv1 = v * v, v * v1
        w = -(P2 * vv + P1 * vv1)
        w[2] += tr.frame.gravity
        k = tr.shares(s)[self.index]
        tension = float(k @ (R.T @ w))
        wire_dir = tuple(float(x) for x in o / self.wire_length)
        return FormationRef(p, dp, ddp, psi[0], psi[1], v, v1, psi[2], v2, wire_dir, tension)

    def eval_dp(self, gamma: float) -> tuple[float, float, float]:
        """p_d'(gamma) only, as 3 floats (from LoadFrame.first_order_state; equal to eval's dp)."""
        tr = self._tr
        if gamma >= tr.gamma_end:
            return self.target.eval_dp(gamma)
        s, s1, s2 = tr.blend(gamma)
        P, _, psi, phi, th = tr.frame.first_order_state(gamma)
        R, R1 = _rotation_jet(psi, phi, th)
        rho, rho1, _ = self._rho_jet(s, s1, s2)
        dp = np.array(P[1]) + R1 @ rho + R @ rho1
        return float(dp[0]), float(dp[1]), float(dp[2])

    def rest_tension_per_kg(self, gamma: float) -> float:
        """T_i / m_l [N/kg] with the load hanging at rest in the pose of gamma (w = g e3), with
        the shares of the formation as it is at gamma."""
        if gamma >= self._tr.gamma_end:
            return self.target.rest_tension_per_kg(gamma)
        r3 = self._tr.frame.matrix(gamma)[2]                  # R_l^n^T e3
        return float(self._tr.frame.gravity * np.dot(self.share(gamma), r3))

    def __call__(self, gamma: float) -> FormationRef:
        return self.eval(gamma)

    def position(self, gamma: float) -> np.ndarray:
        return self.eval(gamma).p

    def load_frame(self, gamma: float) -> np.ndarray:
        """R_l^n(gamma) (3x3)."""
        return self._tr.frame.matrix(gamma)


def transition_paths(frame: LoadFrame, old_slots, new_slots, lengths, gamma_start: float,
                     gamma_length: float, start_shares=None) -> list:
    """The M survivors' TransitionPaths, sharing one blend: old_slots = (mu_a, l_a) and
    new_slots = (mu_b, l_b), each a pair of (M,) arrays [rad]; lengths (M,) [m] the wires;
    gamma_start, gamma_length [m]; start_shares (M, 3): the survivors' shares k_i before the loss
    (None: the designed tension is the blended formation's minimum-norm one throughout)."""
    (mu_a, l_a), (mu_b, l_b) = old_slots, new_slots
    tr = _Transition(frame, mu_a, l_a, mu_b, l_b, lengths, gamma_start, gamma_length, start_shares)
    return [TransitionPath._of(tr, k) for k in range(len(tr.targets))]


# ---------------------------------------------------------------------------------- all of it
@dataclass(frozen=True, eq=False)
class Replan:
    """The re-plan after a loss: the survivors' mission and graph, and their old slots."""
    spec: MissionSpec          # the new mission (survivors only, revision + 1)
    graph: CommGraph           # the new communication graph
    lost: tuple                # the ids lost, sorted
    old_mu: np.ndarray         # (M,) [rad] the survivors' elevations before the loss, in spec.ids order
    old_l: np.ndarray          # (M,) [rad] their azimuths before the loss

    def paths(self, gamma_start: float, gamma_length: float) -> list:
        """One TransitionPath per survivor (spec.ids order) from the old slots to the new ones
        over [gamma_start, gamma_start + gamma_length] [m], on a LoadFrame of the new spec (its
        ends equal formation_paths(self.spec))."""
        s = self.spec
        frame = LoadFrame(s.path, s.profile, float(s.gravity), bool(s.tilt))
        return transition_paths(frame, (self.old_mu, self.old_l), (s.mu, s.l), s.wire_lengths,
                                gamma_start, gamma_length)


def replan(spec: MissionSpec, graph: CommGraph, lost) -> Replan:
    """replan_spec and replan_graph together; the graph must have exactly the spec's ids.
    ValueError (MissionSpecError) if a lost id is not in the mission or no UAV survives."""
    lost_ids = _lost_ids(lost)
    if set(graph.ids) != set(spec.ids):
        raise ValueError(f'the graph has the UAVs {sorted(graph.ids)}, the mission {sorted(spec.ids)}')
    new_spec = replan_spec(spec, lost_ids)
    keep = [k for k, v in enumerate(spec.ids) if v not in lost_ids]
    old_mu, old_l = (np.array(a, dtype=float)[keep] for a in (spec.mu, spec.l))
    for a in (old_mu, old_l):
        a.setflags(write=False)
    return Replan(new_spec, replan_graph(graph, lost_ids), lost_ids, old_mu, old_l)

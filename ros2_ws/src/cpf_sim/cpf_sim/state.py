"""The simulator's state (pure numpy): the layout of the flat state vector, ``SimState`` and
``StepInfo``, and the attitude as the messages' quaternion.

Frames and units: SI and radians, world NED (``E3`` = down), body FRD; ``R`` maps body (FRD)
vectors to the world (NED).

Layout
------
``x`` is one flat float64 vector. ``BLOCKS`` is the one definition of its layout: the blocks in
order, each per UAV (N rows) or of the load (one), with the shape of a row. For N UAVs that is
(``layout(n)``, length 18 N + 6):

========================  =======  ==================================================
slice                     shape    meaning
========================  =======  ==================================================
x[0 : 3N]                 (N, 3)   p_i, UAV positions [m, world NED]
x[3N : 3N+3]              (3,)     p_l, load position [m, world NED]
x[3N+3 : 6N+3]            (N, 3)   v_i, UAV velocities [m/s, world NED]
x[6N+3 : 6N+6]            (3,)     v_l, load velocity [m/s, world NED]
x[6N+6 : 15N+6]           (N,3,3)  R_i, attitude body FRD -> world NED, row-major
x[15N+6 : 18N+6]          (N, 3)   w_i, body rates p, q, r [rad/s, body FRD]
========================  =======  ==================================================

With a rigid-body load (``SimParams.rigid_load``, issue 32) two blocks follow, ``RIGID_BLOCKS``
(``layout(n, rigid=True)``, length 18 N + 13): x[18N+6 : 18N+10] q_l, the load's attitude (x, y,
z, w), body FRD -> world NED, and x[18N+10 : 18N+13] w_l, its body rates [rad/s, body FRD].

The integrator relies on the translational blocks coming first, in this order: then
[p_1 .. p_N, p_l] and [v_1 .. v_N, v_l] are (N+1, 3) views, and both together a (2, N+1, 3) view
(``Layout.pos``, ``Layout.vel``, ``Layout.trans``; checked when a layout is made).

``SimState`` also holds ``yaw_sp`` (N,) [rad] (the low-level controller's yaw setpoints),
``taut`` (N,) bool (wire in the constraint set), ``t`` [s], ``step`` (count),
``slack_transitions`` (count), ``model_breaks`` (count of the steps at which ``Dynamics``
reported that the model's assumptions broke, ``StepInfo.model_break``) and ``released`` (N,)
bool: True for a UAV whose hook has released (a vehicle failure, ``Dynamics.release``): its wire
is detached from the load for good, never taut again and exerts no force; the UAV flies on as a
free rigid body. Optional (default all False). With a ground (``SimParams.ground_z``):
``contact`` (N+1,) bool, rows 0..N-1 the UAVs and row N the load: True while that body rests on
the ground (it is in the contact constraint set), and ``contact_events`` (N+1,) int: per body,
the touchdowns and lift-offs so far (docs/physics.md, "Ground"). With a rigid load both have
N + RIGID_GROUND_ITEMS rows, rows N.. its box's corners (cpf_sim.rigid_ground). Optional (default all
False / 0). Its properties ``p, pl, v, vl, R, w`` are views
into ``x``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ['BLOCKS', 'RIGID_BLOCKS', 'Layout', 'layout', 'layout_of', 'SimState', 'StepInfo', 'StateViews', 'rotation_to_quaternion',
           'E3', 'TINY']

E3 = np.array([0.0, 0.0, 1.0])          # NED down
RIGID_GROUND_ITEMS = 8                  # a rigid load's contact items: its box's corners (cpf_sim.rigid_ground)
TINY = 1e-12                            # guard of divisions by a norm that can vanish

# (name, per UAV (N rows) or of the load (one row), shape of a row, meaning)
BLOCKS = (
    ('p', True, (3,), 'UAV positions (N,3) [m, world NED]'),
    ('pl', False, (3,), 'load position (3,) [m, world NED]'),
    ('v', True, (3,), 'UAV velocities (N,3) [m/s, world NED]'),
    ('vl', False, (3,), 'load velocity (3,) [m/s, world NED]'),
    ('R', True, (3, 3), 'UAV attitudes (N,3,3), body FRD -> world NED'),
    ('w', True, (3,), 'UAV body rates p, q, r (N,3) [rad/s, body FRD]'),
)
# ... and, after them, a rigid-body load's attitude and rate (cpf_sim.rigid; issue 32): the point
# mass's layout is the prefix of the rigid load's
RIGID_BLOCKS = (
    ('ql', False, (4,), 'load attitude (4,), unit quaternion (x, y, z, w), body FRD -> world NED'),
    ('wl', False, (3,), 'load body rates (3,) [rad/s, body FRD]'),
)


class Layout:
    """Where each block of ``BLOCKS`` lives in the flat state of n UAVs: a slice per block name
    (``lay.p``), ``blocks[name]`` = (slice, shape), ``size``, and the joint translational slices
    ``pos`` ([p; p_l]), ``vel`` ([v; v_l]) and ``trans`` (all four). ``rigid``: the load is a
    rigid body, and ``RIGID_BLOCKS`` follow."""

    def __init__(self, n: int, rigid: bool = False):
        self.n = n
        self.rigid = bool(rigid)
        self.blocks = {}
        off = 0
        for name, per_uav, row, _ in BLOCKS + (RIGID_BLOCKS if rigid else ()):
            shape = ((n,) if per_uav else ()) + row
            size = math.prod(shape)
            setattr(self, name, slice(off, off + size))
            self.blocks[name] = (slice(off, off + size), shape)
            off += size
        self.size = off
        if not (self.p.start == 0 and self.pl.start == self.p.stop and self.v.start == self.pl.stop
                and self.vl.start == self.v.stop):
            raise AssertionError('BLOCKS: the integrator needs p, pl, v, vl first and in this order')
        self.pos = slice(self.p.start, self.pl.stop)
        self.vel = slice(self.v.start, self.vl.stop)
        self.trans = slice(self.p.start, self.vl.stop)

    def view(self, x: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of the flat state ``x`` (a view)."""
        sl, shape = self.blocks[name]
        return x[sl].reshape(shape)

    def pack(self, **blocks) -> np.ndarray:
        """A new flat state from every block (arrays of the block's shape)."""
        x = np.empty(self.size)
        for name, (sl, _) in self.blocks.items():
            x[sl] = np.asarray(blocks[name], dtype=float).reshape(-1)
        return x


@functools.lru_cache(maxsize=None)
def layout(n: int, rigid: bool = False) -> Layout:
    """The Layout of the flat state of n UAVs (one shared, read-only instance per n), with a
    rigid-body load's blocks if ``rigid``."""
    return Layout(n, rigid)


def layout_of(n: int, size: int) -> Layout:
    """The Layout of a flat state of n UAVs and ``size`` values: the point mass's or the rigid load's."""
    lay = layout(n)
    if size == lay.size:
        return lay
    rig = layout(n, True)
    if size == rig.size:
        return rig
    raise ValueError(f'state: {size} values fit no layout of {n} UAVs ({lay.size} with a point load, '
                     f'{rig.size} with a rigid one)')


class StateViews:
    """A flat state buffer ``a`` with its blocks as precomputed views: p, pl, v, vl, R, w
    (BLOCKS), b3 (the body z axes, column 2 of R), wc (w as (N,3,1) columns), pos, vel, velu
    (= v), PVu ([p; v] of the UAVs, (2,N,3)) and PVl ([p_l; v_l], (2,1,3)). The integrator's work
    buffers."""
    __slots__ = ('a', 'p', 'v', 'R', 'w', 'pl', 'vl', 'b3', 'wc', 'pos', 'vel', 'PVu', 'PVl', 'velu', 'ql', 'wl')

    def __init__(self, n, a=None, rigid=False):
        lay = layout(n, rigid)
        self.a = a = np.zeros(lay.size) if a is None else a
        self.pos = a[lay.pos].reshape(n + 1, 3)         # [p_1 .. p_N, p_l]
        self.vel = a[lay.vel].reshape(n + 1, 3)         # [v_1 .. v_N, v_l]
        self.p = self.pos[:n]
        self.pl = lay.view(a, 'pl')
        self.v = self.vel[:n]
        self.velu = self.vel[:n]
        self.vl = lay.view(a, 'vl')
        self.R = lay.view(a, 'R')
        self.w = lay.view(a, 'w')
        self.wc = a[lay.w].reshape(n, 3, 1)
        self.b3 = self.R[:, :, 2]
        PV = a[lay.trans].reshape(2, n + 1, 3)
        self.PVu = PV[:, :n]                             # [p; v] of the UAVs
        self.PVl = PV[:, n:]                             # [p_l; v_l]
        self.ql = lay.view(a, 'ql') if rigid else None   # a rigid load's attitude and body rates
        self.wl = lay.view(a, 'wl') if rigid else None


@dataclass(eq=False)
class SimState:
    """Full state of the system; see the module docstring for the layout of ``x``. One property
    per block of ``BLOCKS`` (``p, pl, v, vl, R, w``) is a view into ``x``.

    ``released`` (N,) bool: hooks released (wires detached from the load for good; module
    docstring). None (the default) means none released: it becomes ``zeros(N, bool)``.
    ``contact`` (N+1,) bool: bodies (UAVs 0..N-1, load N) resting on the ground; ``contact_events``
    (N+1,) int: touchdowns + lift-offs per body. With a rigid load (the rigid layout) both have
    N + RIGID_GROUND_ITEMS rows: rows N.. are its box's corners (cpf_sim.rigid_ground). None (the
    default): zeros."""
    x: np.ndarray
    yaw_sp: np.ndarray
    taut: np.ndarray
    t: float = 0.0
    step: int = 0
    slack_transitions: int = 0
    model_breaks: int = 0
    released: np.ndarray | None = None
    contact: np.ndarray | None = None
    contact_events: np.ndarray | None = None

    def __post_init__(self):
        n = self.yaw_sp.shape[0]
        nb = n + (1 if self.x.shape[0] == layout(n).size else RIGID_GROUND_ITEMS)
        c = self.contact
        if c is None:
            self.contact = np.zeros(nb, dtype=bool)
        elif not (type(c) is np.ndarray and c.dtype == bool and c.shape == (nb,)):
            self.contact = c = np.asarray(c, dtype=bool)
            if c.shape != (nb,):
                raise ValueError(f'contact: expected shape ({nb},), got {c.shape}')
        c = self.contact_events
        if c is None:
            self.contact_events = np.zeros(nb, dtype=int)
        elif not (type(c) is np.ndarray and c.dtype.kind == 'i' and c.shape == (nb,)):
            self.contact_events = c = np.asarray(c, dtype=int)
            if c.shape != (nb,):
                raise ValueError(f'contact_events: expected shape ({nb},), got {c.shape}')
        r = self.released
        if r is None:
            self.released = np.zeros(self.yaw_sp.shape[0], dtype=bool)
        elif not (type(r) is np.ndarray and r.dtype == bool and r.shape == self.yaw_sp.shape):
            n = self.yaw_sp.shape[0]
            self.released = r = np.asarray(r, dtype=bool)
            if r.shape != (n,):
                raise ValueError(f'released: expected shape ({n},), got {r.shape}')

    @property
    def n(self) -> int:
        return self.yaw_sp.shape[0]

    def copy(self) -> 'SimState':
        return SimState(self.x.copy(), self.yaw_sp.copy(), self.taut.copy(), self.t, self.step,
                        self.slack_transitions, self.model_breaks, self.released.copy(),
                        self.contact.copy(), self.contact_events.copy())

    def distances(self) -> np.ndarray:
        """||p_i - p_l|| [m], (N,): to the load's centre (a rigid load's wires end at its attachment
        points: ``cpf_sim.rigid.RigidWires.distances``)."""
        d = self.p - self.pl
        return np.sqrt(np.einsum('ij,ij->i', d, d))


def _block_view(name, doc):
    def get(self):
        blocks = layout_of(self.yaw_sp.shape[0], self.x.shape[0]).blocks
        if name not in blocks:
            raise AttributeError(f'{name}: the state has a point-mass load (no attitude)')
        sl, shape = blocks[name]
        return self.x[sl].reshape(shape)
    return property(get, doc=f'{doc}, a view into x')


for _name, _, _, _doc in BLOCKS + RIGID_BLOCKS:
    setattr(SimState, _name, _block_view(_name, _doc))
del _name, _doc


@dataclass(eq=False)
class StepInfo:
    """Outputs of a step, evaluated at the new state with the command held during the step.

    cable_force (N,3) [N, world NED]: force of wire i on UAV i (tau_L,i). tension (N,) [N] >= 0.
    taut (N,) bool. residual (N,) [m]: how far the state violates wire i's constraint (p_l: a rigid
    load's attachment point p_l + R r_i, here and below)
    ||p_i - p_l|| <= L_i: | ||p_i - p_l|| - L_i | on a taut wire (its length is L_i), and
    max(0, ||p_i - p_l|| - L_i) on a slack one (a slack wire shorter than its length is a state of
    the model, not a violation). slack (N,) [m]: L_i - ||p_i - p_l|| on a slack wire, 0 on a taut
    one. thrust (N,) [N] along -b3.
    commanded_force (N,3) [N, world]: f_lim after magnitude and tilt limits. saturated (N,) bool:
    some limit active; magnitude_saturated (thrust magnitude or yaw rate), tilt_limited (N,)
    bool separately.
    load_force (3,) [N, world]: tau_l, the wires' force on the load. load_acceleration (3,) [m/s^2]
    (with every force on the load: gravity, wires, external, ground).
    transitions: list of (t [s], uav index 0..N-1, taut_after: bool), in time order.
    model_break: '' while the step is a state of the modelled system; otherwise the reason the
    model's assumptions broke during the step (docs/physics.md, "Where the model ends").
    max_residual [m].
    Ground (docs/physics.md, "Ground"; rows 0..N-1 the UAVs, row N the load; with a rigid load rows
    N..N+7 its box's corners, cpf_sim.rigid_ground): normal_force
    (N+1,) [N] >= 0, the ground's reaction along the plane's normal (up) on each body, 0 off the
    ground; friction_force (N+1,3) [N, world NED], the ground's tangential force on each body;
    contact (N+1,) bool, the body rests on the ground; sliding (N+1,) bool, in contact and
    sliding (kinetic friction; a body in contact that does not slide sticks);
    contact_transitions: list of (t [s], body row 0..N, touching_after: bool), in time order
    (touchdowns and lift-offs; not slack transitions). Without a ground: zeros, False, [].
    """
    cable_force: np.ndarray
    tension: np.ndarray
    taut: np.ndarray
    residual: np.ndarray
    thrust: np.ndarray
    commanded_force: np.ndarray
    saturated: np.ndarray
    magnitude_saturated: np.ndarray
    tilt_limited: np.ndarray
    load_force: np.ndarray
    load_acceleration: np.ndarray
    transitions: list = field(default_factory=list)
    slack: np.ndarray | None = None
    model_break: str = ''
    normal_force: np.ndarray | None = None
    friction_force: np.ndarray | None = None
    contact: np.ndarray | None = None
    sliding: np.ndarray | None = None
    contact_transitions: list = field(default_factory=list)

    @property
    def max_residual(self) -> float:
        return float(np.max(self.residual)) if self.residual.size else 0.0


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(N,3,3) rotation matrices -> (N,4) unit quaternions (x, y, z, w), w >= 0.

    On Python floats, one matrix at a time: for a team's few matrices numpy's per-call cost is
    most of the work. The arithmetic is ``rotation_to_quaternion_numpy``'s, operation for
    operation (the same sums in the same order, the first largest component on a tie), so the two
    give the same floats (``test_state.py`` compares them bit for bit on seeded random rotations)."""
    R = np.asarray(R, dtype=float)
    single = R.ndim == 2
    rows = R.reshape(-1, 9).tolist()
    q = np.empty((len(rows), 4))
    sqrt = math.sqrt
    for i, (m00, m01, m02, m10, m11, m12, m20, m21, m22) in enumerate(rows):
        q2 = ((1 + m00 - m11 - m22) / 4.0, (1 - m00 + m11 - m22) / 4.0, (1 - m00 - m11 + m22) / 4.0,
              (1 + m00 + m11 + m22) / 4.0)
        k = q2.index(max(q2))
        big = sqrt(max(q2[k], TINY))
        f = 0.25 / big
        if k == 0:
            x, y, z, w = big, (m10 + m01) * f, (m02 + m20) * f, (m21 - m12) * f
        elif k == 1:
            x, y, z, w = (m10 + m01) * f, big, (m21 + m12) * f, (m02 - m20) * f
        elif k == 2:
            x, y, z, w = (m02 + m20) * f, (m21 + m12) * f, big, (m10 - m01) * f
        else:
            x, y, z, w = (m21 - m12) * f, (m02 - m20) * f, (m10 - m01) * f, big
        if w < 0:
            x, y, z, w = x * -1.0, y * -1.0, z * -1.0, w * -1.0
        n = sqrt(x * x + y * y + z * z + w * w)
        q[i] = (x / n, y / n, z / n, w / n)
    return q[0] if single else q


def rotation_to_quaternion_numpy(R: np.ndarray) -> np.ndarray:
    """rotation_to_quaternion, vectorised: the straightforward form its floats are tested against."""
    R = np.asarray(R, dtype=float)
    single = R.ndim == 2
    R = R.reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    # squared magnitudes of the four components (all >= 0 up to rounding)
    q2 = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22,
                   1 + m00 + m11 + m22], axis=1) / 4.0
    k = np.argmax(q2, axis=1)
    big = np.sqrt(np.maximum(q2[np.arange(len(k)), k], TINY))
    # off-diagonal combinations
    s21, s12 = R[:, 2, 1] - R[:, 1, 2], R[:, 2, 1] + R[:, 1, 2]
    s02, s20 = R[:, 0, 2] - R[:, 2, 0], R[:, 0, 2] + R[:, 2, 0]
    s10, s01 = R[:, 1, 0] - R[:, 0, 1], R[:, 1, 0] + R[:, 0, 1]
    q = np.empty((len(k), 4))
    f = 0.25 / big
    cand = [
        np.stack([big, s01 * f, s20 * f, s21 * f], 1),   # x largest
        np.stack([s01 * f, big, s12 * f, s02 * f], 1),   # y largest
        np.stack([s20 * f, s12 * f, big, s10 * f], 1),   # z largest
        np.stack([s21 * f, s02 * f, s10 * f, big], 1),   # w largest
    ]
    for j in range(4):
        sel = k == j
        q[sel] = cand[j][sel]
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q[0] if single else q

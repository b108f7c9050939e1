"""Time series derived from the data dict of cpf_tools.bagmetrics: the gamma matrix, coordination
error, load gamma and load path error, tension spread, phase masks, the load's swing, and a
window of a run cut out as a run of its own (slice_window)."""
import math

import numpy as np

from .bag_read import load_path
from .targets import CRUISE_TRIM
from .timeline import has_faults, team_exits


# ------------------------------------------------------------------ speed profile phases
def phase_index(phases, gamma):
    """Index of the phase containing each gamma; -1 before the first, len(phases) after the last
    (the stop phase), -2 in a gap between two phases."""
    g = np.asarray(gamma, dtype=float)
    idx = np.full(g.shape, -2, dtype=int)
    if not phases:
        return idx
    idx[g < phases[0][0]] = -1
    idx[g > phases[-1][1]] = len(phases)
    for k, (ga, gb, _, _) in enumerate(phases):
        idx[(g >= ga) & (g <= gb) & (idx == -2)] = k
    return idx


# ------------------------------------------------------------------ the gammas
def _team_gamma_matrix(data, sources):
    """gamma_matrix for a run whose team changed: NaN where an agent is out of the team. A step
    counts when every agent in the team at that step has a gamma at it."""
    exits = team_exits(data)
    best = None
    for src in sources:
        ids = sorted(src)
        allsteps = np.unique(np.concatenate([np.asarray(src[i]['step'], dtype=np.int64) for i in ids]))
        G = np.full((len(allsteps), len(ids)), np.nan)
        have = np.zeros(G.shape, bool)
        member = np.ones(G.shape, bool)
        for j, i in enumerate(ids):
            st = np.asarray(src[i]['step'])
            if st.size:
                pos = np.minimum(np.searchsorted(st, allsteps), st.size - 1)
                hit = st[pos] == allsteps
                G[hit, j] = src[i]['gamma'][pos[hit]]
                have[:, j] = hit
            if int(i) in exits:
                member[:, j] = allsteps < exits[int(i)][0]
        G[~member] = np.nan
        ok = member.any(axis=1) & np.all(have | ~member, axis=1)
        longest = max(int(np.count_nonzero(have[:, j] & member[:, j])) for j in range(len(ids)))
        cand = (int(ok.sum()), src, ids, allsteps, G, ok, longest)
        if best is None or cand[0] > best[0]:
            best = cand
    n_ok, g, ids, allsteps, G, ok, longest = best
    if n_ok >= 0.5 * longest:
        steps = allsteps[ok]
        return steps, np.interp(steps, data['step'], data['t']), G[ok]
    # sparse and hardly overlapping: interpolate in time onto the samples of the survivor with the
    # most of them, each agent only before it left the team
    stay = [i for i in ids if int(i) not in exits] or ids
    ref = g[max(stay, key=lambda i: len(g[i]['step']))]
    t = ref['t']
    cols = []
    for i in ids:
        c = np.interp(t, g[i]['t'], g[i]['gamma']) if len(g[i]['t']) else np.full(len(t), np.nan)
        if int(i) in exits:
            c = np.where(t < exits[int(i)][1], c, np.nan)
        cols.append(c)
    return ref['step'], t, np.column_stack(cols)


def _merged(sources):
    """One source of each agent's gamma at every step at which either source has it: a broadcast's
    tag step and a status's step both give the agent's own gamma at that step. The statuses put a
    step in common every status period; event-triggered broadcasts alone can leave long gaps with
    no step in common (a wind run had none from 0.5 s to 15 s), which would be interpolated over."""
    out = {}
    for i in sorted(set().union(*(set(s) for s in sources))):
        parts = [s[i] for s in sources if i in s and len(s[i]['step'])]
        if not parts:
            out[i] = sources[0].get(i) or next(s[i] for s in sources if i in s)
            continue
        st = np.concatenate([np.asarray(p['step'], dtype=np.int64) for p in parts])
        steps, first = np.unique(st, return_index=True)
        out[i] = {'step': steps, 't': np.concatenate([np.asarray(p['t'], dtype=float) for p in parts])[first],
                  'gamma': np.concatenate([np.asarray(p['gamma'], dtype=float) for p in parts])[first]}
    return out


def gamma_matrix(data):
    """(steps, t, G) with G (M, N) the agents' gammas at the steps every agent published.
    Falls back to interpolation in time onto the first agent's samples when the agents' steps
    hardly overlap (realtime mode). In a run whose team changed (has_faults), G is NaN where an
    agent is out of the team (team_exits) and a step counts when every agent still in the team
    published at it."""
    def common_steps(src):
        ids = sorted(src)
        c = src[ids[0]]['step']
        for i in ids[1:]:
            c = np.intersect1d(c, src[i]['step'])
        return c
    # the gammas as broadcast and the agents' own gamma in their statuses (the same steps for every
    # agent), merged (_merged). With event-triggered broadcasting the gammas are sparse, and a
    # broadcast gamma is not the agent's gamma in between.
    sources = [s for s in (data.get('gamma') or {}, data.get('status') or {}) if s]
    if not sources:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 0))
    sources = [_merged(sources)]
    if has_faults(data):
        return _team_gamma_matrix(data, sources)
    common, g = max(((common_steps(s), s) for s in sources), key=lambda cs: len(cs[0]))
    ids = sorted(g)
    longest = max(len(g[i]['step']) for i in ids)
    if len(common) >= 0.5 * longest:
        cols = [g[i]['gamma'][np.searchsorted(g[i]['step'], common)] for i in ids]
        ref = g[ids[0]]
        t = ref['t'][np.searchsorted(ref['step'], common)]
        return common, t, np.column_stack(cols)
    ref = g[ids[0]]
    t = ref['t']
    cols = [np.interp(t, g[i]['t'], g[i]['gamma']) for i in ids]
    return ref['step'], t, np.column_stack(cols)


def coordination_error(data):
    """(t, e): e = max_ij |gamma_i - gamma_j| = max_i gamma_i - min_i gamma_i, over the agents in
    the team at each step."""
    _, t, G = gamma_matrix(data)
    if G.size == 0:
        return t, np.zeros(0)
    if np.isnan(G).any():
        return t, np.nanmax(G, axis=1) - np.nanmin(G, axis=1)
    return t, G.max(axis=1) - G.min(axis=1)


def load_gamma(data):
    """The load's gamma at each state sample, approximated by the mean gamma of the agents in the
    team (by step)."""
    steps, _, G = gamma_matrix(data)
    if G.size == 0:
        return np.full(len(data['t']), np.nan)
    mean = np.nanmean(G, axis=1) if np.isnan(G).any() else G.mean(axis=1)
    return np.interp(data['step'], steps, mean)


def attached_tension(data):
    """(K, N) tensions [N] of the attached wires, NaN where a hook has released."""
    att = data.get('attached')
    if att is None or att.all():
        return data['tension']
    return np.where(att, data['tension'], np.nan)


def load_path_error(data):
    """(K,) ||p_load - p_L(gamma_load)|| [m]: the load's distance from the mission's load path at
    the load gamma (load_gamma: the mean gamma of the agents in the team); NaN without a mission."""
    path = load_path(data.get('mission'))
    k = len(data['t'])
    if path is None:
        return np.full(k, np.nan)
    lg = load_gamma(data)
    ref = np.full((k, 3), np.nan)
    for j, g in enumerate(lg):
        if np.isfinite(g):
            ref[j] = path.jet_list(float(g))[0]
    return np.linalg.norm(data['load_pos'] - ref, axis=1)


def tension_spread(data):
    """(max_i T_i - min_i T_i) / mean_i T_i per state sample over the attached wires (NaN where the
    mean is 0). A released wire's tension is 0: it does not count."""
    att = data.get('attached')
    if att is not None and not att.all():
        T = attached_tension(data)
        with np.errstate(invalid='ignore', divide='ignore'):
            mean = np.nanmean(T, axis=1)
            return np.where(mean > 0, (np.nanmax(T, axis=1) - np.nanmin(T, axis=1)) / mean, np.nan)
    T = data['tension']
    mean = T.mean(axis=1)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(mean > 0, (T.max(axis=1) - T.min(axis=1)) / mean, np.nan)


def _segments(mask):
    """(start, stop) index pairs of the runs of True in mask (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def phase_masks(data, trim=CRUISE_TRIM):
    """Boolean masks over the state samples: 'cruise' (phase with v_start == v_end > 0, trimmed by
    ``trim`` seconds at both ends of each stretch) and 'accel' (phases with v_start != v_end),
    classified by the load gamma ~ mean agent gamma."""
    t = data['t']
    mission = data.get('mission')
    k = len(t)
    if not mission or not mission['phases']:
        return {'cruise': np.zeros(k, bool), 'accel': np.zeros(k, bool), 'phase': np.full(k, -2)}
    phases = mission['phases']
    idx = phase_index(phases, load_gamma(data))
    cruise_ids = [j for j, p in enumerate(phases) if p[2] == p[3] and p[2] > 0]
    accel_ids = [j for j, p in enumerate(phases) if p[2] != p[3]]
    raw_cruise = np.isin(idx, cruise_ids)
    cruise = np.zeros(k, bool)
    for a, b in _segments(raw_cruise):
        cruise[a:b] = (t[a:b] >= t[a] + trim) & (t[a:b] <= t[b - 1] - trim)
    return {'cruise': cruise, 'accel': np.isin(idx, accel_ids), 'phase': idx}


# ------------------------------------------------------------------ reductions that skip NaN
def finite_max(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else float('nan')


def finite_min(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else float('nan')


def finite_mean(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float('nan')


def swing_angle(data):
    """(K,) [deg] the angle between the vertical (down, ned +z) and the vector from the centroid
    of the UAVs whose hooks hold (attached) to the load: the load's swing under the formation."""
    P = data['uav_pos']
    att = data.get('attached')
    if att is None or att.all():
        c = P.mean(axis=1)
    else:
        w = att.astype(float)[:, :, None]
        c = (P * w).sum(axis=1) / np.maximum(w.sum(axis=1), 1.0)
    d = data['load_pos'] - c
    h = np.hypot(d[:, 0], d[:, 1])
    return np.degrees(np.arctan2(h, d[:, 2]))


# ------------------------------------------------------------------ a window as a run of its own
# the cumulative counters of a state and of a status: slice_window counts them from the window's start
_STATE_COUNTERS = ('slack_transitions', 'rejected_commands', 'saturated_commands', 'stale_commands', 'late_commands',
                   'paced_steps', 'model_breaks', 'rejected_faults', 'contact_events', 'uav_contact_events',
                   'load_contact_events')
_STATUS_COUNTERS = ('stale_steps', 'ignored_gammas', 'gammas_sent', 'gammas_received', 'gammas_dropped',
                    'states_skipped')
_NOT_PER_STATE = ('ids',)


def slice_window(data, t0, t1=None):
    """The data of the states with t0 <= t < t1 (t1 None or inf: to the end), as load_bag gives a
    bag, with the time rebased to 0 at t0, so that compute_metrics and acceptance_table judge the
    window as a run of its own (t_settle counted from t0, the cruise and acceleration phases
    classified by the agents' gammas as they are in the window):

    - every per-state series (first dimension K) is cut to the window; the steps are kept (the
      agents' statuses and gammas are matched to the states by step); ``t`` -= t0,
      ``released_at`` -= t0 where >= 0;
    - the cumulative counters (slack_transitions, the command counters, model_breaks, contact
      events, ...) count from the window's start: the value at the last state before it is
      subtracted, so an event at the window's first state counts;
    - every agent's gamma, status and command series is cut to the same times (statuses:
      phase_reason too; their counters stale_steps, ignored_gammas, gammas_*, states_skipped count
      from the window's start as well), ``t`` rebased;
    - graphs: the one in force at t0 (its t clipped to 0) and those that came after, before t1;
    - ``window`` = (t0, t1) [s sim, of the bag]: a slice has no ground metrics of its own.
    """
    t = np.asarray(data['t'], dtype=float)
    t1 = math.inf if t1 is None else float(t1)
    t0 = float(t0)
    k = len(t)
    keep = (t >= t0 - 1e-9) & (t < t1 - 1e-9) if math.isfinite(t1) else (t >= t0 - 1e-9)
    idx = np.flatnonzero(keep)
    before = int(idx[0]) - 1 if idx.size else -1
    out = {}
    for key, v in data.items():
        if isinstance(v, np.ndarray) and key not in _NOT_PER_STATE and v.ndim >= 1 and v.shape[0] == k:
            w = v[keep].copy()
            if key in _STATE_COUNTERS and before >= 0:
                w = w - v[before]
            out[key] = w
        else:
            out[key] = v
    out['t'] = t[keep] - t0
    if 'released_at' in out:
        ra = out['released_at']
        out['released_at'] = np.where(ra >= 0, ra - t0, ra)

    def agents(series):
        res = {}
        for i, s in series.items():
            st = np.asarray(s['t'], dtype=float)
            m = (st >= t0 - 1e-9) & ((st < t1 - 1e-9) if math.isfinite(t1) else True)
            first = int(np.argmax(m)) - 1 if m.any() else -1
            d = {}
            for name, v in s.items():
                if isinstance(v, np.ndarray) and v.shape[:1] == st.shape:
                    w = v[m].copy()
                    if name in _STATUS_COUNTERS and first >= 0:
                        w = w - v[first]
                    d[name] = w
                elif name == 'phase_reason':
                    d[name] = [r for r, x in zip(v, m) if x]
                else:
                    d[name] = v
            d['t'] = st[m] - t0
            res[i] = d
        return res

    for key in ('gamma', 'status', 'cmd'):
        if key in data and data[key] is not None:
            out[key] = agents(data[key])
    gl = sorted(data.get('graphs') or [], key=lambda g: g['revision'])
    old = [g for g in gl if g.get('t_recv', g['t']) < t0]
    new = [g for g in gl if t0 <= g.get('t_recv', g['t']) < t1]
    out['graphs'] = [dict(g, t=max(0.0, g['t'] - t0), t_recv=max(0.0, g.get('t_recv', g['t']) - t0))
                     for g in old[-1:] + new]
    out['window'] = (t0, t1)
    return out

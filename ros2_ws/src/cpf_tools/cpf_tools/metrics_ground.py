"""The metrics of a mission from the ground and back, from the data dict of cpf_tools.bagmetrics:
the phases, the snatch, lift-off, set-down and landing, and TRANSPORT judged as a run of its own."""
import math

import numpy as np

from cpf_core.phases import (HOLD as PHASE_HOLD, LAND as PHASE_LAND, LIFT as PHASE_LIFT,  # AgentStatus.PHASE_*
                             LOWER as PHASE_LOWER, PRETENSION as PHASE_PRETENSION, RELEASE as PHASE_RELEASE,
                             TRANSPORT as PHASE_TRANSPORT)

from .bag_read import load_path_spec
from .metrics_rigid import has_rigid, tilt_deg
from .metrics_run import run_metrics
from .series import finite_max as _max, slice_window, swing_angle
from .targets import CRUISE_TRIM, T_SETTLE
from .timeline import has_ground, phase_check, phase_name, phase_series, phase_windows


def hover_shares(data):
    """{uav id: [N]} each wire's designed share of the load at hover: m_l * tension_per_kg of its
    slot in the formation's first pose (cpf_core.formation, the formation paths rebuilt from the
    bag's mission, evaluated at the slot's gamma0: what PRETENSION ramps each agent's designed
    tension to, cpf_core.phases.pickup_poses). NaN for every wire when the mission gives no load
    mass or no formation."""
    mi = data.get('mission') or {}
    ids = [int(i) for i in data['ids']]
    nan = {i: float('nan') for i in ids}
    slots = sorted(mi.get('formation') or [], key=lambda f: f['uav_id'])
    mass = float(mi.get('load_mass', 0.0) or 0.0)
    path = load_path_spec(mi) if mi else None
    if not slots or mass <= 0 or path is None or not mi.get('phases'):
        return nan
    from cpf_core.formation import formation_paths
    spec = {'path': path, 'profile': tuple(tuple(p) for p in mi['phases']), 'gravity': float(mi['gravity']),
            'tilt': bool(mi['tilt_enabled']), 'mu': [f['mu'] for f in slots], 'l': [f['l'] for f in slots],
            'wire_lengths': [f['wire_length'] for f in slots]}
    try:
        fps = formation_paths(spec)
    except ValueError:
        return nan
    out = dict(nan)
    for f, fp in zip(slots, fps):
        tpk = fp.eval(float(f['gamma0'])).tension_per_kg
        if tpk is not None and int(f['uav_id']) in out:
            out[int(f['uav_id'])] = mass * float(tpk)
    return out


def _touchdown_speed(on, events, vz, phase, which):
    """(index of the first state in the phases ``which`` that is on the ground or whose step had a
    contact event of the body (``events``: its contact_events counter; a touchdown and a lift-off
    can both fall inside one 10 ms step, and the state after it shows the body off the ground at
    rest), |v_z| [m/s] in the state before it) or (None, nan)."""
    inside = np.isin(phase, which)
    hit = np.asarray(on, dtype=bool).copy()
    if events is not None and len(events) > 1:
        hit[1:] |= np.diff(np.asarray(events, dtype=np.int64)) > 0
    cand = np.flatnonzero(inside & hit & ~np.asarray(on, dtype=bool)[np.maximum(np.arange(len(hit)) - 1, 0)])
    if not cand.size:
        return None, float('nan')
    j = int(cand[0])
    return j, (abs(float(vz[j - 1])) if j > 0 else float('nan'))


def ground_metrics(data, t_settle=T_SETTLE, trim=CRUISE_TRIM):
    """Metrics of a mission from the ground and back, from the bag alone; None for a mission
    without a ground (has_ground); its targets are cpf_tools.targets.GROUND. Times [s sim] of the bag; a phase's window runs from its start
    to the next phase's start (exclusive; the last one to the end of the run); the phase of a state
    is the team's (phase_series). A metric with no sample (the phase never came) is NaN.

    phases [(t_start [s], phase (PHASE_*), reason)]: the team's timeline (phase_timeline);
    phase_names [names] the same in words; phase_durations {name: [s]} of each phase (the last
    one to the end of the run); agents_agree (bool) every agent reports the same phases with the
    same start times; disagreeing_agents [ids]; disagreement '' or how the first one differs;
    final_phase name of the last phase ('DONE': landed); hold_reason '' or why the team holds;
    hover_share {id: [N]} each wire's designed share of the load at hover (hover_shares);
    snatch_peak {id: [N]} its peak tension from PRETENSION's start to LIFT's end;
    snatch_ratio [1] max over wires of snatch_peak / hover_share (target <= 1.3);
    peak_ratio [1] the same over the whole run (target <= 1.3: issue 30);
    liftoff_time [s] the first state in LIFT with the load off the ground after which it stays
    off until LOWER; left_ground_time [s] the first state after the load's last state on the
    ground before LOWER, whatever its phase, and left_ground_phase its phase's name (not 'LIFT':
    the load left the ground earlier, e.g. in PRETENSION's tension ramp); liftoff_drag [m] the largest horizontal displacement of the load from where it
    was at PRETENSION's start, up to and with lift-off (target < 0.05);
    lift_swing_max_deg [deg] max in LIFT of the angle between the vertical (down) and the vector
    from the attached UAVs' centroid to the load (swing_angle; target < 5);
    touchdown_time [s] the load's first touchdown in LOWER or RELEASE (LOWER may end with the load
    just above the ground): the first state on the ground, or after a step with a contact event of
    the load (_touchdown_speed); touchdown_speed [m/s] the load's |v_z| in the state before it
    (target < 0.3); set_down [x, y, z] [m, ned] the mission's
    set-down point; set_down_error [m] the load's horizontal distance from it at the end of
    RELEASE (its last state), or at the end of the run when RELEASE did not end (target < 0.2);
    set_down_tilt_deg [deg] with a rigid load (metrics_rigid.has_rigid) only: its tilt from level
    in that state (target < 2: it lies flat);
    uav_touchdown_time {id: [s]} each UAV's first touchdown in LAND (as the load's);
    uav_landing_speed {id: [m/s]} its |v_z| in the state before (NaN: it did not touch down in
    LAND); uav_landing_speed_max [m/s] their max (NaN if one did not land; target < 0.5);
    transport_window [t0, t1] [s] TRANSPORT's start and the next phase's start (the end of the
    run if none); transport: run_metrics(slice_window(data, t0, t1), t_settle, trim) (what
    compute_metrics gives for the slice, which has no ground of its own): the metrics of TRANSPORT
    alone, time counted from its start (judged by targets.PAPER, the issue-6 bounds, as an
    airborne run); None without TRANSPORT;
    slack_transitions {phase name: [count]} taut <-> slack transitions in each phase;
    contact_events [count] touchdowns and lift-offs of every body, whole run;
    load_contact_events [count]; max_constraint_residual [m] max wire residual, whole run;
    model_breaks [count] steps at which the physics left its model;
    'series' {'t', 'phase' (K,) int, 'swing_deg' (K,)}.
    """
    if not has_ground(data):
        return None
    t = data['t']
    k = len(t)
    mi = data['mission']
    chk = phase_check(data)
    tl = chk['timeline']
    ph = phase_series(data, tl)
    t_end = float(t[-1]) if k else 0.0
    win = phase_windows(tl, t_end)
    g = {'phases': tl, 'phase_names': [phase_name(p) for _, p, _ in tl]}
    dur = {}
    for n, (t0, p, _) in enumerate(tl):
        t1 = tl[n + 1][0] if n + 1 < len(tl) else t_end
        dur[phase_name(p)] = dur.get(phase_name(p), 0.0) + (t1 - t0)
    g['phase_durations'] = dur
    g['agents_agree'] = bool(chk['agree'])
    g['disagreeing_agents'] = list(chk['disagreeing'])
    g['disagreement'] = chk['detail']
    g['final_phase'] = phase_name(tl[-1][1]) if tl else 'none'
    g['hold_reason'] = next((r for _, p, r in tl if p == PHASE_HOLD), '')
    ids = [int(i) for i in data['ids']]

    # the snatch
    share = hover_shares(data)
    g['hover_share'] = share
    snatch = (ph == PHASE_PRETENSION) | (ph == PHASE_LIFT)
    T = data['tension']
    g['snatch_peak'] = {i: _max(T[snatch, j]) for j, i in enumerate(ids)}
    ratios = [g['snatch_peak'][i] / share[i] for i in ids if share[i] == share[i] and share[i] > 0]
    g['snatch_ratio'] = _max(ratios) if len(ratios) == len(ids) else float('nan')
    whole = [_max(T[:, j]) / share[i] for j, i in enumerate(ids) if share[i] == share[i] and share[i] > 0]
    g['peak_ratio'] = _max(whole) if len(whole) == len(ids) else float('nan')

    # lift-off
    on = data.get('load_on_ground', np.zeros(k, bool))
    lp = data['load_pos']
    g['liftoff_time'] = float('nan')
    g['liftoff_drag'] = float('nan')
    g['left_ground_time'], g['left_ground_phase'] = float('nan'), ''
    lower = np.flatnonzero(ph == PHASE_LOWER)
    was_on = np.flatnonzero(on[:int(lower[0]) if lower.size else k])
    if was_on.size and was_on[-1] + 1 < (int(lower[0]) if lower.size else k):
        j = int(was_on[-1]) + 1
        g['left_ground_time'], g['left_ground_phase'] = float(t[j]), phase_name(ph[j])
    lift = np.flatnonzero(ph == PHASE_LIFT)
    if lift.size:
        stop = int(np.flatnonzero(ph == PHASE_LOWER)[0]) if (ph == PHASE_LOWER).any() else k
        seg_on = np.flatnonzero(on[lift[0]:stop])
        j = int(lift[0]) + (int(seg_on[-1]) + 1 if seg_on.size else 0)
        if j < k and ph[j] == PHASE_LIFT and not on[j]:
            g['liftoff_time'] = float(t[j])
            pre = np.flatnonzero(ph == PHASE_PRETENSION)
            a = int(pre[0]) if pre.size else int(lift[0])
            d = np.hypot(lp[a:j + 1, 0] - lp[a, 0], lp[a:j + 1, 1] - lp[a, 1])
            g['liftoff_drag'] = _max(d)
    swing = swing_angle(data)
    g['lift_swing_max_deg'] = _max(swing[ph == PHASE_LIFT])

    # set-down
    j, v = _touchdown_speed(on, data.get('load_contact_events'), data['load_vel'][:, 2], ph,
                            (PHASE_LOWER, PHASE_RELEASE))
    g['touchdown_time'] = float(t[j]) if j is not None else float('nan')
    g['touchdown_speed'] = v
    sd = tuple(float(x) for x in mi.get('set_down', (0.0, 0.0, 0.0)))
    g['set_down'] = list(sd)
    rel = np.flatnonzero(ph == PHASE_RELEASE)
    end = int(rel[-1]) if rel.size and (rel[-1] + 1 < k) else k - 1
    g['set_down_error'] = float(math.hypot(lp[end, 0] - sd[0], lp[end, 1] - sd[1])) if k else float('nan')
    if k and has_rigid(data):                            # a rigid load: does it lie flat where it was set down?
        g['set_down_tilt_deg'] = float(tilt_deg(data['load_quat'][end:end + 1])[0])

    # landing
    uon = data.get('uav_on_ground', np.zeros((k, len(ids)), bool))
    g['uav_touchdown_time'], g['uav_landing_speed'] = {}, {}
    for n, i in enumerate(ids):
        ev = data['uav_contact_events'][:, n] if 'uav_contact_events' in data else None
        j, v = _touchdown_speed(uon[:, n], ev, data['uav_vel'][:, n, 2], ph, (PHASE_LAND,))
        g['uav_touchdown_time'][i] = float(t[j]) if j is not None else float('nan')
        g['uav_landing_speed'][i] = v
    speeds = list(g['uav_landing_speed'].values())
    g['uav_landing_speed_max'] = float(max(speeds)) if speeds and all(x == x for x in speeds) else float('nan')

    # TRANSPORT, as a run of its own
    if PHASE_TRANSPORT in win:
        t0, t1 = win[PHASE_TRANSPORT]
        last = tl[-1][1] == PHASE_TRANSPORT
        g['transport_window'] = [float(t0), float(t1)]
        part = slice_window(data, t0, None if last else t1)
        g['transport'] = run_metrics(part, t_settle=t_settle, trim=trim) if len(part['t']) else None
    else:
        g['transport_window'] = None
        g['transport'] = None

    # counters
    sl = data['slack_transitions']
    per = {}
    for n, (t0, p, _) in enumerate(tl):
        m = np.flatnonzero(ph == p)
        if not m.size:
            continue
        base = int(sl[m[0] - 1]) if m[0] > 0 else 0
        per[phase_name(p)] = int(sl[m[-1]]) - base
    g['slack_transitions'] = per
    g['contact_events'] = int(data['contact_events'][-1]) if 'contact_events' in data and k else 0
    g['load_contact_events'] = int(data['load_contact_events'][-1]) if 'load_contact_events' in data and k else 0
    g['max_constraint_residual'] = max(_max(data['max_residual']), _max(data['residual']))
    g['model_breaks'] = int(data['model_breaks'][-1]) if k else 0
    g['series'] = {'t': t, 'phase': ph, 'swing_deg': swing}
    return g

"""The metrics of losing a vehicle in flight, from the data dict of cpf_tools.bagmetrics."""
import numpy as np

from .series import (_segments, attached_tension, coordination_error, finite_max as _max,
                     finite_mean as _mean, finite_min as _min, load_gamma, load_path_error, phase_masks,
                     tension_spread)
from .targets import CRUISE_TRIM, SETTLE_AFTER_LOSS, SLACK_AFTER, T_SETTLE
from .timeline import STATE_FINISHED, STATE_RUNNING, fault_onsets, has_losses, in_team, losses


def fault_metrics(data, settle_after=SETTLE_AFTER_LOSS, t_settle=T_SETTLE, trim=CRUISE_TRIM, _base=None):
    """Metrics of losing a vehicle, from the bag alone; None for a run without a loss (no hook
    released). Times [s sim]; t_first / t_last: the first / last loss; T: the mission's
    transition_time [s]; 'after': from t_last + settle_after on (the survivors have settled).

    losses [{'uav', 't' [s], 'kind' ('release' | 'failsafe')}] (the function losses); loss_steps
    [step] the first state showing each released; lost [ids] in the order lost; faults [{'uav',
    't' [s], 'kind'}] when each UAV's fault
    code first became non-zero (an agent_dies precedes its failsafe release; fault_onsets);
    survivors [count] UAVs attached at the end; survivor_ids;
    agents_lost {survivor id: [ids]} the lost ids as each survivor's last status gives them;
    settle_after [s]; transition_time T [s]; transition_windows [[t_loss, t_loss + T]] per loss;
    transition_observed [[t0, t1]] the stretches in which a survivor's status reported a move in
    progress (transition < 1); released_tension_max [N] the largest tension of a released wire
    after its release (0: it holds nothing); attached_wires_final [count];
    load_path_error_before [m] max ||p_load - p_L(gamma_load)|| over [t_settle, t_first);
    load_path_error_peak [m] its max from t_first on; load_path_error_after [m] its max after;
    load_path_error_final [m]; slack_transitions_after_loss [count] the sim's counter from the
    last state before t_first to the end; slack_transitions_after_2s [count] (as compute_metrics);
    tension_spread_cruise_before / _after [1] max (max-min)/mean over the attached wires in the
    cruise phase (phase_masks) before t_first / after; tension_spread_accel_after [1];
    tension_peak_transition [N] max attached tension over [t_first, t_last + T + 2 s];
    tension_share_before [N] mean attached tension in cruise (after t_settle) before t_first;
    tension_share_after [N] the designed share of the N - 1 (evenly spread: all equal): the mean
    attached tension in cruise after; tension_peak_ratio [1] tension_peak_transition /
    tension_share_after; coordination_error_before [m] max over [t_settle, t_first);
    coordination_error_peak [m] from t_first on; coordination_error_after [m] (agents in the team);
    path_error_after [m] max over the survivors' statuses after; load_speed_after_min / _max [m/s]
    in cruise after; gamma_final [m] the survivors' mean gamma at the end; gamma_end [m] the
    mission's; completed (bool) the run's last state is the sim's last (finished), every survivor's
    last status is RUNNING or FINISHED and no survivor's command is stale at the end;
    rejected_faults [count] fault requests the sim refused; 'series' {'t', 'load_path_error' [m],
    'attached' (K,) count of attached wires, 'in_team' (K, N) bool}.
    A window with no sample gives NaN.
    """
    if not has_losses(data):
        return None
    t = data['t']
    if _base is None:
        tc, ec = coordination_error(data)
        lg = load_gamma(data)
        spread = tension_spread(data)
        masks = phase_masks(data, trim)
    else:
        tc, ec, lg, spread, masks = _base
    mission = data.get('mission') or {}
    lo = losses(data)
    t_first, t_last = lo[0]['t'], lo[-1]['t']
    tt = float(mission.get('transition_time', 0.0) or 0.0)
    t_after = t_last + settle_after
    rel_step = {int(i): int(data['step'][np.argmax(data['released'][:, j])])
                for j, i in enumerate(data['ids']) if data['released'][:, j].any()}
    f = {'losses': lo, 'loss_steps': [rel_step[x['uav']] for x in lo], 'lost': [x['uav'] for x in lo],
         'faults': fault_onsets(data)}
    att = data['attached']
    ids = [int(i) for i in data['ids']]
    surv = [i for j, i in enumerate(ids) if att[-1, j]]
    f['survivors'] = len(surv)
    f['survivor_ids'] = surv
    st = data.get('status') or {}
    f['agents_lost'] = {i: list(st[i]['lost']) for i in surv if i in st}
    f['settle_after'] = float(settle_after)
    f['transition_time'] = tt
    f['transition_windows'] = [[x['t'], x['t'] + tt] for x in lo]
    obs = np.zeros(len(t), bool)
    for i in surv:
        s = st.get(i)
        if s is not None and len(s['step']):
            k = np.searchsorted(s['step'], data['step'], side='right') - 1   # its last status so far
            obs |= (k >= 0) & (s['transition'][np.maximum(k, 0)] < 1.0)
    f['transition_observed'] = [[float(t[a]), float(t[b - 1])] for a, b in _segments(obs)]
    rel = np.where(~att, data['tension'], np.nan)
    f['released_tension_max'] = _max(rel) if (~att).any() else float('nan')
    f['attached_wires_final'] = int(att[-1].sum())

    lpe = load_path_error(data)
    before = (t >= t_settle) & (t < t_first)
    f['load_path_error_before'] = _max(lpe[before])
    f['load_path_error_peak'] = _max(lpe[t >= t_first])
    f['load_path_error_after'] = _max(lpe[t >= t_after])
    f['load_path_error_final'] = float(lpe[-1])

    sl = data['slack_transitions']
    pre = sl[t < t_first]
    f['slack_transitions_after_loss'] = int(sl[-1]) - (int(pre[-1]) if len(pre) else 0)
    pre2 = sl[t < SLACK_AFTER]
    f['slack_transitions_after_2s'] = int(sl[-1]) - (int(pre2[-1]) if len(pre2) else 0)

    cruise, accel = masks['cruise'], masks['accel']
    after = t >= t_after
    f['tension_spread_cruise_before'] = _max(spread[cruise & before])
    f['tension_spread_cruise_after'] = _max(spread[cruise & after])
    f['tension_spread_accel_after'] = _max(spread[accel & after])
    T = attached_tension(data)
    with np.errstate(invalid='ignore'):
        tmean = np.nanmean(T, axis=1) if T.size else np.zeros(0)
    f['tension_peak_transition'] = _max(T[(t >= t_first) & (t <= t_last + tt + 2.0)])
    f['tension_share_before'] = _mean(tmean[cruise & before])
    f['tension_share_after'] = _mean(tmean[cruise & after])
    share = f['tension_share_after']
    f['tension_peak_ratio'] = (f['tension_peak_transition'] / share
                               if share == share and share > 0 else float('nan'))

    f['coordination_error_before'] = _max(ec[(tc >= t_settle) & (tc < t_first)])
    f['coordination_error_peak'] = _max(ec[tc >= t_first])
    f['coordination_error_after'] = _max(ec[tc >= t_after])
    f['path_error_after'] = _max([_max(st[i]['path_error'][st[i]['t'] >= t_after]) for i in surv if i in st]) \
        if surv else float('nan')
    speed = np.linalg.norm(data['load_vel'], axis=1)
    f['load_speed_after_min'] = _min(speed[cruise & after])
    f['load_speed_after_max'] = _max(speed[cruise & after])

    f['gamma_final'] = _mean(lg[-1:])
    f['gamma_end'] = mission.get('gamma_end')
    finished = bool(data['finished'][-1]) if 'finished' in data else False
    states_ok = all(i in st and len(st[i]['state']) and int(st[i]['state'][-1]) in (STATE_RUNNING, STATE_FINISHED)
                    for i in surv)
    stale = any(bool(data['command_stale'][-1, j]) for j, i in enumerate(ids) if i in surv)
    f['completed'] = bool(finished and states_ok and not stale and len(surv) > 0)
    f['rejected_faults'] = int(data['rejected_faults'][-1]) if 'rejected_faults' in data else 0
    team = np.column_stack([in_team(data, i, data['step']) for i in ids])
    f['series'] = {'t': t, 'load_path_error': lpe, 'attached': att.sum(axis=1), 'in_team': team}
    return f

"""The metrics of a run in the air (the paper's run), from the data dict of cpf_tools.bagmetrics,
with those of losing a vehicle (cpf_tools.metrics_fault) when it lost one."""
import math

import numpy as np

from cpf_core.profile import SpeedProfile

from .metrics_fault import fault_metrics
from .series import (attached_tension, coordination_error, finite_max as _max, finite_mean as _mean,
                     finite_min as _min, load_gamma, phase_masks, tension_spread)
from .targets import CRUISE_TRIM, SETTLE_AFTER_LOSS, SLACK_AFTER, T_SETTLE
from .timeline import has_faults, has_losses, in_team

# the metrics that depend on wall-clock time (all others are equal for two lockstep runs)
WALL_CLOCK_KEYS = ('real_time_factor', 'wall_duration', 'agent_compute_time_max')


def run_metrics(data, t_settle=T_SETTLE, trim=CRUISE_TRIM, settle_after=SETTLE_AFTER_LOSS):
    """Scalar metrics of a run (keys below) plus 'series' (numpy arrays for the figures); the
    metrics of a mission from the ground and back are added by bagmetrics.compute_metrics.

    coordination_error_max (after t_settle) / _all / _final; path_error_max (after t_settle, max
    over UAVs) / _all, path_error_max_per_uav; load_speed_cruise_min/max/mean, cruise_window;
    tension_spread_cruise_max, tension_spread_accel_max (after t_settle), tension_spread_accel_max_all,
    tension_mean_cruise; wire_residual_max; slack_transitions, slack_transitions_after_2s,
    taut_changes; stale_commands, rejected_commands, saturated_commands; late_commands,
    paced_steps, model_breaks, command_latency (per UAV), command_age_max, agent_states_skipped,
    agent_compute_time_max; agent_stale_steps, agent_ignored_gammas; graph_swaps,
    graphs; load_speed_profile_error_max (after t_settle); real_time_factor, wall_duration and
    agent_compute_time_max (WALL_CLOCK_KEYS: the only keys that depend on wall-clock time).

    A run that lost a vehicle (a hook released, has_losses) also has 'fault': fault_metrics(data,
    settle_after) (its keys there). In a run whose team changed, the metrics above count only
    what is still in the team: the coordination error, the path error and the command age only
    the agents before they left it (team_exits), the tensions, their spread and the taut
    changes/fraction only the attached wires. A run without faults gives exactly the metrics it
    gave before the fault fields existed.
    """
    t = data['t']
    m = {'t_settle': float(t_settle), 'trim': float(trim), 'n_uavs': int(data['n_uavs']),
         'ids': [int(i) for i in data['ids']], 'steps': int(len(t)),
         't_start': float(t[0]), 't_end': float(t[-1]), 'dt': data['dt'], 'mode': data['mode']}
    m['mission'] = data['mission']['name'] if data.get('mission') else None

    # coordination
    tc, ec = coordination_error(data)
    after = tc >= t_settle
    m['coordination_error_max'] = _max(ec[after])
    m['coordination_error_max_all'] = _max(ec)
    m['coordination_error_final'] = float(ec[-1]) if ec.size else float('nan')

    # path following
    per = {}
    per_all = {}
    for i, s in (data.get('status') or {}).items():
        team = in_team(data, i, s['step'])
        per[int(i)] = _max(s['path_error'][(s['t'] >= t_settle) & team])
        per_all[int(i)] = _max(s['path_error'][team])
    m['path_error_max_per_uav'] = per
    m['path_error_max'] = _max(list(per.values())) if per else float('nan')
    m['path_error_max_all'] = _max(list(per_all.values())) if per_all else float('nan')

    # load speed and tensions by phase
    speed = np.linalg.norm(data['load_vel'], axis=1)
    masks = phase_masks(data, trim)
    cruise, accel = masks['cruise'], masks['accel']
    m['load_speed_cruise_min'] = _min(speed[cruise])
    m['load_speed_cruise_max'] = _max(speed[cruise])
    m['load_speed_cruise_mean'] = _mean(speed[cruise])
    m['cruise_samples'] = int(cruise.sum())
    m['cruise_window'] = [float(t[cruise][0]), float(t[cruise][-1])] if cruise.any() else None
    spread = tension_spread(data)
    m['tension_spread_cruise_max'] = _max(spread[cruise])
    m['tension_spread_accel_max'] = _max(spread[accel & (t >= t_settle)])
    m['tension_spread_accel_max_all'] = _max(spread[accel])
    m['accel_samples'] = int((accel & (t >= t_settle)).sum())
    tension = attached_tension(data)
    if tension is data['tension']:
        m['tension_mean_cruise'] = _mean(tension[cruise].mean(axis=1)) if cruise.any() else float('nan')
    else:
        m['tension_mean_cruise'] = _mean(np.nanmean(tension[cruise], axis=1)) if cruise.any() else float('nan')
    m['tension_max'] = _max(tension)
    if cruise.any():
        t0c, t1c = float(t[cruise][0]), float(t[cruise][-1])
        m['gamma_messages_per_s_cruise'] = {
            int(i): (float(np.count_nonzero((g['t'] >= t0c) & (g['t'] <= t1c))) / (t1c - t0c)
                     if t1c > t0c else float('nan')) for i, g in (data.get('gamma') or {}).items()}
    else:
        m['gamma_messages_per_s_cruise'] = {}
    lg = load_gamma(data)
    if data.get('mission') and data['mission']['phases']:
        v_ref = SpeedProfile(data['mission']['phases']).eval_array(lg)[0]
        m['load_speed_profile_error_max'] = _max(np.abs(speed - v_ref)[t >= t_settle])
    else:
        v_ref = np.full(len(t), np.nan)
        m['load_speed_profile_error_max'] = float('nan')
    m['load_speed_max'] = _max(speed)
    m['gamma_final'] = _mean(lg[-1:])
    m['gamma_end'] = data['mission']['gamma_end'] if data.get('mission') else None

    # wires and counters
    m['wire_residual_max'] = max(_max(data['max_residual']), _max(data['residual']))
    m['slack_transitions'] = int(data['slack_transitions'][-1])
    att = data.get('attached')
    if att is None or att.all():
        m['taut_changes'] = int(np.abs(np.diff(data['taut'].astype(int), axis=0)).sum())
        m['taut_fraction'] = float(data['taut'].mean())
    else:  # attached wires only: a release is no taut -> slack change
        both = att[1:] & att[:-1]
        m['taut_changes'] = int((np.abs(np.diff(data['taut'].astype(int), axis=0)) * both).sum())
        m['taut_fraction'] = float(data['taut'][att].mean())
    before = data['slack_transitions'][t < SLACK_AFTER]
    m['slack_transitions_after_2s'] = m['slack_transitions'] - (int(before[-1]) if len(before) else 0)
    for key in ('stale_commands', 'rejected_commands', 'saturated_commands', 'late_commands', 'paced_steps',
                'model_breaks'):
        m[key] = int(data[key][-1])
    m['command_latency'] = {int(i): int(x) for i, x in zip(data['ids'], data['command_latency'][-1])}
    if len(t) > 1 and has_faults(data):   # the UAVs in the team (a lost one's command ages for good)
        team = np.column_stack([in_team(data, i, data['step']) for i in data['ids']])
        m['command_age_max'] = int(np.where(team, data['command_age'], 0)[1:].max())
    else:
        m['command_age_max'] = int(data['command_age'][1:].max()) if len(t) > 1 else 0
    st = data.get('status') or {}
    m['agent_stale_steps'] = {int(i): int(s['stale_steps'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_ignored_gammas'] = {int(i): int(s['ignored_gammas'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_gammas_dropped'] = {int(i): int(s['gammas_dropped'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_states_skipped'] = {int(i): int(s['states_skipped'][-1]) for i, s in st.items() if len(s['step'])}
    m['agent_compute_time_max'] = {int(i): float(np.max(s['compute_time'])) for i, s in st.items()
                                   if len(s['step'])}
    m['agent_gammas_received'] = {int(i): int(s['gammas_received'][-1]) for i, s in st.items() if len(s['step'])}
    # gamma messages per second per agent, over the run and in cruise (from the bag's /uav<i>/gamma)
    span = float(t[-1] - t[0])
    gam = data.get('gamma') or {}
    m['gamma_messages_per_s'] = {int(i): (len(g['step']) / span if span > 0 else float('nan'))
                                 for i, g in gam.items()}

    # graphs
    graphs = data.get('graphs') or []
    # (data['graphs'] also has t_recv; it comes from wall-clock receive times, so it is left out
    # here: in lockstep two runs give identical metrics)
    m['graphs'] = [{'t': g['t'], 'revision': g['revision'], 'name': g['name'],
                    'edges': [list(e) for e in g['edges']]} for g in graphs]
    m['graph_swaps'] = max(0, len(graphs) - 1)

    # timing
    wall = (data['recv_ns'][-1] - data['recv_ns'][0]) * 1e-9
    m['wall_duration'] = float(wall)
    m['real_time_factor'] = float((t[-1] - t[0]) / wall) if wall > 0 else float('nan')

    m['series'] = {'t_coord': tc, 'coordination_error': ec, 't': t, 'load_speed': speed,
                   'load_speed_profile': v_ref, 'load_gamma': lg, 'tension_spread': spread,
                   'cruise': cruise, 'accel': accel, 'phase': masks['phase']}
    if has_losses(data):
        m['fault'] = fault_metrics(data, settle_after=settle_after, t_settle=t_settle, trim=trim,
                                   _base=(tc, ec, lg, spread, masks))
    return m


def to_jsonable(obj):
    """Metrics without the numpy series; NaN/inf become None; numpy scalars become Python."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items() if k != 'series'}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj

"""Time series and metrics of a recorded run, from the bag alone.

The bag is read with ``rosbags.highlevel.AnyReader``; message types come from the definitions
embedded in the bag, so neither cpf_msgs nor rclpy is needed (numpy, rosbags and the pure
``cpf_core.profile``).

    bagmetrics BAG [--settle S] [--trim S] [--settle-after S] [--json FILE]
    (or: ros2 run cpf_tools bagmetrics BAG)

As a module::

    from cpf_tools import bagmetrics
    data = bagmetrics.load_bag('runs/paper/bag')
    m = bagmetrics.compute_metrics(data)           # scalars + m['series'] (numpy arrays)
    bagmetrics.to_jsonable(m)                      # without the series, NaN -> None
    m.get('fault')                                 # a run that lost a vehicle: fault_metrics(data)
    m.get('ground')                                # a mission from the ground and back: ground_metrics(data)
    bagmetrics.ground_acceptance_table(m)          # its targets (targets.GROUND) and TRANSPORT's issue-6 bounds
    bagmetrics.phase_timeline(data)                # [(t_start, phase, reason)] from the agents' statuses
    bagmetrics.phase_check(data)                   # ... and whether every agent agrees (who does not)
    bagmetrics.slice_window(data, t0, t1)          # a window as a run of its own (time from t0, counters too)
    bagmetrics.losses(data)                        # [{'uav', 't', 'kind'}] hooks released

``load_bag`` returns a dict of numpy arrays; K state samples (one per physics step, repeated
steps dropped), N UAVs (ids ordered as in the state):

- ``t`` (K,) sim time [s] from /cpf/state header stamps; ``step`` (K,); ``dt``; ``ids`` (N,)
- ``uav_pos``, ``uav_vel``, ``cable_force``, ``commanded_force`` (K, N, 3) [ned];
  ``tension``, ``residual``, ``thrust`` (K, N); ``taut``, ``command_stale``, ``command_saturated`` (K, N) bool
- ``load_pos``, ``load_vel``, ``load_acc`` (K, 3); ``max_residual``, ``slack_transitions``,
  ``rejected_commands``, ``saturated_commands``, ``stale_commands`` (K,); ``recv_ns`` (K,) bag time
- losing a vehicle: ``fault`` (K, N) uint8 (UavState.FAULT_*: 0 none, 1 release, 2 agent_dies,
  3 failsafe), ``released`` (K, N) bool (its hook has released: the wire holds nothing),
  ``released_at`` (K, N) [s sim] (-1 while attached), ``attached`` (K, N) bool (= not released);
  ``rejected_faults`` (K,) [count]; ``finished`` (K,) bool (the sim's last state of the run).
  A bag recorded before these fields existed reads as: no fault, attached, -1, 0, False.
- ground contact (scenario ground:): ``uav_on_ground`` (K, N) bool, ``uav_normal_force`` (K, N) [N],
  ``uav_contact_events`` (K, N) [count]; ``load_on_ground``, ``load_sliding`` (K,) bool,
  ``load_normal_force`` (K,) [N], ``load_friction`` (K, 3) [N, ned], ``load_contact_events`` (K,);
  ``contact_events`` (K,) [count] every body's, the sim's total. An older bag: False / 0.
- outside forces: ``uav_push`` (K, N, 3), ``load_push`` (K, 3) [N, ned] the pushes (scenario
  disturbance:); ``uav_wind`` (K, N, 3), ``load_wind`` (K, 3) [m/s, ned] the air's velocity at each
  body and ``uav_drag`` (K, N, 3), ``load_drag`` (K, 3) [N, ned] its force on it (scenario wind:;
  calm air: no wind, the UAVs' -D v, none on the load). An older bag: 0.
- a rigid load (load.kind: rigid; docs/rigid_load.md): ``load_quat`` (K, 4) its attitude body(FRD)
  -> ned (x, y, z, w), ``load_rate`` (K, 3) its body rates [rad/s]. A point mass, or an older bag:
  the identity and 0.
- ``gamma``: {id: {'step', 't', 'gamma', 'gamma_dot'}} from /uav<i>/gamma, by step
- ``status``: {id: {'step', 't', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps',
  'ignored_gammas', 'state' (AgentStatus.STATE_*, 3 = left the team), 'transition' (0..1, 1 when
  no move to a re-planned formation is in progress), ..., 'phase' (int, AgentStatus.PHASE_*),
  'phase_time' [s in the phase], 'phase_reason' (a list of str, one per status), 'lost' (a list:
  the ids lost, as in the agent's last status)}} from /uav<i>/status (an older bag: TRANSPORT, 0, '')
- ``mission``: None or {'name', 'revision', 'phases' [(g_a, g_b, v_a, v_b)], 'gamma_end', 'path',
  'formation', 'transition_time' [s] (0 in an older bag), 'lost', 'ground' (bool), 'ground_height'
  [m], 'ground_friction', the phase settings (MISSION_PHASE_KEYS, [s], [m], [m/s]), 'set_down'
  (x, y, z) [m, ned], ...} (the last /cpf/mission; an older bag: no ground, zeros);
  ``load_path(data['mission'])`` rebuilds its load path p_L(s) (cpf_core.paths)
- ``graphs``: [{'t', 't_recv', 'revision', 'name', 'ids', 'edges', 'algebraic_connectivity'}],
  one per distinct revision of /cpf/comm_graph (``t`` header stamp, ``t_recv`` the sim time at
  which the recorder received it)
- ``topics``: {topic: (msgtype, count)}

This module is the front of the bag tools; each part lives in a module of its own:

- ``cpf_tools.bag_read``: the bag into the data dict (load_bag, BagError, the mission dict, its
  load path);
- ``cpf_tools.timeline``: who was in the team when (losses, faults) and the phases of the team;
- ``cpf_tools.series``: the derived series (gamma matrix, coordination error, load gamma, load path
  error, tension spread, phase masks, swing) and slice_window;
- ``cpf_tools.metrics_run``, ``metrics_fault``, ``metrics_ground``, ``metrics_wind``: the metrics
  per feature (a run in the air, losing a vehicle, from the ground and back, in wind);
- ``cpf_tools.targets``: every target table and the one ``check(metrics, table)``.
"""
import argparse
import json
import sys
from pathlib import Path

from cpf_core.faults import FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_NONE, FAULT_RELEASE  # UavState.FAULT_*
from cpf_core.phases import (DONE as PHASE_DONE, HOLD as PHASE_HOLD, LAND as PHASE_LAND,  # AgentStatus.PHASE_*
                             LIFT as PHASE_LIFT, LOWER as PHASE_LOWER, PHASE_NAMES, PRETENSION as PHASE_PRETENSION,
                             RELEASE as PHASE_RELEASE, TAKEOFF as PHASE_TAKEOFF, TRANSPORT as PHASE_TRANSPORT)

from . import targets
from .bag_read import MISSION_PHASE_KEYS, BagError, load_bag, load_path, load_path_spec
from .metrics_fault import fault_metrics
from .metrics_ground import ground_metrics, hover_shares
from .metrics_rigid import has_rigid, rigid_metrics
from .metrics_run import WALL_CLOCK_KEYS, run_metrics, to_jsonable
from .metrics_wind import has_wind, wind_metrics
from .series import (_segments, attached_tension, coordination_error, gamma_matrix, load_gamma,
                     load_path_error, phase_index, phase_masks, slice_window, swing_angle, tension_spread)
from .targets import FAULT_TENSION_BOUND
from .timeline import (FAULT_KINDS, STATE_FINISHED, STATE_LEFT_TEAM, STATE_RUNNING, agent_timelines,
                       fault_onsets, has_faults, has_ground, has_losses, in_team, losses, phase_check, phase_name,
                       phase_series, phase_timeline, phase_windows, team_exits)


# the names other code uses (tests/test_bagmetrics.py::test_the_facade_keeps_every_name_in_use)
__all__ = [
    'ACCEPTANCE', 'BagError', 'FAULT_AGENT_DIES', 'FAULT_FAILSAFE', 'FAULT_KINDS', 'FAULT_NONE', 'FAULT_RELEASE',
    'FAULT_TENSION_BOUND', 'GROUND_TARGETS', 'MISSION_PHASE_KEYS', 'PHASE_DONE', 'PHASE_HOLD', 'PHASE_LAND',
    'PHASE_LIFT', 'PHASE_LOWER', 'PHASE_NAMES', 'PHASE_PRETENSION', 'PHASE_RELEASE', 'PHASE_TAKEOFF',
    'PHASE_TRANSPORT', 'STATE_FINISHED', 'STATE_LEFT_TEAM', 'STATE_RUNNING', 'WALL_CLOCK_KEYS', '_segments',
    'acceptance_table', 'agent_timelines', 'attached_tension', 'check_acceptance', 'compute_metrics',
    'coordination_error', 'fault_metrics', 'fault_onsets', 'gamma_matrix', 'ground_acceptance_table',
    'ground_metrics', 'has_faults', 'has_ground', 'has_losses', 'has_wind', 'hover_shares', 'in_team', 'load_bag',
    'load_gamma', 'load_path', 'load_path_error', 'load_path_spec', 'losses', 'main', 'phase_check',
    'phase_index', 'phase_masks', 'phase_name', 'phase_series', 'phase_timeline', 'phase_windows',
    'run_metrics', 'slice_window', 'swing_angle', 'team_exits', 'tension_spread', 'to_jsonable', 'wind_metrics']


def compute_metrics(data, t_settle=targets.T_SETTLE, trim=targets.CRUISE_TRIM, settle_after=targets.SETTLE_AFTER_LOSS):
    """The metrics of a run: run_metrics (its keys there; with 'fault', fault_metrics, after a loss),
    for a run in air (has_wind) 'wind': metrics_wind.wind_metrics, and for a mission from the
    ground and back (has_ground), 'ground': ground_metrics; with a rigid-body load (has_rigid),
    'rigid': metrics_rigid.rigid_metrics."""
    m = run_metrics(data, t_settle, trim, settle_after)
    if has_wind(data):
        m['wind'] = wind_metrics(data, trim)
    if has_ground(data):
        m['ground'] = ground_metrics(data, t_settle=t_settle, trim=trim)
    if has_rigid(data):
        m['rigid'] = rigid_metrics(data, trim)
    return m


# ------------------------------------------------------------------ the targets, as the table writers want them
# {key: (op, bound, description)} of targets.PAPER, the issue-6 bounds (README.md, "The paper's scenario")
ACCEPTANCE = {t.key: (t.op, t.bound, t.description) for t in targets.PAPER}
# (key of ground_metrics, op, bound, description): targets.GROUND (issue 22)
GROUND_TARGETS = targets.GROUND


def acceptance_table(metrics):
    """[(key, value, op, bound, ok, description)] for every issue-6 bound (targets.PAPER; NaN/None fails)."""
    return targets.rows(metrics, targets.PAPER)


def check_acceptance(metrics):
    """The failed issue-6 bounds as [(key, value, op, bound, description)]; empty when all pass."""
    return [(k, v, op, b, d) for k, v, op, b, ok, d in acceptance_table(metrics) if not ok]


def ground_acceptance_table(metrics, transport=True):
    """[(key, value, op, bound, ok, description)] for every target of targets.GROUND (a rigid box's
    mission, whose metrics have ``set_down_tilt_deg``: targets.GROUND_BOX) (NaN/None fails) and, with transport, every issue-6 bound of TRANSPORT (key 'transport.<key>', acceptance_table of
    metrics['transport']). metrics: ground_metrics(data) or compute_metrics(data) (its 'ground');
    [] for a mission without a ground."""
    g = metrics if 'snatch_ratio' in metrics else metrics.get('ground')
    if not g:
        return []
    out = targets.rows(g, targets.GROUND_BOX if 'set_down_tilt_deg' in g else targets.GROUND)
    if transport:
        tm = g.get('transport')
        if tm:
            out += [(f'transport.{k}', v, op, b, ok, f'TRANSPORT: {d}') for k, v, op, b, ok, d in acceptance_table(tm)]
        else:
            out += [(f'transport.{t.key}', float('nan'), t.op, t.bound, False,
                     f'TRANSPORT: {t.description} (no TRANSPORT)') for t in targets.PAPER]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog='bagmetrics', description='Metrics of a recorded run, from the bag alone.')
    ap.add_argument('bag', help='rosbag2 directory')
    ap.add_argument('--settle', type=float, default=targets.T_SETTLE, metavar='S',
                    help=f't_settle [s] (default {targets.T_SETTLE:g})')
    ap.add_argument('--trim', type=float, default=targets.CRUISE_TRIM, metavar='S',
                    help=f'cruise trim at both ends [s] (default {targets.CRUISE_TRIM:g})')
    ap.add_argument('--settle-after', type=float, default=targets.SETTLE_AFTER_LOSS, metavar='S',
                    help='after a loss: the fault metrics "after" count from the last loss + S [s] '
                         f'(default {targets.SETTLE_AFTER_LOSS:g})')
    ap.add_argument('--json', metavar='FILE', help='also write the metrics to FILE')
    a = ap.parse_args(argv)
    try:
        data = load_bag(a.bag)
    except BagError as exc:
        print(f'[bagmetrics] ERROR: {exc}', file=sys.stderr)
        return 2
    m = to_jsonable(compute_metrics(data, a.settle, a.trim, a.settle_after))
    text = json.dumps(m, indent=2, ensure_ascii=False)
    print(text)
    if a.json:
        Path(a.json).write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""From the ground and back: the issue-22 cases, each a whole mission recorded from the real system.

    python analysis/pickup_runs.py [--cases three,ring6,three_tilt,ring6_tilt,box] [--out analysis/results] [--keep DIR]

Runs ``scripts/launch.sh --config config/pickup.yaml --compose-agents --record`` for each case
(lockstep; ``ring6`` adds ``--uavs 6``: the rescaled team in a ring; ``box`` flies
config/pickup_box.yaml instead, issue 32's rigid box on four, judged by targets.GROUND_BOX: the
box set down flat, and not the whole mission's peak), reads each bag with
cpf_tools.bagmetrics (``compute_metrics(...)['ground']``: nothing but the bag) and draws its
``phases`` figure (cpf_tools.plot). Writes ``pickup_runs.json``, ``pickup_runs.md``
(its table) and ``pickup_<case>.png`` to --out; progress on stderr, and the
table into docs/pickup.md (block ``pickup_runs``; ``--tables-only`` does only that, from the committed
pickup_runs.json, running nothing). Use a ROS_DOMAIN_ID of your own.
About 4 minutes on the project's 2-core machine.

The targets (issue 22; bagmetrics.GROUND_TARGETS): peak tension from PRETENSION to the end of LIFT
<= 1.3 x the wire's designed share at hover; the load drags < 5 cm before lift-off; its swing in
LIFT < 5 deg; it touches down at < 0.3 m/s within 0.2 m of the set-down point; the UAVs land at
< 0.5 m/s; TRANSPORT meets the issue-6 bounds (N = 3) or the issue-14 bounds (N = 6).
"""
from __future__ import annotations

import os
import sys

CASES = {   # name: (launch.sh options, label)
    'three': (['--config', 'config/pickup.yaml'], 'N = 3 (the paper\'s team)'),
    'ring6': (['--config', 'config/pickup.yaml', '--uavs', '6'], 'N = 6, ring'),
    'three_tilt': (['--config', 'config/pickup.yaml', '--law', 'tilt'], 'N = 3, the tilt law (`--law tilt`)'),
    'ring6_tilt': (['--config', 'config/pickup.yaml', '--uavs', '6', '--law', 'tilt'], 'N = 6, ring, the tilt law'),
    'box': (['--config', 'config/pickup_box.yaml'], 'N = 4, a rigid box (`config/pickup_box.yaml`, issue 32)'),
}
ISSUE14 = (('tension_spread_cruise_max', 0.02), ('tension_spread_accel_max', 0.05))


def run_case(name: str, work: str) -> dict:
    from cpf_tools.analysis_runs import record
    from cpf_tools import bagmetrics
    extra, _ = CASES[name]
    m, fig, wall = record(name, work, extra)
    g = m['ground']
    tr = g['transport']
    if int(m['n_uavs']) == 3:
        transport_ok = not bagmetrics.check_acceptance(tr)
        transport_text = 'issue-6 bounds hold' if transport_ok else 'issue-6 bounds missed: ' + ', '.join(
            k for k, *_ in bagmetrics.check_acceptance(tr))
    else:
        transport_ok = all((tr.get(k) if tr.get(k) is not None else 1.0) < b for k, b in ISSUE14) \
            and tr.get('slack_transitions_after_2s') == 0
        transport_text = (f'spread {100 * tr["tension_spread_cruise_max"]:.2f} % cruise, '
                          f'{100 * tr["tension_spread_accel_max"]:.2f} % accel., '
                          f'{tr["slack_transitions_after_2s"]} slack after 2 s')
    targets = {row[0]: bool(row[4]) for row in bagmetrics.ground_acceptance_table(g, transport=False)}
    out = {'case': name, 'wall_s': wall, 'n': int(m['n_uavs']),
           'real_time_factor': m['real_time_factor'],
           'ground': {k: v for k, v in bagmetrics.to_jsonable(g).items() if k != 'transport'},
           'transport': {k: bagmetrics.to_jsonable(tr.get(k)) for k in (
               'coordination_error_max', 'path_error_max', 'load_speed_cruise_min', 'load_speed_cruise_max',
               'tension_spread_cruise_max', 'tension_spread_accel_max', 'slack_transitions_after_2s')},
           'transport_text': transport_text, 'targets': targets,
           'ok': transport_ok and all(targets.values()), 'figure': os.path.join(fig, 'phases.png')}
    return out


def table(results: list) -> str:
    rows = ['| case | snatch: peak / hover share | whole mission: peak / hover share | drag before lift-off | swing in LIFT | touchdown | '
            'set-down error | set down flat (a box) | UAVs land at | TRANSPORT | slack transitions (PRETENSION, LOWER, '
            'RELEASE; TRANSPORT) | ground contacts | mission |',
            '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in results:
        g = r['ground']
        sl = g['slack_transitions']
        mission = 'ends landed (DONE)' if g['final_phase'] == 'DONE' else f'{g["final_phase"]}: {g["hold_reason"]}'
        peak = f'{g["peak_ratio"]:.3f}' if 'peak_ratio' in g else '–'
        flat = f'{g["set_down_tilt_deg"]:.2f}°' if 'set_down_tilt_deg' in g else '–'
        rows.append(f'| {CASES[r["case"]][1]} | {g["snatch_ratio"]:.3f} | {peak} | {1000 * g["liftoff_drag"]:.2g} mm | '
                    f'{g["lift_swing_max_deg"]:.2f}° | {g["touchdown_speed"]:.3f} m/s | '
                    f'{1000 * g["set_down_error"]:.2g} mm | {flat} | {g["uav_landing_speed_max"]:.2g} m/s | '
                    f'{r["transport_text"]} | {sl.get("PRETENSION", 0)}, {sl.get("LOWER", 0)}, '
                    f'{sl.get("RELEASE", 0)}; {sl.get("TRANSPORT", 0)} | {g["contact_events"]} | {mission} |')
    return '\n'.join(rows)


def blocks(path=None) -> dict:
    """The docs' block ``pickup_runs`` from the committed results (or ``path``): nothing is run."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('pickup_runs', table, path)


def main(argv=None) -> int:
    from cpf_tools.analysis_runs import main as run_main
    return run_main(argv, name='pickup_runs', doc=__doc__, cases=CASES, run_case=run_case, table=table,
                    title='# From the ground and back: the issue-22 cases (commit {commit}, {date})',
                    intro='Each row is one whole mission of config/pickup.yaml (117 s: the paper\'s circle from a load '
                          'on the ground to the load set down and the UAVs landed), lockstep, recorded with '
                          '`scripts/launch.sh --config config/pickup.yaml --compose-agents --record` and measured from '
                          'its bag alone (cpf_tools.bagmetrics ground metrics); `python analysis/pickup_runs.py` makes '
                          'them.',
                    verdict=lambda r: 'all targets hold' if r['ok'] else str(r['targets']))


if __name__ == '__main__':
    sys.exit(main())

"""Losing a vehicle in flight: the issue-21 cases, each a whole mission recorded from the real system.

    python analysis/fault_runs.py [--cases ring6,complete4,ring12,three,three_tilt,ring6_realtime] [--out analysis/results]

Runs ``scripts/launch.sh --config config/fault_<case>.yaml --compose-agents --record`` for each
case (lockstep, and the ring of 6 again in realtime), reads each bag with cpf_tools.bagmetrics
(``compute_metrics(...)['fault']``, the fault metrics: nothing but the bag), and draws its
``fault`` figure (cpf_tools.plot). Writes ``fault_runs.json``, ``fault_runs.md``
(its table) and ``fault_<case>.png`` to --out; progress on stderr, and the
table into docs/faults.md (block ``fault_runs``; ``--tables-only`` does only that, from the committed
fault_runs.json, running nothing). Use a ROS_DOMAIN_ID of your own.
About 10 minutes on the project's 2-core machine.

The bounds checked (issue 21, and the one this project states for the tensions): load path error
peak < 0.5 m and < 0.05 m from 10 s after the last loss; no slack transition; tension spread in
cruise from 10 s after < 2 %; the mission completes with the survivors; no wire above
bagmetrics.FAULT_TENSION_BOUND times its designed N - 1 share during the move.
"""
from __future__ import annotations

import os
import sys

CASES = {   # name: (config, extra launch.sh options, what the issue asks)
    'ring6': ('fault_ring6', [], 'N = 6 ring, UAV 3 `release` at 20 s'),
    'complete4': ('fault_complete4', [], 'N = 4 complete, UAV 2 `agent_dies` at 20 s'),
    'ring12': ('fault_ring12', [], 'N = 12 ring, UAVs 4 and 9 `release` at 15 s and 25 s'),
    'three': ('fault_three', [], 'N = 3 complete, UAV 1 `release` at 20 s'),
    'three_tilt': ('fault_three', ['--law', 'tilt'], 'N = 3 complete, UAV 1 `release` at 20 s, the tilt law (the pair\'s law after it)'),
    'ring6_realtime': ('fault_ring6', ['--realtime'], 'N = 6 ring, UAV 3 `release` at 20 s, **realtime**'),
}


def run_case(name: str, work: str) -> dict:
    from cpf_tools.analysis_runs import record
    from cpf_tools import bagmetrics
    cfg, extra, _ = CASES[name]
    m, fig, wall = record(name, work, ['--config', f'config/{cfg}.yaml', *extra])
    f = bagmetrics.to_jsonable(m['fault'])
    f.pop('series', None)
    out = {'case': name, 'wall_s': wall, 'n': int(m['n_uavs']),
           'real_time_factor': m['real_time_factor'], 'paced_steps': m['paced_steps'],
           'slack_transitions': m['slack_transitions'], 'wire_residual_max': m['wire_residual_max'],
           'model_breaks': m['model_breaks'], 'fault': f, 'figure': os.path.join(fig, 'fault.png')}
    out['ok'] = verdict(out)
    return out


def verdict(r: dict) -> dict:
    from cpf_tools.bagmetrics import FAULT_TENSION_BOUND as TENSION_BOUND
    f = r['fault']
    return {'peak < 0.5 m': f['load_path_error_peak'] < 0.5, 'after < 0.05 m': f['load_path_error_after'] < 0.05,
            'no slack': r['slack_transitions'] == 0,
            'spread < 2 %': (f['tension_spread_cruise_after'] or 1.0) < 0.02,
            'completes': bool(f['completed']), f'tension < {TENSION_BOUND} share': f['tension_peak_ratio'] < TENSION_BOUND}


def table(results: list) -> str:
    rows = ['| case | load path error, peak | from 10 s after the last loss | slack transitions | cruise tension '
            'spread from 10 s after | peak tension in the move / designed N − 1 share | coordination error after | '
            'mission | bounds |',
            '|---|---|---|---|---|---|---|---|---|']
    for r in results:
        f = r['fault']
        bad = [k for k, ok in r['ok'].items() if not ok]
        mission = (f'completes with {f["survivors"]}' if f['completed'] else f'does not complete ({f["survivors"]} left)')
        rt = f' (RTF {r["real_time_factor"]:.2f}, {r["paced_steps"]} paced steps)' if r['case'].endswith('realtime') else ''
        rows.append(f'| {CASES[r["case"]][2]}{rt} | {f["load_path_error_peak"]:.3f} m | '
                    f'{f["load_path_error_after"]:.4f} m | {r["slack_transitions"]} | '
                    f'{100 * f["tension_spread_cruise_after"]:.2f} % | {f["tension_peak_transition"]:.2f} N / '
                    f'{f["tension_share_after"]:.2f} N = {f["tension_peak_ratio"]:.2f} | '
                    f'{f["coordination_error_after"]:.1e} m | {mission} | '
                    f'{"all hold" if not bad else "missed: " + ", ".join(bad)} |')
    return '\n'.join(rows)


def blocks(path=None) -> dict:
    """The docs' block ``fault_runs`` from the committed results (or ``path``): nothing is run."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('fault_runs', table, path)


def main(argv=None) -> int:
    from cpf_tools.analysis_runs import main as run_main
    return run_main(argv, name='fault_runs', doc=__doc__, cases=CASES, run_case=run_case, table=table,
                    title='# Losing a vehicle: the issue-21 cases (commit {commit}, {date})',
                    intro='Each row is one whole mission (73 s: three laps of the paper\'s circle, cruising at 3 m/s '
                          'from 12 s to 47 s), lockstep unless marked, recorded with `scripts/launch.sh --config '
                          'config/fault_<case>.yaml --compose-agents --record` and measured from its bag alone '
                          '(cpf_tools.bagmetrics fault metrics); `python analysis/fault_runs.py` makes them. The load '
                          'path error is the load\'s distance from the load path at the survivors\' mean gamma.',
                    verdict=lambda r: str(r['ok']))


if __name__ == '__main__':
    sys.exit(main())

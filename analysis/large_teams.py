"""Larger teams (issue 14), N = 3, 6, 12 on a complete graph and a ring: whole missions of the real system.

    python analysis/large_teams.py [--cases complete3,ring6,complete6,ring12,complete12] [--out analysis/results]

Runs ``scripts/launch.sh --compose-agents --record`` with config/paper.yaml (lockstep, 45 s: the
whole mission, the default ``comm:``: event-triggered gamma, 1 mm threshold) for each case:
``complete3`` is the paper's team as it is (gamma_0 = 0, 0.5, 1.0 m), the others add ``--uavs N
--graph G`` (the rescaled team, gamma_0 = 0, 0.25, 0, ... m). Reads each bag with
cpf_tools.bagmetrics (``compute_metrics``: nothing but the bag) and draws its figures
(cpf_tools.plot). Writes ``large_teams.json``, ``large_teams.md`` (its table) and
``large_<case>.png`` (the tensions) to --out; progress on stderr, and the table into
docs/large_teams.md (block ``large_teams``; ``--tables-only`` does only that, from the committed
large_teams.json, running nothing). Use a ROS_DOMAIN_ID of your own.
About 6.5 minutes on the project's 2-core machine (the rings and complete graphs of 12 about 1m45 each).

The bounds checked: the tensions of larger teams (cpf_tools.targets.LARGE_TEAM: spread in cruise
and in acceleration, no slack after 2 s, the wire residual), coordination and path following
(targets.COORDINATED) and the mean cruise tension within targets.TENSION_SHARE_REL of its analytic
share m_l |g e3 - a| / (N sin mu) (targets.tension_share; paper_run.analytic_tension).
"""
from __future__ import annotations

import os
import sys

CASES = {   # name: (N, graph, extra launch.sh options)
    'complete3': (3, 'complete', []),
    'ring6': (6, 'ring', ['--uavs', '6', '--graph', 'ring']),
    'complete6': (6, 'complete', ['--uavs', '6', '--graph', 'complete']),
    'ring12': (12, 'ring', ['--uavs', '12', '--graph', 'ring']),
    'complete12': (12, 'complete', ['--uavs', '12', '--graph', 'complete']),
}

TITLE = '# Larger teams: N = 3, 6, 12, complete and ring (commit {commit}, {date})'
INTRO = ('Each row is one whole mission of config/paper.yaml (45 s), lockstep, with the default '
         '`comm:` (event-triggered γ, 1 mm threshold), recorded with `scripts/launch.sh [--uavs N '
         '--graph G] --compose-agents --record` and measured from its bag alone '
         '(cpf_tools.bagmetrics.compute_metrics); `python analysis/large_teams.py` makes them. '
         'N = 3 is the paper\'s team (γ₀ = 0, 0.5, 1.0 m), N = 6 and 12 the rescaled teams '
         '(γ₀ = 0, 0.25, 0, … m).')


def _paper_run():
    """analysis/paper_run.py, the sibling whose measurements these are (by path: also when this
    script is loaded by a test, not run from its directory)."""
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/paper_run.py')


def run_case(name: str, work: str) -> dict:
    pr = _paper_run()
    CONFIG, measure = pr.CONFIG, pr.measure
    n, graph, extra = CASES[name]
    out, fig = measure(name, work, ['--config', CONFIG, *extra])
    if out['n'] != n or out['graph'] != graph:
        raise RuntimeError(f'{name}: the bag has N = {out["n"]} on {out["graph"]}, not N = {n} on {graph}')
    out['missed'] = missed(out)
    out['figure'] = os.path.join(fig, 'tension.png')
    return out


def targets_of(r: dict) -> tuple:
    from cpf_tools import targets
    return targets.merge(targets.COORDINATED, targets.LARGE_TEAM,
                         targets.tension_share(r['tension_analytic']['value']))


def missed(r: dict) -> list:
    """The targets the result misses, one line each (targets.check on its metrics); [] if all hold."""
    from cpf_tools import targets
    return targets.check(r['metrics'], targets_of(r))


def verdict(r: dict) -> str:
    bad = missed(r)
    return 'every bound holds' if not bad else 'missed: ' + '; '.join(bad)


def table(results: list) -> str:
    from cpf_tools import targets
    _num, sci = _paper_run()._num, _paper_run().sci
    rows = ['| N | graph | spread cruise (max) | spread accel/decel (max) | slack after 2 s (all) | '
            'T̄ cruise / formula | coordination err. after 5 s | path err. after 5 s |',
            '|---|---|---|---|---|---|---|---|']
    for r in results:
        m = r['metrics']
        rows.append(f'| {r["n"]} | {r["graph"]} | {100 * m["tension_spread_cruise_max"]:.2f} % | '
                    f'{100 * m["tension_spread_accel_max"]:.1f} % | '
                    f'{m["slack_transitions_after_2s"]} ({m["slack_transitions"]}) | '
                    f'{m["tension_mean_cruise"]:.4f} / {r["tension_analytic"]["value"]:.4f} N | '
                    f'{sci(m["coordination_error_max"])} m | {1000 * m["path_error_max"]:.1f} mm |')
    bad = [f'N = {r["n"]} {r["graph"]}: ' + ', '.join(line.split(' ')[0] for line in r['missed'])
           for r in results if r['missed']]
    return '\n'.join(rows) + '\n\n' + (
        'Every run meets ' if not bad else 'Missed: ' + '; '.join(bad) + '. The bounds: ') + (
        f'cruise spread {targets.SPREAD_CRUISE.op} {100 * targets.SPREAD_CRUISE.bound:g} %, '
        f'accel/decel spread {targets.SPREAD_ACCEL.op} {100 * targets.SPREAD_ACCEL.bound:g} %, no slack after '
        f'{targets.SLACK_AFTER:g} s, coordination error {targets.COORDINATION.op} {targets.COORDINATION.bound:g} m, '
        f'path error {targets.PATH_ERROR.op} {targets.PATH_ERROR.bound:g} m, wire residual '
        f'{targets.RESIDUAL.op} {_num(targets.RESIDUAL.bound)} m, T̄ within {targets.TENSION_SHARE_REL:.0%} of the formula '
        '(cpf_tools.targets: LARGE_TEAM, COORDINATED, tension_share).')


def blocks(path=None) -> dict:
    """The docs' block ``large_teams`` from the committed results (or ``path``): nothing is run."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('large_teams', table, path)



def main(argv=None) -> int:
    from cpf_tools.analysis_runs import main as run_main
    return run_main(argv, name='large_teams', doc=__doc__, cases=CASES, run_case=run_case, table=table, title=TITLE,
                    intro=INTRO, verdict=verdict)


if __name__ == '__main__':
    sys.exit(main())

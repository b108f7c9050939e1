"""The tilt law with and without its shift (issue 30, load_control.shift_kp and shift_kd): each UAV's
reference moved by the load's error, s = -fade (shift_kp e_f + shift_kd de/dt) with e_f the error less
its slow part, beside the tilt.

    python analysis/load_shift.py [--workers 2 | --scheduler ADDRESS] [--out analysis/results]
                                  [--tables-only]

analysis/tension_yield.py's cases (load_law_runs' but the strong wind) are flown by each law of
LAWS: the tilt law as paper.yaml has it (no shift), the shift added with paper.yaml's integral, and
the shift with the integral SHIFT_KI that its phase margin allows (the gains of config/load_shift.yaml;
docs/load_control.md, "The shift"), with perfect sensing (wind seed 1) and, but for the middle one, with config/sensors.yaml's
sensors for seeds 1 to SEEDS (the seed of the sensors and of the wind; a real row is the worst seed
of each figure). The paper's law flies the calm case, whose bound it is. Each run is measured as in
load_law_runs and judged against the issue's row as in tension_yield (cpf_tools.targets), with the
load's error split along, across and down the track (split). Writes ``load_shift.json`` and ``.md``
to --out, and the tables into docs/load_control.md (blocks ``load_shift`` and ``load_shift_split``;
--tables-only does only that). About 11 minutes on 2 cores.
"""
from __future__ import annotations

import os
import sys


def _gains() -> dict:
    """config/load_shift.yaml's load_control: section, the one place the shift's gains are written."""
    import yaml
    with open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
                           'load_shift.yaml')) as f:
        return yaml.safe_load(f)['load_control']


_GAINS = _gains()
SHIFT_KP, SHIFT_KD, SHIFT_KI = (float(_GAINS[k]) for k in ('shift_kp', 'shift_kd', 'ki'))   # [m/m], [s], [1/s^3]
# name: (what it is, its load_control: section over paper.yaml's, flown with real sensors)
LAWS = {'tilt': ("the tilt law (paper.yaml's)", 'law: tilt', True),
        'shift': (f'+ the shift ({SHIFT_KP:g} m/m, {SHIFT_KD:g} s)', f'law: tilt, shift_kp: {SHIFT_KP!r}, '
                  f'shift_kd: {SHIFT_KD!r}', False),
        'shift_ki': (f'+ the shift and ki {SHIFT_KI:g} /s³', f'law: tilt, shift_kp: {SHIFT_KP!r}, '
                     f'shift_kd: {SHIFT_KD!r}, ki: {SHIFT_KI!r}', True)}
PAPER = 'paper'                                    # the paper's law: the calm row's bound
SEEDS = 5


def _script(name: str):
    from cpf_tools.doc_blocks import load_script
    return load_script(f'analysis/{name}.py')


def jobs() -> list:
    """(case, law, sensing, seed, the scenario YAML over paper.yaml) of every run."""
    runs, ty = _script('load_law_runs'), _script('tension_yield')
    cases = runs.cases()
    real = lambda c, seed: cases[c][1](seed) + runs.sensors_text(seed) + '\n'
    section = lambda law: 'load_control: {' + (LAWS[law][1] if law != PAPER else 'law: paper') + '}\n'
    out = [(c, law, 'perfect', 1, cases[c][1](1) + section(law)) for c in ty.CASES for law in LAWS]
    out += [(c, law, 'real', seed, real(c, seed) + section(law))
            for c in ty.CASES for law in LAWS if LAWS[law][2] for seed in range(1, SEEDS + 1)]
    out += [(c, PAPER, 'perfect', 1, cases[c][1](1) + section(PAPER)) for c in ty.PAPER_CASES]
    out += [(c, PAPER, 'real', seed, real(c, seed) + section(PAPER)) for c in ty.PAPER_CASES
            for seed in range(1, SEEDS + 1)]
    return out


def run_one(job) -> dict:
    case, law, sensing, seed, text = job
    return {'case': case, 'law': law, 'sensing': sensing, 'seed': seed,
            **_script('load_law_runs').measured(text, extra=('path_error_max',), also=lambda d: {'split': split(d)})}


def split(data) -> dict:
    """The load's error p_load - p_L(gamma_bar) over the cruise (cpf_tools.metrics_wind's window) split along the
    load path's tangent, across it (horizontal, to the right of the track) and down: {part: (mean, RMS)} [m]."""
    import numpy as np
    from cpf_tools.series import load_gamma, load_path, phase_masks
    from cpf_tools.targets import CRUISE_TRIM
    path, lg = load_path(data['mission']), load_gamma(data)
    cruise = phase_masks(data, CRUISE_TRIM)['cruise']
    parts = []
    for p, g in zip(data['load_pos'][cruise], lg[cruise]):
        pl, d = (np.asarray(x, float) for x in path.jet_list(float(g))[:2])
        tx, ty = d[:2] / np.hypot(d[0], d[1])
        e = p - pl
        parts.append((e[0] * tx + e[1] * ty, -e[0] * ty + e[1] * tx, e[2]))
    parts = np.array(parts)
    return {name: (float(parts[:, j].mean()), float(np.sqrt(np.mean(parts[:, j] ** 2))))
            for j, name in enumerate(('along', 'across', 'down'))}


def error_split(case: str = 'breeze', law: str = 'tilt', seed: int = 1) -> dict:
    """split() of ``case`` flown in-process by ``law`` (LAWS) with perfect sensing and wind seed ``seed``."""
    runs = _script('load_law_runs')
    data, _ = runs.fly_text(runs.cases()[case][1](seed) + 'load_control: {' + LAWS[law][1] + '}\n')
    return split(data)


def worst(results: list) -> dict:
    """{(case, sensing, law): the worst seed of each figure of its runs, with 'seeds'}."""
    key = lambda r: (r['case'], r['sensing'], r['law'])
    return {key(r): r for r in _script('load_law_runs').worst(results, key, _script('tension_yield').FIELDS)}


def table(results: list) -> str:
    ty = _script('tension_yield')
    by = worst(results)
    # tension_yield.bounds reads the paper's law's row under the key (case, sensing, None)
    paper = {(c, s, None): r for (c, s, law), r in by.items() if law == PAPER}
    rows = ['Each cell: load error RMSE / max [cm]; UAV path error RMSE [cm]; cruise tension spread mean / max [%]; '
            'slack transitions after 2 s; **met** where every bound of the issue\'s row holds (its last column, '
            '`cpf_tools.targets`; the issue asks them with noise on, worst of 5 seeds; calm: at most the paper\'s '
            'law\'s errors with the same sensing).', '',
            '| case | sensing | ' + ' | '.join(LAWS[law][0] for law in LAWS) + ' | the issue\'s bounds |',
            '|---|---|' + '---|' * len(LAWS) + '---|']
    cell = lambda r: (f"{100 * r['load_error_rmse']:.2f} / {100 * r['load_error_max']:.2f}; "
                      f"{100 * r['path_error_rmse']:.1f}; "
                      f"{100 * r['tension_spread_mean']:.1f} / {100 * r['tension_spread_max']:.1f}; {r['slack_after_2s']}")
    rows += ty.judged_rows(by, list(LAWS), cell, '–', paper)
    return '\n'.join(rows) + ('\n\nThe linear model of one axis (analysis/load_swing_theory.py: the 3-D model with the attitude '
                               'lag, paper.yaml\'s numbers) under each law, `model`:\n\n' + model_table())


TURN = 0.3          # [rad/s] the paper's circle's turn rate at cruise, 3 m/s on 10 m: a force steady along the track turns at it


def model() -> list:
    """analysis/load_swing_theory.py's axis (the 3-D model with the attitude lag, paper.yaml's numbers) under
    each law of LAWS and under paper.yaml's tilt law with SHIFT_KI but no shift, the shift's kP on e less its
    low-pass of time constant ``share`` as the agents' (high_pass): (name, phase margin [deg],
    crossover [rad/s], delay margin [s], gain margin, |S(j TURN)|, the slowest mode's decay rate [1/s])."""
    import yaml
    lst = _script('load_swing_theory')
    P = lst.model_params()
    from cpf_core.scenario import load_scenario
    lc = load_scenario(None).load_control
    out = []
    for name, (_, text, _) in list(LAWS.items()) + [('ki_alone', ('', f'law: tilt, ki: {SHIFT_KI!r}', False))]:
        g = dict(vars(lc), **yaml.safe_load('{' + text + '}'))
        gains = lst.agent_gains(P, g['kp'], g['kd'], g['ki'], g['shift_kp'], g['shift_kd'])
        L = lst.loop_tf(P, gains, 'both', 'full', True, high_pass=g['share'])
        A, b, c = lst.closed_loop(P, gains, 'both', 'full', True, high_pass=g['share'])
        out.append((name, *lst.margins(L), lst.sensitivity(L, TURN), -max(lst.modes(A, b, c).real)))
    return out


def model_table() -> str:
    names = dict({k: v[0] for k, v in LAWS.items()}, ki_alone=f"the tilt law with ki {SHIFT_KI:g} /s³, no shift")
    rows = ['| law | phase margin | crossover [rad/s] | delay margin [s] | gain margin | |S| at the turn rate '
            f'{TURN:g} rad/s | slowest decay [1/s] |', '|---|---|---|---|---|---|---|']
    for name, pm, wc, dm, gm, s, decay in model():
        rows.append(f'| {names[name]} | {pm:.0f}° | {wc:.2f} | {dm:.3f} | {gm:.1f} | {s:.3f} | {decay:.2f} |')
    return '\n'.join(rows)


def split_table(results: list, case: str = 'breeze') -> str:
    """split() of ``case``'s perfect-sensing run under each law: mean / RMS [cm] along, across and down."""
    rows = ['| law | along the track, mean / RMS [cm] | across (to its right) | down | load error RMSE [cm] |',
            '|---|---|---|---|---|']
    for law in LAWS:
        r = next((r for r in results if (r['case'], r['sensing'], r['law']) == (case, 'perfect', law)), None)
        if r is not None:
            rows.append(f'| {LAWS[law][0]} | ' + ' | '.join(f"{100 * r['split'][k][0]:.2f} / {100 * r['split'][k][1]:.2f}"
                                                           for k in ('along', 'across', 'down'))
                        + f" | {100 * r['load_error_rmse']:.2f} |")
    return '\n'.join(rows)


def blocks(path=None) -> dict:
    """The docs' blocks ``load_shift`` (table) and ``load_shift_split`` (split_table) from the results."""
    from cpf_tools.analysis_runs import blocks as results_blocks
    return {**results_blocks('load_shift', table, path),
            'load_shift_split': results_blocks('load_shift', split_table, path)['load_shift']}


def progress(r: dict) -> str:
    return (f"{r['case']} {r['sensing']} seed {r['seed']} {r['law']}: {100 * r['load_error_rmse']:.2f} cm, spread max "
            f"{100 * r['tension_spread_max']:.0f} %, slack {r['slack_after_2s']}")


def main(argv=None) -> int:
    return _script('load_law_runs').study('load_shift', __doc__, argv, jobs(), run_one, progress,
                                          'The tilt law with and without its shift (analysis/load_shift.py)',
                                          table, blocks)


if __name__ == '__main__':
    sys.exit(main())

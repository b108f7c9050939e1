"""The box in the air (issue 32's box, issue 29's air; docs/rigid_load.md, "In the air").

    python analysis/box_wind.py [--workers 2] [--out analysis/results] [--tables-only]

Flies config/box.yaml (four UAVs, the 2 kg box 0.8 x 0.6 x 0.3 m on its top corners, the swing
damper) around the paper's circle at 3 m/s in the in-process loop (cpf_tools.single_process), in
each air of AIRS: calm, config/wind.yaml's mean wind alone (5 m/s from the west, 1/7 power-law
shear), and its whole fresh breeze (the mean wind, Dryden turbulence of sigma 1.5 m/s and a 4 m/s
gust), with the damper as paper.yaml has it (load_control.pair_ki 0) and with its integral
(pair_ki = KI); the box in the mean wind at each gain of SWEEP; config/plate.yaml in calm air with
both (the integral's cost on issue 32's row 2), and config/box_loss.yaml (its row 4: UAV 2 released
at 20 s; the peak after, and the error and attitude from 10 s after, as analysis/rigid_damper.py
measures them) with both. The box meets
the drag of its faces, turned with it (cpf_core.wind.body_drag; C_d 1.05). Measured every 5 steps
over the cruise (gamma in the profile's middle phase), as tests/test_targets_box.py measures
issue 32's first rows: the load's error against p_L of the agents' mean gamma, its attitude
against level with its heading, its tilt, the smallest tension, and the slack transitions of the
whole run, and its largest body rate. Writes ``box_wind.json`` and ``.md`` to --out and the table into docs/rigid_load.md
(block ``box_wind``; --tables-only does only that). About a minute on 2 cores.
"""
from __future__ import annotations

import os
import sys
import time

AIRS = ('calm', 'mean', 'breeze')      # no wind: section; wind.yaml's mean wind; wind.yaml's whole wind:
KI = 3.0                               # [1/s^3] load_control.pair_ki of the integral's runs
SWEEP = (0.1, 0.3, 1.0, 6.0, 10.0, 20.0)   # [1/s^3] further gains of the box in the mean wind
CASES = ([('box', air, ki) for air in AIRS for ki in (0.0, KI)] + [('box', 'mean', ki) for ki in SWEEP]
         + [('plate', 'calm', ki) for ki in (0.0, KI)] + [('box_loss', 'calm', ki) for ki in (0.0, KI)])
LABEL = {'calm': 'calm air', 'mean': 'the mean wind alone: 5 m/s, 1/7 shear',
         'breeze': 'the fresh breeze (config/wind.yaml): 5 m/s, σ 1.5 m/s, a 4 m/s gust'}


def _runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py')


def scenario_text(load: str, air: str, ki: float) -> str:
    """config/``load``.yaml in ``air`` (with none, the mean or the whole of config/wind.yaml's wind:
    section) with load_control.pair_ki = ki."""
    import yaml
    from cpf_tools.doc_blocks import ROOT
    with open(os.path.join(ROOT, 'config', f'{load}.yaml')) as f:
        d = yaml.safe_load(f)
    with open(os.path.join(ROOT, 'config', 'wind.yaml')) as f:
        wind = yaml.safe_load(f)['wind']
    if air != 'calm':
        d['wind'] = wind if air == 'breeze' else {'mean': wind['mean']}
    d.setdefault('load_control', {})['pair_ki'] = float(ki)
    return yaml.safe_dump(d)


def fly(case) -> dict:
    """The figures of one case (load, air, pair_ki) of CASES, in the in-process loop, sampled as
    analysis/rigid_damper.py samples its runs (its ``samples``), over the cruise."""
    import numpy as np
    from cpf_tools.doc_blocks import load_script
    damper = load_script('analysis/rigid_damper.py')
    load, air, ki = case
    t0 = time.perf_counter()
    if load == 'box_loss':                     # issue 32's row 4, measured as analysis/rigid_damper.py does
        r = damper.fly(scenario_text(load, air, ki))
        return dict(r, load=load, air=air, pair_ki=ki, wall_s=time.perf_counter() - t0)
    cl, c = damper.samples(scenario_text(load, air, ki))
    m = c['cruise']
    err, att, tilt = c['error'][m], c['attitude'][m], c['tilt'][m]
    return {'load': load, 'air': air, 'pair_ki': ki, 'samples': int(m.sum()), 'rmse': float(np.sqrt(np.mean(err ** 2))),
            'max': float(err.max()), 'attitude_rms': float(np.sqrt(np.mean(att ** 2))), 'attitude_max': float(att.max()),
            'tilt_rms': float(np.sqrt(np.mean(tilt ** 2))), 'tension_min': float(c['tension'][m].min()),
            'rate_max': float(c['rate'][m].max()),
            'slack': int(cl.sim.state.slack_transitions), 'finished': bool(cl.sim.finished),
            'wall_s': time.perf_counter() - t0}


def _law(ki: float) -> str:
    return 'pair_kp e' if ki == 0.0 else f'+ {ki:g} ∫e'


def table(results: list) -> str:
    order = {'calm': 0, 'mean': 1, 'breeze': 2}
    flown = sorted((r for r in results if r['load'] != 'box_loss'),
                   key=lambda r: (r['load'] != 'box', order[r['air']], r['pair_ki']))
    lines = ['| the load, the air | the damper | load error RMS (max) [cm] | attitude error RMS (max) [deg] | '
             'tilt RMS [deg] | body rate max [rad/s] | smallest tension [N] | slack transitions | completes |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in flown:
        lines.append(f"| {r['load']}, {LABEL[r['air']]} | {_law(r['pair_ki'])} | {100 * r['rmse']:.2f} "
                     f"({100 * r['max']:.2f}) | {r['attitude_rms']:.2f} ({r['attitude_max']:.2f}) | {r['tilt_rms']:.2f} | "
                     f"{r['rate_max']:.2f} | {r['tension_min']:.2f} | {r['slack']} | {'yes' if r['finished'] else 'no'} |")
    lines += ['', '| config/box_loss.yaml, calm air | the damper | peak after the loss [m] (< 0.5) | '
              'load error from 10 s after, max [m] (< 0.05) | attitude from 10 s after, max [deg] (< 5) | '
              'slack transitions | completes |', '|---|---|---|---|---|---|---|']
    for r in sorted((r for r in results if r['load'] == 'box_loss'), key=lambda r: r['pair_ki']):
        lines.append(f"| UAV 2 released at 20 s | {_law(r['pair_ki'])} | {r['peak']:.3f} | {r['after_max']:.3f} | "
                     f"{r['after_attitude_max']:.2f} | {r['slack']} | {'yes' if r['finished'] else 'no'} |")
    return '\n'.join(lines)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('box_wind', table, path)


def main(argv=None) -> int:
    return _runs().study('box_wind', __doc__, argv, CASES, fly, lambda r: (
        f"{r['load']}, {r['air']}, pair_ki {r['pair_ki']:g}: slack {r['slack']}"),
        'The box in the air (analysis/box_wind.py)', table, blocks, page='docs/rigid_load.md')

if __name__ == '__main__':
    sys.exit(main())

"""The swing damper of a rigid load against its gain (issue 32; docs/rigid_load.md, "Damping the swing").

    python analysis/rigid_damper.py [--workers 2] [--out analysis/results] [--tables-only]

The tilt law flies a rigid load as b = pair_kp e on each wire's attachment point (cpf_agent.load_law).
For each gain of GAINS this flies, in the in-process loop (cpf_tools.single_process), the two cases
the paper's law misses: config/plate.yaml (issue 32's second row: the load's error RMS over the
cruise, gamma in the profile's middle phase) and config/box_loss.yaml (its fourth: the peak after
UAV 2's loss at 20 s, and the error and the attitude from 10 s after), every 5 steps, as
tests/test_targets_box.py measures them. Gain 0 is the paper's law. Writes ``rigid_damper.json``
and ``.md`` to --out and the table into docs/rigid_load.md (block ``rigid_damper``; --tables-only
does only that). About 2 minutes on 2 cores.
"""
from __future__ import annotations

import math
import os
import sys
import time

GAINS = (0.0, -1.0, -2.0, -2.5, -3.0, -3.5, -5.0)   # [1/s^2] load_control.pair_kp; 0: the paper's law
EVERY = 5                                          # [steps] sampled
LOSS_AT, AFTER = 20.0, 10.0                        # [s] box_loss.yaml's release, and the "10 s after"


def _runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py')


def scenario_text(name: str, gain: float) -> str:
    """config/``name``.yaml with load_control.pair_kp = gain (0: law paper)."""
    import yaml
    from cpf_tools.doc_blocks import ROOT
    with open(os.path.join(ROOT, 'config', f'{name}.yaml')) as f:
        d = yaml.safe_load(f)
    d['load_control'] = {'law': 'paper'} if gain == 0.0 else {'law': 'tilt', 'pair_kp': float(gain)}
    return yaml.safe_dump(d)


def samples(text: str) -> tuple:
    """(loop, columns): the scenario ``text`` flown in the in-process loop, sampled every EVERY
    steps; columns of numpy arrays: t [s], gamma [m] (the mean of the UAVs not released), error [m]
    (the load from p_L(gamma)), attitude [deg] (from R_d(gamma)), tilt [deg] (from level), tension
    [N] (the smallest), rate [rad/s] (|the load's body rate|), cruise (gamma in the profile's
    cruise, no UAV released)."""
    import tempfile
    import numpy as np
    from cpf_core.formation import formation_paths
    from cpf_sim.rigid import quat_to_matrix
    from cpf_tools.single_process import ClosedLoop
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write(text)
    try:
        cl = ClosedLoop(scenario=f.name)
    finally:
        os.unlink(f.name)
    fps = formation_paths(cl.scn)
    cruise = cl.scn.profile[1][:2]
    rows = []
    for k in range(cl.end_step):
        cl.step()
        if k % EVERY:
            continue
        st, info = cl.sim.state, cl.sim.info
        g = float(np.mean([a.gamma for a, gone in zip(cl.agents, st.released) if not gone]))
        Rd, R = fps[0].load_attitude(g), quat_to_matrix(st.ql)
        rows.append(((k + 1) * cl.dt, g, float(np.linalg.norm(st.pl - fps[0].load_position(g))),
                     math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(Rd.T @ R) - 1.0) / 2.0)))),
                     math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2])))), float(info.tension.min()),
                     float(np.linalg.norm(st.wl)), cruise[0] <= g <= cruise[1] and not st.released.any()))
    cl.finish()
    names = ('t', 'gamma', 'error', 'attitude', 'tilt', 'tension', 'rate', 'cruise')
    return cl, dict(zip(names, (np.array(c) for c in zip(*rows))))


def fly(text: str) -> dict:
    """The figures of one run of the scenario ``text`` (samples): the cruise's RMS load error; after
    a loss, the peak after it and the largest error and attitude from AFTER s after it."""
    import numpy as np
    cl, c = samples(text)
    t, err, att, in_cruise = c['t'], c['error'], c['attitude'], c['cruise']
    out = {'slack': int(cl.sim.state.slack_transitions), 'finished': bool(cl.sim.finished)}
    if in_cruise.any():
        out['cruise_rmse'] = float(np.sqrt(np.mean(err[in_cruise] ** 2)))
    if cl.sim.state.released.any():
        late = t >= LOSS_AT + AFTER
        out.update(peak=float(err[t >= LOSS_AT].max()), after_max=float(err[late].max()),
                   after_attitude_max=float(att[late].max()))
    return out


def run_one(gain: float) -> dict:
    t0 = time.perf_counter()
    plate, loss = fly(scenario_text('plate', gain)), fly(scenario_text('box_loss', gain))
    return {'pair_kp': gain, 'plate': plate, 'box_loss': loss, 'wall_s': time.perf_counter() - t0}


def table(results: list) -> str:
    head = ['pair_kp [1/s²]'] + [('0 (the paper\'s law)' if r['pair_kp'] == 0.0 else format(r['pair_kp'], 'g'))
                                 for r in results]
    rows = [('the plate, cruise load error RMS [cm]', lambda r: f"{100 * r['plate']['cruise_rmse']:.2f}"),
            ('the box\'s loss: peak [m]', lambda r: f"{r['box_loss']['peak']:.3f}"),
            ('the box\'s loss: load error from 10 s after, max [m]', lambda r: f"{r['box_loss']['after_max']:.3f}"),
            ('the box\'s loss: attitude from 10 s after, max [deg]',
             lambda r: f"{r['box_loss']['after_attitude_max']:.2f}"),
            ('slack transitions (plate, loss)', lambda r: f"{r['plate']['slack']}, {r['box_loss']['slack']}")]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines += ['| ' + ' | '.join([name] + [fn(r) for r in results]) + ' |' for name, fn in rows]
    return '\n'.join(lines)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('rigid_damper', table, path)


def main(argv=None) -> int:
    return _runs().study('rigid_damper', __doc__, argv, list(GAINS), run_one, lambda r: (
        f"pair_kp {r['pair_kp']:g}: plate {100 * r['plate']['cruise_rmse']:.2f} cm, loss after "
        f"{r['box_loss']['after_max']:.3f} m"),
        'The swing damper of a rigid load (analysis/rigid_damper.py)', table, blocks, page='docs/rigid_load.md')

if __name__ == '__main__':
    sys.exit(main())

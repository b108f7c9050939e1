"""gust: the closed loop's answer to a gust, as a figure and a summary.

    gust [--scenario config/gust.yaml] [--uavs N] [--out docs/figures] [--duration S]

Runs the scenario (default config/gust.yaml: the paper's mission with a 2 N, 2 s push on the load
in cruise, a force of the 1 - cos form stated in newtons: cpf_core.disturbance) in the single-process closed loop (cpf_tools.single_process: the sim's physics,
CommandGate and initial state, and the agents' AgentCore, stepped in lockstep exactly as the ROS
nodes do, with the push applied in the physics as sim_node applies it), and plots the
path-following error max_i |p_i - p_d,i|, the coordination error max|gamma_i - gamma_j| and the
tension spread (max - min) / mean against time, with the gusts shaded. Writes gust.png and
gust_summary.json / gust_summary.md to --out: per quantity the value just before the first gust,
the peak from the gust's start on, and the recovery time: how long after the end of the last gust
the path error stays below --recovered (default 0.05 m) for the rest of the run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from cpf_tools.measured_loop import MeasuredLoop

RECOVERED = 0.05      # [m] path error below which the formation counts as recovered


def default_scenario() -> str:
    """config/gust.yaml of the repository (this file is ros2_ws/src/cpf_tools/cpf_tools/gust.py
    or its build copy), else the name as given."""
    here = os.path.dirname(os.path.abspath(__file__))
    for up in range(3, 7):
        cand = os.path.join(here, *(['..'] * up), 'config', 'gust.yaml')
        if os.path.isfile(cand):
            return os.path.normpath(cand)
    return 'config/gust.yaml'


def run(scenario: str, uavs: int | None = None, duration: float | None = None) -> dict:
    """Step the closed loop; returns time series t [s], path [m], coord [m], spread [-] and the gusts."""
    loop = MeasuredLoop(uavs, scenario)
    dur = float(loop.scn.duration if duration is None else duration)
    steps = int(math.ceil(dur / loop.dt - 1e-9))
    t, path, coord, spread, resid, fl = [], [], [], [], [], []
    for _ in range(steps):
        loop.step()
        T = loop.info.tension
        t.append(loop.state.t)
        path.append(loop.path_now)
        coord.append(loop.coord_now)
        spread.append(float((T.max() - T.min()) / T.mean()) if T.mean() > 0 else math.nan)
        resid.append(loop.info.max_residual)
        fl.append(float(np.linalg.norm(loop.sim.outside.pushes[1])))
    gusts = [(g.start, g.end, g.amplitude) for g in loop.sim.air.pushes.pushes]
    return {'t': np.array(t), 'path': np.array(path), 'coord': np.array(coord), 'spread': np.array(spread),
            'residual': np.array(resid), 'load_force': np.array(fl), 'gusts': gusts,
            'slack_transitions': int(loop.state.slack_transitions), 'n': loop.n, 'scenario': loop.scn.name}


def summarize(r: dict, recovered: float = RECOVERED) -> dict:
    """Before/peak per quantity and the path error's recovery time after the last gust [s]."""
    t = r['t']
    if not r['gusts']:
        raise ValueError('the scenario has no push (disturbance.pushes)')
    g0 = min(g[0] for g in r['gusts'])
    g1 = max(g[1] for g in r['gusts'])
    before = (t >= g0 - 1.0) & (t < g0)
    during = t >= g0
    out = {'scenario': r['scenario'], 'uavs': r['n'], 'gust_start': g0, 'gust_end': g1,
           'gust_amplitude': max(g[2] for g in r['gusts']), 'recovered_below_m': recovered}
    for key in ('path', 'coord', 'spread'):
        x = r[key]
        i = int(np.nanargmax(np.where(during, x, -np.inf)))
        out[f'{key}_before'] = float(np.nanmax(x[before])) if before.any() else math.nan
        out[f'{key}_peak'] = float(x[i])
        out[f'{key}_peak_t'] = float(t[i])
    above = np.flatnonzero((t >= g1) & (r['path'] >= recovered))
    if above.size == 0:
        out['recovery_time'] = 0.0
    elif above[-1] == len(t) - 1:
        out['recovery_time'] = math.inf          # not recovered by the end of the run
    else:
        out['recovery_time'] = float(t[above[-1] + 1] - g1)
    out['max_residual'] = float(np.max(r['residual']))
    out['slack_transitions'] = r['slack_transitions']
    return out


def plot(r: dict, s: dict, path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    t = r['t']
    series = [('path', 1e3, 'path-following error [mm]'), ('coord', 1e3, 'coordination error [mm]'),
              ('spread', 100.0, 'tension spread [%]')]
    for a, (key, scale, label) in zip(ax, series):
        a.plot(t, r[key] * scale, lw=1.0)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        for g in r['gusts']:
            a.axvspan(g[0], g[1], color='tab:orange', alpha=0.2)
        a.plot([s[f'{key}_peak_t']], [s[f'{key}_peak'] * scale], 'o', color='tab:red', ms=4)
    ax[0].axhline(s['recovered_below_m'] * 1e3, color='grey', ls='--', lw=0.8)
    ax[0].set_ylim(0, max(2.0 * s['path_peak'] * 1e3, 10.0))
    ax[1].set_ylim(0, max(2.0 * s['coord_peak'] * 1e3, 1e-3))
    ax[2].set_ylim(0, max(2.0 * s['spread_peak'] * 100, 1.0))
    ax[-1].set_xlabel('t [s]')
    ax[0].set_title(f'{s["gust_amplitude"]:g} N gust on the load, t = {s["gust_start"]:g}-{s["gust_end"]:g} s '
                    f'(shaded), N = {s["uavs"]}: peak path error {s["path_peak"] * 1e3:.1f} mm, '
                    f'recovered {s["recovery_time"]:.2f} s after', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(s: dict) -> str:
    rows = [('path-following error', 'path', 1e3, 'mm'), ('coordination error', 'coord', 1e3, 'mm'),
            ('tension spread', 'spread', 100.0, '%')]
    lines = [f'Gust of {s["gust_amplitude"]:g} N on the load from t = {s["gust_start"]:g} s to {s["gust_end"]:g} s '
             f'({s["scenario"]}, N = {s["uavs"]}).', '',
             '| quantity | 1 s before | peak | at t [s] |', '|---|---|---|---|']
    for name, key, sc, unit in rows:
        lines.append(f'| {name} [{unit}] | {s[key + "_before"] * sc:.3g} | {s[key + "_peak"] * sc:.3g} | '
                     f'{s[key + "_peak_t"]:.2f} |')
    lines += ['', f'Path error back under {s["recovered_below_m"]:g} m for good {s["recovery_time"]:.2f} s after the '
              f'gust\'s end; wire residual max {s["max_residual"]:.2g} m; slack transitions {s["slack_transitions"]}.', '']
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='gust', description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default=None, help='scenario YAML with a disturbance.pushes entry '
                    '(default: config/gust.yaml)')
    ap.add_argument('--uavs', type=int, default=None, help='rescale the scenario to N UAVs')
    ap.add_argument('--duration', type=float, default=None, help='simulated seconds (default: the scenario\'s)')
    ap.add_argument('--recovered', type=float, default=RECOVERED, help='path error counted as recovered [m]')
    ap.add_argument('--out', default='.', help='directory for gust.png and gust_summary.{json,md}')
    a = ap.parse_args(argv)
    r = run(a.scenario or default_scenario(), a.uavs, a.duration)
    s = summarize(r, a.recovered)
    os.makedirs(a.out, exist_ok=True)
    plot(r, s, os.path.join(a.out, 'gust.png'))
    with open(os.path.join(a.out, 'gust_summary.json'), 'w') as f:
        json.dump(s, f, indent=2)
        f.write('\n')
    md = markdown(s)
    with open(os.path.join(a.out, 'gust_summary.md'), 'w') as f:
        f.write(md)
    print(md)
    return 0


if __name__ == '__main__':
    sys.exit(main())

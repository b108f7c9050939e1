"""Issue 30's strong-wind row against what the vehicles can do: the air speed past which a UAV
cannot hold itself, and how long each seed's wind holds the team past it.

    python analysis/strong_authority.py [--workers 2 | --scheduler ADDRESS] [--out analysis/results]
                                        [--tables-only]

The case is analysis/load_law_runs.py's ``strong_ring6`` (the ring of 6 on the paper's circle at
3 m/s; 8 m/s of mean wind, σ 2.5 m/s, a 4 m/s gust from 20 s), flown by both laws with perfect
sensing for wind seeds 1 to 5 (load_law_runs' default; the real-sensor rows of docs/load_control.md
use the same winds, and seed 1 gives 7.4 and 7.9 cm without and with sensor noise: the wind
decides), and by the tilt law without its swing limit (load_control.swing_limit 0: LAWS).

A UAV of mass m holds its position when its thrust f balances its weight, its drag and its wire:
f = -(m g e3 + tau_drag + tau_L) (NED, a = 0). Its attitude loop tilts it at most ``max_tilt``
from the vertical (paper.yaml: 30 deg), so it can hold only while that f's tilt is within it.
With the wires at mu from the horizontal sharing the load's weight (T = m_L g / (N sin mu), its
horizontal part T cos mu against the UAV in the worst case), the UAV's own quadratic drag and its
share of the load's, 1/2 rho (C_dA + C_dA_L / N) U^2, the horizontal air speed it can hold against is

    U* = sqrt(2 [(m g + T sin mu) tan(max_tilt) - T cos mu] / (rho (C_dA + C_dA_L / N)))

(``authority_speed``; the scenario's values). Each run reports the largest horizontal air speed
at a UAV (|w - v| in the horizontal), and the time and the first moment any UAV's balance needed more than max_tilt, from the
loop's drag and wire forces, and the lowest a UAV flew (whether the team kept its height). Writes ``strong_authority.json`` and ``.md`` to --out and the table
into docs/load_control.md (block ``strong_authority``; --tables-only does only that). About 4
minutes on 2 cores.
"""
from __future__ import annotations

import math
import sys

SEEDS = (1, 2, 3, 4, 5)                 # the wind's seeds (load_law_runs' --seeds 5)
LAWS = {'paper': '{law: paper}',        # the table's rows per seed: label -> load_control
        'tilt': '{law: tilt}',
        'tilt, no swing limit': '{law: tilt, swing_limit: 0}'}


def _runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py')


def scenario_of(text: str):
    """The cpf_core Scenario of the YAML ``text`` over paper.yaml."""
    import yaml
    from cpf_core.scenario import scenario_from_dict
    return scenario_from_dict(yaml.safe_load(text) or {})


def authority_speed(s) -> float:
    """U* [m/s] of the module doc for the first UAV of the Scenario ``s`` (equal shares)."""
    u = s.uavs[0]
    n, mu, g = s.n, float(s.mu[0]), s.gravity
    T = s.load_mass * g / (n * math.sin(mu))
    hold = (u.mass * g + T * math.sin(mu)) * math.tan(u.max_tilt) - T * math.cos(mu)
    cda = float(u.drag_area[0]) + float(s.load_drag_area[0]) / n
    return math.sqrt(2.0 * hold / (s.air_density * cda))


def beyond(data, masses, max_tilt: float, g: float) -> tuple:
    """(the largest horizontal air speed at a UAV [m/s], the number of steps at which any UAV's
    balance needs more than max_tilt [rad], the first such time [s] or None), from the loop's data."""
    import numpy as np
    t = np.asarray(data['t'], dtype=float)
    drag, wire = np.asarray(data['uav_drag'], dtype=float), np.asarray(data['cable_force'], dtype=float)
    weight = np.zeros_like(drag)
    weight[..., 2] = np.asarray(masses, dtype=float)[None, :] * g
    f = -(weight + drag + wire)
    tilt = np.arctan2(np.hypot(f[..., 0], f[..., 1]), -f[..., 2])
    rel = np.asarray(data['uav_wind'], dtype=float) - np.asarray(data['uav_vel'], dtype=float)
    air = np.hypot(rel[..., 0], rel[..., 1])
    over = (tilt > max_tilt).any(axis=1)
    return float(air.max()), int(over.sum()), (float(t[over][0]) if over.any() else None)


def run_one(item) -> dict:
    law, seed = item
    runs = _runs()
    from cpf_tools import bagmetrics
    from cpf_tools.metrics_wind import wind_metrics
    text = runs.cases()['strong_ring6'][1](seed) + f'load_control: {LAWS[law]}\n'
    s = scenario_of(text)
    data, wall = runs.fly_text(text)
    w, m = wind_metrics(data), bagmetrics.compute_metrics(data)
    air, steps, first = beyond(data, [u.mass for u in s.uavs], s.uavs[0].max_tilt, s.gravity)
    z = [p[2] for row in data['uav_pos'] for p in row]
    return {'law': law, 'seed': seed, 'wall_s': wall, 'authority_speed': authority_speed(s),
            'load_error_rmse': w['load_error_rmse'], 'load_error_max': w['load_error_max'],
            'slack_after_2s': int(m['slack_transitions_after_2s']), 'air_max': air,
            'beyond_s': steps * s.dt, 'beyond_first': first, 'uav_z_max': float(max(z))}


def table(results: list) -> str:
    u = results[0]['authority_speed'] if results else float('nan')
    lines = [f'U* = {u:.1f} m/s of air at a UAV (the module doc).', '',
             '| wind seed | law | load error RMSE [cm] | load error max [cm] | slack after 2 s | largest horizontal air '
             'speed at a UAV [m/s] | time any UAV is past its tilt to hold [s] | first [s] | the lowest a UAV flew [m above z = 0; cruise 12.6] |',
             '|---|---|---|---|---|---|---|---|---|']
    order = list(LAWS)
    for r in sorted(results, key=lambda r: (r['seed'], order.index(r['law']))):
        first = '-' if r['beyond_first'] is None else f"{r['beyond_first']:.2f}"
        lines.append(f"| {r['seed']} | {r['law']} | {100 * r['load_error_rmse']:.1f} | {100 * r['load_error_max']:.1f} | "
                     f"{r['slack_after_2s']} | {r['air_max']:.1f} | {r['beyond_s']:.2f} | {first} | "
                     f"{-r['uav_z_max']:.1f} |")
    return '\n'.join(lines)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('strong_authority', table, path)


def main(argv=None) -> int:
    todo = [(law, seed) for seed in SEEDS for law in LAWS]
    return _runs().study('strong_authority', __doc__, argv, todo, run_one, lambda r: (
        f"seed {r['seed']} {r['law']}: {100 * r['load_error_rmse']:.1f} cm, air {r['air_max']:.1f} m/s, "
        f"past the tilt {r['beyond_s']:.2f} s"),
        "The strong wind against the vehicles' authority (analysis/strong_authority.py)", table, blocks)


if __name__ == '__main__':
    sys.exit(main())

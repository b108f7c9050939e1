"""What the gust row of issue 30 asks of a tilting formation, with the push known exactly (an oracle).

    python analysis/gust_oracle.py [--workers 2] [--out analysis/results] [--tables-only]

config/gust.yaml pushes the load with 2 N (1 - cos over 2 s, east, from 19 s). Issue 30 asks for
< 3 cm of load error at most and < 25 % of tension spread. No estimate of the push can do better
than the push itself, so this script hands every agent the push as it is, F(t) of
cpf_core.disturbance, and flies the paper's law with:

- the formation tilted by b(t) = F(t) / m_l at once (LoadFrame.set_bias: the wires' resultant
  balances the weight and the push, with equal designed tensions), and
- the tilted reference's rate, and ``acc`` times its acceleration, fed forward to each UAV's
  backstepping (v - dp_d/dt in its error, m d2p_d/dt2 + D dp_d/dt on its force; the rates by
  central differences of the reference in b over 10 ms), ``lead`` seconds ahead of the push.

Each (acc, lead) is one run of the in-process loop, measured as analysis/load_law_runs.py measures
(cpf_tools.metrics_wind). The oracle is not a law: it is put into the agents here, in this
process (``oracle``), and nothing of it is in the packages. Writes ``gust_oracle.json`` and
``.md`` to --out and the table into docs/load_control.md (block ``gust_oracle``; --tables-only
does only that). About 2 minutes on 2 cores.
"""
from __future__ import annotations

import contextlib
import sys

ACCS = (0.0, 0.25, 0.5, 0.75, 1.0)     # the share of the reference's acceleration fed forward
LEADS = (0.0, 0.1, 0.2)                # [s] the oracle acts this far ahead of the push
STEP = 0.01                            # [s] the central differences' step


def _runs():
    from cpf_tools.doc_blocks import load_script
    return load_script('analysis/load_law_runs.py')


def pusher():
    """b(t) = F(t) / m_l [m/s^2, ned], or None while F is zero: the load's push of the gust case,
    from its scenario (cpf_core.disturbance, what the simulator applies)."""
    import yaml
    from cpf_core.disturbance import disturbance_from_dict
    from cpf_core.scenario import paper_scenario
    ml = paper_scenario().load_mass
    dist = disturbance_from_dict(yaml.safe_load(_runs().GUST)['disturbance'], 3)

    def b(t: float):
        f = dist.forces(t)[1]
        return tuple(float(x) / ml for x in f) if f.any() else None
    return b


@contextlib.contextmanager
def oracle(acc: float, lead: float):
    """The oracle in the agents of this process (module doc), taken out again on leaving."""
    from dataclasses import replace
    import numpy as np
    from cpf_agent import agent_core, controller
    push, now = pusher(), {}
    step, compute = agent_core.AgentCore.step, controller.PathFollower.compute

    def tilted_step(self, t, *a, **k):
        frame = getattr(self.ref_fn, 'frame', None)
        if frame is not None:
            frame.set_bias(push(t + lead))
        now.update(t=t, core=self)
        return step(self, t, *a, **k)

    def fed_forward(self, p, v, psi, tau_L, gamma, gamma_dot, ref, v_tilde=0.0):
        t, core = now['t'] + lead, now['core']
        frame = core.ref_fn.frame
        ps = []
        for s in (t - STEP, t, t + STEP):
            frame.set_bias(push(s))
            ps.append(np.asarray(core.ref_fn(gamma).p, dtype=float))
        frame.set_bias(push(t))
        d1 = (ps[2] - ps[0]) / (2.0 * STEP)
        d2 = (ps[2] - 2.0 * ps[1] + ps[0]) / STEP ** 2
        out = compute(self, p, np.asarray(v, dtype=float) - d1, psi, tau_L, gamma, gamma_dot, ref, v_tilde)
        return replace(out, force=out.force + acc * self.mass * d2 + np.asarray(self.drag) * d1)

    agent_core.AgentCore.step, controller.PathFollower.compute = tilted_step, fed_forward
    try:
        yield
    finally:
        agent_core.AgentCore.step, controller.PathFollower.compute = step, compute


def run_one(item) -> dict:
    """One (acc, lead); acc None: the paper's law without the oracle."""
    acc, lead = item
    runs = _runs()
    with oracle(acc, lead) if acc is not None else contextlib.nullcontext():
        w, m, wall = runs.measure(runs.GUST + 'load_control: {law: paper}\n')
    return {'acc': acc, 'lead': lead, 'wall_s': wall, **{k: w[k] for k in runs.KEYS},
            'slack_after_2s': int(m['slack_transitions_after_2s'])}


def table(results: list) -> str:
    lines = ['| the push known | acceleration fed forward | lead [s] | load error max [cm] | load error RMSE [cm] '
             '| tension spread max / mean [%] | UAV path error RMSE [cm] |', '|---|---|---|---|---|---|---|']
    for r in results:
        ok = r['load_error_max'] < 0.03 and r['tension_spread_max'] < 0.25
        known = "no (the paper's law)" if r['acc'] is None else 'yes'
        lines.append(f"| {known} | "
                     f"{'-' if r['acc'] is None else format(r['acc'], 'g')} | {r['lead']:g} | "
                     f"{100 * r['load_error_max']:.2f} | {100 * r['load_error_rmse']:.2f} | "
                     f"{100 * r['tension_spread_max']:.0f} / {100 * r['tension_spread_mean']:.0f}"
                     f"{' (both met)' if ok else ''} | {100 * r['path_error_rmse']:.2f} |")
    return '\n'.join(lines)


def blocks(path=None) -> dict:
    from cpf_tools.analysis_runs import blocks as results_blocks
    return results_blocks('gust_oracle', table, path)


def main(argv=None) -> int:
    todo = [(None, 0.0)] + [(acc, lead) for acc in ACCS for lead in LEADS]
    return _runs().study('gust_oracle', __doc__, argv, todo, run_one, lambda r: (
        f"acc {r['acc']} lead {r['lead']}: max {100 * r['load_error_max']:.2f} cm, spread "
        f"{100 * r['tension_spread_max']:.0f} %"),
        'The gust with the push known (analysis/gust_oracle.py)', table, blocks)

if __name__ == '__main__':
    sys.exit(main())

"""Closed loop of 3 ideal-plant UAVs (no wires) with AgentCore, i.e. exactly the node's per-step
computation: path following + coordination over a graph on the paper's circle (no rclpy)."""

import numpy as np
import pytest

from cpf_agent.agent_core import AgentCore, NeighborGamma
from cpf_agent.controller import E3
from cpf_core.graph import preset

from agent_refs import paper_formation_ref, paper_gains

MASS, DRAG, G, DT = 4.0, np.array([0.3, 0.3, 0.3]), 9.81, 0.01


def run(graph, refs, gamma0, t_end):
    n = len(refs)
    agents = [AgentCore(refs[i], MASS, DRAG, paper_gains(), G, gamma0[i]) for i in range(n)]
    # start at rest in the formation's pose at gamma = 0 (as the sim does)
    x = [np.concatenate([refs[i](0.0).p, np.zeros(3), [refs[i](0.0).psi]]) for i in range(n)]
    steps = int(round(t_end / DT))
    gam = np.empty((steps, n))
    perr = np.empty((steps, n))
    for k in range(steps):
        t = k * DT
        published = {i + 1: NeighborGamma(a.gamma, a.gamma_dot, t, k) for i, a in enumerate(agents)}
        cmds = []
        for i, a in enumerate(agents):
            nbs = {j: published[j] for j in graph.neighbors(i + 1)}
            gam[k, i] = a.gamma
            res = a.step(t, DT, x[i][0:3], x[i][3:6], x[i][6], np.zeros(3), nbs, step=k, latency=0)
            perr[k, i] = np.linalg.norm(res.output.z1)
            cmds.append((res.output.force, res.output.yaw_rate))
        for i in range(n):      # ideal plant (18), RK4 with the command held over the step
            f, r = cmds[i]

            def rhs(s):
                return np.concatenate([s[3:6], (f - DRAG * s[3:6] + MASS * G * E3) / MASS, [r]])
            s = x[i]
            k1 = rhs(s)
            k2 = rhs(s + DT / 2 * k1)
            k3 = rhs(s + DT / 2 * k2)
            k4 = rhs(s + DT * k3)
            x[i] = s + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.arange(steps) * DT, gam, perr


def mission_refs():
    """cpf_core's formation paths of the paper scenario (tilted load frame), as the node uses."""
    import cpf_core.formation as formation
    import cpf_core.mission as spec_mod
    import cpf_core.scenario as scenario
    spec = spec_mod.MissionSpec.from_scenario(scenario.load_scenario())
    return [f.eval for f in formation.formation_paths(spec)]


@pytest.mark.parametrize('graph, source', [('complete', 'local'), ('line', 'local'),
                                           ('complete', 'cpf_core'), ('line', 'cpf_core')])
def test_three_uavs_coordinate_on_the_papers_circle(graph, source):
    refs = [paper_formation_ref(i) for i in range(3)] if source == 'local' else mission_refs()
    t, gam, perr = run(preset(graph, [1, 2, 3]), refs, [0.0, 0.5, 1.0], t_end=6.0)
    coord = gam.max(axis=1) - gam.min(axis=1)
    late = t >= 5.0
    assert coord[0] == pytest.approx(1.0)
    assert coord[late].max() < 2e-4
    assert perr[late].max() < 0.01
    assert gam[-1].mean() > 3.0          # the formation moves along the circle (0.5 m/s at first)

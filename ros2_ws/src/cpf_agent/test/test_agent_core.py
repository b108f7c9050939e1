"""Unit tests of the per-step agent logic (pure, no rclpy)."""
import math

import numpy as np
import pytest

from cpf_agent.agent_core import GAMMA_HISTORY, AgentCore, NeighborBuffer, NeighborGamma

from agent_refs import circle_ref, paper_gains


def test_neighbor_buffer_keeps_steps_and_newest():
    buf = NeighborBuffer()
    for k in (3, 1, 2):
        buf.add(NeighborGamma(float(k), 1.0, 0.01 * k, k))
    assert buf.newest.step == 3                  # a late older step does not replace the newest
    assert buf.by_step[2].gamma == 2.0
    assert buf.best_for(2).step == 2
    assert buf.best_for(10).step == 3
    assert buf.best_for(0).step == 3             # nothing that old: the newest
    for k in range(4, 4 + 2 * GAMMA_HISTORY):
        buf.add(NeighborGamma(float(k), 1.0, 0.01 * k, k))
    assert len(buf.by_step) == GAMMA_HISTORY
    assert min(buf.by_step) == 4 + GAMMA_HISTORY


def test_step_advances_gamma_and_matches_the_controller():
    ref = circle_ref(speed=2.0)
    core = AgentCore(ref, 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, gamma0=1.0)
    assert core.gamma_dot == 2.0                 # eta(0) = 0 by default
    r = ref(1.0)
    res = core.step(0.0, 0.01, r.p, r.dp * r.v, r.psi, [0.0, 0.0, 3.8],
                    {2: NeighborGamma(1.0, 2.0, 0.0, 0)}, step=0, latency=0)
    assert res.gamma == 1.0 and res.v_tilde == pytest.approx(0.0)
    assert res.output.gamma_ddot == pytest.approx(0.0, abs=1e-9)
    assert core.gamma == pytest.approx(1.02, abs=1e-9)       # on the path at v_L: exact advance
    assert core.gamma_dot == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize('p, match', [([math.nan, 0.0, 0.0], 'UAV state or cable force is not finite')])
def test_step_rejects_non_finite_state_and_keeps_gamma(p, match):
    core = AgentCore(circle_ref(), 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, gamma0=1.0)
    with pytest.raises(ValueError, match=match):
        core.step(0.0, 0.01, p, np.zeros(3), 0.0, np.zeros(3), {}, step=0, latency=0)
    assert core.gamma == 1.0


def test_bad_gamma0_rejected():
    with pytest.raises(ValueError, match='gamma0 must be finite'):
        AgentCore(circle_ref(), 4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81, gamma0=math.nan)

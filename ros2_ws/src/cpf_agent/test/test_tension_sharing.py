"""Tension sharing (docs/tension_sharing.md): the path follower cancels the designed cable force of
its slot and yields along its wire to an excess tension; the load's mass is learned once."""
import math

import numpy as np
import pytest

from cpf_agent.agent_mission import agent_reference
from cpf_agent.controller import TENSION_YIELD, Gains, PathFollower
from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario


@pytest.fixture(scope='module')
def slot():
    scn = load_scenario(None, uav_count=6)
    fp = formation_paths(scn)[2]
    return scn, fp, agent_reference(fp, 1.0)


def _follower():
    return PathFollower(4.0, [0.3, 0.3, 0.3], Gains.paper())


def test_the_designed_force_replaces_the_measured_one(slot):
    scn, fp, ref_fn = slot
    ref = ref_fn(30.0)
    f = _follower()
    f.load_mass = scn.load_mass
    u = np.array(ref.wire_dir)
    t_d = scn.load_mass * ref.tension_per_kg
    tau_d = -t_d * u
    p, v = ref.p + [0.01, -0.02, 0.005], ref.dp * ref.v + [0.1, 0.0, -0.05]
    out = f.compute(p, v, ref.psi + 0.01, tau_d, 30.0, ref.v, ref)
    paper = _follower().compute(p, v, ref.psi + 0.01, tau_d, 30.0, ref.v, ref._replace(wire_dir=None, tension_per_kg=None))
    assert out.force == pytest.approx(paper.force, abs=1e-12)      # measured == designed: the same law
    # a transverse error of the measurement changes nothing; an excess tension d along u_i makes the
    # UAV yield: the force changes by -TENSION_YIELD d u_i
    w = np.cross(u, [0.0, 0.0, 1.0])
    assert f.compute(p, v, ref.psi, tau_d + 0.7 * w, 30.0, ref.v, ref).force == \
        pytest.approx(f.compute(p, v, ref.psi, tau_d, 30.0, ref.v, ref).force, abs=1e-12)
    d = 0.3
    diff = f.compute(p, v, ref.psi, tau_d - d * u, 30.0, ref.v, ref).force - \
        f.compute(p, v, ref.psi, tau_d, 30.0, ref.v, ref).force
    assert diff == pytest.approx(-TENSION_YIELD * d * u, abs=1e-12)
    assert 0.0 < TENSION_YIELD < 1.5      # stable range of the discrete loop (docs/tension_sharing.md)


def test_without_the_load_mass_the_paper_law_is_used(slot):
    _, _, ref_fn = slot
    ref = ref_fn(10.0)
    tau = np.array([0.3, -0.2, -1.5])
    a = _follower().compute(ref.p, ref.dp * ref.v, ref.psi, tau, 10.0, ref.v, ref)
    b = _follower().compute(ref.p, ref.dp * ref.v, ref.psi, tau, 10.0, ref.v,
                            ref._replace(wire_dir=None, tension_per_kg=None))
    assert a.force == pytest.approx(b.force, abs=0)


def test_the_load_mass_is_learned_from_the_first_taut_measurement(slot):
    scn, fp, ref_fn = slot
    f = _follower()
    f.observe_load([0.0, 0.0, 0.0], ref_fn)            # slack: nothing learned
    assert f.load_mass is None
    s = ref_fn.start_tension_per_kg
    f.observe_load([0.0, 0.6 * 1.7 * s, -0.8 * 1.7 * s], ref_fn)
    assert f.load_mass == pytest.approx(1.7)
    f.observe_load([0.0, 0.0, -100.0], ref_fn)          # once only
    assert f.load_mass == pytest.approx(1.7)
    g = _follower()
    ref_fn2 = agent_reference(fp, 1.0, load_mass=2.5)   # a mission that says it
    g.observe_load([0.0, 0.0, -1.0], ref_fn2)
    assert g.load_mass == 2.5
    assert math.isfinite(s) and s > 0

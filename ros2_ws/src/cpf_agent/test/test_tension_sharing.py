"""Tension sharing (docs/tension_sharing.md): the path follower cancels the designed cable force of
its slot and yields along its wire to an excess tension; the load's mass is learned once."""
import math

import numpy as np
import pytest

from cpf_agent.agent_mission import agent_reference
from cpf_agent.controller import TENSION_YIELD, PathFollower
from cpf_core.formation import formation_paths
from cpf_core.scenario import load_scenario

from agent_refs import paper_gains


@pytest.fixture(scope='module')
def slot():
    scn = load_scenario(None, uav_count=6)
    fp = formation_paths(scn)[2]
    return scn, fp, agent_reference(fp, 1.0)


def _follower():
    return PathFollower(4.0, [0.3, 0.3, 0.3], paper_gains(), 9.81)


@pytest.mark.parametrize('kappa', [TENSION_YIELD, 0.0, -0.5, -1.0])
def test_the_designed_force_replaces_the_measured_one(slot, kappa):
    """kappa: the controller's tension_yield (TENSION_YIELD, or the tilt law's load_control.tension_yield)."""
    scn, fp, ref_fn = slot
    ref = ref_fn(30.0)
    f = _follower()
    f.load_mass = scn.load_mass
    f.tension_yield = kappa
    u = np.array(ref.wire_dir)
    t_d = scn.load_mass * ref.tension_per_kg
    tau_d = -t_d * u
    p, v = ref.p + [0.01, -0.02, 0.005], ref.dp * ref.v + [0.1, 0.0, -0.05]
    out = f.compute(p, v, ref.psi + 0.01, tau_d, 30.0, ref.v, ref)
    paper = _follower().compute(p, v, ref.psi + 0.01, tau_d, 30.0, ref.v, ref._replace(wire_dir=None, tension_per_kg=None))
    assert out.force == pytest.approx(paper.force, abs=1e-12)      # measured == designed: the same law
    # a transverse error of the measurement changes nothing; an excess tension d along u_i makes the
    # UAV yield: the force changes by -kappa d u_i
    w = np.cross(u, [0.0, 0.0, 1.0])
    assert f.compute(p, v, ref.psi, tau_d + 0.7 * w, 30.0, ref.v, ref).force == \
        pytest.approx(f.compute(p, v, ref.psi, tau_d, 30.0, ref.v, ref).force, abs=1e-12)
    d = 0.3
    diff = f.compute(p, v, ref.psi, tau_d - d * u, 30.0, ref.v, ref).force - \
        f.compute(p, v, ref.psi, tau_d, 30.0, ref.v, ref).force
    assert diff == pytest.approx(-kappa * d * u, abs=1e-12)
    if kappa == -1.0:                     # cancels the measured tension along u_i: the paper's law there
        tau_m = tau_d - d * u
        assert f.compute(p, v, ref.psi, tau_m, 30.0, ref.v, ref).force == pytest.approx(
            _follower().compute(p, v, ref.psi, tau_m, 30.0, ref.v, ref._replace(wire_dir=None, tension_per_kg=None)).force,
            abs=1e-12)


def test_paper_yaml_flies_the_sharings_own_yield():
    """paper.yaml's load_control.tension_yield is TENSION_YIELD, the sharing's own: so the tilt law flies
    the yield that every other phase and the paper's law fly, and every digest stays the same. The
    value lies in the discrete loop's stable range (docs/tension_sharing.md: below 1.5)."""
    assert load_scenario(None).load_control.tension_yield == TENSION_YIELD
    assert 0.0 < TENSION_YIELD < 1.5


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


def test_a_capped_reference_cancels_no_more_than_the_wire_carries(slot):
    """Setting a load down (cpf_core.phases.PhaseRef.capped): the feed-forward is the designed
    tension while the wire carries at least that, the measured one when it carries less (a wire
    that goes slack as the load touches the ground cancels nothing)."""
    from cpf_core.phases import PhaseRef
    scn, fp, ref_fn = slot
    r = ref_fn(30.0)
    f = _follower()
    f.load_mass = scn.load_mass
    u = np.array(r.wire_dir)
    t_d = scn.load_mass * r.tension_per_kg
    ref = PhaseRef(r.p, r.dp * r.v, np.zeros(3), r.psi, r.wire_dir, r.tension_per_kg, 1.0, capped=True)
    p, v = r.p + [0.01, -0.02, 0.005], r.dp * r.v
    no_wire = PhaseRef(r.p, r.dp * r.v, np.zeros(3), r.psi, None, None, 1.0)

    def force(ref, tension):
        return f.compute(p, v, r.psi, -tension * u, 0.0, 1.0, ref).force

    # the paper's law (measured) when the wire carries less than the design ...
    for t_m in (0.0, 0.4 * t_d):
        assert force(ref, t_m) == pytest.approx(force(no_wire, t_m), abs=1e-12)
    # ... and the design, without the yield, when it carries more: an excess tension changes nothing
    assert force(ref, 1.3 * t_d) == pytest.approx(force(ref, t_d), abs=1e-12)
    assert force(ref, t_d) == pytest.approx(force(no_wire, t_d), abs=1e-12)

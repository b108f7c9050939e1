"""Helpers of the cpf_sim tests (importable from every test folder: pytest.ini ``pythonpath``)."""
import functools
import math

import numpy as np

from cpf_core.geometry import formation_offsets
from cpf_core.scenario import paper_scenario
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state
from cpf_sim.params import SimParams


@functools.lru_cache(maxsize=None)
def _scenario(n):
    return paper_scenario(uav_count=n)


TEST_FRICTION = 0.5     # [-] the ground's Coulomb coefficient of the tests that give a ground_z and no friction


def paper_params(n: int = 3, **overrides) -> SimParams:
    """SimParams of the built-in paper scenario (rescaled to n UAVs), with ``overrides`` (a ground_z
    without a friction gets TEST_FRICTION: the paper has no ground)."""
    if overrides.get('ground_z') is not None:
        overrides.setdefault('friction', TEST_FRICTION)
    return SimParams.from_scenario(_scenario(n), **overrides)


def random_params(n: int, rng, **overrides) -> SimParams:
    """paper_params(n) with seeded random masses, inertias, drags, attitude loops and load mass
    (every term of the model exercised with unequal UAVs), and ``overrides``."""
    return paper_params(n, mass=rng.uniform(3.0, 5.0, n), inertia=rng.uniform(0.06, 0.15, (n, 3)),
                        drag=rng.uniform(0.0, 0.5, (n, 3)), att_natural_frequency=rng.uniform(20, 30, n),
                        att_damping_ratio=rng.uniform(0.7, 1.0, n), load_mass=rng.uniform(1.0, 2.0), **overrides)


def flown_state(P: SimParams, rng, steps: int, force_sigma: float):
    """(Dynamics(P), a state, the hover forces): the hover formation about a load at 10 m up (every
    wire at 60 deg elevation, or straight down for one UAV; the yaws seeded random), flown
    ``steps`` steps under the hover forces plus seeded noise of ``force_sigma`` [N] and yaw rates
    of 0.5 rad/s sigma, off the hover (velocities, rates, a small attitude error) with the wires
    taut."""
    n = P.n_uav
    load = np.array([0.0, 0.0, -10.0])
    el = np.full(n, math.radians(60.0)) if n > 1 else np.array([math.pi / 2])
    rho = formation_offsets(el, 2 * np.pi * np.arange(n) / n, P.wire_length)
    s, f = hover_state(P, load + rho, load, yaw=rng.uniform(-3, 3, n), max_imbalance=1e-6)
    dyn = Dynamics(P)
    for _ in range(steps):
        s, _ = dyn.step(s, (f + rng.normal(0, force_sigma, (n, 3)), rng.normal(0, 0.5, n)))
    return dyn, s, f

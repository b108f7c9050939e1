"""Helpers of the cpf_sim tests (importable from every test folder: pytest.ini ``pythonpath``)."""
import functools

from cpf_core.scenario import paper_scenario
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

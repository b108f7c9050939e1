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

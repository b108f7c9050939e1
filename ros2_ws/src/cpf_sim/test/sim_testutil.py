"""Helpers of the cpf_sim tests (importable from every test folder: pytest.ini ``pythonpath``)."""
import functools

from cpf_core.scenario import paper_scenario
from cpf_sim.params import SimParams


@functools.lru_cache(maxsize=None)
def _scenario(n):
    return paper_scenario(uav_count=n)


def paper_params(n: int = 3, **overrides) -> SimParams:
    """SimParams of the built-in paper scenario (rescaled to n UAVs), with ``overrides``."""
    return SimParams.from_scenario(_scenario(n), **overrides)

"""Each pytest-xdist worker of scripts/test.sh has a ROS domain of its own (the root conftest.py):
no two workers of a run share one, and every domain is one the suite may use."""
import importlib.util
import os

import pytest

from cpf_testutil import ROOT

_spec = importlib.util.spec_from_file_location('root_conftest', os.path.join(ROOT, 'conftest.py'))
root_conftest = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(root_conftest)


@pytest.mark.parametrize('workers', [1, 2, 3, 8])
@pytest.mark.parametrize('base', [20, 21, 59, 98, 99])
def test_the_workers_of_a_run_have_distinct_domains_in_range(base, workers):
    got = [root_conftest.worker_domain(base, f'gw{i}', workers) for i in range(workers)]
    assert got[0] == base
    assert len(set(got)) == workers
    assert all(d in root_conftest.DOMAINS for d in got)


def test_two_workers_are_half_the_range_apart():
    assert [root_conftest.worker_domain(30, f'gw{i}', 2) for i in (0, 1)] == [30, 70]
    assert [root_conftest.worker_domain(90, f'gw{i}', 2) for i in (0, 1)] == [90, 50]

"""Fixtures for the system tests. Helpers live in cpf_testutil (on the import path: pytest.ini)."""
import pytest

from cpf_testutil import Procs


@pytest.fixture
def procs(tmp_path):
    pr = Procs(str(tmp_path))
    try:
        yield pr
    finally:
        pr.stop_all()

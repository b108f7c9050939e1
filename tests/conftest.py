"""Fixtures for the system tests. Helpers live in cpf_testutil (importable: this folder is put on sys.path)."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cpf_testutil import Procs  # noqa: E402


@pytest.fixture
def procs(tmp_path):
    pr = Procs(str(tmp_path))
    try:
        yield pr
    finally:
        pr.stop_all()

"""analysis/comm_theory.py: the delay margin of the coordination law against known cases."""
import importlib.util
import os

import pytest

_spec = importlib.util.spec_from_file_location('comm_theory', os.path.join(os.path.dirname(__file__), 'comm_theory.py'))
theory = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(theory)


def test_the_papers_gains_tolerate_about_50_ms():
    assert theory.delay_margin(30.0, 30.0) == pytest.approx(0.051, abs=0.003)


def test_smaller_gains_tolerate_much_more_and_no_prediction_any_delay():
    assert theory.delay_margin(2.0, 10.0) > 1.0
    assert theory.delay_margin(30.0, 30.0, predict=False) is None     # the own undelayed term dominates


def test_no_delay_is_stable():
    assert theory.rightmost_root(50.0, 930.0, 0.0, True) < 0

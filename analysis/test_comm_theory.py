"""analysis/comm_theory.py: the delay margins of the coordination law against analytic answers."""
import cmath
import importlib.util
import math
import os

import pytest

_spec = importlib.util.spec_from_file_location('comm_theory', os.path.join(os.path.dirname(__file__), 'comm_theory.py'))
theory = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(theory)

K1, K2, KETA = 30.0, 30.0, 20.0
C, D = K1 * (1 + K2), KETA + K2


def analytic_common_mode_margin(deg):
    """F = 1, lambda = deg: |P(iw)| = c deg at w^2 = 2 c deg - d^2, and e^{-i w tau} = P(iw) / (c deg)."""
    w = math.sqrt(2 * C * deg - D * D)
    p = complex(C * deg - w * w, D * w)
    return ((-cmath.phase(p / (C * deg))) % (2 * math.pi)) / w


@pytest.mark.parametrize('est', ['hold', 'nominal'])
def test_without_the_filter_the_common_mode_has_a_finite_margin(est):
    assert theory.delay_margin(est, K1, K2, KETA, ('complete', 3)) == pytest.approx(analytic_common_mode_margin(2), rel=1e-6)
    assert analytic_common_mode_margin(2) == pytest.approx(0.145, abs=1e-3)
    assert theory.delay_margin(est, K1, K2, KETA, ('complete', 12)) == pytest.approx(analytic_common_mode_margin(11), rel=1e-6)


@pytest.mark.parametrize('graph', [('complete', 3), ('ring', 6), ('ring', 12), ('complete', 12)])
def test_the_filter_makes_every_mode_stable_for_every_delay(graph):
    assert theory.delay_margin('filtered', K1, K2, KETA, graph) is None
    assert theory.delay_margin('filtered', K1, K2, KETA, graph, factor=1.01) is None      # T > 1 / d suffices


def test_a_filter_faster_than_one_over_d_is_not_enough():
    m = theory.delay_margin('filtered', K1, K2, KETA, ('complete', 12), factor=0.3)
    assert m is not None and 0.0 < m < theory.TAU_MAX


def test_the_first_order_prediction_tolerates_about_50_ms_on_the_papers_graph():
    deg, _ = theory.graph_modes('complete', 3)
    assert theory.mode_margin('first-order', K1, K2, KETA, deg, -1.0) == pytest.approx(0.051, abs=0.003)


def test_no_delay_is_stable():
    f = theory.char('filtered', C, D, 2, -1.0, 0.0, 0.04)
    assert theory.rightmost_root(f, False) < 0

"""cpf_sim.viz: NED -> ENU and the tension colour map (pure)."""
import numpy as np
import pytest

from cpf_sim.viz import NED_TO_ENU, ned_to_enu, tension_colors


@pytest.mark.parametrize('ned,enu', [([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),      # north -> +y
                                     ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),      # east -> +x
                                     ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]),     # down -> -z
                                     ([1.0, -2.0, -10.0], [-2.0, 1.0, 10.0])])
def test_ned_to_enu(ned, enu):
    np.testing.assert_array_equal(ned_to_enu(ned), enu)
    np.testing.assert_array_equal(NED_TO_ENU @ np.array(ned), enu)
    assert np.linalg.det(NED_TO_ENU) == pytest.approx(1.0)    # a proper rotation


def test_tension_colors():
    c = tension_colors([0.0, 3.8, 7.6, 20.0, 3.8], [True, True, True, True, False], 3.8)
    np.testing.assert_allclose(c[0], [0, 0, 1, 1])      # 0 N: blue
    np.testing.assert_allclose(c[1], [0, 1, 0, 1])      # nominal: green
    np.testing.assert_allclose(c[2], [1, 0, 0, 1])      # 2 x nominal: red
    np.testing.assert_allclose(c[3], [1, 0, 0, 1])      # clipped
    np.testing.assert_allclose(c[4], [0.6, 0.6, 0.6, 0.6])   # slack: grey

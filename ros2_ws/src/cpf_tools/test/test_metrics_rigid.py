"""The rigid load's metrics (cpf_tools.metrics_rigid; issue 32) on the in-process loop's data of the
box (config/box.yaml, 26 s: the cruise starts at 18 s), against the same angles computed here from the
load's quaternions and the level formation's desired attitude; a point-mass run has none."""
import math
import os

import numpy as np

from cpf_tools import loop_data
from cpf_tools.bagmetrics import compute_metrics
from cpf_tools.metrics_rigid import has_rigid, load_attitude_errors

ROOT = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..')


def test_the_box_runs_attitude_metrics_are_its_angles_against_level_with_its_heading():
    data = loop_data.run(scenario=os.path.join(ROOT, 'config', 'box.yaml'), duration=26.0)
    assert has_rigid(data)
    m = compute_metrics(data)['rigid']
    att, tilt = load_attitude_errors(data)
    assert m['cruise_samples'] > 50
    assert np.isfinite(att).all() and np.isfinite(tilt).all()
    # the tilt, computed here: the angle of each quaternion's body z axis from the vertical
    x, y, z, w = np.asarray(data['load_quat'], dtype=float).T
    np.testing.assert_allclose(tilt, np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1))), atol=1e-9)
    # held level (cpf_core.level_formation): the box's cruise within 0.5 deg of it, where the point
    # mass's frame would have tilted it by atan(v^2 / (R g)) = 5.24 deg (docs/rigid_load.md)
    assert m['attitude_error_max_deg'] < 0.5 and m['tilt_max_deg'] < 0.5
    assert m['tilt_rms_deg'] <= m['attitude_error_rms_deg'] + 1e-9          # the tilt is a part of the error
    # the first state is level with the heading at gamma = 0; the team's mean gamma there is the mean
    # of the rescaled gamma0 (0, 0.25, 0, 0.25 m): 0.125 m of heading on the 10 m circle
    assert tilt[0] < 1e-9 and abs(att[0] - math.degrees(0.125 / 10.0)) < 0.01
    paper = loop_data.run(duration=1.0)
    assert not has_rigid(paper) and 'rigid' not in compute_metrics(paper)

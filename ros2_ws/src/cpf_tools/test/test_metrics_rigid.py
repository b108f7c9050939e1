"""The rigid load's metrics (cpf_tools.metrics_rigid; issue 32) on the in-process loop's data of the
box (config/box.yaml, 26 s: the cruise starts at 18 s), against the same angles computed here from the
simulator's own state and the formation's frame; a point-mass run has none."""
import math
import os

import numpy as np

from cpf_tools import loop_data
from cpf_tools.bagmetrics import compute_metrics
from cpf_tools.metrics_rigid import has_rigid, load_attitude_errors

ROOT = os.path.join(os.path.dirname(__file__), '..', '..', '..', '..')


def test_the_box_runs_attitude_metrics_are_its_angles_against_the_load_frame_and_level():
    data = loop_data.run(scenario=os.path.join(ROOT, 'config', 'box.yaml'), duration=26.0)
    assert has_rigid(data)
    m = compute_metrics(data)['rigid']
    att, tilt = load_attitude_errors(data)
    # the frame tilts with the load's acceleration: in the cruise on the 10 m circle at 3 m/s,
    # atan(v^2 / (R g)) = 5.24 deg, and the box turns with it (docs/rigid_load.md)
    assert m['cruise_samples'] > 50
    assert m['attitude_error_max_deg'] < 1.0
    assert abs(m['tilt_rms_deg'] - math.degrees(math.atan(9.0 / (10.0 * 9.81)))) < 0.3
    assert np.isfinite(att).all() and np.isfinite(tilt).all()
    # the first state's attitude is the load frame's at gamma = 0; the team's mean gamma there is
    # the mean of the rescaled gamma0 (0, 0.25, 0, 0.25 m): 0.125 m of heading on the 10 m circle
    assert abs(att[0] - math.degrees(0.125 / 10.0)) < 0.01
    paper = loop_data.run(duration=1.0)
    assert not has_rigid(paper) and 'rigid' not in compute_metrics(paper)

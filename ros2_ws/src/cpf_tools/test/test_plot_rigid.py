"""The rigid load's figure of cpf_tools.plot (rigid.png; issue 32, item 4) on the in-process loop's
data (cpf_tools.loop_data: the dict a bag gives): config/box.yaml for 4 s draws a real PNG, and
main (its bag reader patched to give the loop's data) writes rigid.png for the box only, not for
the paper's point mass."""
import os

import matplotlib
import numpy as np
import pytest

from cpf_tools import bagmetrics, loop_data, metrics_rigid, plot
from cpf_tools.doc_blocks import ROOT

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(scope='module')
def box():
    return loop_data.run(scenario=os.path.join(ROOT, 'config', 'box.yaml'), duration=4.0)


@pytest.fixture(scope='module')
def point():
    return loop_data.run(duration=1.0)


def test_fig_rigid_writes_a_png_of_the_boxs_angles(box, tmp_path):
    m = bagmetrics.compute_metrics(box)
    out = tmp_path / 'rigid.png'
    plot.fig_rigid(plt, box, m, out)
    assert out.is_file() and out.stat().st_size > 5000
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert plt.get_fignums() == []          # the figure is closed
    att, tilt = metrics_rigid.load_attitude_errors(box)
    assert np.isfinite(att).all() and tilt.max() > 1.0     # the start's rocking: something to draw


def test_fig_rigid_is_exported_and_documented():
    assert 'fig_rigid' in plot.__all__ and 'has_rigid' in plot.__all__
    assert 'rigid.png' in plot.__doc__


@pytest.mark.parametrize('case', ['box', 'point'])
def test_main_draws_rigid_png_only_for_a_rigid_load(case, box, point, tmp_path, monkeypatch):
    data = box if case == 'box' else point
    monkeypatch.setattr(bagmetrics, 'load_bag', lambda bag: data)
    out = tmp_path / 'fig'
    assert plot.main([str(tmp_path / 'bag'), '--out', str(out), '--snapshots', '2', '--dpi', '40']) == 0
    assert (out / 'tension.png').is_file()
    assert (out / 'rigid.png').is_file() == (case == 'box')

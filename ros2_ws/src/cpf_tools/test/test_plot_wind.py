"""The wind figure of cpf_tools.plot (wind.png) on the in-process loop's data (cpf_tools.loop_data:
the dict a bag gives): config/wind.yaml for 3 s draws a real PNG; main draws it only for a run in
air (plot.has_wind), which the calm paper scenario is not; main on each (its bag reader patched
to give the loop's data) writes wind.png for the windy run only."""
import os

import matplotlib
import pytest

from cpf_tools import bagmetrics, loop_data, plot
from cpf_tools.doc_blocks import ROOT

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

WIND_YAML = os.path.join(ROOT, 'config', 'wind.yaml')


@pytest.fixture(scope='module')
def windy():
    return loop_data.run(scenario=WIND_YAML, duration=3.0)


@pytest.fixture(scope='module')
def calm():
    return loop_data.run(duration=1.0)


def test_has_wind_is_true_in_wind_and_false_in_calm_air(windy, calm):
    assert plot.has_wind(windy)
    assert not plot.has_wind(calm)
    assert not calm['load_wind'].any() and not calm['uav_wind'].any()


def test_fig_wind_writes_a_png(windy, tmp_path):
    m = bagmetrics.compute_metrics(windy)
    out = tmp_path / 'wind.png'
    plot.fig_wind(plt, windy, m, out)
    assert out.is_file() and out.stat().st_size > 5000
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert plt.get_fignums() == []          # the figure is closed


def test_fig_wind_is_exported():
    assert 'fig_wind' in plot.__all__ and 'has_wind' in plot.__all__
    assert 'wind.png' in plot.__doc__


@pytest.mark.parametrize('case', ['windy', 'calm'])
def test_main_draws_wind_png_only_in_air(case, windy, calm, tmp_path, monkeypatch):
    data = windy if case == 'windy' else calm
    monkeypatch.setattr(bagmetrics, 'load_bag', lambda bag: data)
    out = tmp_path / 'fig'
    assert plot.main([str(tmp_path / 'bag'), '--out', str(out), '--snapshots', '2', '--dpi', '40']) == 0
    assert (out / 'tension.png').is_file()
    assert (out / 'wind.png').is_file() == (case == 'windy')

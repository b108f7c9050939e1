"""analysis/wind_runs.py without a run: every case's scenario loads with the air it names, calm air
has one run, the summary is the mean and the worst over the seeds, the table says both and whether
the bag equals the loop. Pure and fast (its block in docs/wind.md: tests/test_doc_blocks.py)."""
import math

import pytest

from cpf_core.scenario import scenario_from_dict
from cpf_tools import doc_blocks as _blocks

wind_runs = _blocks.load_script('analysis/wind_runs.py')


@pytest.mark.parametrize('config', list(wind_runs.CONFIGS))
@pytest.mark.parametrize('wind', list(wind_runs.WINDS))
def test_every_case_is_a_valid_scenario_with_its_air(config, wind):
    import yaml
    scn = scenario_from_dict(yaml.safe_load(wind_runs.scenario_text(config, wind, 3)))
    mean, sigma, gust, _ = wind_runs.WINDS[wind]
    assert scn.n == (6 if config == 'ring6' else 3)
    if mean is None:
        assert scn.wind is None                                  # the paper's plant
        return
    w = scn.wind
    assert w.carrier == pytest.approx(mean) if mean else w.mean is None
    if sigma:
        assert w.turbulence.seed == 3 and w.turbulence.params.sigma == (sigma,) * 3
        assert w.turbulence.params.scale[2] == pytest.approx(10.0)          # L_w = h (MIL-F-8785C)
    else:
        assert w.turbulence is None
    assert [g.amplitude for g in w.gusts] == ([gust] if gust else [])
    if gust:
        assert w.gusts[0].start == wind_runs.CONFIGS[config][1] < scn.duration


def test_the_figure8_is_one_lemniscate_at_1_m_s():
    import yaml
    from cpf_core.paths import make_path
    scn = scenario_from_dict(yaml.safe_load(wind_runs.scenario_text('figure8', 'calm', 1)))
    assert make_path(scn.path).length == pytest.approx(wind_runs.FIG8_LENGTH, abs=1e-5)
    assert scn.profile[-1][1] == pytest.approx(wind_runs.FIG8_LENGTH, abs=1e-5)
    assert max(p[3] for p in scn.profile) == 1.0


def test_calm_air_runs_once_and_turbulence_per_seed():
    assert wind_runs.seeds_of('calm', 5) == [1] and wind_runs.seeds_of('paper', 5) == [1]
    assert wind_runs.seeds_of('strong', 5) == [1, 2, 3, 4, 5]


def _run(config, wind, seed, rmse):
    r = {k: float(seed) for k in wind_runs.METRICS}
    r.update(config=config, wind=wind, seed=seed, load_error_rmse=rmse)
    return r


def test_the_summary_is_the_mean_and_the_worst_and_the_table_says_both():
    runs = [_run('circle3', 'breeze', s, x) for s, x in ((1, 0.1), (2, 0.4), (3, 0.25))]
    runs.append(_run('circle3', 'calm', 1, 0.003))
    summary = wind_runs.summarise(runs)
    assert [(r['config'], r['wind']) for r in summary] == [('circle3', 'calm'), ('circle3', 'breeze')]
    breeze = summary[1]
    assert breeze['load_error_rmse'] == {'mean': pytest.approx(0.25), 'worst': 0.4}
    assert breeze['slack_transitions'] == {'mean': 2.0, 'worst': 3.0}
    saved = {'summary': summary, 'bags': [{'case': 'circle3_breeze', 'equal': False, 'differ': ['tension']},
                                          {'case': 'circle3_calm', 'equal': True, 'differ': []}]}
    lines = wind_runs.table(saved).splitlines()
    assert len(lines) == 6 and lines[0].startswith('Each cell: the mean over the seeds')
    assert '| calm (still air) (1 run) | 0.003 |' in lines[4] and lines[4].endswith('| yes |')
    assert '| 0.250 (0.400) |' in lines[5] and lines[5].endswith('| NO: tension |')
    assert not math.isnan(breeze['load_error_max']['mean'])


"""analysis/load_law_runs.py and load_law_sweeps.py without a run: every case is a valid scenario with
the sensors, wind and radio it names; a noisy row is the worst seed of each figure; the sweeps' grid
and table. Pure and fast (their blocks in docs/load_control.md: tests/test_doc_blocks.py)."""
import numpy as np
import pytest
import yaml

from cpf_core.scenario import load_scenario, scenario_from_dict
from cpf_tools import doc_blocks as _blocks

runs = _blocks.load_script('analysis/load_law_runs.py')
sweeps = _blocks.load_script('analysis/load_law_sweeps.py')


@pytest.mark.parametrize('case', list(runs.cases()))
def test_every_case_is_a_valid_scenario_with_the_real_sensors(case):
    text = runs.cases()[case][1](4) + runs.sensors_text(4) + '\nload_control: {law: tilt}\n'
    scn = scenario_from_dict(yaml.safe_load(text))
    assert scn.sensors.seed == 4 and scn.sensors.position == 0.005 and scn.sensors.position_time == 10.0
    assert scn.load_control.tilt
    assert scn.n == (6 if case.endswith('ring6') else 3)
    if case == 'breeze_radio':
        assert (scn.comm.delay, scn.comm.loss, scn.comm.seed) == (0.1, 0.3, 4)
        assert set(scn.latency_steps) == {3}
    if case in ('tether', 'breeze', 'tether_figure8', 'breeze_radio') or case.endswith('ring6'):
        assert scn.wind.turbulence.seed == 4                       # the wind's seed is the run's


def test_config_sensors_yaml_is_a_scenario_of_its_own():
    scn = scenario_from_dict(yaml.safe_load(open(_blocks.ROOT + '/config/sensors.yaml')))
    assert not scn.sensors.perfect and scn.sensors.angle_bias == 0.2


def test_a_noisy_row_is_the_worst_seed_of_each_figure():
    base = dict(case='calm', law='tilt', sensing='real', load_error_rmse=0.01, load_error_max=0.02,
                path_error_rmse=0.03, tension_spread_mean=0.1, tension_spread_max=0.2, slack_after_2s=0,
                coordination_error_max=1e-3)
    rows = [dict(base, seed=1), dict(base, seed=2, load_error_rmse=0.05, tension_spread_max=0.1, slack_after_2s=3)]
    (w,) = runs.worst(rows)
    assert (w['seeds'], w['load_error_rmse'], w['tension_spread_max'], w['slack_after_2s']) == (2, 0.05, 0.2, 3)
    assert '| tilt | real, worst of 2 | 5.00 | 2.00 |' in runs.table(rows)


def test_the_sweeps_grid_and_its_table():
    jobs = sweeps.jobs()
    n = len(sweeps.LAWS) * (len(sweeps.WIND_LEVELS) + len(sweeps.DELAYS) * len(sweeps.LOSSES))
    assert len(jobs) == n == 36
    for sweep, x, loss, law, text in jobs:
        scn = scenario_from_dict(yaml.safe_load(text + sweeps._sensors() + f'load_control: {{law: {law}}}\n'))
        if sweep == 'radio':
            assert (scn.comm.delay, scn.comm.loss) == (x, loss) and scn.wind.carrier == pytest.approx(1.2)
        elif x > 0:
            assert scn.wind.carrier == pytest.approx(x) and scn.wind.turbulence.params.sigma[0] == pytest.approx(0.3 * x)
    rows = [dict(sweep=s, x=x, loss=lo, law=law, load_error_rmse=0.012, load_error_max=0.03, slack_after_2s=0)
            for s, x, lo, law, _ in jobs]
    t = sweeps.table(rows)
    assert t.count('1.20 / 3.0') == n and '| tilt, loss 0.5 |' in t


def test_the_rigid_dampers_sweep_sets_the_gain_in_the_scenario_and_tables_each_figure():
    """analysis/rigid_damper.py without a run: gain 0 is the paper's law, any other the tilt law with
    that pair_kp, on config/plate.yaml's and config/box_loss.yaml's text; the table has a column per gain."""
    import yaml
    from cpf_core.scenario import scenario_from_dict
    damper = _blocks.load_script('analysis/rigid_damper.py')
    paper = scenario_from_dict(yaml.safe_load(damper.scenario_text('plate', 0.0)))
    tilt = scenario_from_dict(yaml.safe_load(damper.scenario_text('box_loss', -3.0)))
    assert paper.load_control.law == 'paper' and paper.load_body is not None
    assert tilt.load_control.tilt and tilt.load_control.pair_kp == -3.0 and tilt.faults
    r = {'plate': {'cruise_rmse': 0.001, 'slack': 0}, 'box_loss': {'peak': 0.45, 'after_max': 0.011,
                                                                  'after_attitude_max': 3.16, 'slack': 0}}
    lines = damper.table([dict(r, pair_kp=0.0), dict(r, pair_kp=-2.5)]).splitlines()
    assert lines[0] == "| pair_kp [1/s²] | 0 (the paper's law) | -2.5 |"
    assert lines[2] == '| the plate, cruise load error RMS [cm] | 0.10 | 0.10 |' and len(lines) == 7


def test_the_tension_yield_study_sets_kappa_in_the_scenario_and_marks_a_met_row(tmp_path):
    """analysis/tension_yield.py without a run: every job is the tilt law with its kappa on its case's
    text (the real ones with config/sensors.yaml's sensors and the run's seed), or the paper's law for
    the calm row's bound; a cell is met only where every target of its row holds (cpf_tools.targets;
    calm: the paper's law's errors with the same sensing)."""
    study = _blocks.load_script('analysis/tension_yield.py')
    jobs = study.jobs()
    papers = len(study.PAPER_CASES) * (1 + study.SEEDS)
    assert len(jobs) == len(study.CASES) * (len(study.KAPPAS) + len(study.REAL_KAPPAS) * study.SEEDS) + papers
    for case, kappa, sensing, seed, text in jobs:
        scn = scenario_from_dict(yaml.safe_load(text))
        assert scn.load_control.tilt == (kappa is not None)
        assert kappa is None or scn.load_control.tension_yield == kappa
        assert scn.sensors.perfect == (sensing == 'perfect') and scn.n == (6 if case.endswith('ring6') else 3)
        assert sensing == 'perfect' and seed == 1 or scn.sensors.seed == seed
    base = dict(case='push', kappa=-0.5, sensing='perfect', seed=1, load_error_rmse=0.009, load_error_max=0.019,
                path_error_rmse=0.01, path_error_max=0.02, tension_spread_mean=0.02, tension_spread_max=0.049,
                slack_after_2s=0, coordination_error_max=1e-3)
    push = study.bounds('push', 'perfect', {})
    assert study.meets(base, push) and not study.meets(dict(base, tension_spread_max=0.05), push)
    assert not study.meets(dict(base, coordination_error_max=0.02), push)
    tether = study.bounds('tether', 'perfect', {})
    assert not study.meets(dict(base, slack_after_2s=1), tether) and study.meets(base, tether)
    assert study.meets(dict(base, load_error_rmse=1.0, load_error_max=0.029), study.bounds('gust', 'perfect', {}))
    calm = dict(base, case='calm')
    by = study.worst([dict(calm, kappa=None, seed=s, load_error_rmse=0.01 * s) for s in (1, 2)])
    assert study.bounds('calm', 'perfect', {}) == () and not study.meets(calm, ())          # no paper run: not met
    assert study.meets(dict(calm, load_error_rmse=0.02), study.bounds('calm', 'perfect', by))     # <= the worst paper seed's
    assert not study.meets(dict(calm, load_error_rmse=0.0201), study.bounds('calm', 'perfect', by))
    real = [dict(base, sensing='real', seed=1), dict(base, sensing='real', seed=2, load_error_max=0.05)]
    (w,) = study.worst(real).values()                                      # the worst seed of each figure
    assert (w['seeds'], w['load_error_rmse'], w['load_error_max']) == (2, 0.009, 0.05) and not study.meets(w, push)
    assert '| a steady 0.5 N push on the load, east, N = 3 | real, worst of 2 | 0.90 / 5.00;' in study.table(real)
    assert set(study.LABELS) == set(study.CASES)
    assert study.progress(dict(calm, kappa=None)) == "calm perfect seed 1 the paper's law: 0.90 cm, spread max 5 %, slack 0"
    assert study.progress(base) == 'push perfect seed 1 κ -0.5: 0.90 cm, spread max 5 %, slack 0'
    study.figure([base, dict(calm, kappa=None)], str(tmp_path / 'f.png'))      # the paper's rows are not drawn
    assert (tmp_path / 'f.png').stat().st_size > 0
    lines = study.table([base, dict(base, kappa=0.5, load_error_rmse=0.03)]).splitlines()
    assert lines[2].startswith('| case | sensing | κ = 0.5 (paper.yaml) | κ = -0.5 |')
    assert lines[4] == ('| a steady 0.5 N push on the load, east, N = 3 | perfect | 3.00 / 1.90; 2.0 / 4.9; 0 | '
                        '0.90 / 1.90; 2.0 / 4.9; 0 **met** | RMSE < 1 cm, max < 2 cm, spread < 5 %, '
                        'coordination < 1 cm, no slack |')


def test_the_tension_yields_model_leans_the_load_as_the_3d_model_does():
    """analysis/tension_yield.py's model(): its lean ratio is the steady lean of analysis/load_swing_theory.py's
    3-D model with the attitude lag (another derivation) at kappa over that at paper.yaml's 0.5, for every
    kappa of the study but -1, which it takes as -0.999 (K finite, and large)."""
    study = _blocks.load_script('analysis/tension_yield.py')
    lst = _blocks.load_script('analysis/load_swing_theory.py')
    P = lst.model_params()

    def lean(kappa):
        A, bF, cx = lst.closed_loop(lst.derived(dict(P, kappa=kappa)), channel='none', model='full', lag=True)
        return -cx @ np.linalg.solve(A, bF)
    rows = {row[0]: row[1:] for row in study.model()}
    for kappa in (0.0, -0.5, -0.8):
        assert rows[kappa][1] == pytest.approx(lean(kappa) / lean(0.5), rel=1e-9)
    assert 1e3 < rows[-1.0][0] < 1e5


def test_the_shift_study_sets_each_laws_gains_and_judges_a_row_as_tension_yield_does():
    """analysis/load_shift.py without a run: every job is its law's section over its case's text (the
    shift's gains, and ki where the law names it; real sensors with the run's seed for the laws flown
    with them; the paper's law for the calm row's bound), and its table marks a row met by
    tension_yield's bounds."""
    study = _blocks.load_script('analysis/load_shift.py')
    ty = _blocks.load_script('analysis/tension_yield.py')
    jobs = study.jobs()
    real = sum(1 for v in study.LAWS.values() if v[2])
    assert len(jobs) == len(ty.CASES) * (len(study.LAWS) + real * study.SEEDS) + len(ty.PAPER_CASES) * (1 + study.SEEDS)
    paper = load_scenario().load_control
    for case, law, sensing, seed, text in jobs:
        lc = scenario_from_dict(yaml.safe_load(text)).load_control
        assert lc.tilt == (law != study.PAPER)
        assert (lc.shift_kp, lc.shift_kd) == ((study.SHIFT_KP, study.SHIFT_KD) if law.startswith('shift') else (0.0, 0.0))
        assert lc.ki == (study.SHIFT_KI if law == 'shift_ki' else paper.ki)
        assert sensing == 'perfect' or study.LAWS.get(law, (0, 0, True))[2]
    base = dict(case='push', sensing='perfect', seed=1, load_error_rmse=0.009, load_error_max=0.019,
                path_error_rmse=0.01, path_error_max=0.02, tension_spread_mean=0.02, tension_spread_max=0.049,
                slack_after_2s=0, coordination_error_max=1e-3)
    rows = [dict(base, law='tilt', load_error_rmse=0.02), dict(base, law='shift_ki')]
    line = [x for x in study.table(rows).splitlines() if x.startswith('| a steady 0.5 N push')][0]
    assert line == ('| a steady 0.5 N push on the load, east, N = 3 | perfect | 2.00 / 1.90; 1.0; 2.0 / 4.9; 0 | – | '
                    '0.90 / 1.90; 1.0; 2.0 / 4.9; 0 **met** | RMSE < 1 cm, max < 2 cm, spread < 5 %, '
                    'coordination < 1 cm, no slack |')
    names = [m[0] for m in study.model()]
    assert names == list(study.LAWS) + ['ki_alone']


def test_the_shift_studys_split_of_the_error_is_an_orthonormal_one():
    """load_shift.split of the paper's law under the steady 0.5 N push (in-process): along, across and down
    are the components of p_load - p_L(gamma_bar) in an orthonormal frame, so their mean squares add up
    to metrics_wind's RMSE squared; the push leans the load by about 4.7 cm (docs/load_control.md), which
    is horizontal (the mean down is under a tenth of it)."""
    from cpf_tools.metrics_wind import wind_metrics
    study = _blocks.load_script('analysis/load_shift.py')
    runs = _blocks.load_script('analysis/load_law_runs.py')
    data, _ = runs.fly_text(runs.cases()['push'][1](1) + 'load_control: {law: paper}\n')
    s = study.split(data)
    rmse = wind_metrics(data)['load_error_rmse']
    assert sum(rms ** 2 for _, rms in s.values()) == pytest.approx(rmse ** 2, rel=1e-9)
    lean = np.hypot(s['along'][0], s['across'][0])
    assert 0.04 < lean < 0.055 and abs(s['down'][0]) < 0.1 * lean

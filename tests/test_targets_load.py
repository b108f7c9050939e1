"""The load-aware tilt law (issue 30, load_control.law: tilt) over whole missions of the paper, on
the in-process loop (the same states as the nodes: tests/test_loop_data_equals_bag.py's 'tilt'
case): in calm air it loses nothing against the paper's law, and under a steady 0.5 N push on the
load (config/load_tilt.yaml) it holds the load on its path with equal tensions, where the paper's
law lets it lean 4.7 cm with a 20 % spread. The bounds are cpf_tools.targets' (LOAD_CALM,
LOAD_PUSH), and with real sensors (config/sensors.yaml) the push is still carried (LOAD_PUSH_REAL). On
the ring of 6 in the fresh breeze (LOAD_BREEZE) it meets the largest error and misses the rest. In
the strong wind's worst seed its swing limit keeps the team in the air (LOAD_STRONG_ALOFT)."""
import math
import os
import tempfile

import numpy as np
import pytest

from cpf_testutil import ROOT
from cpf_tools import bagmetrics, loop_data, targets
from cpf_tools.metrics_wind import wind_metrics

pytestmark = pytest.mark.slow
PUSH = os.path.join(ROOT, 'config', 'load_tilt.yaml')
SENSORS = os.path.join(ROOT, 'config', 'sensors.yaml')


def _fly(text: str) -> dict:
    """The in-process loop's data of the scenario YAML ``text`` (over paper.yaml)."""
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write(text)
    try:
        return loop_data.run(scenario=f.name)
    finally:
        os.unlink(f.name)


def _run(text: str) -> dict:
    data = _fly(text)
    m = bagmetrics.compute_metrics(data)
    m['load'] = wind_metrics(data)
    return m


def test_in_calm_air_the_tilt_law_holds_the_load_at_least_as_close_as_the_papers():
    tilt, paper = _run('load_control: {law: tilt}\n'), _run('load_control: {law: paper}\n')
    assert targets.check(tilt, targets.LOAD_CALM) == []
    assert tilt['load']['load_error_rmse'] <= paper['load']['load_error_rmse']
    assert tilt['load']['load_error_max'] <= paper['load']['load_error_max']


def test_a_steady_push_on_the_load_is_carried_with_equal_tensions():
    with open(PUSH, encoding='utf-8') as f:
        text = f.read()
    tilt, paper = _run(text), _run(text.replace('law: tilt', 'law: paper'))
    assert targets.check(tilt, targets.LOAD_PUSH) == []
    assert paper['load']['load_error_rmse'] > 0.04 and paper['load']['tension_spread_max'] > 0.15   # the lean it takes away


def test_with_real_sensors_the_push_is_still_carried_and_the_papers_law_leans():
    """config/sensors.yaml's errors (GNSS/INS, load cell, cable angle) on every agent: the tilt law's
    agents share the slow part of their tilt over the links, so their sensors' biases do not part
    them; the load stays within LOAD_PUSH_REAL while the paper's law leans by the push (> 4 cm)."""
    with open(PUSH, encoding='utf-8') as f:
        text = f.read()
    with open(SENSORS, encoding='utf-8') as f:
        sensors = f.read()
    tilt, paper = _run(text + sensors), _run(text.replace('law: tilt', 'law: paper') + sensors)
    assert targets.check(tilt, targets.LOAD_PUSH_REAL) == []
    assert paper['load']['load_error_rmse'] > 0.04 > 3 * tilt['load']['load_error_rmse']


def test_the_ring_of_six_in_the_fresh_breeze_is_held_under_the_issues_largest_error():
    """analysis/load_law_runs.py's case breeze_ring6 with perfect sensing (its five seeds of real
    sensors are in docs/load_control.md's table): the tilt law keeps the load under LOAD_BREEZE's
    15 cm at most and LOAD_BREEZE_HELD's 10 cm, an RMSE under a fifth of the paper's law's
    (measured: a seventh), and misses exactly the RMSE, the spread and
    the slack (266 transitions: each slack spell now restarts the law's rate observer; before,
    the spell's one Euler step sent b to max_bias and the load to 9.8 cm, 26.6 cm at most)."""
    from cpf_tools.doc_blocks import load_script
    text = load_script('analysis/load_law_runs.py').cases()['breeze_ring6'][1](1)
    tilt, paper = _run(text + 'load_control: {law: tilt}\n'), _run(text + 'load_control: {law: paper}\n')
    missed = [key for key, value, op, bound, ok, _ in targets.rows(tilt, targets.LOAD_BREEZE) if not ok]
    assert missed == ['load.load_error_rmse', 'load.tension_spread_max', 'slack_transitions_after_2s']
    assert targets.check(tilt, targets.LOAD_BREEZE_HELD) == []
    assert paper['load']['load_error_rmse'] > targets.LOAD_BREEZE_GAIN * tilt['load']['load_error_rmse']


def test_the_strong_winds_authority_speed_and_the_tilt_each_balance_needs():
    """analysis/strong_authority.py: U* against a hand calculation of paper.yaml's UAV on the ring of
    6 (4 kg, 30 deg, C_dA 0.163 m^2 and the load's 0.0945 / 6; the 1 kg load on wires at 60 deg:
    T = 9.81 / (6 sin 60) N), 14.38 m/s. Then beyond() against U*: a UAV whose wire pulls it
    downwind (T cos mu along the air) and whose horizontal force is the drag at U* needs exactly its
    30 deg; 1e-6 below U* it holds, 1e-6 above it does not; with the wire's pull against the air
    it holds to 1.04 U* (3 % past it here). The air speed is the horizontal |w - v|."""
    from cpf_tools.doc_blocks import load_script
    study = load_script('analysis/strong_authority.py')
    s = study.scenario_of(load_script('analysis/load_law_runs.py').cases()['strong_ring6'][1](1))
    mu, tilt, m, g = math.pi / 3, math.pi / 6, 4.0, 9.81
    T = 1.0 * g / (6 * math.sin(mu))
    hold = (m * g + T * math.sin(mu)) * math.tan(tilt) - T * math.cos(mu)
    u_star = math.sqrt(2 * hold / (1.225 * (0.163 + 0.0945 / 6)))
    assert study.authority_speed(s) == pytest.approx(u_star, rel=1e-12) and 14.38 < u_star < 14.39

    def drag_at(u):
        return 0.5 * 1.225 * (0.163 + 0.0945 / 6) * u * u
    steps = np.zeros((4, 1, 3))
    wire = np.zeros((4, 1, 3))
    for k, (u, side) in enumerate([(0.0, 1.0), (u_star * (1 - 1e-6), 1.0), (u_star * (1 + 1e-6), 1.0),
                                   (u_star * 1.03, -1.0)]):             # against: holds to 1.04 U*
        steps[k, 0, 1] = drag_at(u)                               # the drag along +y (east)
        wire[k, 0] = (0.0, side * T * math.cos(mu), T * math.sin(mu))  # down, and with (+1) or against the air
    wind = np.zeros((4, 1, 3))
    wind[:, 0] = (3.0, 4.0, -9.0)                                # the vertical part is not counted
    data = {'t': [0.0, 0.01, 0.02, 0.03], 'uav_drag': steps, 'cable_force': wire, 'uav_wind': wind,
            'uav_vel': np.tile([1.0, 1.0, 0.5], (4, 1, 1))}
    air, count, first = study.beyond(data, [m], tilt, g)
    assert (air, count, first) == (pytest.approx(math.sqrt(2.0 ** 2 + 3.0 ** 2), rel=1e-12), 1, 0.02)


def test_in_the_strong_winds_worst_seed_the_swing_limit_keeps_the_team_in_the_air():
    """Seed 2 of the strong wind on the ring of 6 (analysis/strong_authority.py's table, perfect
    sensing): the air holds the UAVs past their tilt for seconds, and the tilt law's team, with
    paper.yaml's swing limit of 1 m, keeps every UAV at least LOAD_STRONG_ALOFT above z = 0 (7.9 m
    measured). Without the limit it was driven to 11.7 m below z = 0 (the table's 'no swing limit'
    row; that run is chaotic, so only the case with the limit is held here). The load's error is
    the row's (< 15 cm is beyond these vehicles: docs/load_control.md)."""
    from cpf_tools.doc_blocks import load_script
    text = load_script('analysis/load_law_runs.py').cases()['strong_ring6'][1](2) + 'load_control: {law: tilt}\n'
    data = _fly(text)
    lowest = -float(np.max(np.asarray(data['uav_pos'], dtype=float)[..., 2]))
    assert lowest > targets.LOAD_STRONG_ALOFT, f'the lowest UAV flew {lowest:.2f} m above z = 0'

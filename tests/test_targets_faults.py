"""Losing a vehicle (issue 21): a ring of six loses a hook, four lose an agent; their targets over
whole missions, on the in-process loop's runs (tests/target_runs.py). The bounds are
cpf_tools.targets'; a test restates none."""
import pytest

from cpf_core.faults import faults_from_text
from cpf_tools import bagmetrics, loop_data, targets
from target_runs import RUNS, digest_test, run

pytestmark = pytest.mark.slow


test_the_in_process_loop_reproduces_the_bags_digest = digest_test('faults')


# ------------------------------------------------------------------ losing a vehicle (was test_faults.py)
def _check_loss(m, n, lost, kind, t_loss):
    f = m['fault']
    assert [(x['uav'], x['kind']) for x in f['losses']] == [(lost, kind)]
    assert f['losses'][0]['t'] == pytest.approx(t_loss, abs=1e-9)
    assert f['survivors'] == n - 1
    assert targets.check(m, targets.FAULT) == []


def test_a_ring_of_six_loses_uav_3_and_five_complete_the_mission():
    data, m = run('fault_ring6')
    _check_loss(m, 6, 3, 'release', 20.0)
    assert data['released'][-1].tolist() == [False, False, True, False, False, False]


def test_four_lose_uav_2_to_a_dead_agent_and_three_complete_the_mission():
    _, m = run('fault_complete4')
    _check_loss(m, 4, 2, 'failsafe', 20.5)              # agent dead at 20 s, held 0.5 s, released
    assert m['stale_commands'] == 50                    # the 50 steps its command was held


def test_a_fault_given_to_the_loop_replaces_the_scenarios():
    """What `--fault 2:agent_dies:3` gives the sim (tests/test_faults.py launches it): the loss at 3.5 s."""
    data = loop_data.run(scenario=RUNS['fault_complete4'][0], duration=7.0, faults=faults_from_text('2:agent_dies:3', 4))
    assert bagmetrics.losses(data) == [{'uav': 2, 't': pytest.approx(3.5), 'kind': 'failsafe'}]


def test_three_lose_uav_1_and_the_pair_law_damps_the_survivors_swing():
    """config/fault_three.yaml with --law tilt: the tilt law, and after the loss the pair's law (b = pair_kp e on
    the survivors' frame). The swing that the paper's law leaves at 0.44 m 10 s after the loss is
    damped within issue 21's 5 cm, and every bound of the loss holds but the first swing's peak,
    which no move of the pair that the UAVs can fly keeps under 0.5 m (docs/load_control.md, "Two
    after a loss": 1.46 m for the 6 s move, as the paper's law)."""
    data, m = run('fault_three_tilt')
    f = m['fault']
    assert [(x['uav'], x['kind']) for x in f['losses']] == [(1, 'release')] and f['survivors'] == 2
    missed = [key for key, value, op, bound, ok, _ in targets.rows(m, targets.FAULT) if not ok]
    assert missed == ['fault.load_path_error_peak']
    assert 1.3 < f['load_path_error_peak'] < 1.6


def test_the_loops_law_override_is_the_scenarios_law(tmp_path):
    """ClosedLoop(law='tilt') over config/fault_three.yaml (launch.sh --law's path through
    broadcast_mission) flies what the scenario's own load_control.law: tilt flies: the same states,
    field by field."""
    import numpy as np
    scenario = RUNS['fault_three_tilt'][0]
    own = tmp_path / 'fault_three_tilt.yaml'
    own.write_text(open(scenario).read() + '\nload_control:\n  law: tilt\n')
    a = loop_data.run(scenario=str(own), duration=3.0)
    b = loop_data.run(scenario=scenario, duration=3.0, law='tilt')
    for key in ('uav_pos', 'uav_vel', 'load_pos', 'tension', 'commanded_force'):
        assert np.array_equal(a[key], b[key]), key
    assert a['mission']['law'] == b['mission']['law'] == 1

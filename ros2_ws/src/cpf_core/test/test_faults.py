"""The ``faults:`` section and the checks of a fault request (cpf_core.faults): every refusal
names the key and says why; the scenario refuses what the sim would refuse at runtime."""
import pytest

from cpf_core.faults import Fault, FaultError, faults_from_list, faults_from_text, request_problem
from cpf_core.scenario import ScenarioError, paper_scenario, scenario_from_dict


def test_entries_are_taken_and_ordered_by_time_then_uav():
    got = faults_from_list([{'uav': 3, 'at': 20, 'kind': 'release'}, {'uav': 2, 'at': 5.5, 'kind': 'agent_dies'},
                            {'uav': 1, 'at': 5.5, 'kind': 'release'}], 6)
    assert got == (Fault(1, 5.5, 'release'), Fault(2, 5.5, 'agent_dies'), Fault(3, 20.0, 'release'))
    assert faults_from_list(None, 3) == () and faults_from_list([], 3) == ()


@pytest.mark.parametrize('entries, n, message', [
    ([{'uav': 7, 'at': 1, 'kind': 'release'}], 3, 'faults[0].uav: unknown UAV 7: the team has UAVs 1..3'),
    ([{'uav': 0, 'at': 1, 'kind': 'release'}], 3, 'faults[0].uav: unknown UAV 0'),
    ([{'uav': 1.5, 'at': 1, 'kind': 'release'}], 3, 'faults[0].uav: unknown UAV 1.5'),
    ([{'uav': True, 'at': 1, 'kind': 'release'}], 3, 'faults[0].uav: unknown UAV True'),
    ([{'uav': 1, 'at': -1, 'kind': 'release'}], 3, 'faults[0].at: -1 s is in the past'),
    ([{'uav': 1, 'at': float('nan'), 'kind': 'release'}], 3, 'faults[0].at: must be a finite time'),
    ([{'uav': 1, 'at': 'soon', 'kind': 'release'}], 3, "faults[0].at: must be a time [s sim], got 'soon'"),
    ([{'uav': 1, 'at': 1, 'kind': 'explode'}], 3, "faults[0].kind: unknown kind 'explode': one of release, agent_dies"),
    ([{'uav': 1, 'at': 1}], 3, 'faults[0].kind: is required'),
    ([{'uav': 1, 'at': 1, 'kind': 'release', 'when': 2}], 3, 'faults[0].when: unknown key'),
    ([{'uav': 1, 'at': 1, 'kind': 'release'}, {'uav': 1, 'at': 2, 'kind': 'agent_dies'}], 3,
     'faults[1].uav: UAV 1 already has a fault: one per UAV'),
    ([{'uav': 1, 'at': 1, 'kind': 'release'}, {'uav': 2, 'at': 2, 'kind': 'release'}], 3,
     'faults[1].uav: a fault on UAV 2 would leave one UAV to carry the load (at least two must stay'),
    ([{'uav': 1, 'at': 1, 'kind': 'release'}], 2, 'faults[0].uav: a fault on UAV 1 would leave one UAV'),
    ([{'uav': 1, 'at': 0, 'kind': 'release'}], 3, 'faults[0].at: 0 s is in the past'),
    ('release', 3, 'faults: must be a list'),
    ([3], 3, 'faults[0]: must be a mapping'),
])
def test_bad_entries_are_refused_with_the_key_and_the_reason(entries, n, message):
    with pytest.raises(FaultError) as e:
        faults_from_list(entries, n)
    assert message in str(e.value)


def test_runtime_requests_are_checked_against_the_time_and_the_faults_in_force():
    assert request_problem(2, 'release', 10.0, 3, 9.99, set()) == ''
    assert request_problem(2, 'release', 9.0, 3, 9.99, set()) == \
        '9 s is in the past (the sim is at t = 9.99 s; a fault comes after it)'
    assert request_problem(2, 'release', 9.99, 3, 9.99, set()).startswith('9.99 s is in the past')
    assert request_problem(2, 'agent_dies', 12.0, 3, 0.0, {2}) == 'UAV 2 already has a fault: one per UAV'
    assert request_problem(3, 'release', 12.0, 4, 0.0, {1, 2}).startswith(
        'a fault on UAV 3 would leave one UAV to carry the load')
    assert request_problem(3, 'release', 12.0, 3, 0.0, {1, 2}).startswith(
        'a fault on UAV 3 would leave no UAV to carry the load')
    assert request_problem(4, 'release', 12.0, 3, 0.0, set()) == 'unknown UAV 4: the team has UAVs 1..3'


def test_the_text_form_of_launch_sh_and_the_sim_parameter():
    assert faults_from_text('3:release:20, 4:agent_dies:1.5', 6) == (Fault(4, 1.5, 'agent_dies'),
                                                                      Fault(3, 20.0, 'release'))
    assert faults_from_text('', 6) == ()
    for bad, message in (('3:release', 'must be UAV:KIND:TIME'), ('x:release:2', 'UAV must be an integer'),
                         ('7:release:2', 'fault[0].uav: unknown UAV 7')):
        with pytest.raises(FaultError, match=message.replace('[', r'\[').replace(']', r'\]')):
            faults_from_text(bad, 6)


def test_the_scenario_section_and_its_settings():
    scn = paper_scenario()
    assert scn.faults == () and scn.transition_time > 0 and all(u.failsafe_timeout > 0 for u in scn.uavs)
    scn = scenario_from_dict({'uavs': {'count': 6, 'failsafe_timeout': 0},
                              'faults': [{'uav': 3, 'at': 20, 'kind': 'release'}]})
    assert scn.faults == (Fault(3, 20.0, 'release'),) and scn.uavs[0].failsafe_timeout == 0.0
    for d, message in (({'faults': [{'uav': 4, 'at': 1, 'kind': 'release'}]}, 'faults[0].uav: unknown UAV 4'),
                       ({'formation': {'transition_time': 0}}, 'formation.transition_time'),
                       ({'uavs': {'failsafe_timeout': -1}}, 'uavs.failsafe_timeout'),
                       ({'uavs': {'failsafe_climb': -2}}, 'uavs.failsafe_climb')):
        with pytest.raises(ScenarioError, match=message.replace('[', r'\[').replace(']', r'\]')):
            scenario_from_dict(d)

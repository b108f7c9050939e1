"""Every bad Mission and CommGraph of tests/rogue.py is rejected by the agent's pure code, with
its reason, whichever UAV receives it; the mission node rejects every bad graph request."""
import pytest

from cpf_agent.agent_mission import AgentMissionError, build_agent_mission, replacement_problem
from cpf_agent.answer import graph_neighbors
from cpf_core.graph import GraphError
from cpf_core.ros.convert import graph_from_msg, mission_to_msg
from cpf_mission.mission_node import resolve_graph_request
from cpf_core.scenario import load_scenario

import rogue

SCN = load_scenario(None)
GOOD = mission_to_msg(SCN, revision=1)
IN_FORCE = {i: build_agent_mission(GOOD, i) for i in SCN.ids}


def _use_mission(msg, uav_id):
    model = build_agent_mission(msg, uav_id)
    problem = replacement_problem(IN_FORCE[uav_id], model)
    if problem:
        raise AgentMissionError(problem)
    return model


@pytest.mark.parametrize('uav_id', SCN.ids)
@pytest.mark.parametrize('name, msg', rogue.bad_missions(GOOD), ids=[n for n, _ in rogue.bad_missions(GOOD)])
def test_every_bad_mission_is_rejected(name, msg, uav_id):
    with pytest.raises(AgentMissionError):
        _use_mission(msg, uav_id)


def test_the_good_mission_is_accepted_again():
    for i in SCN.ids:
        assert _use_mission(GOOD, i).same_content(IN_FORCE[i])


@pytest.mark.parametrize('uav_id', SCN.ids)
@pytest.mark.parametrize('name, msg', rogue.bad_graphs(), ids=[n for n, _ in rogue.bad_graphs()])
def test_every_bad_graph_is_rejected(name, msg, uav_id):
    with pytest.raises(GraphError):
        graph_neighbors(uav_id, graph_from_msg(msg), SCN.ids)


@pytest.mark.parametrize('name, req, match', rogue.bad_graph_requests(), ids=[n for n, _, _ in rogue.bad_graph_requests()])
def test_every_bad_graph_request_is_answered_with_its_reason(name, req, match):
    with pytest.raises(GraphError, match=match):
        resolve_graph_request(req, SCN.ids)

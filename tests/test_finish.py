"""The end of the mission reaches everyone: the sim publishes its last state with
SystemState.finished, each agent answers it with a hover command, reports STATE_FINISHED and
exits 0, and a launch.sh that runs only agents (the remote-agent deployment) then exits 0."""
import os

import numpy as np
import pytest

from cpf_core import cdr
from cpf_core.ros.qos import STATE_QOS
from cpf_core.scenario import load_scenario
from cpf_msgs.msg import AgentStatus, ForceCommand
from cpf_testutil import ROOT
from launchutil import Launch, Listener

pytestmark = pytest.mark.system


def test_agents_started_alone_finish_with_the_mission(tmp_path):
    agents = Launch(tmp_path / 'agents', ['--nodes', 'uav1,uav2,uav3'])
    lis = Listener()
    cmds = []
    lis.node.create_subscription(ForceCommand, '/uav1/cmd', lambda raw: cmds.append(cdr.FORCE_COMMAND_CODEC.decode(raw)[1]),
                                 STATE_QOS, raw=True)
    core = None
    try:
        # the sim is started once this listener hears the agents (a short run: discovery first)
        lis.spin_until(lambda: all(lis.node.count_publishers(f'/uav{i}/status') >= 1 for i in (1, 2, 3))
                       and lis.node.count_publishers('/uav1/cmd') >= 1, 120, 'the agents to be discovered')
        core = Launch(tmp_path / 'core', ['--nodes', 'sim,mission', '--duration', '6'])
        lis.spin_until(lambda: agents.shell.poll() is not None, 180, 'the agents-only launch to exit')
        assert agents.wait(10) == 0, agents.output()[-3000:]
        assert 'every agent finished' in agents.output()
        assert core.wait(60) == 0, core.output()[-3000:]
        assert lis.state.finished and lis.state.step == 600
        for i in (1, 2, 3):
            last = lis.status[i][max(lis.status[i])]
            assert last.step == 600 and last.state == AgentStatus.STATE_FINISHED
            assert 'holding hover' in agents.log(f'agent{i}')
        # the answer to the last state holds hover: -m g e3 - the cable force, zero yaw rate
        lis.spin_until(lambda: cmds and cmds[-1][3] == 600, 10, "agent 1's answer to the last state")
        _, _, _, _, fx, fy, fz, yaw_rate, _ = cmds[-1]
        k = lis.state.index_of(1)
        scn = load_scenario(os.path.join(ROOT, 'config', 'paper.yaml'))
        expected = np.array([0.0, 0.0, -scn.uavs[0].mass * scn.gravity]) - lis.state.cable_force[k]
        np.testing.assert_allclose([fx, fy, fz], expected, atol=1e-9)
        assert yaw_rate == 0.0
    finally:
        lis.close()
        agents.close()
        if core is not None:
            core.close()

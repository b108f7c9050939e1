"""The pure modules import no ROS: neither rclpy nor any message package. Each is imported in a
fresh interpreter, so that another test's imports cannot hide one."""
import subprocess
import sys

import pytest

PURE = [
    # the core library (all but cpf_core.ros)
    'cpf_core', 'cpf_core.cdr', 'cpf_core.formation', 'cpf_core.geometry', 'cpf_core.graph',
    'cpf_core.mission', 'cpf_core.paths', 'cpf_core.profile', 'cpf_core.scenario', 'cpf_core.throttle',
    # the models and protocols of the nodes
    'cpf_sim.dynamics', 'cpf_sim.commands', 'cpf_sim.initial', 'cpf_sim.viz', 'cpf_sim.protocol',
    'cpf_agent.agent_core', 'cpf_agent.controller', 'cpf_agent.coordination', 'cpf_agent.protocol',
    'cpf_agent.agent_mission',
    # the no-ROS closed loop
    'cpf_tools.single_process',
]
ROS = ('rclpy', 'rcl_interfaces', 'cpf_msgs', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs',
       'visualization_msgs', 'builtin_interfaces')


@pytest.mark.parametrize('module', PURE)
def test_pure_module_imports_no_ros(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            f'print(sorted(m for m in sys.modules if m.split(".")[0] in {ROS!r}))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == '[]', f'{module} imports {r.stdout.strip()}'


def test_the_ros_side_is_marked():
    import cpf_core.ros
    assert 'only part of cpf_core that imports rclpy' in cpf_core.ros.__doc__

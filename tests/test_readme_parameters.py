"""Each node package README's parameter table is the rendering of the node's one parameter table.

Every node declares its parameters once, as ``PARAMETERS`` (a cpf_core.params.ParamTable) in its
module; the ROS descriptors, the validation and the README's "## Parameters" table come from it.
This test checks that the README holds exactly ``PARAMETERS.markdown()``, and that the node, built
in-process (its own rclpy Context), declares those parameters and no others (rclpy's own, such as
use_sim_time, left out) with the table's type, default, range and read-only flag.

Regenerate the three tables after changing a PARAMETERS table:

    python tests/test_readme_parameters.py
"""
import importlib
import os
import sys

import pytest
import rclpy
from rclpy.parameter import Parameter

from cpf_core.params import TYPE_NAMES, readme_table, update_readme

pytestmark = pytest.mark.system

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

NODES = {
    'cpf_sim': ('cpf_sim.sim_node', 'SimNode', {}, []),
    'cpf_mission': ('cpf_mission.mission_node', 'MissionNode', {}, []),
    'cpf_agent': ('cpf_agent.agent_node', 'AgentNode', {'namespace': '/uav1'}, [Parameter('uav_id', value=1)]),
}


def readme_path(package: str) -> str:
    return os.path.join(ROOT, 'ros2_ws', 'src', package, 'README.md')


def table_of(package: str):
    return importlib.import_module(NODES[package][0]).PARAMETERS


def parameters_section(package: str) -> str:
    with open(readme_path(package), encoding='utf-8') as f:
        text = f.read()
    return text.split('\n## Parameters\n', 1)[1].split('\n## ', 1)[0]


def declared(module: str, cls: str, kwargs: dict, overrides: list) -> dict:
    """name -> (type name, value, read_only, (lo, hi) or None) of the node's own parameters."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        probe = rclpy.create_node('readme_probe', namespace='/cpf_test_readme', context=ctx)
        nodes.append(probe)
        builtin = set(probe._parameters)          # use_sim_time, start_type_description_service
        node = getattr(importlib.import_module(module), cls)(context=ctx, parameter_overrides=overrides,
                                                              **kwargs)
        nodes.append(node)
        out = {}
        for name in set(node._parameters) - builtin:
            p = node.get_parameter(name)
            d = node.describe_parameter(name)
            ranges = list(d.floating_point_range) + list(d.integer_range)
            rng = (ranges[0].from_value, ranges[0].to_value) if ranges else None
            out[name] = (p.type_.name.lower(), p.value, bool(d.read_only), rng)
        return out
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize('package', sorted(NODES))
def test_readme_table_is_the_rendered_parameter_table(package):
    section = parameters_section(package)
    assert readme_table(section) == table_of(package).markdown(), (
        f'{package}/README.md: the parameter table differs from {NODES[package][0]}.PARAMETERS; '
        f'regenerate it with `python tests/test_readme_parameters.py`')


@pytest.mark.parametrize('package', sorted(NODES))
def test_the_node_declares_its_table(package):
    module, cls, kwargs, overrides = NODES[package]
    table = table_of(package)
    params = declared(module, cls, kwargs, overrides)
    assert set(params) == set(table.names)
    given = {p.name: p.value for p in overrides}
    for p in table:
        typ, value, read_only, rng = params[p.name]
        assert typ == TYPE_NAMES[p.type], p.name
        assert value == given.get(p.name, p.default), p.name
        assert read_only == p.read_only, p.name
        assert rng == (None if p.range is None else pytest.approx(p.range)), p.name


def test_the_rendering_reads_as_documented():
    from cpf_core.params import Param, ParamTable
    t = ParamTable(Param('rate', float, 10.0, 'maximum rate of `/x`', range=(0.1, 1e7), unit='Hz wall'),
                   Param('name', str, '', 'a file', read_only=True),
                   Param('id', int, 0, 'required', range=(0, 1000), doc_default='required', check=lambda v: ''))
    assert t.markdown().splitlines()[2:] == [
        '| `rate` | double | `10.0` | `0.1` to `1e7` [Hz wall] | no | maximum rate of `/x` |',
        "| `name` | string | `''` | — | yes | a file |",
        '| `id` | integer | required | `0` to `1000` | no | required |']


def main() -> int:
    for package in sorted(NODES):
        changed = update_readme(readme_path(package), table_of(package))
        print(f'{package}/README.md: {"updated" if changed else "unchanged"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

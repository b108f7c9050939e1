"""Each node package README's "## Parameters" table against the parameters the node declares.

The node is built in-process (its own rclpy Context) and asked for its parameters and their
descriptors; the README's table must list exactly those names (rclpy's own, such as
use_sim_time, left out), with the declared type, default, range and read-only flag. So the
tables cannot drift from the code.

Table rows look like

    | `name` | type | default | range [unit] | read-only | meaning |

where type is bool, integer, double or string; default is the literal in backticks (a cell
without backticks, e.g. "required", only for a parameter the test overrides); range is
"`lo` to `hi`" followed by the unit, or no backticks at all when the descriptor has no range;
read-only is yes or no.
"""
import os
import re

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

NODES = {
    'cpf_sim': ('cpf_sim.sim_node', 'SimNode', {}, []),
    'cpf_mission': ('cpf_mission.mission_node', 'MissionNode', {}, []),
    'cpf_agent': ('cpf_agent.agent_node', 'AgentNode', {'namespace': '/uav1'}, [Parameter('uav_id', value=1)]),
}


def readme_rows(package: str) -> dict:
    """name -> list of the cells of its row in the package README's "## Parameters" table."""
    path = os.path.join(ROOT, 'ros2_ws', 'src', package, 'README.md')
    rows, inside = {}, False
    with open(path) as f:
        for line in f:
            if line.startswith('## '):
                inside = line.strip() == '## Parameters'
                continue
            if inside and line.startswith('| `'):
                cells = [c.strip() for c in line.strip().strip('|').split('|')]
                name = cells[0].strip('`')
                assert name not in rows, f'{package}/README.md lists {name} twice'
                rows[name] = cells
    return rows


def ticks(cell: str) -> list:
    return re.findall(r'`([^`]*)`', cell)


def declared(module: str, cls: str, kwargs: dict, overrides: list) -> dict:
    """name -> (type name, value, read_only, (lo, hi) or None) of the node's own parameters."""
    import importlib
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
def test_readme_parameters_match_the_node(package):
    module, cls, kwargs, overrides = NODES[package]
    params = declared(module, cls, kwargs, overrides)
    rows = readme_rows(package)
    assert set(rows) == set(params), (
        f'{package}/README.md "## Parameters" lists {sorted(rows)}, the node declares {sorted(params)}')
    overridden = {p.name for p in overrides}
    for name, (typ, value, read_only, rng) in params.items():
        cells = rows[name]
        assert len(cells) >= 6, f'{package}/README.md, {name}: expected 6 columns, got {cells}'
        r_type, r_default, r_range, r_ro = cells[1], cells[2], cells[3], cells[4]
        assert r_type == typ, f'{name}: README type {r_type!r}, declared {typ!r}'
        literal = ticks(r_default)
        if literal:
            doc = yaml.safe_load(literal[0]) if typ != 'string' else literal[0].strip("'\"")
            if typ == 'double':
                assert float(doc) == pytest.approx(value), f'{name}: README default {doc!r}, declared {value!r}'
            else:
                assert doc == value, f'{name}: README default {doc!r}, declared {value!r}'
        else:
            assert name in overridden, f'{name}: the README gives no default in backticks ({r_default!r})'
        bounds = ticks(r_range)
        if rng is None:
            assert not bounds, f'{name}: README range {r_range!r}, but the node declares none'
        else:
            assert len(bounds) == 2, f'{name}: README range {r_range!r}, declared {rng}'
            assert (float(bounds[0]), float(bounds[1])) == pytest.approx(rng), \
                f'{name}: README range {bounds}, declared {rng}'
        assert r_ro in ('yes', 'no'), f'{name}: read-only column must be yes or no, got {r_ro!r}'
        assert (r_ro == 'yes') == read_only, f'{name}: README read-only {r_ro}, declared {read_only}'

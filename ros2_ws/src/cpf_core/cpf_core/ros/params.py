"""A node's parameter table (cpf_core.params) on a ROS node: descriptors and on-set validation.

    self.params = NodeParameters(self, TABLE, on_change=self._apply)
    self.params['duration']          # the validated value in force

``NodeParameters`` declares every parameter of the table with its ParameterDescriptor (range,
read-only, description; float parameters with dynamic typing, so that ``-p duration:=10`` is
accepted and validated as a number), validates the values given at start (ParameterError, which
the node's main() reports with exit code 2), and refuses a change with the reason (read-only,
type, range, the parameter's own rule, or ``check``, the node's rule over all the values);
an accepted change is handed to ``on_change`` with the changed values only. A ROS-side module.
"""
from __future__ import annotations

from typing import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult

from ..params import Param, ParamTable

__all__ = ['NodeParameters', 'descriptor']


def descriptor(p: Param) -> ParameterDescriptor:
    d = ParameterDescriptor(description=p.plain_description, read_only=p.read_only,
                            dynamic_typing=p.type is float)
    if p.range is not None and p.type is float:
        d.floating_point_range = [FloatingPointRange(from_value=float(p.range[0]), to_value=float(p.range[1]),
                                                     step=0.0)]
    elif p.range is not None and p.type is int:
        d.integer_range = [IntegerRange(from_value=int(p.range[0]), to_value=int(p.range[1]), step=1)]
    return d


class NodeParameters:
    def __init__(self, node, table: ParamTable, on_change: Callable[[dict], None] | None = None,
                 check: Callable[[dict], None] | None = None):
        self.table, self.on_change, self.check = table, on_change, check
        for p in table:
            node.declare_parameter(p.name, p.default, descriptor(p))
        self.values = table.validate({p.name: node.get_parameter(p.name).value for p in table})
        if check is not None:
            check(self.values)
        node.add_on_set_parameters_callback(self._on_set)

    def __getitem__(self, name: str):
        return self.values[name]

    def _on_set(self, params) -> SetParametersResult:
        given = {p.name: p.value for p in params if p.name in self.table}
        for name in given:
            if self.table[name].read_only:
                return SetParametersResult(successful=False, reason=f'{name} is read-only: restart the node to change it')
        try:
            values = {**self.values, **self.table.validate(given)}
            if self.check is not None:
                self.check(values)
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self.values = values
        if self.on_change is not None and given:
            self.on_change({name: values[name] for name in given})
        return SetParametersResult(successful=True, reason='accepted')


"""A node's parameters, declared once in a table (pure module: no rclpy).

In the spirit of generate_parameter_library: each node lists its parameters as ``Param`` rows
of one ``ParamTable`` (name, type, default, range, unit, read-only, description). From that
table come

* the ROS ParameterDescriptors and the on-set validation (``cpf_core.ros.params``),
* the validation of the values at start-up and of every change (``ParamTable.validate``), and
* the package README's "## Parameters" table (``ParamTable.markdown``; ``update_readme``
  writes it, and tests/test_readme_parameters.py checks that the README holds it).

Types are bool, int, float and str. A float parameter also accepts an integer (``-p
duration:=10``); a bool is never taken for a number.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable, Iterator

__all__ = ['Param', 'ParamTable', 'ParameterError', 'update_readme']

TYPE_NAMES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}


class ParameterError(ValueError):
    """An invalid parameter value; the message names the parameter and says why."""


@dataclass(frozen=True)
class Param:
    name: str
    type: type                       # bool, int, float or str
    default: object
    description: str                 # markdown (backticks); the descriptor gets it without markup
    range: tuple | None = None       # (lo, hi), both included
    unit: str = ''                   # e.g. 's wall'; shown after the range
    read_only: bool = False
    check: Callable[[object], str] | None = None   # a further rule: '' or why the value is refused
    doc_default: str = ''            # the README's default cell, for a parameter that must be given
    see: str = ''                    # a link shown after the description in the README

    def __post_init__(self):
        if self.type not in TYPE_NAMES:
            raise TypeError(f'parameter {self.name}: type must be bool, int, float or str')
        if not self.doc_default:
            self.coerce(self.default)        # a bad default is a bug of the table

    @property
    def plain_description(self) -> str:
        """The description without markdown (for the ROS descriptor)."""
        return self.description.replace('`', '')

    def coerce(self, value):
        """The value as this parameter's type, checked against its range and rule;
        ParameterError with the reason otherwise."""
        t = self.type
        if t is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f'{self.name} must be a number, got {value!r}')
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(f'{self.name} must be finite, got {value!r}')
        elif t is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(f'{self.name} must be an integer, got {value!r}')
        elif not isinstance(value, t):
            raise ParameterError(f'{self.name} must be a {TYPE_NAMES[t]}, got {value!r}')
        if self.range is not None:
            lo, hi = self.range
            if not lo <= value <= hi:
                raise ParameterError(f'{self.name} must be in [{_num(lo)}, {_num(hi)}], got {value!r}')
        if self.check is not None:
            why = self.check(value)
            if why:
                raise ParameterError(why)
        return value

    def markdown_row(self) -> str:
        default = self.doc_default or f'`{_literal(self.default)}`'
        if self.range is None:
            rng = '—'
        else:
            rng = f'`{_num(self.range[0])}` to `{_num(self.range[1])}`' + (f' [{self.unit}]' if self.unit else '')
        what = self.description + (f' ([why]({self.see}))' if self.see else '')
        if self.range is None and self.unit:
            what = f'[{self.unit}] ' + what
        return (f'| `{self.name}` | {TYPE_NAMES[self.type]} | {default} | {rng} | '
                f'{"yes" if self.read_only else "no"} | {what} |')


class ParamTable:
    """The parameters of one node, in the order they are declared and documented."""

    HEADER = ('| parameter | type | default | range [unit] | read-only | meaning |\n'
              '|---|---|---|---|---|---|')

    def __init__(self, *params: Param):
        self.params = tuple(params)
        self.by_name = {p.name: p for p in self.params}
        if len(self.by_name) != len(self.params):
            raise ValueError('a parameter is listed twice')

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params)

    def __getitem__(self, name: str) -> Param:
        return self.by_name[name]

    def __contains__(self, name: str) -> bool:
        return name in self.by_name

    @property
    def names(self) -> tuple:
        return tuple(self.by_name)

    def validate(self, values: dict) -> dict:
        """The values (name -> value, every one of the table's) coerced to their types and
        checked; ParameterError with the reason for the first bad one."""
        unknown = set(values) - set(self.by_name)
        if unknown:
            raise ParameterError(f'unknown parameter(s) {sorted(unknown)}')
        return {p.name: p.coerce(values[p.name]) for p in self.params if p.name in values}

    def markdown(self) -> str:
        """The README's parameter table (header and one row per parameter)."""
        return '\n'.join([self.HEADER] + [p.markdown_row() for p in self.params]) + '\n'


def _num(x) -> str:
    """A bound as written in the README: 3600, 0.001, 1e7, -1, 4294967295."""
    x = float(x)
    if x == int(x):
        a = abs(int(x))
        if a >= 100000 and math.log10(a).is_integer():
            return f'{"-" if x < 0 else ""}1e{int(math.log10(a))}'
        return str(int(x))
    return repr(x)


def _literal(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return f"'{v}'" if v else "''"
    return repr(v)


_TABLE = re.compile(r'^\| parameter \| type \|.*?(?=^(?!\|))', re.M | re.S)


def readme_table(text: str) -> str:
    """The parameter table (the lines from its header to the last row) in a README's text."""
    m = _TABLE.search(text + '\n\n')
    if m is None:
        raise ValueError('no "| parameter | type | ..." table')
    return m.group(0)


def update_readme(path: str, table: ParamTable) -> bool:
    """Write the table into the README at path, in place of the one there; True if it changed."""
    with open(path, encoding='utf-8') as f:
        text = f.read()
    old = readme_table(text)
    new = text.replace(old, table.markdown(), 1)
    if new != text:
        with open(path, 'w', encoding='utf-8') as f:
            f.write(new)
    return new != text

"""Every Python copy of a cpf_msgs constant has the .msg file's value, and no constant of an enum
that Python copies is missing from the copy.

The pure modules cannot import cpf_msgs (they run without ROS), so cpf_core.phases, cpf_core.faults
and cpf_core.cdr write the enums of AgentStatus, UavState and SystemState again, and bagmetrics the
agent states and the path kinds. This test reads the .msg and .srv files as text (no rclpy, no
build) and holds each copy to them. A scan of the packages' sources (ast) finds every module-level
integer constant named as a .msg constant (FAULT_RELEASE) or as one without its prefix (TAKEOFF
for PHASE_TAKEOFF): each must be one of the COPIES below, so that a new copy cannot go unchecked.
"""
from __future__ import annotations

import ast
import glob
import importlib
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MSGS = os.path.join(ROOT, 'ros2_ws', 'src', 'cpf_msgs')
SOURCES = sorted(glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', '*', 'cpf_*', '**', '*.py'), recursive=True))

# (module, message, prefix of the enum's constants, the Python name of a .msg name, complete):
# complete: the module copies every constant of the enum (a new .msg constant must be added to it)
COPIES = [
    ('cpf_core.phases', 'AgentStatus', 'PHASE_', lambda name: name[len('PHASE_'):], True),
    ('cpf_core.faults', 'UavState', 'FAULT_', lambda name: name, True),
    ('cpf_core.cdr', 'SystemState', 'MODE_', lambda name: name, True),
    ('cpf_core.status', 'AgentStatus', 'STATE_', lambda name: name, True),
]
# module-level mappings {value: name} of an enum: (module, attribute, message, prefix, the mapped name)
MAPPINGS = [
    ('cpf_core.phases', 'PHASE_NAMES', 'AgentStatus', 'PHASE_', lambda name: name[len('PHASE_'):]),
    ('cpf_core.mission_msg', 'PATH_KINDS', 'Mission', 'PATH_', lambda name: name[len('PATH_'):].lower()),
]

_CONSTANT = re.compile(r'^\s*([a-z][a-z0-9_]*(?:/[A-Za-z0-9_]+)?(?:\[\d*\])?)\s+([A-Z][A-Z0-9_]*)\s*=\s*(.*)$')


def _value(text: str):
    text = text.split('#', 1)[0].strip()          # the constants of cpf_msgs are numbers (no '#' inside)
    return ast.literal_eval(text)


def msg_constants() -> dict:
    """{message or service name: {CONSTANT: value}} of every .msg and .srv file of cpf_msgs."""
    out = {}
    for path in sorted(glob.glob(os.path.join(MSGS, 'msg', '*.msg')) + glob.glob(os.path.join(MSGS, 'srv', '*.srv'))):
        consts = out.setdefault(os.path.splitext(os.path.basename(path))[0], {})
        with open(path, encoding='utf-8') as f:
            for k, line in enumerate(f, 1):
                m = _CONSTANT.match(line)
                if m:
                    assert m.group(2) not in consts, f'{path}:{k}: {m.group(2)} twice'
                    consts[m.group(2)] = _value(m.group(3))
    return out


MSG = msg_constants()


def enum(message: str, prefix: str) -> dict:
    return {name: v for name, v in MSG[message].items() if name.startswith(prefix)}


def _int_constants(tree) -> dict:
    """{name: value} of the module-level names bound to integers: ``A = 1``, ``A, B = 0, 1``,
    ``A, B, C = range(1, 4)`` (what the copies look like)."""
    out = {}
    for node in tree.body:
        if not isinstance(node, ast.Assign):
            continue
        try:
            value = ast.literal_eval(node.value)
        except ValueError:
            v = node.value
            if not (isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id == 'range'):
                continue
            value = tuple(range(*[ast.literal_eval(a) for a in v.args]))
        for target in node.targets:
            if isinstance(target, ast.Name) and isinstance(value, int):
                out[target.id] = value
            elif isinstance(target, ast.Tuple) and isinstance(value, tuple) and len(value) == len(target.elts):
                out.update({t.id: x for t, x in zip(target.elts, value)
                            if isinstance(t, ast.Name) and isinstance(x, int)})
    return out


def _module_name(path: str) -> str:
    rel = os.path.relpath(path, os.path.join(ROOT, 'ros2_ws', 'src'))
    parts = rel[:-3].split(os.sep)[1:]
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def test_the_msg_files_are_read():
    assert MSG['AgentStatus']['PHASE_TRANSPORT'] == 4 and MSG['AgentStatus']['STATE_LEFT_TEAM'] == 3
    assert MSG['UavState']['FAULT_FAILSAFE'] == 3 and MSG['SystemState']['MODE_REALTIME'] == 1
    assert enum('Mission', 'PATH_') == {'PATH_CIRCLE': 0, 'PATH_LINE': 1, 'PATH_LEMNISCATE': 2, 'PATH_SPLINE': 3}
    assert len(enum('AgentStatus', 'PHASE_')) == 9


@pytest.mark.parametrize('module, message, prefix, py_name, complete', COPIES, ids=lambda x: x if isinstance(x, str) else '')
def test_each_python_copy_has_the_msg_value(module, message, prefix, py_name, complete):
    mod = importlib.import_module(module)
    consts = enum(message, prefix)
    assert consts, f'{message}.msg has no {prefix}* constant'
    wrong = {py_name(name): (getattr(mod, py_name(name)), v) for name, v in consts.items()
             if hasattr(mod, py_name(name)) and getattr(mod, py_name(name)) != v}
    assert wrong == {}, f'{module}: constants that differ from {message}.msg (python, msg): {wrong}'
    copied = [name for name in consts if hasattr(mod, py_name(name))]
    assert copied, f'{module} copies no {message}.{prefix}* constant'
    missing = [f'{message}.{name}' for name in consts if not hasattr(mod, py_name(name))]
    if complete:
        assert missing == [], f'{module} lacks {missing}'


@pytest.mark.parametrize('module, attr, message, prefix, mapped', MAPPINGS, ids=lambda x: x if isinstance(x, str) else '')
def test_each_python_mapping_of_an_enum_is_the_msg_enum(module, attr, message, prefix, mapped):
    got = getattr(importlib.import_module(module), attr)
    assert got == {v: mapped(name) for name, v in enum(message, prefix).items()}, f'{module}.{attr} vs {message}.msg'


def test_every_copy_of_a_msg_constant_is_checked_here():
    """A module-level integer named as a .msg constant, or as one without its prefix, is a copy:
    it must be one of COPIES (which the test above holds to the .msg value)."""
    exact = {name for consts in MSG.values() for name in consts}
    unprefixed = {name.split('_', 1)[1] for name in exact if '_' in name}
    checked = {(module, py_name(name)) for module, message, prefix, py_name, _ in COPIES
               for name in enum(message, prefix)}
    found, untied = set(), []
    for path in SOURCES:
        with open(path, encoding='utf-8') as f:
            tree = ast.parse(f.read(), path)
        module = _module_name(path)
        for name in _int_constants(tree):
            if name in exact or name in unprefixed:
                found.add((module, name))
                if (module, name) not in checked:
                    untied.append(f'{module}.{name}')
    assert untied == [], f'copies of .msg constants that COPIES does not tie to their .msg: {untied}'
    # the scan sees the copies it must (a scan that finds nothing would pass the line above)
    assert {('cpf_core.phases', 'TAKEOFF'), ('cpf_core.faults', 'FAULT_RELEASE'), ('cpf_core.cdr', 'MODE_REALTIME'),
            ('cpf_core.status', 'STATE_LEFT_TEAM')} <= found

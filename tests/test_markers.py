"""The markers mean what they say (pytest.ini): every test file that starts a process or a ROS node
carries ``pytestmark = pytest.mark.system``, and every file so marked starts one.

scripts/test.sh --quick deselects ``system`` and ``slow``, so a file that starts nodes without the
marker would slow the quick run down, and could flake in it. The check reads the sources (ast), it
starts nothing itself. What starts a process or a node:

* a call of subprocess, multiprocessing, os.system / os.popen / os.fork / os.exec* / os.spawn*, pty.spawn,
  asyncio.create_subprocess_*, or rclpy.init;
* a name of a helper module (tests/, the packages' test/ folders) or a fixture of a conftest.py
  whose code does, used by the test file (launchutil.Launch, cpf_testutil.Procs, the ``procs``
  fixture, ...), found the same way.
"""
from __future__ import annotations

import ast
import functools
import glob
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEST_DIRS = ['tests', 'bench', 'analysis'] + sorted(
    os.path.relpath(d, ROOT) for d in glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', '*', 'test')))

STARTING_MODULES = {'subprocess', 'multiprocessing'}
STARTING_CALLS = {('os', 'system'), ('os', 'popen'), ('os', 'fork'), ('os', 'forkpty'), ('os', 'posix_spawn'),
                  ('os', 'posix_spawnp'),
                  ('pty', 'spawn'), ('asyncio', 'create_subprocess_exec'), ('asyncio', 'create_subprocess_shell'),
                  ('rclpy', 'init')}


@functools.lru_cache(maxsize=None)
def _parse(path: str) -> ast.Module:
    with open(path, encoding='utf-8') as f:
        return ast.parse(f.read(), path)


def _dotted(node) -> tuple:
    """('os', 'system') of os.system, ('subprocess', 'run', ...) of subprocess.run."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return tuple(reversed(parts))
    return ()


def _starts_directly(tree) -> list:
    """Where ``tree`` starts a process or a node itself: ['subprocess.run', 'rclpy.init', ...]."""
    found = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Call):
            d = _dotted(n.func)
            if d and (d[0] in STARTING_MODULES or d[:2] in STARTING_CALLS
                      or (d[0] == 'os' and len(d) > 1 and d[1].startswith(('exec', 'spawn')))):
                found.append('.'.join(d))
        elif isinstance(n, ast.ImportFrom) and (n.module or '').split('.')[0] in STARTING_MODULES:
            found.append(f'from {n.module} import ...')
    return found


def _defs(tree) -> dict:
    """The module's top-level functions and classes by name."""
    return {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}


def _starting_names(tree) -> set:
    """Top-level names of a helper module whose code starts a process or a node (directly, or through
    another of its names)."""
    defs = _defs(tree)
    starting = {name for name, d in defs.items() if _starts_directly(d)}
    grew = True
    while grew:
        grew = False
        for name, d in defs.items():
            if name not in starting and {n.id for n in ast.walk(d) if isinstance(n, ast.Name)} & starting:
                starting.add(name)
                grew = True
    return starting


@functools.lru_cache(maxsize=1)
def _helpers() -> dict:
    """Helper module name -> its starting names (the non-test modules of the test folders)."""
    out = {}
    for d in TEST_DIRS:
        for path in glob.glob(os.path.join(ROOT, d, '*.py')):
            name = os.path.basename(path)[:-3]
            if not name.startswith('test_') and name != 'conftest':
                out[name] = _starting_names(_parse(path))
    return out


@functools.lru_cache(maxsize=1)
def _starting_fixtures() -> set:
    """Fixtures of the conftest.py files whose code starts a process or a node (through a helper too)."""
    helpers = _helpers()
    out = set()
    for d in TEST_DIRS:
        path = os.path.join(ROOT, d, 'conftest.py')
        if not os.path.isfile(path):
            continue
        tree = _parse(path)
        used = _used_helper_names(tree, helpers)
        for name, node in _defs(tree).items():
            if _starts_directly(node) or {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} & used:
                out.add(name)
    return out


def _used_helper_names(tree, helpers) -> set:
    """Names the module imports from a helper module that start a process or a node (a plain
    ``import helper`` counts if it uses one of them as helper.name)."""
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and n.module in helpers:
            out |= {a.asname or a.name for a in n.names if a.name in helpers[n.module]}
        elif isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in helpers \
                and n.attr in helpers[n.value.id]:
            out.add(f'{n.value.id}.{n.attr}')
    return out


def why_it_starts(path: str, helpers: dict, fixtures: set) -> list:
    """What in the test file at ``path`` starts a process or a node ([] if nothing)."""
    tree = _parse(path)
    why = _starts_directly(tree) + sorted(_used_helper_names(tree, helpers))
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name.startswith('test'):
            why += [f'fixture {a.arg}' for a in n.args.args if a.arg in fixtures]
    return sorted(set(why))


def file_markers(path: str) -> set:
    """The marker names of the file's ``pytestmark`` (pytest.mark.X, or a list of them)."""
    out = set()
    for n in _parse(path).body:
        if isinstance(n, ast.Assign) and any(isinstance(t, ast.Name) and t.id == 'pytestmark' for t in n.targets):
            for m in ast.walk(n.value):
                d = _dotted(m)
                if len(d) == 3 and d[:2] == ('pytest', 'mark'):
                    out.add(d[2])
    return out


def _test_files() -> list:
    return sorted(p for d in TEST_DIRS for p in glob.glob(os.path.join(ROOT, d, 'test_*.py')))


def test_the_scan_finds_the_helpers_that_start_processes():
    helpers = _helpers()
    assert {'Launch', 'Listener', 'recorded_run'} <= helpers['launchutil']
    assert 'Procs' in helpers['cpf_testutil'] and 'tool' not in helpers['cpf_testutil']
    assert 'procs' in _starting_fixtures()
    assert helpers['agent_refs'] == set()


def test_the_scan_reads_a_file_that_starts_a_node(tmp_path):
    f = tmp_path / 'test_x.py'
    f.write_text('import pytest\nimport rclpy\nfrom launchutil import Launch as L\n\n'
                 'pytestmark = [pytest.mark.slow]\n\n\ndef test_a(procs):\n    rclpy.init()\n    L()\n')
    assert why_it_starts(str(f), _helpers(), _starting_fixtures()) == ['L', 'fixture procs', 'rclpy.init']
    assert file_markers(str(f)) == {'slow'}
    g = tmp_path / 'test_y.py'
    g.write_text('import subprocess\n\n\ndef test_a():\n    """subprocess.run(launch.sh)"""\n')
    assert why_it_starts(str(g), _helpers(), _starting_fixtures()) == []      # an import or a word starts nothing


def test_every_file_that_starts_processes_or_nodes_is_marked_system():
    helpers, fixtures = _helpers(), _starting_fixtures()
    unmarked = {}
    for path in _test_files():
        why = why_it_starts(path, helpers, fixtures)
        if why and 'system' not in file_markers(path):
            unmarked[os.path.relpath(path, ROOT)] = why
    assert unmarked == {}, ('these start processes or ROS nodes: add `pytestmark = pytest.mark.system` '
                            f'(pytest.ini): {unmarked}')


def test_every_file_marked_system_starts_processes_or_nodes():
    helpers, fixtures = _helpers(), _starting_fixtures()
    idle = [os.path.relpath(p, ROOT) for p in _test_files()
            if 'system' in file_markers(p) and not why_it_starts(p, helpers, fixtures)]
    assert idle == [], f'marked system but start no process and no node: {idle}'


def test_the_markers_are_the_ones_pytest_ini_declares():
    import configparser
    ini = configparser.ConfigParser()
    ini.read(os.path.join(ROOT, 'pytest.ini'))
    declared = {line.split(':')[0].strip() for line in ini['pytest']['markers'].strip().splitlines()}
    assert declared == {'system', 'slow'}
    used = set().union(*(file_markers(p) for p in _test_files())) - {'skipif', 'parametrize', 'filterwarnings'}
    assert used <= declared, used - declared

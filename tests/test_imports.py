"""Every module of the workspace's Python packages imports in a fresh interpreter, whichever is
imported first: a cycle of imports that only works in one order fails here (the acyclic graph of
cpf_core is cpf_core/test/test_import_graph.py). One interpreter for all: before each module the
workspace's modules are dropped from sys.modules, so each is imported from scratch."""
import json
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.system

PACKAGES = ('cpf_core', 'cpf_sim', 'cpf_agent', 'cpf_mission', 'cpf_tools')

SCRIPT = textwrap.dedent('''
    import importlib, importlib.util, json, pkgutil, sys, traceback
    packages = %r
    names = []
    for pkg in packages:
        spec = importlib.util.find_spec(pkg)
        names.append(pkg)
        names += [m.name for m in pkgutil.walk_packages(spec.submodule_search_locations, prefix=pkg + '.')]
    failed = {}
    for name in names:
        for m in [m for m in sys.modules if m.split('.')[0] in packages]:
            del sys.modules[m]
        try:
            importlib.import_module(name)
        except BaseException:
            failed[name] = traceback.format_exc(limit=-3)
    print(json.dumps({'imported': names, 'failed': failed}))
''')


def test_every_module_imports_first_in_a_fresh_interpreter():
    r = subprocess.run([sys.executable, '-c', SCRIPT % (PACKAGES,)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out['failed'] == {}, '\n'.join(f'{m}:\n{tb}' for m, tb in out['failed'].items())
    for m in ('cpf_core.comm', 'cpf_core.scenario', 'cpf_sim.sim_node', 'cpf_agent.agent_node',
              'cpf_mission.mission_node', 'cpf_tools.single_process'):
        assert m in out['imported'], m
    assert len(out['imported']) > 50

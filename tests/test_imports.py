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


def test_a_point_mass_agent_process_does_not_load_the_compiler():
    """One process per agent is the default: an agent node's imports leave numba out (it costs each
    process about 0.6 s and 127 MB, measured on d97cec6, whose compiled gamma exponential loaded it
    for 6 us a step); only a rigid load's level formation (cpf_core.level_kernel) needs it."""
    code = 'import sys, cpf_agent.agent_node, cpf_agent.agent_mission; print(sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "llvmlite")))'
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip() == '[]', r.stdout[:500]

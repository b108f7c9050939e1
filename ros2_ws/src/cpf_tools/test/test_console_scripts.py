"""Every console script of cpf_tools is installed where `ros2 run cpf_tools NAME` finds it and
answers --help; the thin wrappers in scripts/ run the same tools."""
import os
import re
import subprocess
import sys

import pytest

from cpf_testutil import ROOT, tool

pytestmark = pytest.mark.system

SETUP = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'setup.py')


def console_scripts():
    """{name: 'module:function'} as declared in setup.py."""
    with open(SETUP, encoding='utf-8') as f:
        return dict(re.findall(r"'(\w+) = (cpf_tools\.\w+:\w+)'", f.read()))


def test_the_declared_tools():
    assert console_scripts() == {
        'record': 'cpf_tools.record:main', 'monitor': 'cpf_tools.monitor:main',
        'bagmetrics': 'cpf_tools.bagmetrics:main', 'plot': 'cpf_tools.plot:main',
        'single_process': 'cpf_tools.measured_loop:main', 'echo': 'cpf_tools.echo:main',
        'gust': 'cpf_tools.gust:main', 'sweep': 'cpf_tools.sweep:main',
        'topics': 'cpf_tools.topics:main'}


@pytest.mark.parametrize('name', sorted(console_scripts()))
def test_help(name):
    r = subprocess.run([tool(name), '--help'], capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f'usage: {name} '), r.stdout[:200]


@pytest.mark.parametrize('name', sorted(console_scripts()))
def test_python_m_runs_the_same_main(name):
    module = console_scripts()[name].split(':')[0]
    r = subprocess.run([sys.executable, '-m', module, '--help'], capture_output=True, text=True,
                       timeout=60, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f'usage: {name} ')


@pytest.mark.parametrize('wrapper, name', [(['python', 'scripts/plot.py'], 'plot'),
                                           (['bash', 'scripts/plot.sh'], 'plot'),
                                           (['bash', 'scripts/echo.sh'], 'echo'),
                                           (['bash', 'scripts/topics.sh'], 'topics'),
                                           (['bash', 'scripts/sweep.sh'], 'sweep')])
def test_scripts_wrappers(wrapper, name):
    cmd = [sys.executable if wrapper[0] == 'python' else wrapper[0], os.path.join(ROOT, wrapper[1])]
    r = subprocess.run(cmd + ['--help'], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f'usage: {name} ')


def test_bad_arguments_are_rejected():
    r = subprocess.run([tool('monitor')], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and '--uavs' in r.stderr
    r = subprocess.run([tool('record'), '/tmp', '--duration', '-1'], capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and '--duration must be > 0' in r.stderr

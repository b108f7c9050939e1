"""The user-facing scripts: --help everywhere, clear rejection of bad options, docs in step."""
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPTS = ['setup.sh', 'launch.sh', 'test.sh', 'record.sh', 'set_graph.sh', 'inject_fault.sh', 'plot.py']


def run(args, timeout=120):
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize('script', SCRIPTS)
def test_help(script):
    path = os.path.join(ROOT, 'scripts', script)
    cmd = [sys.executable, path, '--help'] if script.endswith('.py') else ['bash', path, '--help']
    r = run(cmd)
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.strip().splitlines()) >= 2
    assert 'usage' in r.stdout.lower() or script in r.stdout


def test_launch_help_lists_contract_options():
    r = run(['bash', 'scripts/launch.sh', '--help'])
    for opt in ['--uavs', '--graph', '--duration', '--realtime', '--record', '--config', '--nodes',
                '--clock-rate']:
        assert opt in r.stdout, opt


def test_clock_rate_is_justified_by_the_tools_that_take_clock():
    """No node of the system takes /clock (issue 18): --help and the sim's parameter say what
    --clock-rate is for, the recorder and the tools on sim time, not "use_sim_time nodes"."""
    from cpf_sim.node_params import PARAMETERS
    r = run(['bash', 'scripts/launch.sh', '--help'])
    text = r.stdout[r.stdout.index('--clock-rate'):r.stdout.index('--comm-threshold')]
    for doc in (text, PARAMETERS['clock_rate'].description):
        assert 'No node of the system takes /clock' in doc.replace('`', '')
        assert 'recorder' in doc and 'set_graph --at-time' in ' '.join(doc.replace('`', '').split())
        assert 'use_sim_time node' not in doc


@pytest.mark.parametrize('args, message', [
    (['--uavs', 'three'], '--uavs must be an integer'),
    (['--uavs', '0'], '--uavs must be an integer'),
    (['--duration', '-3'], '--duration must be a non-negative number'),
    (['--graph', 'hexagon'], "neither complete|line|ring|star nor an existing YAML file"),
    (['--config', '/nonexistent.yaml'], 'no such file'),
    (['--bogus'], "unknown option '--bogus'"),
    (['--clock-rate', 'fast'], '--clock-rate must be a non-negative number'),
    (['--clock-rate'], '--clock-rate needs a rate'),
    (['--fault', '3:explode:20'], '--fault must be UAV:KIND:TIME with KIND release or agent_dies'),
    (['--fault', '3:release'], '--fault must be UAV:KIND:TIME'),
    (['--fault'], '--fault needs UAV:KIND:TIME'),
    (['--fault', '9:release:20'], '--fault 9:release:20: no UAV 9 (UAVs 1..3)'),
    (['--failsafe-timeout', '-1'], '--failsafe-timeout must be seconds >= 0'),
    (['--law', 'pid'], "--law: 'pid' is not paper|tilt"),
    (['--law'], '--law needs paper|tilt'),
])
def test_launch_rejects_bad_options(args, message):
    r = run(['bash', 'scripts/launch.sh'] + args)
    assert r.returncode == 2
    assert message in r.stderr


def test_launch_rejects_invalid_scenario(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(open(os.path.join(ROOT, 'config', 'paper.yaml')).read().replace('mass: 4.0', 'mass: -4.0'))
    r = run(['bash', 'scripts/launch.sh', '--config', str(bad)])
    assert r.returncode == 2
    assert 'invalid scenario' in r.stderr and 'mass' in r.stderr


def test_interfaces_doc_in_step_with_contract():
    contract = os.path.join(ROOT, '..', 'shared', 'CONTRACT.md')
    if not os.path.exists(contract):
        pytest.skip('no ../shared/CONTRACT.md beside this checkout')
    body = open(contract).read().split('\n', 1)[1]
    doc = open(os.path.join(ROOT, 'docs', 'interfaces.md')).read()
    assert body.strip() in doc

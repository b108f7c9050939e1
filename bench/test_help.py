"""Every benchmark script starts: ``--help`` exits 0 with its usage. A script whose imports broke (a
function moved to another module) is found here, not in the next full bench run."""
import glob
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system          # each script runs as a process

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPTS = sorted(os.path.basename(p) for p in glob.glob(os.path.join(HERE, '*.py'))
                 if not os.path.basename(p).startswith(('_', 'test_')) and 'argparse' in open(p, encoding='utf-8').read())


def test_the_scripts_are_found():
    assert {'bench_physics.py', 'lockstep.py', 'sweep.py', 'versus.py', 'transport.py'} <= set(SCRIPTS)


@pytest.mark.parametrize('script', SCRIPTS)
def test_help(script):
    r = subprocess.run([sys.executable, os.path.join(HERE, script), '--help'], capture_output=True, text=True,
                       timeout=120, stdin=subprocess.DEVNULL, cwd=HERE)
    assert r.returncode == 0, r.stderr[-2000:]
    assert 'usage:' in r.stdout, r.stdout[:300]

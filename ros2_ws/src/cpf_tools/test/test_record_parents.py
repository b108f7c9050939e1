"""record (and scripts/record.sh) create the missing parent directories of the bag; the bag
directory itself must still be new."""
import os
import subprocess

import pytest

from cpf_testutil import ROOT, tool

pytestmark = pytest.mark.system


def _run(cmd, **kw):
    env = dict(os.environ, CPF_RECORDER='python')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return subprocess.run(cmd, capture_output=True, text=True, timeout=90, stdin=subprocess.DEVNULL, env=env, **kw)


def test_record_creates_missing_parents(tmp_path):
    bag = tmp_path / 'new' / 'deeper' / 'bag'
    r = _run([tool('record'), str(bag), '--duration', '0.5', '--uavs', '0', '--topics', '/cpf/state'])
    assert r.returncode == 0, r.stderr
    assert (bag / 'metadata.yaml').is_file(), os.listdir(bag)


def test_record_sh_creates_missing_parents(tmp_path):
    bag = tmp_path / 'a' / 'b' / 'bag'
    r = _run(['bash', os.path.join(ROOT, 'scripts', 'record.sh'), str(bag), '--duration', '0.5', '--uavs', '0',
              '--topics', '/cpf/state'])
    assert r.returncode == 0, r.stderr
    assert (bag / 'metadata.yaml').is_file()


def test_the_bag_directory_itself_must_be_new(tmp_path):
    r = _run([tool('record'), str(tmp_path), '--duration', '0.5'])
    assert r.returncode == 2 and 'exists already' in r.stderr
    blocker = tmp_path / 'file'
    blocker.write_text('')
    r = _run([tool('record'), str(blocker / 'bag'), '--duration', '0.5'])
    assert r.returncode == 2 and 'cannot create the parent directory' in r.stderr

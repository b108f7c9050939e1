"""Nothing changes in what the closed loop computes: the in-process loop reproduces, bit for bit,
the digests of whole lockstep bags of the multi-process system recorded before the engines were
written once (tests/data/digests.json, `python tests/digests.py record`): the paper's run, a
delayed, jittered, lossy, bursty radio with an outage, a vehicle loss (an agent that dies and its
failsafe), a pickup from the ground and back, and a ring of 12. The bag == loop equality itself is
checked on a live system by tests/test_loop_data_equals_bag.py."""
import json

import pytest

import digests

pytestmark = pytest.mark.slow
WANT = json.load(open(digests.DATA))['cases']


def test_every_case_has_a_committed_digest():
    assert sorted(WANT) == sorted(digests.CASES)


@pytest.mark.parametrize('name', sorted(digests.CASES))
def test_the_in_process_loop_reproduces_the_bag(name):
    got = digests.loop_digest(**digests.CASES[name][1])
    assert digests.first_difference(WANT[name], got) == '', f'{name}: {digests.first_difference(WANT[name], got)}'


def test_a_changed_state_is_found_where_it_changed():
    want = {'steps': 1500, 'sha256': 'a', 'checkpoints': ['x', 'y', 'z']}
    assert digests.first_difference(want, dict(want)) == ''
    assert digests.first_difference(want, dict(want, checkpoints=['x', 'q', 'z'])) == 'first differs in steps 500..999'
    assert digests.first_difference(want, dict(want, steps=1400, sha256='b', checkpoints=['x', 'y'])) == \
        '1400 steps, not 1500'

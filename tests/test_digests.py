"""The digests that hold "nothing changes in what the closed loop computes" (tests/digests.py):
every case has one committed, and a digest says where two runs first differ. The in-process loop
is held to them in tests/test_targets_*.py, on the runs that check the targets (a whole mission is
run once for both); a lockstep bag equals the loop on a live system in
tests/test_loop_data_equals_bag.py."""
import json

import digests

WANT = json.load(open(digests.DATA))['cases']


def test_every_case_has_a_committed_digest():
    assert sorted(WANT) == sorted(digests.CASES)


def test_a_changed_state_is_found_where_it_changed():
    want = {'steps': 1500, 'sha256': 'a', 'checkpoints': ['x', 'y', 'z']}
    assert digests.first_difference(want, dict(want)) == ''
    assert digests.first_difference(want, dict(want, checkpoints=['x', 'q', 'z'])) == 'first differs in steps 500..999'
    assert digests.first_difference(want, dict(want, steps=1400, sha256='b', checkpoints=['x', 'y'])) == \
        '1400 steps, not 1500'

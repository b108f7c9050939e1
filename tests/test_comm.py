"""gamma over a link a radio can carry (event-triggered broadcasting, delay, jitter, loss, bursts,
outages) through the real multi-process system, lockstep, short runs: two launches over a lossy
radio are identical field by field. What the radio does to the mission (coordination after 5 s
and after the outage, at most 10 gammas per agent per second, drops at the loss rate) is checked
on the in-process loop (tests/test_targets.py), which gives a lockstep bag's data field by field
(tests/test_loop_data_equals_bag.py, with a radio).
"""
import pytest

from cpf_tools import bagmetrics
from cpf_testutil import assert_identical_runs as _identical
from launchutil import Launch

pytestmark = pytest.mark.system
DURATION = '6'           # [s sim]: the start and the outage of UAV 2 (4 to 6 s)
RADIO = ['--comm-delay', '0.05', '--comm-jitter', '0.15', '--comm-loss', '0.3', '--comm-burst', '0.2',
         '--comm-outage', '2:4:6', '--comm-seed', '7']


def _run(tmp_path, name, args, duration=DURATION):
    run = Launch(tmp_path / name, ['--duration', duration, '--record', str(tmp_path / name / 'bag'), *args])
    try:
        assert run.wait(300) == 0, run.output()[-3000:]
    finally:
        run.close()
    data = bagmetrics.load_bag(str(tmp_path / name / 'bag'), read_commands=True)
    return data, bagmetrics.compute_metrics(data)


def test_two_lockstep_launches_over_a_lossy_radio_are_identical_field_by_field(tmp_path):
    """Delay, jitter, loss, Gilbert-Elliott bursts and an outage of UAV 2: two launches give the same
    bag, field by field (they differed from step 2 on when a delayed lost gamma left the choice to
    DDS timing), and the link did drop gammas."""
    a, ma = _run(tmp_path, 'radio_a', RADIO)
    b, _ = _run(tmp_path, 'radio_b', RADIO)
    _identical(a, b)
    assert all(n > 0 for n in ma['agent_gammas_dropped'].values()), ma['agent_gammas_dropped']
    assert ma['gamma_messages_per_s'].keys() == {1, 2, 3}

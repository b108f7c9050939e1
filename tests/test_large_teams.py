"""Larger teams (issue 14) through the real system: scripts/launch.sh --uavs 12 --graph ring
--compose-agents --record, lockstep, a short run. The shells carry a team of 12 (the agents
composed in one process) and its bag is the in-process loop's data of the same run, field by field
(cpf_tools.loop_data; tests/test_loop_data_equals_bag.py). The targets of the rings of 6 and 12
over 21 s (every wire its share, none slack after 2 s, the quarter-metre start) are checked on the
in-process loop (tests/test_targets_*.py).
"""
import os

import pytest

from cpf_tools import bagmetrics, loop_data
from launchutil import Launch
from test_loop_data_equals_bag import diff

pytestmark = pytest.mark.system

N = 12
DURATION = 2.0        # [s sim] a short run: the shells carry the bytes
RUN_TIMEOUT = 900.0   # [s wall] a deadline, not a timing assertion


def test_a_ring_of_12_composed_is_carried_as_the_in_process_loop_gives_it(tmp_path):
    bag = os.path.join(str(tmp_path), 'bag')
    run = Launch(tmp_path / 'n12', ['--uavs', str(N), '--graph', 'ring', '--record', bag,
                                    '--duration', f'{DURATION:g}', '--compose-agents'])
    try:
        rc = run.wait(RUN_TIMEOUT)
    finally:
        run.close()
    assert rc == 0, f'launch.sh exited {rc}:\n{run.output()[-3000:]}'
    data = bagmetrics.load_bag(bag)
    assert data['step'].tolist() == list(range(int(DURATION * 100) + 1)) and len(data['ids']) == N
    assert data['graphs'][0]['name'] == 'ring'
    (tmp_path / 'ring.yaml').write_text('graph: ring\n')
    loop = loop_data.run(n=N, scenario=str(tmp_path / 'ring.yaml'), duration=DURATION)
    assert diff(data, loop) == []
    assert [f['gamma0'] for f in data['mission']['formation']] == [0.25 * (k % 2) for k in range(N)]
    assert 'mission complete' in run.output()

"""The in-process runs that tests/test_targets_*.py check every whole-mission target on
(cpf_tools.loop_data: the data a lockstep bag of the multi-process system gives, field by field,
tests/test_loop_data_equals_bag.py), where it is cheapest to check it. No process is started.

* the paper's mission (Sec. VIII, issue 6): every bound, the analytic cruise tension;
* larger teams (issue 14): rings of 6 and 12, every wire its share, none slack after 2 s;
* the radio: event-triggered broadcasting, delay + loss, jitter + bursts + an outage, the loss rate;
* latency (issue 20): 3 steps, N = 3 (the paper's bounds) and a ring of 6 (the large-team bounds);
* losing a vehicle (issue 21): a ring of 6 loses UAV 3's hook, 4 lose UAV 2 to a dead agent;
* from the ground and back (issue 22): N = 3 and a ring of 6, and a load too heavy to lift;
* nothing changes in what the loop computes (issue 28): six of these runs reproduce, bit for bit,
  the digests of whole lockstep bags of the multi-process system (tests/digests.py), checked on
  the same runs as the targets.

Each run is made once per test process (``run``, cached) and belongs to one GROUP, whose targets
are the file tests/test_targets_<group>.py: a file's tests stay on one pytest-xdist worker
(scripts/test.sh, --dist loadfile), so each run is made once in a suite, and the groups spread the
runs over the workers. The bounds are written once, in cpf_tools.targets, whose ``check`` judges
them (a test restates none). The multi-process suite keeps one short run per feature (the shells
carry the bytes).
"""
import functools
import json
import math
import os
import tempfile

from cpf_tools import bagmetrics, loop_data
from cpf_testutil import ROOT
import digests

PICKUP = os.path.join(ROOT, 'config', 'pickup.yaml')
# the radio (tests/digests.py's: delay, jitter, loss, bursts) with an outage of UAV 2
OUTAGE_UAV, OUTAGE_START, OUTAGE_END = (float(x) for x in digests.RADIO['outages'].split(':'))
LATENCY = 'uavs:\n  latency_steps: 3\n'
# name -> (scenario text (None: none) or file, loop_data.run keyword arguments)
RUNS = {
    'paper': (None, {'duration': 45.0}),
    'ring6': ('graph: ring\n', {'n': 6, 'duration': 21.0}),
    'ring12': ('graph: ring\n', {'n': 12}),                       # the whole mission: a digest too
    'ring24': ('graph: ring\n', {'n': 24, 'duration': 25.0}),     # through the profile's acceleration (to 21 s)
    'event': (None, {'duration': 30.0}),
    'delay_loss': (None, {'duration': 15.0, 'comm': {'delay': 0.1, 'loss': 0.3, 'seed': 7}}),
    'radio': (None, {'comm': digests.RADIO}),                       # the whole mission: a digest too
    'loss_rate': (None, {'duration': 30.0, 'comm': {'threshold': 0, 'loss': 0.3, 'delay': 0.02, 'seed': 7}}),
    'latency3': (LATENCY, {'duration': 25.0}),
    'latency6': ('graph: ring\n' + LATENCY, {'n': 6, 'duration': 21.0}),
    'fault_ring6': (os.path.join(ROOT, 'config', 'fault_ring6.yaml'), {}),
    'fault_complete4': (os.path.join(ROOT, 'config', 'fault_complete4.yaml'), {}),
    'fault_three_tilt': (os.path.join(ROOT, 'config', 'fault_three.yaml'), {'law': 'tilt'}),   # --law tilt: a digest too
    'pickup3': (PICKUP, {}),
    'pickup6': (PICKUP, {'n': 6}),
    'heavy': (open(PICKUP).read() + '\nload:\n  mass: 30.0\n', {'duration': 40.0}),   # 30 kg: cannot be lifted
}
# tests/digests.py's cases -> the run above that is that case (its ClosedLoop arguments)
DIGEST_RUNS = {'paper': 'paper', 'radio': 'radio', 'fault': 'fault_complete4', 'pickup': 'pickup3',
               'ring12': 'ring12', 'fault_tilt': 'fault_three_tilt'}
DIGESTS = {}                     # run name -> the digest of its states (tests/digests.py), filled by run()


GROUPS = {   # tests/test_targets_<group>.py -> the runs whose targets it checks
    'teams': ('paper', 'ring6', 'ring12', 'ring24', 'latency3', 'latency6'),
    'radio': ('event', 'delay_loss', 'radio', 'loss_rate'),
    'faults': ('fault_ring6', 'fault_complete4', 'fault_three_tilt'),
    'pickup': ('pickup3', 'pickup6', 'heavy'),
}


@functools.lru_cache(maxsize=None)
def run(name, t_settle=5.0):
    """(data, metrics) of the in-process loop's run of RUNS[name] (compute_metrics with t_settle)."""
    if t_settle != 5.0:
        data, _ = run(name)
        return data, bagmetrics.compute_metrics(data, t_settle=t_settle)
    scenario, kw = RUNS[name]
    with tempfile.TemporaryDirectory() as tmp:
        if scenario is not None and not os.path.isfile(scenario):
            path = os.path.join(tmp, f'{name}.yaml')
            with open(path, 'w') as f:
                f.write(scenario)
            scenario = path
        digest = digests.Digest()
        data = loop_data.run(scenario=scenario, on_state=digest.add, **kw)
    DIGESTS[name] = digest.result()
    return data, bagmetrics.compute_metrics(data)



def digest_difference(case: str) -> str:
    """'' if the run of digest case ``case`` gives the bag's digest (tests/digests.py), else where it differs."""
    want = json.load(open(digests.DATA))['cases'][case]
    run(DIGEST_RUNS[case])
    return digests.first_difference(want, DIGESTS[DIGEST_RUNS[case]])


def digest_cases(group: str) -> list:
    """The digest cases whose runs are ``group``'s."""
    return sorted(c for c, r in DIGEST_RUNS.items() if r in GROUPS[group])


def digest_test(group: str):
    """The test of tests/test_targets_<group>.py that its runs reproduce their bags' digests."""
    import pytest

    @pytest.mark.parametrize('case', digest_cases(group))
    def test_the_in_process_loop_reproduces_the_bags_digest(case):
        why = digest_difference(case)
        assert why == '', f'{case}: {why}'
    return test_the_in_process_loop_reproduces_the_bags_digest


def analytic_tension(n):
    """m_l |g e3 - a| / (N sin mu): the mean wire tension in cruise at 3 m/s on R = 10 m."""
    return 1.0 * math.hypot(9.81, 3.0 ** 2 / 10.0) / (n * math.sin(math.radians(60.0)))

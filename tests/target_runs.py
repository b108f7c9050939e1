"""The in-process runs that tests/test_targets_*.py check every whole-mission target on
(cpf_tools.loop_data: the data a lockstep bag of the multi-process system gives, field by field,
tests/test_loop_data_equals_bag.py), where it is cheapest to check it. No process is started.

* the paper's mission (Sec. VIII, issue 6): every bound, the analytic cruise tension;
* larger teams (issue 14): rings of 6 and 12, every wire its share, none slack after 2 s;
* the radio: event-triggered broadcasting, delay + loss, jitter + bursts + an outage, the loss rate;
* latency (issue 20): 3 steps, N = 3 (the paper's bounds) and a ring of 6 (the large-team bounds);
* losing a vehicle (issue 21): a ring of 6 loses UAV 3's hook, 4 lose UAV 2 to a dead agent;
* from the ground and back (issue 22): N = 3 and a ring of 6, and a load too heavy to lift; and
  a rigid box on four (issue 32);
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
    'pickup_box': (os.path.join(ROOT, 'config', 'pickup_box.yaml'), {}),   # issue 32: a rigid box, the whole mission
}
# tests/digests.py's cases -> the run above that is that case (its ClosedLoop arguments)
DIGEST_RUNS = {'paper': 'paper', 'radio': 'radio', 'fault': 'fault_complete4', 'pickup': 'pickup3',
               'ring12': 'ring12', 'fault_tilt': 'fault_three_tilt'}
DIGESTS = {}                     # run name -> the digest of its states (tests/digests.py), filled by run()


GROUPS = {   # tests/test_targets_<group>.py -> the runs whose targets it checks
    'teams': ('paper', 'ring6', 'ring12', 'ring24', 'latency3', 'latency6'),
    'radio': ('event', 'delay_loss', 'radio', 'loss_rate'),
    'faults': ('fault_ring6', 'fault_complete4', 'fault_three_tilt'),
    'pickup': ('pickup3', 'pickup6', 'heavy', 'pickup_box'),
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


# ------------------------------------------------------------------ every figure, before and after a change
def _flat(prefix, v, out):
    """The numbers of a metrics tree as {'a.b.c': float} (bools and ints as floats; text dropped)."""
    if isinstance(v, dict):
        for k, x in v.items():
            _flat(f'{prefix}.{k}' if prefix else str(k), x, out)
    elif isinstance(v, (list, tuple)):
        for i, x in enumerate(v):
            _flat(f'{prefix}[{i}]', x, out)
    elif isinstance(v, (bool, int, float)) and not isinstance(v, str):
        out[prefix] = float(v)
    elif hasattr(v, 'tolist'):
        _flat(prefix, v.tolist(), out)
    return out


def figures(names=None) -> dict:
    """{run: {metric: value}} of the runs ``names`` (default: all of RUNS), and their digests."""
    out = {}
    for name in names or RUNS:
        _, m = run(name)
        out[name] = {'metrics': _flat('', m, {}), 'digest': DIGESTS[name]['sha256']}
    return out


def compare(before: dict, after: dict, rel=1e-6):
    """[(run, metric, before, after)] of every figure that differs by more than ``rel`` (relative to
    max(1, |before|)), and the largest relative difference of each run."""
    diffs, worst = [], {}
    for name, b in before.items():
        a = after.get(name, {}).get('metrics', {})
        w = 0.0
        for key, x in b['metrics'].items():
            y = a.get(key)
            if y is None:
                diffs.append((name, key, x, None))
                continue
            if math.isnan(x) and math.isnan(y):
                continue
            d = abs(y - x) / max(1.0, abs(x)) if math.isfinite(x) and math.isfinite(y) else (0.0 if x == y else math.inf)
            w = max(w, d)
            if d > rel:
                diffs.append((name, key, x, y))
        worst[name] = w
    return diffs, worst


def main(argv=None) -> int:
    import argparse
    import sys
    ap = argparse.ArgumentParser(description='Every figure of the target runs (tests/test_targets_*.py), to hold a '
                                             'change that alters the last bits of the physics to "the same within rounding".')
    sub = ap.add_subparsers(dest='cmd', required=True)
    d = sub.add_parser('dump', help='run the target runs in-process and write their metrics and digests as JSON')
    d.add_argument('out')
    d.add_argument('--runs', help='comma-separated subset of ' + ','.join(RUNS))
    c = sub.add_parser('compare', help='the figures of two dumps that differ, and the largest difference per run')
    c.add_argument('before')
    c.add_argument('after')
    c.add_argument('--rel', type=float, default=1e-6, help='report differences above this (relative; default 1e-6)')
    a = ap.parse_args(argv)
    if a.cmd == 'dump':
        names = [x for x in (a.runs or '').split(',') if x] or list(RUNS)
        bad = [x for x in names if x not in RUNS]
        if bad:
            ap.error(f'unknown run(s) {bad}')
        res = {}
        for i, name in enumerate(names):
            print(f'[{i + 1}/{len(names)}] {name}', file=sys.stderr, flush=True)
            res.update(figures([name]))
        with open(a.out, 'w') as f:
            json.dump(res, f, indent=1, sort_keys=True)
        print(f'wrote {a.out}: {len(res)} runs')
        return 0
    before, after = json.load(open(a.before)), json.load(open(a.after))
    diffs, worst = compare(before, after, a.rel)
    for name, w in worst.items():
        same = before[name]['digest'] == after.get(name, {}).get('digest')
        print(f'{name:18s} digest {"same" if same else "differs"}; largest relative difference {w:.3g}')
    for name, key, x, y in diffs:
        print(f'  {name}: {key}: {x!r} -> {y!r}')
    print(f'{len(diffs)} figures differ by more than {a.rel:g} (relative to max(1, |before|))')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""Digests of whole lockstep runs: what "nothing changes in what it computes" is checked against.

    python tests/digests.py record [--cases paper,radio,...] [--out tests/data/digests.json]
    python tests/digests.py check  [--cases ...]          # the in-process loop against the file

A digest is the SHA-256 of every ``/cpf/state`` message of a run, one per physics step in step
order, as the CDR bytes the sim published, padded to 4 bytes as the middleware does (a republished step 0 is the same bytes and counts
once), plus a checkpoint every CHECKPOINT steps so that a mismatch says where a run first
differs. ``record`` runs each case as a user does (``scripts/launch.sh ... --record``, every node
its own process, lockstep), digests the bag, and checks that the in-process loop
(cpf_tools.single_process) gives the same bytes before it writes the file; tests/test_targets_*.py
then holds every later tree to the committed digests through the in-process loop, where it is
cheapest to check (the multi-process suite keeps the lockstep-bag == loop equality).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, 'tests', 'data', 'digests.json')
CHECKPOINT = 500                 # [steps] a running digest is kept every 5 s of sim time

RADIO = {'delay': 0.05, 'jitter': 0.1, 'loss': 0.3, 'burst': 0.1, 'seed': 5, 'outages': '2:3:4'}

# name -> (launch.sh arguments, ClosedLoop keyword arguments); every case runs its whole mission
CASES = {
    'paper': ([], {}),
    'radio': ([a for k, v in RADIO.items() for a in (f'--comm-{"outage" if k == "outages" else k}', f'{v}')],
              {'comm': RADIO}),
    'fault': (['--config', 'config/fault_complete4.yaml'], {'scenario': 'config/fault_complete4.yaml'}),
    'pickup': (['--config', 'config/pickup.yaml'], {'scenario': 'config/pickup.yaml'}),
    'ring12': (['--uavs', '12', '--graph', 'ring'], {'n': 12, 'graph': 'ring'}),   # graph: as a scenario key
    'fault_tilt': (['--config', 'config/fault_three.yaml', '--law', 'tilt'],
                   {'scenario': 'config/fault_three.yaml', 'law': 'tilt'}),
}


class Digest:
    """The running digest of a run's states, fed one step at a time."""

    def __init__(self):
        self.h = hashlib.sha256()
        self.steps = 0
        self.checkpoints = []

    def add(self, raw: bytes) -> None:
        # the middleware pads a serialised message to 4 bytes (a bag holds 1056 where 1053 went out)
        self.h.update(raw + b'\0' * (-len(raw) % 4))
        self.steps += 1
        if self.steps % CHECKPOINT == 0:
            self.checkpoints.append(self.h.hexdigest()[:16])

    def result(self) -> dict:
        return {'steps': self.steps, 'sha256': self.h.hexdigest(), 'checkpoints': self.checkpoints}


def first_difference(want: dict, got: dict) -> str:
    """Where two digests of one case part ('' if they are equal)."""
    keys = ('steps', 'sha256', 'checkpoints')
    if all(want[k] == got[k] for k in keys):
        return ''
    for k, (a, b) in enumerate(zip(want['checkpoints'], got['checkpoints'])):
        if a != b:
            return f'first differs in steps {k * CHECKPOINT}..{(k + 1) * CHECKPOINT - 1}'
    if want['steps'] != got['steps']:
        return f'{got["steps"]} steps, not {want["steps"]}'
    return f'differs after step {len(want["checkpoints"]) * CHECKPOINT}'


def bag_digest(bag: str) -> dict:
    """The digest of a bag's /cpf/state, one message per step (repeats of a step must be the same bytes)."""
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    from cpf_core import cdr
    codec = cdr.SystemStateCodec()
    d, last, last_raw = Digest(), -1, None
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/cpf/state']
        for _, _, raw in reader.messages(connections=conns):
            raw = bytes(raw)
            step = codec.decode(raw).step
            if step == last:
                if raw != last_raw:
                    raise ValueError(f'{bag}: step {step} was published twice with other bytes')
                continue
            if step != last + 1:
                raise ValueError(f'{bag}: step {step} follows step {last} (a state is missing)')
            d.add(raw)
            last, last_raw = step, raw
    return d.result()


def loop_digest(**kw) -> dict:
    """The digest of the in-process loop's run of one case (cpf_tools.single_process)."""
    from cpf_tools.single_process import ClosedLoop
    kw = dict(kw)
    graph = kw.pop('graph', None)
    if graph is not None:                  # launch.sh --graph: the mission's graph over the scenario's
        with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
            f.write(f'graph: {graph}\n')
        try:
            loop = ClosedLoop(scenario=f.name, **kw)
        finally:
            os.unlink(f.name)
    else:
        loop = ClosedLoop(**kw)
    d = Digest()
    d.add(loop.state_bytes())
    while loop.state.step < loop.end_step:
        loop.step()
        d.add(loop.state_bytes())
    return d.result()


def record_case(name: str, tmp: str) -> dict:
    args, _ = CASES[name]
    bag = os.path.join(tmp, name, 'bag')
    cmd = ['bash', 'scripts/launch.sh', '--quiet', '--compose-agents', '--log-dir', os.path.join(tmp, name, 'logs'),
           '--record', bag, *args]
    print(f'[digests] {name}: {" ".join(cmd[2:])}', file=sys.stderr, flush=True)
    r = subprocess.run(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=1800)
    if r.returncode != 0:
        raise RuntimeError(f'{name}: launch.sh exited {r.returncode}:\n{r.stdout[-3000:]}')
    return bag_digest(bag)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('what', choices=('record', 'check'))
    ap.add_argument('--cases', default=','.join(CASES), help=f'comma-separated, of {", ".join(CASES)}')
    ap.add_argument('--out', default=DATA, help='the digest file (record writes it, check reads it)')
    a = ap.parse_args(argv)
    names = [c for c in a.cases.split(',') if c]
    bad = [c for c in names if c not in CASES]
    if bad:
        ap.error(f'unknown case(s) {bad}; known: {list(CASES)}')
    if a.what == 'check':
        want = json.load(open(a.out))['cases']
        failed = 0
        for name in names:
            got = loop_digest(**CASES[name][1])
            why = first_difference(want[name], got)
            print(f'{name}: {"same" if not why else why}')
            failed += bool(why)
        return 1 if failed else 0
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    old = json.load(open(a.out))['cases'] if os.path.exists(a.out) else {}
    out = dict(old)
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            bag = record_case(name, tmp)
            loop = loop_digest(**CASES[name][1])
            why = first_difference(bag, loop)
            if why:
                print(f'{name}: the in-process loop is not the bag: {why}', file=sys.stderr)
                return 1
            print(f'{name}: {bag["steps"]} steps, {bag["sha256"][:16]} (bag = in-process loop)', file=sys.stderr)
            out[name] = dict(bag, commit=commit, launch=' '.join(CASES[name][0]))
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w') as f:
        json.dump({'about': 'tests/digests.py: digests of whole lockstep runs (bags of the multi-process system)',
                   'checkpoint_steps': CHECKPOINT, 'cases': out}, f, indent=1)
        f.write('\n')
    print(f'wrote {a.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())

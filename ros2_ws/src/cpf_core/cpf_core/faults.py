"""Vehicle faults: the scenario's ``faults:`` entries and the runtime requests (pure module).

A fault is ``{uav: k, at: t, kind: ...}``: UAV k fails at sim time t [s]. The kinds (README,
"Losing a vehicle"):

* ``release``: UAV k's hook releases, and its wire no longer holds the load (cpf_sim.faults).
* ``agent_dies``: UAV k's agent stops answering for good, as a crashed companion computer. The
  sim does not release the hook: the vehicle's failsafe does once its command has been held for
  ``uavs.failsafe_timeout`` (cpf_sim.faults).

The same checks apply to a scenario's entries (``faults_from_list``: ScenarioError names the key)
and to a request at runtime (``request_problem``: the reason, '' if it is accepted):
an unknown UAV, an unknown kind, a time that is not finite or is not after the state in force (a
scenario's: after the start, t > 0), a second fault on the same UAV, and a fault that would leave
fewer than two UAVs to carry the load.
"""
from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ['Fault', 'KINDS', 'FAULT_NONE', 'FAULT_RELEASE', 'FAULT_AGENT_DIES', 'FAULT_FAILSAFE', 'FaultError', 'faults_from_list', 'faults_from_text', 'request_problem']

KINDS = ('release', 'agent_dies')
# UavState.FAULT_*: the fault in force on a UAV, as the sim publishes it (cpf_sim.faults)
FAULT_NONE, FAULT_RELEASE, FAULT_AGENT_DIES, FAULT_FAILSAFE = 0, 1, 2, 3


class FaultError(ValueError):
    """A fault entry that cannot be taken; the message names the key and the reason."""


class Fault(NamedTuple):
    uav: int          # UAV id, 1..N
    at: float         # [s sim] when it happens
    kind: str         # one of KINDS


def request_problem(uav, kind, at, n: int, now: float, faulted) -> str:
    """Why a fault of ``kind`` on UAV ``uav`` at sim time ``at`` cannot be taken ('' if it can).
    n: UAVs in the team; now [s sim]: the time of the state in force (published: a fault must come
    after it; a scenario's after the start, now = 0); faulted: the ids that already have a fault
    (scheduled or in force)."""
    return _problem(uav, kind, at, n, now, faulted)[1]


def _problem(uav, kind, at, n, now, faulted) -> tuple[str, str]:
    """(the key at fault, the reason), ('', '') if the fault can be taken."""
    try:
        uid = int(uav)
    except (TypeError, ValueError, OverflowError):
        return 'uav', f'must be a UAV id, got {uav!r}'
    if isinstance(uav, bool) or uid != uav or not 1 <= uid <= n:
        return 'uav', f'unknown UAV {uav!r}: the team has UAVs 1..{n}'
    if kind not in KINDS:
        return 'kind', f'unknown kind {kind!r}: one of {", ".join(KINDS)}'
    try:
        t = float(at)
    except (TypeError, ValueError, OverflowError):
        return 'at', f'must be a time [s sim], got {at!r}'
    if isinstance(at, bool) or not math.isfinite(t):
        return 'at', f'must be a finite time [s sim], got {at!r}'
    if t <= now + 1e-9:
        return 'at', f'{t:g} s is in the past (the sim is at t = {now:g} s; a fault comes after it)'
    faulted = set(int(i) for i in faulted)
    if uid in faulted:
        return 'uav', f'UAV {uid} already has a fault: one per UAV'
    if len(faulted | {uid}) > n - 2:
        left = n - len(faulted | {uid})
        return 'uav', (f'a fault on UAV {uid} would leave {"no UAV" if left <= 0 else "one UAV"} to carry the load '
                       f'(at least two must stay: one wire cannot hold the load in a formation)')
    return '', ''


def faults_from_list(entries, n: int, key: str = 'faults') -> tuple:
    """The scenario's ``faults:`` list as a tuple of Fault, ordered by time then UAV; raises
    FaultError naming the entry (``faults[1].uav``) and the reason."""
    if entries is None:
        return ()
    if not isinstance(entries, (list, tuple)):
        raise FaultError(f'{key}: must be a list of {{uav, at, kind}} entries, got {entries!r}')
    out, faulted = [], []
    for k, e in enumerate(entries):
        where = f'{key}[{k}]'
        if not isinstance(e, dict):
            raise FaultError(f'{where}: must be a mapping {{uav: k, at: t, kind: ...}}, got {e!r}')
        unknown = set(e) - {'uav', 'at', 'kind'}
        if unknown:
            raise FaultError(f'{where}.{sorted(unknown)[0]}: unknown key (uav, at, kind)')
        for f in ('uav', 'at', 'kind'):
            if f not in e:
                raise FaultError(f'{where}.{f}: is required')
        field, why = _problem(e['uav'], e['kind'], e['at'], n, 0.0, faulted)
        if why:
            raise FaultError(f'{where}.{field}: {why}')
        out.append(Fault(int(e['uav']), float(e['at']), str(e['kind'])))
        faulted.append(int(e['uav']))
    return tuple(sorted(out, key=lambda f: (f.at, f.uav)))


def faults_from_text(text: str, n: int) -> tuple:
    """Faults from ``K:KIND:T[,K:KIND:T...]`` (launch.sh --fault, the sim's ``faults`` parameter);
    '' gives none. FaultError with the reason."""
    text = (text or '').strip()
    if not text:
        return ()
    entries = []
    for part in text.split(','):
        bits = part.strip().split(':')
        if len(bits) != 3:
            raise FaultError(f'fault {part.strip()!r}: must be UAV:KIND:TIME, e.g. 3:release:20')
        try:
            entries.append({'uav': int(bits[0]), 'kind': bits[1].strip(), 'at': float(bits[2])})
        except ValueError:
            raise FaultError(f'fault {part.strip()!r}: UAV must be an integer and TIME a number [s]') from None
    return faults_from_list(entries, n, key='fault')

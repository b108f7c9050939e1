"""Who was in the team when, and the phases the team went through: the events of a recorded run,
from the data dict of cpf_tools.bagmetrics (losses and faults from the states, phases from the
agents' statuses)."""
import numpy as np

from cpf_core.faults import FAULT_AGENT_DIES, FAULT_FAILSAFE, FAULT_NONE, FAULT_RELEASE  # UavState.FAULT_*
from cpf_core.phases import PHASE_NAMES, TRANSPORT as PHASE_TRANSPORT  # AgentStatus.PHASE_*
from cpf_core.status import STATE_FINISHED, STATE_LEFT_TEAM, STATE_RUNNING  # noqa: F401 (AgentStatus.STATE_*)


# ------------------------------------------------------------------ losing a vehicle
FAULT_KINDS = {FAULT_RELEASE: 'release', FAULT_AGENT_DIES: 'agent_dies', FAULT_FAILSAFE: 'failsafe'}


def has_faults(data):
    """True when a UAV of the bag had a fault or a released hook: the team changed during the run
    (otherwise every metric is computed exactly as for a bag without the fault fields)."""
    f, r = data.get('fault'), data.get('released')
    return bool((f is not None and np.any(f != FAULT_NONE)) or (r is not None and np.any(r)))


def has_losses(data):
    """True when a UAV's hook released during the run (a loss)."""
    r = data.get('released')
    return bool(r is not None and np.any(r))


def team_exits(data):
    """{id: (step, t)}: the first state at which UAV id was out of the team, for the UAVs that left
    it: its hook released (``released``) or its agent was made to stop answering
    (FAULT_AGENT_DIES: from then on it neither answers nor broadcasts; its hook releases later,
    by the failsafe). t [s] is that state's time. An agent's gamma and status count from no
    earlier state than this one on."""
    out = {}
    if not has_faults(data):
        return out
    gone = data['released'] | (data['fault'] == FAULT_AGENT_DIES)
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(gone[:, j])
        if k.size:
            out[int(i)] = (int(data['step'][k[0]]), float(data['t'][k[0]]))
    return out


def losses(data):
    """The UAVs lost (hooks released) in the order lost: [{'uav', 't' [s sim] (its released_at, to
    the nanosecond as a header stamp), 'kind' ('release': on request, 'failsafe': the vehicle's
    failsafe after its commands stopped; UavState.fault at the first state that shows it
    released)}]."""
    out = []
    if not has_losses(data):
        return out
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(data['released'][:, j])
        if not k.size:
            continue
        k0 = int(k[0])
        at = float(data['released_at'][k0, j])
        t = round(at, 9) if at >= 0 else float(data['t'][k0])
        out.append({'uav': int(i), 't': t, 'kind': FAULT_KINDS.get(int(data['fault'][k0, j]), 'unknown')})
    return sorted(out, key=lambda x: (x['t'], x['uav']))


def fault_onsets(data):
    """[{'uav', 't' [s sim], 'kind' ('release' | 'agent_dies' | 'failsafe')}]: the first
    state at which each UAV's UavState.fault was not FAULT_NONE, with that code, in time order."""
    out = []
    if not has_faults(data):
        return out
    for j, i in enumerate(data['ids']):
        k = np.flatnonzero(data['fault'][:, j] != FAULT_NONE)
        if k.size:
            k0 = int(k[0])
            out.append({'uav': int(i), 't': float(data['t'][k0]),
                        'kind': FAULT_KINDS.get(int(data['fault'][k0, j]), 'unknown')})
    return sorted(out, key=lambda x: (x['t'], x['uav']))


def in_team(data, uav_id, steps):
    """Boolean mask over steps (of its gammas or statuses): True where agent uav_id was still in
    the team (every step of a run without faults)."""
    steps = np.asarray(steps)
    ex = team_exits(data).get(int(uav_id))
    return np.ones(steps.shape, bool) if ex is None else steps < ex[0]


# ------------------------------------------------------------------ the phases (from the ground and back)
_T_EPS = 1e-6        # [s] two phase start times are the same within this (a nanosecond stamp minus a float)


def has_ground(data):
    """True for a mission from the ground and back (Mission.ground); False for the paper's mission
    in the air, an older bag, a bag without a mission, and a window cut by slice_window."""
    mi = data.get('mission')
    return bool(mi and mi.get('ground')) and data.get('window') is None


def phase_name(phase):
    """'LIFT' for PHASE_LIFT; 'phase 0' for a code that is not a phase."""
    return PHASE_NAMES.get(int(phase), f'phase {int(phase)}')


def agent_timelines(data):
    """{uav id: [(t_start [s sim], phase, reason)]}: the phases each agent's statuses report, in step
    order, t_start = header.stamp - phase_time (rounded to the nanosecond, as a stamp is); a new
    entry where the phase or its start changes; reason: the phase's phase_reason ('' but in HOLD).
    Statuses with no phase (0: waiting for the mission) are skipped."""
    out = {}
    for i, s in sorted((data.get('status') or {}).items()):
        ph = s.get('phase')
        if ph is None:
            continue
        reasons = s.get('phase_reason') or [''] * len(ph)
        tl = []
        for k in range(len(ph)):
            p = int(ph[k])
            if p not in PHASE_NAMES:
                continue
            t0 = round(float(s['t'][k]) - float(s['phase_time'][k]), 9)
            if tl and tl[-1][1] == p and abs(tl[-1][0] - t0) <= _T_EPS:
                if not tl[-1][2] and reasons[k]:
                    tl[-1] = (tl[-1][0], p, str(reasons[k]))
                continue
            tl.append((t0, p, str(reasons[k])))
        out[int(i)] = tl
    return out


def _same_timeline(a, b):
    return len(a) == len(b) and all(x[1] == y[1] and abs(x[0] - y[0]) <= _T_EPS for x, y in zip(a, b))


def phase_check(data):
    """{'timeline': the team's [(t_start, phase, reason)], 'agree': bool, 'disagreeing': [uav ids],
    'detail': ''}: the team's timeline is the one most agents report (ties: the lowest id's); an
    agent disagrees if its sequence of phases or any start time differs (by more than 1 us), and
    ``detail`` says how, for the first one. An agent that left the team (a loss) is compared on
    the statuses it published: a prefix of the team's timeline agrees. Without a ground:
    [(t0, TRANSPORT, '')], agree True."""
    t0 = float(data['t'][0]) if len(data.get('t', ())) else 0.0
    if not has_ground(data):
        return {'timeline': [(t0, PHASE_TRANSPORT, '')], 'agree': True, 'disagreeing': [], 'detail': ''}
    tls = {i: tl for i, tl in agent_timelines(data).items() if tl}
    if not tls:
        return {'timeline': [], 'agree': False, 'disagreeing': [], 'detail': 'no agent status reports a phase'}
    ids = sorted(tls)
    votes = {i: sum(_same_timeline(tls[i], tls[j]) for j in ids) for i in ids}
    ref = max(ids, key=lambda i: (votes[i], -i))
    team = tls[ref]
    bad, detail = [], ''
    for i in ids:
        tl = tls[i]
        if _same_timeline(tl, team):
            continue
        if i in team_exits(data) and len(tl) <= len(team) and _same_timeline(tl[:-1], team[:len(tl) - 1]) \
                and tl[-1][1] == team[len(tl) - 1][1]:
            continue
        bad.append(i)
        if not detail:
            k = next((k for k, (x, y) in enumerate(zip(tl, team)) if x[1] != y[1] or abs(x[0] - y[0]) > _T_EPS),
                     min(len(tl), len(team)))
            mine = f'{phase_name(tl[k][1])} from {tl[k][0]:.3f} s' if k < len(tl) else 'nothing more'
            theirs = f'{phase_name(team[k][1])} from {team[k][0]:.3f} s' if k < len(team) else 'nothing more'
            detail = f'UAV {i} reports {mine} where UAV {ref} reports {theirs} (phase #{k + 1})'
    return {'timeline': [(float(a), int(p), r) for a, p, r in team], 'agree': not bad, 'disagreeing': bad,
            'detail': detail}


def phase_timeline(data):
    """The team's phases [(t_start [s sim], phase (PHASE_*), reason ('' but in HOLD))] from the
    agents' statuses (t_start = stamp - phase_time); phase_check says whether every agent agrees.
    A bag without a ground: [(t0, TRANSPORT, '')]."""
    return phase_check(data)['timeline']


def phase_series(data, timeline=None):
    """(K,) int: the team's phase at each state sample (0 before the first phase starts)."""
    tl = phase_timeline(data) if timeline is None else timeline
    t = data['t']
    out = np.zeros(len(t), dtype=int)
    for t0, p, _ in tl:
        out[t >= t0 - 1e-9] = p
    return out


def phase_windows(timeline, t_end):
    """{phase: (t_start, t_next)}: each phase's first stretch, from its start to the next phase's
    start (the end of the run, t_end, for the last: then inclusive)."""
    out = {}
    for k, (t0, p, _) in enumerate(timeline):
        if p not in out:
            out[p] = (t0, timeline[k + 1][0] if k + 1 < len(timeline) else float(t_end))
    return out

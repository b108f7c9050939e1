"""The sim node's parameters, once (pure): the node's descriptors and validation and
cpf_sim/README.md's table come from this table; ``latency_from_text`` reads its latency_steps."""
from __future__ import annotations

from cpf_core.faults import FaultError, faults_from_text
from cpf_core.params import Param, ParamTable
from cpf_core.scenario import MAX_LATENCY_STEPS, MAX_UAVS

from .protocol import REALTIME_POLICIES


def _faults_problem(text: str) -> str:
    try:
        faults_from_text(text, 10 ** 6)      # the syntax; the ids are checked against the team at start
    except FaultError as e:
        return str(e)
    return ''


def _not_zero(name):
    return lambda v: f'{name} must be > 0 s (or < 0: from the scenario), got 0' if v == 0 else ''


# The node's parameters, once: descriptors, validation and cpf_sim/README.md's table come from here
PARAMETERS = ParamTable(
    Param('scenario', str, '', 'scenario YAML file; empty: the built-in paper scenario (`config/paper.yaml`)',
          read_only=True),
    Param('uav_count', int, 0, 'rescale the scenario to this many UAVs (symmetric formation); 0: as in the file',
          range=(0, MAX_UAVS), unit='UAVs', read_only=True),
    Param('realtime', bool, False, 'wall-clock pacing at the physics rate (what a late command does: '
          '`realtime_policy`); false: lockstep', read_only=True),
    Param('realtime_policy', str, 'pace', 'realtime: what a tick does when a command due for the step (the one '
          "for state k - latency) has not arrived. `pace`: wait for it (the sim's clock slows; RTF <= 1, no "
          'command acts late); `stop`: end the run with the reason, exit code 4; `hold`: integrate the newest '
          'command however old (comparison only). See cpf_sim/protocol.py', read_only=True,
          check=lambda v: '' if v in REALTIME_POLICIES else
          f'realtime_policy must be one of {", ".join(REALTIME_POLICIES)}, got {v!r}'),
    Param('latency_steps', str, '', "state-to-command latency [steps]: one number for every UAV or N "
          "comma-separated; empty: the scenario's `uavs.latency_steps`", read_only=True),
    Param('faults', str, '', "vehicle faults `UAV:KIND:TIME[,...]` (KIND `release` or `agent_dies`, TIME [s sim]), "
          "e.g. `3:release:20`; empty: the scenario's `faults:`. More at runtime: the service `/cpf/inject_fault`",
          read_only=True, check=lambda v: _faults_problem(v)),
    Param('failsafe_timeout', float, -1.0, "a vehicle whose command has been held (stale) this long releases its "
          "hook (its failsafe; the team re-plans without it); 0: never (a silent vehicle holds its last command, "
          "and a restarted agent can rejoin); < 0: the scenario's `uavs.failsafe_timeout`", range=(-1.0, 1e6),
          unit='s sim', read_only=True),
    Param('duration', float, -1.0, "simulated time to run; < 0: the scenario's `sim.duration`; 0: forever",
          range=(-1e7, 1e7), unit='s sim'),
    Param('lockstep_timeout', float, -1.0, "per step, before a silent UAV's last command is held (stale); "
          "< 0: the scenario's `sim.lockstep_timeout`; 0 is refused. Realtime: how long a paced step waits for a "
          "late command before holding the last one (stale); `hold`: a command older than this is stale", range=(-1.0, 3600.0), unit='s wall', check=_not_zero('lockstep_timeout')),
    Param('startup_timeout', float, -1.0, "to wait for every UAV's first command (and `min_subscribers`) "
          "before starting anyway, with the UAVs of gone agents held (one whose agent is alive is waited "
          "for); < 0: the scenario's `sim.startup_timeout`; 0 is refused",
          range=(-1.0, 86400.0), unit='s wall', check=_not_zero('startup_timeout')),
    Param('publish_markers', bool, True, 'publish `/cpf/markers`'),
    Param('marker_rate', float, 10.0, 'maximum rate of `/cpf/markers`', range=(0.1, 100.0), unit='Hz wall'),
    Param('clock_rate', float, 0.0, 'rate of `/clock`; 0: every physics step (step 0 and the last step '
          'always). No node of the system takes `/clock` (the agents and the mission run on the time in '
          '`/cpf/state`): it is for tools on sim time, the recorder (one message per step in the bag), '
          'rviz2 or rqt with `use_sim_time`, `set_graph --at-time`. A lower rate costs them less, and '
          'their ROS time then advances in ticks', range=(0.0, 1e6), unit='Hz of sim time'),
    Param('min_subscribers', int, 0, 'lockstep: do not leave step 0 before `/cpf/state` has this many '
          'matched subscriptions (launch.sh sets agents + monitor, + the recorder with `--record`; the agents of '
          '`--compose-agents` count one: they share a subscription); bounded by '
          '`startup_timeout`', range=(0, 10000), unit='subscriptions', read_only=True),
)


def latency_from_text(text: str, scn) -> tuple:
    """The latency_steps parameter: '' the scenario's; one number for all; N comma-separated.
    ValueError with the reason otherwise."""
    text = (text or '').strip()
    if not text:
        return scn.latency_steps
    try:
        values = [int(x) for x in text.split(',')]
    except ValueError:
        raise ValueError(f'latency_steps must be whole steps, one or {scn.n} comma-separated, got {text!r}') from None
    if len(values) == 1:
        values *= scn.n
    if len(values) != scn.n or not all(0 <= v <= MAX_LATENCY_STEPS for v in values):
        raise ValueError(f'latency_steps must be one or {scn.n} values in 0..{MAX_LATENCY_STEPS}, got {text!r}')
    return tuple(values)

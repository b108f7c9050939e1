"""The agent's parameters, once (pure): the node's descriptors and validation, cpf_agent/README.md's
table, and the single-process loop's agents all come from this table."""
from __future__ import annotations

from cpf_core.comm import PARAMETERS as COMM_PARAMETERS
from cpf_core.params import Param, ParamTable

from .agent_mission import DDP_WINDOW


def _uav_id_given(v) -> str:
    return '' if v >= 1 else 'parameter uav_id is required and must be an integer >= 1 (e.g. --ros-args -p uav_id:=2)'


COMM_NOTES = {'threshold': ' than this; 0: every step', 'delay': ' (a gamma is used once it has elapsed)',
              'loss': ' (deterministic in seed, sender, receiver and tag)'}

# The node's parameters, once: descriptors, validation and cpf_agent/README.md's table come from here
PARAMETERS = ParamTable(
    Param('uav_id', int, 0, 'the UAV this agent controls (1..N); the node is `/uav<uav_id>/agent`',
          range=(0, 1000), read_only=True, check=_uav_id_given, doc_default='required (declared 0, which is refused)'),
    Param('gamma_timeout', float, 1.0, "lockstep: how long to wait for the neighbours' gamma of a step before "
          "using the newest held (flagged stale; those neighbours are then not waited for until heard)",
          range=(0.001, 600.0), unit='s wall'),
    Param('startup_gamma_timeout', float, 10.0, 'the same, for the first step the agent answers (discovery '
          'between processes can take seconds)', range=(0.001, 600.0), unit='s wall'),
    Param('reference_window', float, DDP_WINDOW, "half-width of the window over which p_d'' is averaged, so that "
          "the commanded force stays continuous where the C² speed profile changes phase; 0: the exact p_d''; "
          "read when a mission arrives", range=(0.0, 10.0), unit='m of gamma',
          see='../../../docs/architecture.md#the-references-second-derivative'),
    Param('status_period', float, 0.1, 'period of `/uav<i>/status` (also published on every step '
          'with a stale neighbour); 0: every answered step', range=(0.0, 3600.0), unit='s sim'),
    Param('extra_compute', float, 0.0, 'added to the computation of every answer (a sleep): stands in for a '
          'slower onboard computer, to try and test how realtime behaves when an agent cannot keep up',
          range=(0.0, 10.0), unit='s wall'),
    Param('scenario', str, '', 'accepted for uniformity with the other nodes and ignored: everything comes '
          'from `/cpf/mission`', read_only=True),
    *(Param(f'comm_{key}', float, -1.0, f"{what}{COMM_NOTES.get(key, '')}; -1: as in the mission (the "
            f"scenario's `comm:`)", range=(-1.0, hi), unit=unit) for key, unit, hi, what in COMM_PARAMETERS),
)


def comm_overrides(values: dict) -> dict:
    """The comm_* parameters as cpf_core.comm.apply_overrides takes them."""
    return {key: values[f'comm_{key}'] for key, *_ in COMM_PARAMETERS}


def defaults() -> dict:
    """AgentRuntime's settings with every parameter at its default (the single-process loop's agents)."""
    return dict(status_period=PARAMETERS['status_period'].default,
                reference_window=PARAMETERS['reference_window'].default,
                comm_overrides=comm_overrides({p.name: p.default for p in PARAMETERS}))

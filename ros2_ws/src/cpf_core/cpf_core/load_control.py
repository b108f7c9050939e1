"""The scenario's ``load_control:`` section: which law the agents fly, and the load-aware law's gains
(pure module; issue 30, docs/load_control.md).

    load_control:
      law: paper        # paper: each UAV tracks its own path (the paper's law with the tension sharing)
                        # tilt: ... and the formation tilts to carry the load's error and outside force
      kp:               # [1/s^2]  b = kp e + kd de/dt + ki int e  [m/s^2], e [m] the load's error from
      kd:               # [1/s]    its path point, measured from the UAV's own wire
      ki:               # [1/s^3]
      filter:           # [s] 1 / natural frequency of the observer of the error's rate
      max_bias:         # [m/s^2] |b| is bounded by it
      min_tension:      # [N] a wire below it is slack: it measures nothing
      delay:            # [s] after its first measurement the law fades in, from delay
      rise:             # [s] ... over rise (0: at once)
      dob:              # [1/s] bandwidth of each UAV's observer of the outside force on itself (0: none)
      share:            # [s] the slow part of e (this low-pass) is averaged with the neighbours' over the
                        # links, riding on the gamma broadcasts (0: not shared)
      pair_kp:          # [1/s^2] after a loss that leaves two, b = pair_kp e on the survivors' frame (any
                        # sign; 0: the paper's law after any loss); on a rigid load the law itself,
                        # from the start and after any re-plan, on the attachment points (0 refused)
      pair_delay:       # [s] ... faded in from this long after the re-plan, over rise
      pair_ki:          # [1/s^3] ... plus pair_ki int e (0: none), which carries a steady outside force
                        # with e -> 0
      swing_limit:      # [m] the team's law (not the pair's, not a rigid load's) applies no b while the
                        # agent's own |e| is beyond it, and holds its integral (0: no limit)
      tension_yield:    # [-] the tension sharing's yield kappa while the team's law flies, in [-1, 1]
                        # (docs/tension_sharing.md; -1 cancels the measured force along the wire): lower
                        # holds the load stiffer, at the cost of a wider tension spread
      shift_kp:         # [m/m] the team's law also moves its UAV's reference by
      shift_kd:         # [s]   s = -(shift_kp e + shift_kd de/dt), e less its slow part, out of gamma's
                        # dynamics: the load answers a shift at once, through its wires (0, 0: none)

paper.yaml holds the values (this module has no defaults); ``load_control_from_dict`` validates a
merged section and raises LoadControlError naming the key.
"""
from __future__ import annotations

from dataclasses import dataclass

from .disturbance import _mapping, _number

__all__ = ['LoadControl', 'LoadControlError', 'load_control_from_dict', 'LAWS', 'LAW_PAPER', 'LAW_TILT']

LAW_PAPER, LAW_TILT = 'paper', 'tilt'
LAWS = (LAW_PAPER, LAW_TILT)             # Mission.law is the index: LAW_PAPER 0, LAW_TILT 1
_KEYS = {'law', 'kp', 'kd', 'ki', 'filter', 'max_bias', 'min_tension', 'delay', 'rise', 'dob', 'share',
         'pair_kp', 'pair_delay', 'pair_ki', 'swing_limit', 'tension_yield', 'shift_kp', 'shift_kd'}


class LoadControlError(ValueError):
    """An invalid ``load_control:`` section: the message names the key and the reason."""


@dataclass(frozen=True)
class LoadControl:
    law: str                 # LAWS
    kp: float                # [1/s^2]
    kd: float                # [1/s]
    ki: float                # [1/s^3]
    filter: float            # [s]
    max_bias: float          # [m/s^2]
    min_tension: float       # [N]
    delay: float             # [s]
    rise: float              # [s]
    dob: float               # [1/s]
    share: float = 0.0       # [s]
    pair_kp: float = 0.0     # [1/s^2] any sign; 0: after a loss to two the paper's law, as for more (a rigid load: refused)
    pair_delay: float = 0.0  # [s]
    pair_ki: float = 0.0     # [1/s^3] a rigid load's damper's integral gain (0: none; the pair after a loss has none)
    swing_limit: float = 0.0  # [m] no b from the team's law while the agent's own |e| is beyond it (0: no limit)
    tension_yield: float | None = None  # [-] kappa while the team's law flies; None (a Mission from before the
    #                                     field): the tension sharing's own (cpf_agent.controller.TENSION_YIELD)
    shift_kp: float = 0.0    # [m/m] the team's law's shift of its UAV's reference, s = -(shift_kp e + shift_kd de/dt)
    shift_kd: float = 0.0    # [s]   (0, 0: none; an older Mission: none)

    @property
    def tilt(self) -> bool:
        return self.law == LAW_TILT


def load_control_from_dict(d) -> LoadControl:
    """Validate a (merged) ``load_control:`` mapping: every key is required."""
    d = _mapping(d, 'load_control', _KEYS, error=LoadControlError)
    for k in sorted(_KEYS):
        if k not in d:
            raise LoadControlError(f'load_control.{k}: is required')
    if d['law'] not in LAWS:
        raise LoadControlError(f'load_control.law: must be one of {", ".join(LAWS)}, got {d["law"]!r}')
    num = {k: _number(d[k], f'load_control.{k}', nonneg=True, error=LoadControlError)
           for k in ('kp', 'kd', 'ki', 'min_tension', 'delay', 'rise', 'dob', 'share', 'pair_delay', 'pair_ki', 'swing_limit',
                     'shift_kp', 'shift_kd')}
    num['pair_kp'] = _number(d['pair_kp'], 'load_control.pair_kp', error=LoadControlError)
    for k in ('filter', 'max_bias'):
        num[k] = _number(d[k], f'load_control.{k}', positive=True, error=LoadControlError)
    ky = d['tension_yield']                  # None: the tension sharing's own (a Mission from before the field)
    num['tension_yield'] = None if ky is None else _number(ky, 'load_control.tension_yield', error=LoadControlError)
    if ky is not None and not -1.0 <= num['tension_yield'] <= 1.0:
        raise LoadControlError(f'load_control.tension_yield: must be in [-1, 1] (docs/tension_sharing.md: the '
                               f'wires chatter from about 1.5), got {d["tension_yield"]!r}')
    return LoadControl(law=d['law'], **num)


def check_rigid(lc) -> None:
    """Raise LoadControlError if the law ``lc`` (a LoadControl or None) cannot fly a rigid load. The
    tilt law flies a rigid load as the proportional damper b = pair_kp e on each wire's attachment
    point (cpf_agent.load_law; docs/rigid_load.md, "Damping the swing"); with pair_kp 0 it would be
    the team's PID on the attachment points, which excites the swing the wires do not hold (measured
    on the plate: the load metres off its path)."""
    if lc is not None and lc.tilt and lc.pair_kp == 0.0:
        raise LoadControlError('load_control.pair_kp: must not be 0 with a rigid load: the tilt law flies it as '
                               'the damper b = pair_kp e on the attachment points (docs/rigid_load.md)')

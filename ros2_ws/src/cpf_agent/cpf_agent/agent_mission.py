"""What one agent needs from a cpf_msgs/Mission message (no rclpy; the message is duck-typed).

The Mission is decoded by cpf_core.ros.convert into a MissionSpec, and the agent's own
path p_d,i(gamma) is cpf_core.formation's FormationPath for its slot (formation_paths(spec)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from .controller import Gains


# Half-width [m of gamma] of the window over which p_d'' is averaged (see smoothed_reference).
DDP_WINDOW = 1.0


def smoothed_reference(eval_fn: Callable[[float], Any], window: float) -> Callable[[float], Any]:
    """The reference with p_d'' averaged over [gamma - w, gamma + w]: (p_d'(g + w) - p_d'(g - w)) / 2w.

    The paper's speed profile (57) is only C2, so v_L''' jumps at every phase boundary; with the
    load-frame tilt (54)-(55), which depends on v_L v_L', p_d'' jumps there too, and so does the
    feed-forward force M alpha_hat_dot. The low-level controller cannot turn the thrust instantly,
    and the jump shows up as a tension spike (README.md, "Where the paper needed correcting", has
    the spreads with and without the window). Averaging p_d'' over +-1 m (0.7 s at 3 m/s) makes
    the commanded force continuous and leaves p_d'' unchanged elsewhere to O(w^2 p_d''''):
    about w^2 / (6 R^2) = 1.7e-3 relative on the R = 10 m circle (test_agent_reference.py bounds it).
    This is the kind of practical simplification of the second derivatives that the paper's
    Remark 1 allows. window = 0 returns eval_fn itself.

    When eval_fn is the ``eval`` method of an object that also has ``eval_dp(gamma)`` (p_d' alone
    as 3 floats: cpf_core.formation.FormationPath), the two side points use eval_dp instead
    of a full evaluation; the numbers are the same. When it also has ``eval_smoothed(gamma,
    window)`` (cpf_core.level_formation.LevelFormationPath), that gives the whole reference, the
    same numbers again.
    """
    w = float(window)
    if not (math.isfinite(w) and w >= 0.0):
        raise ValueError(f'window must be finite and >= 0 m, got {window!r}')
    if w == 0.0:
        return eval_fn
    two_w = 2.0 * w
    owner = getattr(eval_fn, '__self__', None)
    is_eval = getattr(eval_fn, '__func__', None) is getattr(type(owner), 'eval', None)
    # a level rigid load's path: the same numbers, in one call (its own method, not one that a
    # wrapper such as cpf_core.level_formation.LevelTransition hands on from the path it blends to)
    if is_eval and getattr(type(owner), 'eval_smoothed', None) is not None:
        smoothed = owner.eval_smoothed

        def ref_smoothed(gamma: float):
            return smoothed(gamma, w)
        return ref_smoothed
    dp_fn = getattr(owner, 'eval_dp', None)
    if dp_fn is not None and getattr(eval_fn, '__func__', None) is getattr(type(owner), 'eval', None):

        def ref_dp(gamma: float):
            r = eval_fn(gamma)
            ax, ay, az = dp_fn(gamma + w)
            bx, by, bz = dp_fn(gamma - w)
            ddp = np.array(((ax - bx) / two_w, (ay - by) / two_w, (az - bz) / two_w))
            return r._replace(ddp=ddp)
        return ref_dp

    def ref(gamma: float):
        r = eval_fn(gamma)
        ddp = (eval_fn(gamma + w).dp - eval_fn(gamma - w).dp) / two_w
        return r._replace(ddp=ddp) if hasattr(r, '_replace') else replace(r, ddp=ddp)
    return ref


def agent_reference(fpath: Any, window: float = DDP_WINDOW, load_mass: float | None = None):
    """The agent's reference function gamma -> FormationRef for its FormationPath: p_d'' averaged
    (smoothed_reference), with what the controller needs to cancel the designed cable force
    (docs/tension_sharing.md) as attributes: ``load_mass`` [kg] (None: the mission does not say)
    and ``start_tension_per_kg`` [N/kg], the slot's tension per kg of load at rest in the start
    pose (gamma = 0, cpf_sim.initial)."""
    base = smoothed_reference(fpath.eval, window)

    def ref(gamma: float):
        return base(gamma)
    ref.load_mass = None if load_mass is None else float(load_mass)
    ref.start_tension_per_kg = fpath.rest_tension_per_kg(0.0)
    ref.frame = fpath.frame                     # the load frame a load-aware law tilts (cpf_agent.load_law)
    ref.uav_count = getattr(fpath, 'uav_count', None)   # a re-planned transition's survivors (else None)
    ref.attach_offset = getattr(fpath, 'attach_offset', None)   # a rigid load's: gamma -> R_d r_i [m] (else None)
    return ref


class AgentMissionError(ValueError):
    """The mission cannot be used by this agent (the message says why)."""


@dataclass(frozen=True)
class AgentMission:
    uav_id: int
    ids: tuple
    ref_fn: Callable[[float], Any]   # gamma -> cpf_core.formation.FormationRef of this UAV
    mass: float
    drag: np.ndarray
    gains: Gains
    gravity: float
    gamma0: float
    gamma_end: float
    spec: Any = None                 # the cpf_core.mission.MissionSpec it was built from
    speed: Any = None                # gamma -> v_L(gamma) [m/s], the mission's speed profile

    def same_content(self, other: 'AgentMission | None') -> bool:
        return other is not None and self.uav_id == other.uav_id and self.spec.same_content(other.spec)

    @property
    def n(self) -> int:
        return len(self.ids)


def build_agent_mission(msg: Any, uav_id: int, ddp_window: float = DDP_WINDOW) -> AgentMission:
    """Build the agent's model from a Mission message; raises AgentMissionError with the reason.

    ddp_window: half-width [m] of the p_d'' averaging window (smoothed_reference); 0 = exact."""
    try:
        from cpf_core.ros import convert
    except ImportError as e:            # pragma: no cover - packaging error
        raise AgentMissionError(f'cpf_core is not importable: {e}') from None
    try:
        spec = convert.mission_from_msg(msg)
    except (ValueError, TypeError, KeyError, AttributeError) as e:
        raise AgentMissionError(f'cannot decode the mission: {e}') from None
    return agent_mission_from_spec(spec, uav_id, ddp_window)


def agent_mission_from_spec(spec: Any, uav_id: int, ddp_window: float = DDP_WINDOW) -> AgentMission:
    """The agent's model from a cpf_core.mission.MissionSpec (what the Mission message carries;
    the no-ROS closed loop starts here); raises AgentMissionError with the reason."""
    from cpf_core.formation import formation_paths
    ids = tuple(int(i) for i in spec.ids)
    if uav_id not in ids:
        raise AgentMissionError(f'UAV {uav_id} has no formation slot (slots: {list(ids)})')
    k = ids.index(uav_id)
    try:
        fpath = formation_paths(spec)[k]
        gains = Gains.from_mapping(spec.gains)
        ref0 = fpath.eval(float(spec.gamma0[k]))
    except (ValueError, TypeError, KeyError, AttributeError) as e:
        raise AgentMissionError(f'cannot build the formation path of UAV {uav_id}: {e}') from None
    mass = float(spec.masses[k])
    drag = np.asarray(spec.drags[k], dtype=float).reshape(3)
    gamma0 = float(spec.gamma0[k])
    gravity = float(spec.gravity)
    gamma_end = float(spec.gamma_end)
    for name, x in (('mass', mass), ('gravity', gravity), ('gamma0', gamma0)):
        if not math.isfinite(x):
            raise AgentMissionError(f'{name} of UAV {uav_id} is not finite: {x!r}')
    if not (mass > 0.0):
        raise AgentMissionError(f'mass of UAV {uav_id} must be > 0 kg, got {mass!r}')
    if not (np.all(np.isfinite(drag)) and np.all(drag >= 0.0)):
        raise AgentMissionError(f'drag of UAV {uav_id} must be finite and >= 0, got {drag.tolist()}')
    if not all(math.isfinite(float(x)) for x in (ref0.v, ref0.dv, ref0.psi, *ref0.p)):
        raise AgentMissionError(f'the formation path of UAV {uav_id} is not finite at gamma0 = {gamma0}')
    return AgentMission(uav_id=uav_id, ids=ids,
                        ref_fn=agent_reference(fpath, ddp_window, getattr(spec, 'load_mass', 0.0) or None),
                        mass=mass, drag=drag, gains=gains, gravity=gravity, gamma0=gamma0,
                        gamma_end=gamma_end, spec=spec, speed=fpath.profile)


def replacement_problem(current: AgentMission | None, new: AgentMission) -> str:
    """Why ``new`` cannot replace the mission in force (``current``; None: none yet), '' if it can.
    The team is fixed for a run: a mission that names other UAV ids (a slot lost or added) is
    rejected, and the one in force stays."""
    if current is not None and tuple(sorted(new.ids)) != tuple(sorted(current.ids)):
        return f'the mission names UAVs {sorted(new.ids)}, the one in force {sorted(current.ids)}'
    return ''

"""How one agent learns that the team lost a vehicle, and re-plans (pure module, no rclpy).

The decision is taken by every agent, by the same deterministic rule (docs/architecture.md,
"Losing a vehicle: who re-plans"): each survivor reads the hook flags in ``/cpf/state``
(``UavState.released``, as a hook sensor gives them) and, on the first state that shows a new
loss, replaces its mission and graph by ``cpf_core.replan``'s re-plan of them without the lost
UAVs. Every agent answers that same state with the new plan, so a lockstep run stays
deterministic, and no message has to reach anyone first.

``TeamWatch.check(state, gamma)`` is called on every new state before the protocol decides about
it. It returns None (nothing new), or a ``TeamEvent``:

* ``DIES``: this agent's own UAV has the ``agent_dies`` fault (UavState.FAULT_AGENT_DIES): the
  agent stops answering and broadcasting for good, as a crashed computer would;
* ``LEFT``: this agent's own UAV's hook has released: it is no longer in the team (the sim flies it
  clear) and answers no more states;
* ``REPLAN``: other UAVs were lost: ``model`` is this agent's new AgentMission (its reference is
  the move from its slot to the re-planned one over ``transition_time`` s at the load's speed at
  the loss, cpf_core.replan.TransitionPath) and ``neighbors`` its neighbours in the re-planned graph.

The mission and graph received from ``/cpf/mission`` and ``/cpf/comm_graph`` are the *base*; the
plan in force is the base re-planned for every loss so far, one release time after the other
(``UavState.released_at``). A graph swapped after a loss (``/cpf/set_comm_graph`` with every id) is
re-planned the same way (``graph``), so that swaps keep working. An agent (re)started after a loss
re-plans from the slots and gamma it has then: it ends on the team's slots, graph and shares, but
its move starts where it joins, not where the team's did.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cpf_core.graph import CommGraph
from cpf_core.faults import FAULT_AGENT_DIES
from cpf_core.formation import LoadFrame, formation_paths
from cpf_core.replan import replan_graph, replan_spec, transition_paths

from .agent_mission import DDP_WINDOW, AgentMission, agent_mission_from_spec, agent_reference

DIES = 'dies'
LEFT = 'left'
REPLAN = 'replan'


@dataclass(frozen=True)
class TeamEvent:
    kind: str                        # DIES, LEFT or REPLAN
    lost: tuple = ()                 # the ids newly lost (REPLAN)
    model: Any = None                # REPLAN: the new AgentMission
    graph: Any = None                # REPLAN: the re-planned CommGraph in force
    neighbors: tuple = ()            # REPLAN: this agent's neighbours in it


# a survivor's designed tension at the start of the move is at least this fraction of the one it
# had before the loss (start_shares)
TENSION_FLOOR = 0.5


def start_shares(old, mu, l, lengths) -> np.ndarray:
    """(M, 3) the survivors' shares k_i at the start of the move (cpf_core.replan.TransitionPath
    blends them into those of the new slots). The minimum-norm shares of the survivors where they
    are carry the load at once, but they can leave a wire with no tension (a square that loses a
    corner: the opposite wire carries nothing), and that wire then goes slack. So the start is
    lam k_old + (1 - lam) k_min with the least lam in [0, 1] that keeps every designed tension at
    least TENSION_FLOOR of the one it had (``old``, the shares before the loss): the load is carried
    at once where the geometry allows it, and no wire is asked to go slack where it does not."""
    from cpf_core.geometry import formation_offsets
    k_old = np.asarray(old, dtype=float)
    rho = formation_offsets(mu, l, lengths)
    k_min = -np.linalg.pinv((rho / np.asarray(lengths)[:, None]).T)
    a, b = k_old[:, 2], k_min[:, 2]          # the tensions at rest, per kg and g, in the load frame
    need = b < TENSION_FLOOR * a
    lam = float(np.max((TENSION_FLOOR * a[need] - b[need]) / (a[need] - b[need]), initial=0.0))
    lam = min(max(lam, 0.0), 1.0)
    return lam * k_old + (1.0 - lam) * k_min


def transition_length(spec, gamma: float) -> float:
    """[m of gamma] over which the move to the re-planned slots is spread: transition_time at the
    load's speed v_L(gamma) at the loss (at rest: at the profile's top speed, so that the move
    happens once the load moves)."""
    from cpf_core.profile import SpeedProfile
    prof = SpeedProfile(spec.profile)
    v = float(prof.eval_third_order(gamma)[0])
    if not v > 1e-6:
        v = max(max(p[2], p[3]) for p in spec.profile)
    return float(spec.transition_time) * v


class TeamWatch:
    """One agent's view of the team. ``base``: the AgentMission received (None until then);
    ``base_graph``: the CommGraph received."""

    def __init__(self, uav_id: int, window: float = DDP_WINDOW):
        self.uav_id = int(uav_id)
        self.window = float(window)
        self.lost: tuple = ()            # every id lost so far, in the order lost
        self.events: list = []           # the losses as they came: [(ids, gamma at the loss)]
        self.gone = ''                   # '' while this agent is in the team, else DIES or LEFT
        self.checked = -1                # newest state step checked

    # ------------------------------------------------------------------ plan in force
    def graph(self, base_graph: CommGraph | None) -> CommGraph | None:
        """The graph in force: the base re-planned for every loss so far (None: none yet)."""
        g = base_graph
        if g is None:
            return None
        for ids, _ in self.events:
            g = replan_graph(g, ids)
        return g

    def model(self, base: AgentMission | None) -> AgentMission | None:
        """The mission in force: the base re-planned for every loss so far, with the move of the
        last loss as the reference (None: no base yet)."""
        if base is None or not self.events:
            return base
        spec, paths = base.spec, None
        for ids, gamma in self.events:
            before = spec
            spec = replan_spec(before, ids)
            keep = [before.ids.index(j) for j in spec.ids]
            if spec.attach is not None:     # a rigid load: from the path in force to the survivors' level slots
                from cpf_core.level_formation import LevelTransition
                old = formation_paths(before) if paths is None else paths
                paths = [LevelTransition(old[k], new, gamma, transition_length(before, gamma), spec.n)
                         for k, new in zip(keep, formation_paths(spec))]
                continue
            if paths is None:         # from the slots of the mission in force ...
                mu_a, l_a = np.asarray(before.mu)[keep], np.asarray(before.l)[keep]
                shares = start_shares([formation_paths(before)[k].share for k in keep], mu_a, l_a,
                                      np.asarray(spec.wire_lengths))
            else:                     # ... or from where the last move has got to at this loss
                at = np.array([paths[k].slot(gamma) for k in keep])
                mu_a, l_a = at[:, 0], at[:, 1]
                shares = start_shares([paths[k].share(gamma) for k in keep], mu_a, l_a,
                                      np.asarray(spec.wire_lengths))
            frame = LoadFrame(spec.path, spec.profile, spec.gravity, spec.tilt)
            paths = transition_paths(frame, (mu_a, l_a), (np.asarray(spec.mu), np.asarray(spec.l)),
                                     np.asarray(spec.wire_lengths), gamma, transition_length(before, gamma),
                                     start_shares=shares)
        k = spec.ids.index(self.uav_id)
        m = agent_mission_from_spec(spec, self.uav_id, self.window)
        path = paths[k]
        r = agent_reference(path, self.window, getattr(spec, 'load_mass', 0.0) or None)
        r.progress = lambda g: path.blend(g)[0]
        return replace(m, ref_fn=r)

    # ------------------------------------------------------------------ per state
    def check(self, state, gamma: float, base: AgentMission | None, base_graph: CommGraph | None):
        """A new state (cpf_core.cdr.StateArrays) and this agent's gamma [m] before answering it:
        None or a TeamEvent (module doc)."""
        k = int(state.step)
        if k <= self.checked or self.gone or state.released is None:
            return None
        self.checked = k
        me = state.index_of(self.uav_id)
        if me >= 0 and bool(state.released[me]):
            self.gone = LEFT
            return TeamEvent(LEFT)
        if me >= 0 and int(state.fault[me]) == FAULT_AGENT_DIES:
            self.gone = DIES
            return TeamEvent(DIES)
        if base is None:
            return None
        gone = [(float(state.released_at[r]), int(state.ids[r])) for r in np.nonzero(state.released)[0]]
        new = sorted((t, j) for t, j in gone if j not in self.lost and j in base.ids)
        if not new:
            return None
        # one re-plan per release time, in time order (as an agent that saw each state would)
        for t in sorted({t for t, _ in new}):
            ids = tuple(j for tj, j in new if tj == t)
            self.lost = self.lost + ids
            self.events.append((ids, float(gamma)))
        new = tuple(j for _, j in new)
        model = self.model(base)
        graph = self.graph(base_graph)
        nbrs = tuple(sorted(int(j) for j in graph.neighbors(self.uav_id))) if graph is not None else ()
        return TeamEvent(REPLAN, lost=new, model=model, graph=graph, neighbors=nbrs)

    def progress(self, model: AgentMission | None, gamma: float) -> float:
        """0..1 of the move to the re-planned formation at gamma; 1 when none is in progress."""
        f = getattr(model.ref_fn, 'progress', None) if model is not None else None
        return 1.0 if f is None else float(f(gamma))

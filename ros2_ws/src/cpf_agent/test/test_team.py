"""How an agent learns of a loss and re-plans (cpf_agent.team), in one process: the states are
cpf_core.cdr.StateArrays with the hook flags the sim publishes (UavState.fault, released)."""
import numpy as np
import pytest

from cpf_agent.agent_mission import agent_mission_from_spec
from cpf_agent.team import DIES, LEFT, REPLAN, TENSION_FLOOR, TeamWatch, start_shares, transition_length
from cpf_core.cdr import MODE_LOCKSTEP, StateArrays
from cpf_core.formation import formation_paths
from cpf_core.graph import preset
from cpf_core.mission import MissionSpec
from cpf_core.replan import replan_spec
from cpf_core.scenario import paper_scenario

DT_NS = 10_000_000


def state(k, n, released=(), dies=()):
    z3, z = np.zeros((n, 3)), np.zeros(n)
    fault = np.zeros(n, dtype=np.uint8)
    rel = np.zeros(n, dtype=bool)
    for i in released:
        fault[i - 1], rel[i - 1] = 1, True
    for i in dies:
        fault[i - 1] = 2
    return StateArrays(stamp_ns=k * DT_NS, frame_id='ned', step=k, dt=0.01, mode=MODE_LOCKSTEP,
                       ids=np.arange(1, n + 1, dtype=np.uint32), p=z3, q=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                       v=z3, w=z3, cable_force=z3, tension=z, residual=z, thrust=z, commanded_force=z3,
                       taut=~rel, stale=np.zeros(n, dtype=bool), saturated=np.zeros(n, dtype=bool),
                       load_p=np.zeros(3), load_v=np.zeros(3), load_a=np.zeros(3), counters=(0,) * 8,
                       max_residual=0.0, gamma_step=np.zeros(n, dtype=np.uint64), fault=fault, released=rel,
                       released_at=np.where(rel, k * 0.01, -1.0))


def team(n, graph):
    spec = MissionSpec.from_scenario(paper_scenario(uav_count=n))
    return spec, preset(graph, list(spec.ids))


def test_own_release_and_own_death_end_the_agent_and_nothing_else_does():
    spec, g = team(6, 'ring')
    base = agent_mission_from_spec(spec, 3)
    w = TeamWatch(3)
    assert w.check(state(10, 6), 5.0, base, g) is None and not w.gone
    assert w.check(state(11, 6, released=[3]), 5.0, base, g).kind == LEFT and w.gone == LEFT
    assert w.check(state(12, 6, released=[3, 4]), 5.0, base, g) is None       # gone: nothing more
    w = TeamWatch(2)
    assert w.check(state(11, 6, dies=[2]), 5.0, agent_mission_from_spec(spec, 2), g).kind == DIES
    w = TeamWatch(1)
    assert w.check(state(11, 6, dies=[2]), 5.0, agent_mission_from_spec(spec, 1), g) is None   # not a loss yet


def test_a_loss_re_plans_slots_graph_and_reference_once():
    spec, g = team(6, 'ring')
    base = agent_mission_from_spec(spec, 2)
    w = TeamWatch(2)
    ev = w.check(state(2000, 6, released=[3]), 30.0, base, g)
    assert ev.kind == REPLAN and ev.lost == (3,) and w.lost == (3,)
    assert ev.model.ids == (1, 2, 4, 5, 6) and ev.neighbors == (1, 4)         # the ring closed over the gap
    assert ev.model.spec.same_content(replan_spec(spec, [3]))
    assert ev.model.spec.lost == (3,) and ev.model.spec.revision == spec.revision + 1
    assert w.check(state(2000, 6, released=[3]), 30.0, base, g) is None       # the same state: once
    assert w.check(state(2001, 6, released=[3]), 30.01, base, g) is None      # the same loss: once
    # the reference: the move from the old slot (at gamma 30) to the new one (after the transition)
    L = transition_length(spec, 30.0)
    assert L == pytest.approx(spec.transition_time * 3.0)                     # at the cruise speed
    ref = ev.model.ref_fn
    old, new = formation_paths(spec)[1], formation_paths(replan_spec(spec, [3]))[1]
    np.testing.assert_allclose(ref(30.0).p, old.eval(30.0).p, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ref(30.0 + L + 1.0).p, new.eval(30.0 + L + 1.0).p)
    assert ref.progress(30.0) == 0.0 and ref.progress(30.0 + L / 2) == pytest.approx(0.5) and \
        ref.progress(30.0 + L) == 1.0
    assert w.progress(ev.model, 30.0 + L / 2) == pytest.approx(0.5)
    # a graph swapped after the loss (with every id) is re-planned the same way
    assert w.graph(preset('complete', list(spec.ids))).ids == (1, 2, 4, 5, 6)


def test_two_losses_one_after_the_other():
    spec, g = team(12, 'ring')
    base = agent_mission_from_spec(spec, 5)
    w = TeamWatch(5)
    assert w.check(state(1500, 12, released=[4]), 20.0, base, g).neighbors == (3, 6)
    ev = w.check(state(2500, 12, released=[4, 9]), 50.0, base, g)
    assert ev.lost == (9,) and w.lost == (4, 9) and ev.model.n == 10
    assert ev.model.spec.same_content(replan_spec(replan_spec(spec, [4]), [9]))
    assert sorted(ev.graph.edges) == sorted({(1, 2), (2, 3), (3, 5), (5, 6), (6, 7), (7, 8), (8, 10), (10, 11),
                                             (11, 12), (1, 12)})


def test_start_shares_carry_the_load_at_once_where_no_wire_is_left_without_tension():
    spec, _ = team(6, 'ring')
    paths = formation_paths(spec)
    keep = [0, 1, 3, 4, 5]
    mu, l, L = np.asarray(spec.mu)[keep], np.asarray(spec.l)[keep], np.asarray(spec.wire_lengths)[keep]
    k = start_shares([paths[i].share for i in keep], mu, l, L)
    from cpf_core.geometry import formation_offsets
    k_min = -np.linalg.pinv((formation_offsets(mu, l, L) / L[:, None]).T)
    np.testing.assert_allclose(k, k_min, rtol=0, atol=1e-15)                  # ring of 6 minus 1: minimum norm
    spec, _ = team(4, 'complete')
    paths = formation_paths(spec)
    keep = [0, 2, 3]                                                          # a square loses a corner
    mu, l, L = np.asarray(spec.mu)[keep], np.asarray(spec.l)[keep], np.asarray(spec.wire_lengths)[keep]
    old = np.array([paths[i].share for i in keep])
    k = start_shares(old, mu, l, L)
    k_min = -np.linalg.pinv((formation_offsets(mu, l, L) / L[:, None]).T)
    assert k_min[:, 2].min() == pytest.approx(0.0, abs=1e-12)                 # the opposite wire would carry nothing
    assert k[:, 2].min() == pytest.approx(TENSION_FLOOR * old[:, 2].min())    # the floor holds, and binds
    assert np.all(k[:, 2] >= TENSION_FLOOR * old[:, 2] - 1e-12)


def test_after_a_second_loss_the_move_starts_from_shares_that_carry_the_load():
    spec, g = team(12, 'ring')
    ws = {i: TeamWatch(i) for i in spec.ids if i not in (4, 9)}
    models = {}
    for i, w in ws.items():
        base = agent_mission_from_spec(spec, i)
        w.check(state(1500, 12, released=[4]), 20.0, base, g)
        models[i] = w.check(state(2500, 12, released=[4, 9]), 50.0, base, g).model
    refs = [models[i].ref_fn(50.0) for i in sorted(models)]       # the start of the second move
    f = sum(np.array(r.wire_dir) * r.tension_per_kg for r in refs)
    fr = formation_paths(replan_spec(spec, [4]))[0].frame
    w = np.array([0.0, 0.0, fr.gravity]) - fr.load_acceleration(50.0)
    np.testing.assert_allclose(f, -w, rtol=0, atol=1e-9)


def test_losses_seen_together_are_re_planned_one_release_time_after_the_other():
    spec, g = team(12, 'ring')
    base = agent_mission_from_spec(spec, 5)
    seq = TeamWatch(5)
    seq.check(state(1500, 12, released=[4]), 20.0, base, g)
    a = seq.check(state(2500, 12, released=[4, 9]), 50.0, base, g).model
    late = TeamWatch(5)                                        # (re)started after both losses
    s = state(2600, 12, released=[4, 9])
    s.released_at[3], s.released_at[8] = 15.0, 25.0
    b = late.check(s, 50.0, base, g).model
    assert late.lost == (4, 9) and len(late.events) == 2
    assert b.spec.same_content(a.spec) and b.ids == a.ids


def test_a_loss_in_a_mission_from_the_ground_holds_the_team_with_the_reason():
    """The phases are not re-planned for N - 1: the re-planned mission keeps the agent's
    PhaseRunner, which holds (HOLD) where its UAV is, saying which UAV was lost."""
    from types import SimpleNamespace
    import numpy as np
    from cpf_agent.agent_mission import agent_mission_from_spec
    from cpf_agent.answer import phase_fields
    from cpf_agent.protocol import AgentProtocol
    from cpf_core.mission import MissionSpec
    from cpf_core.phases import HOLD, TAKEOFF
    from cpf_core.replan import replan_spec
    from cpf_core.scenario import scenario_from_dict
    spec = MissionSpec.from_scenario(scenario_from_dict({'ground': {'height': 0.0, 'friction': 0.5},
                                                         'initial': {'gamma': 0.0}, 'uavs': {'count': 4}}))
    proto = AgentProtocol(uav_id=1)
    base = agent_mission_from_spec(spec, 1)
    runner = proto.phase_runner(base)
    assert proto.phase_runner(base) is runner and phase_fields(runner, 3.0) == (TAKEOFF, 3.0, '')
    lost = agent_mission_from_spec(replan_spec(spec, (3,)), 1)
    p = np.array([[1.0, 2.0, -3.0]] * 4)
    state = SimpleNamespace(step=900, stamp=9.0, p=p, index_of=lambda uid: uid - 1, load_on_ground=True)
    assert proto.phase_runner(lost, state, lambda: base.ref_fn(0.0)) is runner
    assert runner.phase == HOLD and phase_fields(runner, 10.0) == (
        HOLD, 1.0, 'UAV 3 lost: a mission from the ground is not re-planned for fewer UAVs')
    assert np.array_equal(runner.reference(10.0).p, [1.0, 2.0, -3.0])

"""The sim's lockstep protocol (cpf_sim.protocol) with a real CommandGate, in one process."""
import numpy as np

from cpf_sim.commands import CommandGate
from cpf_sim.protocol import (ADVANCE, LATE, MAX_UNACKED_COPIES, NOTHING, REPUBLISH, START, START_LATE, START_TIMED_OUT,
                              START_UNSUBSCRIBED, STARTUP_REPUBLISH, STARTUP_REPUBLISH_BACKOFF, STARTUP_REPUBLISH_UNACKED, STOP_LATE, RunSettings,
                              SimProtocol, command_topic_problem, run_settings)

HOVER = (0.0, 0.0, -40.0)


def rig(n=3, realtime=False, min_subscribers=0, policy='pace', latency=0):
    gate = CommandGate(n, 100.0, np.radians(30), 2.0, realtime=realtime, latency=latency)
    proto = SimProtocol(n, realtime, dt=0.01, startup_timeout=60.0, lockstep_timeout=2.0,
                        min_subscribers=min_subscribers, t_start=0.0, policy=policy)
    return gate, proto


def running(n=3):
    """A lockstep rig past step 0: every UAV answered it, the run started and step 1 is awaited."""
    gate, proto = rig(n)
    for i in range(1, n + 1):
        answer(gate, proto, i, 0)
    proto.start(gate, False)
    advance(gate, proto, 0)
    return gate, proto


def answer(gate, proto, uav, step, subs=0):
    v = gate.offer(uav, step, HOVER, 0.0)
    assert v.accepted, v.reason
    return proto.on_command(gate, subs)


def advance(gate, proto, step):
    """What the node does on ADVANCE: book the held commands, step, wait for the next step."""
    begins, ends = proto.mark_stale(proto.stale_for_step(gate, step))
    gate.advance(step + 1)
    return begins, ends


def test_starts_once_every_uav_has_answered_step_0_and_advances_at_once():
    gate, proto = rig()
    assert answer(gate, proto, 1, 0) == NOTHING
    assert answer(gate, proto, 2, 0) == NOTHING
    assert answer(gate, proto, 3, 0) == START
    assert proto.start(gate, timed_out=False) is True


def test_startup_republishes_step_0_until_everyone_answers():
    gate, proto = rig()
    answer(gate, proto, 1, 0)
    assert proto.on_tick(gate, now=0.1, t_published=0.0, subscriptions=0) == NOTHING
    assert proto.on_tick(gate, now=STARTUP_REPUBLISH, t_published=0.0, subscriptions=0) == REPUBLISH
    # not while a reader has yet to acknowledge the last copy (a slow link): no copies pile up
    assert proto.on_tick(gate, now=STARTUP_REPUBLISH, t_published=0.0, subscriptions=0, acked=False) == NOTHING
    assert proto.on_tick(gate, now=61.0, t_published=60.9, subscriptions=0) == START_TIMED_OUT
    assert proto.start(gate, timed_out=True) is True
    assert advance(gate, proto, 0) == ([2, 3], [])     # the silent UAVs are held (stale)


def test_startup_republishes_unacknowledged_step_0_for_a_new_reader_and_then_ever_more_slowly():
    """A reader that does not acknowledge (its side of discovery half done) does not stop step 0
    for good: a reader matched since the last copy gets one (the writer is volatile: it has none
    for it), and every STARTUP_REPUBLISH_UNACKED s a copy goes out while fewer than
    MAX_UNACKED_COPIES are unacknowledged, then every STARTUP_REPUBLISH_BACKOFF s (a reader that missed
    every copy still gets one, and copies pile up slowly); acknowledged, the 0.5 s period is back."""
    gate, proto = rig()

    def tick(now, t_pub, subs, acked):
        return proto.on_tick(gate, now=now, t_published=t_pub, subscriptions=subs, acked=acked)

    # two readers matched after the first copy (published at 0): a copy for them, acknowledged or not
    assert tick(0.2, 0.0, 2, False) == NOTHING                      # not before STARTUP_REPUBLISH
    assert tick(STARTUP_REPUBLISH, 0.0, 2, False) == REPUBLISH
    t = STARTUP_REPUBLISH
    assert tick(t + 1.0, t, 2, False) == NOTHING                    # unacknowledged, no new reader
    for _ in range(MAX_UNACKED_COPIES):                             # the slow period, a bounded number of times
        assert tick(t + STARTUP_REPUBLISH_UNACKED - 0.1, t, 2, False) == NOTHING
        assert tick(t + STARTUP_REPUBLISH_UNACKED, t, 2, False) == REPUBLISH
        t += STARTUP_REPUBLISH_UNACKED
    assert proto.unacked_copies == MAX_UNACKED_COPIES
    for _ in range(2):                                              # then the back-off period, for good
        assert tick(t + STARTUP_REPUBLISH_BACKOFF - 0.1, t, 2, False) == NOTHING
        assert tick(t + STARTUP_REPUBLISH_BACKOFF, t, 2, False) == REPUBLISH
        t += STARTUP_REPUBLISH_BACKOFF
    assert proto.unacked_copies == MAX_UNACKED_COPIES + 2
    # a new reader gets its copy at once, past the bound
    assert tick(t + 1.0, t, 3, False) == REPUBLISH
    t += 1.0
    assert tick(t + 9.0, t, 3, False) == NOTHING                    # (within the back-off period)
    # a reader leaves and another is matched: a copy for the new one
    assert tick(t + 9.1, t, 2, False) == NOTHING
    assert tick(t + 9.2, t, 3, False) == REPUBLISH
    t += 9.2
    # every copy acknowledged: republished every STARTUP_REPUBLISH again, and the bound starts over
    assert tick(t + STARTUP_REPUBLISH, t, 3, True) == REPUBLISH and proto.unacked_copies == 0
    t += STARTUP_REPUBLISH
    assert tick(t + STARTUP_REPUBLISH_UNACKED, t, 3, False) == REPUBLISH and proto.unacked_copies == 1


def test_startup_waits_past_its_timeout_for_a_silent_uav_whose_agent_is_alive():
    """A first command that is only late (its agent's node is alive, e.g. over a slow link) is
    waited for past startup_timeout, as a step is (START_LATE, with step 0 still republished);
    its answer then starts the run with nothing held. A gone agent's UAV is held at the timeout."""
    gate, proto = rig()
    answer(gate, proto, 1, 0)
    answer(gate, proto, 2, 0)
    none_gone = np.array([False, False, False])
    assert proto.on_tick(gate, now=61.0, t_published=60.9, subscriptions=0, gone=none_gone) == START_LATE
    assert proto.silent_alive(gate, none_gone) == [3]
    assert proto.on_tick(gate, now=200.0, t_published=199.0, subscriptions=0, gone=none_gone) == REPUBLISH
    line = proto.late_line(START_LATE, gate, none_gone, 0, 200.0, 199.0)
    assert line[:2] == ('warning', 'start_late') and '[3]' in line[2] and '200.0 s' in line[2]
    assert answer(gate, proto, 3, 0) == START
    assert proto.start(gate, timed_out=False) is True
    assert advance(gate, proto, 0) == ([], []) and proto.stale_commands == 0
    gate2, proto2 = rig()
    answer(gate2, proto2, 1, 0)
    answer(gate2, proto2, 2, 0)
    third_gone = np.array([False, False, True])
    assert proto2.on_tick(gate2, now=59.0, t_published=58.9, subscriptions=0, gone=third_gone) == NOTHING
    assert proto2.on_tick(gate2, now=61.0, t_published=60.9, subscriptions=0, gone=third_gone) == START_TIMED_OUT


def test_min_subscribers_holds_step_0_until_the_recorder_listens():
    gate, proto = rig(min_subscribers=5)
    for i in (1, 2):
        answer(gate, proto, i, 0, subs=4)
    assert answer(gate, proto, 3, 0, subs=4) == NOTHING
    assert proto.on_tick(gate, 1.0, 0.9, subscriptions=5) == START
    gate2, proto2 = rig(min_subscribers=5)
    for i in (1, 2, 3):
        answer(gate2, proto2, i, 0, subs=1)
    assert proto2.on_tick(gate2, 61.0, 60.9, subscriptions=1) == START_UNSUBSCRIBED


def test_lockstep_advances_when_every_uav_answered_and_a_duplicate_changes_nothing():
    gate, proto = running()
    assert answer(gate, proto, 1, 1) == NOTHING
    assert not gate.offer(1, 1, HOVER, 0.0).accepted              # duplicate: rejected, no advance
    assert gate.by_reason['duplicate'] == 1
    assert answer(gate, proto, 2, 1) == NOTHING
    assert answer(gate, proto, 3, 1) == ADVANCE


def test_a_silent_uav_is_waited_for_once_per_episode_then_held_stale():
    gate, proto = running()
    answer(gate, proto, 1, 1)
    answer(gate, proto, 2, 1)
    # UAV 3 silent: the step goes on after lockstep_timeout
    assert proto.on_tick(gate, now=10.0, t_published=9.0, subscriptions=0) == NOTHING
    assert proto.on_tick(gate, now=11.1, t_published=9.0, subscriptions=0) == ADVANCE
    assert advance(gate, proto, 1) == ([3], [])
    assert proto.stale.tolist() == [False, False, True] and proto.stale_commands == 1
    # the next step is not waited for: the answers of 1 and 2 advance it
    answer(gate, proto, 1, 2)
    assert answer(gate, proto, 2, 2) == ADVANCE
    assert advance(gate, proto, 2) == ([], [])
    assert proto.stale_commands == 2
    # UAV 3 answers again: its episode ends, and it is waited for again
    answer(gate, proto, 3, 3)
    answer(gate, proto, 1, 3)
    assert answer(gate, proto, 2, 3) == ADVANCE
    assert advance(gate, proto, 3) == ([], [3])
    answer(gate, proto, 1, 4)
    assert answer(gate, proto, 2, 4) == NOTHING


def test_a_late_uav_whose_agent_is_alive_is_waited_for_and_a_gone_one_is_held():
    """Lockstep: past lockstep_timeout a missing UAV is held only if its agent is gone (its process
    died, its node left, an agent_dies fault); one that is only late is waited for (LATE), however
    long, and its answer then advances the step with nothing held."""
    gate, proto = running()
    answer(gate, proto, 1, 1)
    answer(gate, proto, 2, 1)
    alive = np.array([False, False, False])          # gone: none (every agent alive)
    assert proto.on_tick(gate, now=11.1, t_published=9.0, subscriptions=0, gone=alive) == LATE
    assert proto.late_alive(gate, alive) == [3]
    assert proto.on_tick(gate, now=500.0, t_published=9.0, subscriptions=0, gone=alive) == LATE
    assert answer(gate, proto, 3, 1) == ADVANCE
    assert advance(gate, proto, 1) == ([], []) and proto.stale_commands == 0
    # step 2: UAV 3's agent is gone: held once lockstep_timeout has passed
    answer(gate, proto, 1, 2)
    answer(gate, proto, 2, 2)
    gone = np.array([False, False, True])
    assert proto.on_tick(gate, now=10.0, t_published=9.0, subscriptions=0, gone=gone) == NOTHING
    assert proto.late_alive(gate, gone) == []
    assert proto.on_tick(gate, now=11.1, t_published=9.0, subscriptions=0, gone=gone) == ADVANCE
    assert advance(gate, proto, 2) == ([3], []) and proto.stale_commands == 1
    # a UAV in a stale episode whose agent is back (a restart) is not waited for until it answers
    answer(gate, proto, 1, 3)
    assert answer(gate, proto, 2, 3) == ADVANCE


def test_realtime_hold_policy_holds_a_command_older_than_lockstep_timeout_as_stale():
    gate, proto = rig(realtime=True, policy='hold')
    for i in (1, 2, 3):
        gate.offer(i, 0, HOVER, 0.0)
    proto.start(gate, False)
    assert proto.on_tick(gate, 5.0, 0.0, 0) == NOTHING          # the 100 Hz timer steps, not the ticks
    gate.advance(250)
    for i in (1, 2):
        gate.offer(i, 250, HOVER, 0.0)
    assert proto.stale_for_step(gate, 250).tolist() == [False, False, True]   # 250 steps = 2.5 s > 2 s
    assert proto.on_realtime_tick(gate, 5.0) == ADVANCE      # hold: every tick steps, however old


def realtime_running(policy, latency=0):
    gate, proto = rig(realtime=True, policy=policy, latency=latency)
    for i in (1, 2, 3):
        gate.offer(i, 0, HOVER, 0.0)
    proto.start(gate, False)
    return gate, proto


def test_realtime_pace_waits_for_the_due_command_then_steps_at_its_arrival():
    gate, proto = realtime_running('pace')
    assert proto.on_realtime_tick(gate, 0.01) == ADVANCE      # every command for state 0 is in
    advance(gate, proto, 0)
    gate.offer(1, 1, HOVER, 0.0)
    gate.offer(2, 1, HOVER, 0.0)
    assert proto.on_realtime_tick(gate, 0.02) == NOTHING      # UAV 3 owes state 1: the step waits
    assert proto.on_realtime_tick(gate, 0.03) == NOTHING
    assert proto.paced_steps == 1                              # once per step, however many ticks
    assert proto.late_uavs(gate) == [3]
    assert gate.offer(3, 1, HOVER, 0.0).accepted
    assert proto.on_command(gate, 0) == ADVANCE                # it came: the step starts at once
    assert advance(gate, proto, 1) == ([], [])                 # and nothing was held
    # a UAV silent beyond lockstep_timeout is held (stale) and no longer waited for
    gate.offer(1, 2, HOVER, 0.0)
    gate.offer(2, 2, HOVER, 0.0)
    assert proto.on_realtime_tick(gate, 1.0) == NOTHING
    assert proto.on_realtime_tick(gate, 3.1) == ADVANCE        # 2.1 s > lockstep_timeout
    assert advance(gate, proto, 2) == ([3], [])
    gate.offer(1, 3, HOVER, 0.0)
    gate.offer(2, 3, HOVER, 0.0)
    assert proto.on_realtime_tick(gate, 3.2) == ADVANCE        # UAV 3 is not waited for again
    assert proto.paced_steps == 2


def test_realtime_pace_with_latency_lets_the_sim_run_ahead_by_the_latency():
    gate, proto = realtime_running('pace', latency=2)
    for k in range(2):                  # states 1 and 2 may go out before any command for them
        assert proto.on_realtime_tick(gate, 0.01 * (k + 1)) == ADVANCE
        advance(gate, proto, k)
    advance(gate, proto, 2)             # step from 2 needs state 0's commands: in
    assert proto.on_realtime_tick(gate, 0.04) == NOTHING       # step from 3 needs state 1's
    for i in (1, 2, 3):
        gate.offer(i, 1, HOVER, 0.0)
    assert proto.on_command(gate, 0) == ADVANCE


def test_realtime_stop_ends_the_run_at_the_first_late_command():
    gate, proto = realtime_running('stop')
    assert proto.on_realtime_tick(gate, 0.01) == ADVANCE
    advance(gate, proto, 0)
    gate.offer(1, 1, HOVER, 0.0)
    assert proto.on_realtime_tick(gate, 0.02) == STOP_LATE
    assert proto.late_uavs(gate) == [2, 3]


def test_run_settings_take_the_scenarios_values_where_a_parameter_is_negative():
    values = dict(duration=-1.0, lockstep_timeout=0.5, startup_timeout=-1.0, clock_rate=10.0,
                  publish_markers=True)
    r = run_settings(values, duration=40.0, lockstep_timeout=2.0, startup_timeout=30.0)
    assert r == RunSettings(duration=40.0, lockstep_timeout=0.5, startup_timeout=30.0, clock_rate=10.0)


def test_configure_sets_the_last_step_and_the_clock_decimation():
    _, proto = rig()
    proto.configure(RunSettings(duration=0.05, lockstep_timeout=1.0, startup_timeout=5.0, clock_rate=20.0))
    assert (proto.end_step, proto.clock_every, proto.lockstep_timeout, proto.timeout_of(0)) == (5, 5, 1.0, 5.0)
    assert [k for k in range(8) if proto.is_last(k)] == [5, 6, 7]
    assert all(proto.clock_due(k) for k in range(4))          # before the start: every republished step 0
    proto.started = True
    assert [k for k in range(12) if proto.clock_due(k)] == [0, 5, 6, 7, 8, 9, 10, 11]   # and from the last step on
    proto.configure(RunSettings(duration=0.0, lockstep_timeout=1.0, startup_timeout=5.0, clock_rate=0.0))
    assert proto.end_step == 0 and not proto.is_last(10 ** 6)   # forever
    assert all(proto.clock_due(k) for k in range(12))          # 0: every step
    proto.configure(RunSettings(duration=1e-4, lockstep_timeout=1.0, startup_timeout=5.0, clock_rate=1e6))
    assert proto.end_step == 1 and proto.clock_every == 1      # at least one step; above 100 Hz: every step


def test_a_command_on_another_uavs_topic_is_named_for_what_it_is():
    assert command_topic_problem(2, 2, 3) == ''
    assert command_topic_problem(3, 2, 3) == 'uav_id mismatch'
    assert command_topic_problem(7, 2, 3) == 'unknown uav_id'
    assert command_topic_problem(0, 1, 3) == 'unknown uav_id'


def test_realtime_pace_waits_again_for_a_stale_uav_once_it_answers():
    """A UAV held after lockstep_timeout is not waited for while it stays silent; as soon as it
    answers again (a slow agent, behind), it is waited for again: paced, not dropped."""
    gate, proto = realtime_running('pace')
    advance(gate, proto, 0)
    gate.offer(1, 1, HOVER, 0.0)
    gate.offer(2, 1, HOVER, 0.0)
    proto.on_realtime_tick(gate, 1.0)
    assert proto.on_realtime_tick(gate, 3.1) == ADVANCE          # UAV 3 timed out: held
    assert advance(gate, proto, 1) == ([3], [])
    for i in (1, 2):
        gate.offer(i, 2, HOVER, 0.0)
    assert proto.on_realtime_tick(gate, 3.2) == ADVANCE          # silent: not waited for
    advance(gate, proto, 2)
    for i in (1, 2):
        gate.offer(i, 3, HOVER, 0.0)
    assert gate.offer(3, 1, HOVER, 0.0).accepted                 # it answers again, behind
    assert proto.on_realtime_tick(gate, 3.3) == NOTHING          # so it is waited for again
    assert proto.late_uavs(gate) == [3]

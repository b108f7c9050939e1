"""One protocol everywhere: the single-process loop (cpf_tools.single_process, no ROS) and a
lockstep bag of the multi-process system give the same states, field by field.

Both run the default scenario through the same AgentProtocol, trigger, neighbour estimate and
link model; the loop hands its agents the very bytes the sim node publishes. Every physics field
of every state, every commanded force and every broadcast gamma is compared exactly, with the
defaults and with a delayed, jittered, lossy, bursty link with an outage; and through two vehicle
faults (an agent that dies, whose failsafe then releases its hook, and a hook released on request),
the re-plans that follow and the silent agents.
"""
import numpy as np
import pytest

from cpf_tools import bagmetrics
from cpf_tools.single_process import ClosedLoop
from launchutil import Launch

pytestmark = pytest.mark.system
DURATION = 6.0          # [s sim]: the start, the transient of coordination, and past the 5 s mark
FIELDS = ('uav_pos', 'uav_vel', 'cable_force', 'tension', 'commanded_force', 'load_pos', 'load_vel', 'taut',
          'thrust', 'residual')
RADIO = {'delay': 0.05, 'jitter': 0.1, 'loss': 0.3, 'burst': 0.1, 'seed': 5, 'outages': '2:3:4'}


def _bag(tmp_path, name, comm, extra=(), duration=DURATION):
    args = list(extra)
    for key, v in comm.items():
        args += [f'--comm-{key[:-1] if key == "outages" else key}', f'{v}']
    run = Launch(tmp_path / name, ['--duration', f'{duration:g}', '--record', str(tmp_path / name / 'bag'), *args])
    try:
        assert run.wait(300) == 0, run.output()[-3000:]
    finally:
        run.close()
    return bagmetrics.load_bag(str(tmp_path / name / 'bag'), read_commands=True)


def _loop(comm, duration=DURATION, **kw):
    loop = ClosedLoop(comm=comm, duration=duration, **kw)
    rows = []

    def grab():
        s, info = loop.state, loop.info
        rows.append({'uav_pos': s.p.copy(), 'uav_vel': s.v.copy(),
                     'cable_force': info.cable_force.copy(), 'tension': info.tension.copy(),
                     'commanded_force': info.commanded_force.copy(), 'load_pos': s.pl.copy(),
                     'load_vel': s.vl.copy(), 'taut': info.taut.copy(), 'thrust': info.thrust.copy(),
                     'residual': info.residual.copy(), 'released': s.released.copy(),
                     'fault': loop.faults.fault.copy(), 'uav_on_ground': s.contact[:-1].copy(),
                     'load_on_ground': s.contact[-1], 'load_normal_force': info.normal_force[-1]})
    grab()
    while loop.state.step < loop.end_step:
        loop.step()
        grab()
    loop.finish()
    return loop, {k: np.array([r[k] for r in rows]) for k in rows[0]}


def _first(a, b):
    bad = np.nonzero(~np.all(np.equal(a, b).reshape(len(a), -1), axis=1))[0]
    return int(bad[0]) if len(bad) else None


@pytest.mark.parametrize('name, comm', [('default', {}), ('radio', RADIO)])
def test_the_single_process_loop_gives_the_lockstep_bags_states(tmp_path, name, comm):
    data = _bag(tmp_path, name, comm)
    loop, got = _loop(comm)
    assert data['step'].tolist() == list(range(loop.end_step + 1))
    for key in FIELDS:
        assert data[key].shape == got[key].shape, key
        assert np.array_equal(data[key], got[key]), f'{key} differs (first at step {_first(data[key], got[key])})'
    for i in loop.by_id:
        g, sent = data['gamma'][i], loop.broadcasts[i]
        tags = sorted(sent)
        assert g['step'].tolist() == tags, f'UAV {i} broadcast other tags'
        assert np.array_equal(g['gamma'], [sent[t][1] for t in tags])
        assert np.array_equal(g['gamma_dot'], [sent[t][2] for t in tags])
        assert data['cmd'][i]['step'].tolist() == list(range(loop.end_step + 1))
        assert len(tags) < loop.end_step / 2                   # event-triggered, not every step


def test_the_single_process_loop_gives_the_lockstep_bags_states_through_two_faults(tmp_path):
    """N = 4, every UAV talking to every other: UAV 2's agent dies at 2 s (its failsafe releases the
    hook 0.5 s later) and UAV 4's hook releases at 4 s; the survivors 1 and 3 re-plan twice."""
    from cpf_core.faults import faults_from_text
    text = '2:agent_dies:2,4:release:4'
    data = _bag(tmp_path, 'faults', {}, ['--uavs', '4', '--graph', 'complete', '--fault', '2:agent_dies:2',
                                         '--fault', '4:release:4'])
    loop, got = _loop({}, n=4, faults=faults_from_text(text, 4))
    assert loop.scn.graph == 'complete'
    assert data['step'].tolist() == list(range(loop.end_step + 1))
    for key in FIELDS + ('released', 'fault'):
        assert data[key].shape == got[key].shape, key
        assert np.array_equal(data[key], got[key]), f'{key} differs (first at step {_first(data[key], got[key])})'
    assert got['released'][-1].tolist() == [False, True, False, True]
    assert int(np.argmax(got['released'][:, 1])) == 250 and int(np.argmax(got['released'][:, 3])) == 400
    for i in loop.by_id:
        g, sent = data['gamma'][i], loop.broadcasts[i]
        assert g['step'].tolist() == sorted(sent), f'UAV {i} broadcast other tags'
        assert np.array_equal(g['gamma'], [sent[t][1] for t in sorted(sent)])


def test_the_single_process_loop_gives_the_lockstep_bags_states_from_the_ground(tmp_path):
    """config/pickup.yaml for 13 s: TAKEOFF from the pads, PRETENSION (the wires pushed taut one by
    one, the load on the ground under a normal force), LIFT, the load leaving the ground at 12 s."""
    data = _bag(tmp_path, 'pickup', {}, ['--config', 'config/pickup.yaml'], duration=13.0)
    loop, got = _loop({}, duration=13.0, scenario='config/pickup.yaml')
    assert data['step'].tolist() == list(range(loop.end_step + 1))
    for key in FIELDS + ('uav_on_ground', 'load_on_ground', 'load_normal_force'):
        assert data[key].shape == got[key].shape, key
        assert np.array_equal(data[key], got[key]), f'{key} differs (first at step {_first(data[key], got[key])})'
    assert got['uav_on_ground'][0].all() and not got['uav_on_ground'][-1].any()
    assert got['load_on_ground'][0] and not got['load_on_ground'][-1]        # lifted off
    assert got['load_normal_force'][0] == pytest.approx(9.81, rel=1e-12)
    for i in loop.by_id:
        g, sent = data['gamma'][i], loop.broadcasts[i]
        assert g['step'].tolist() == sorted(sent), f'UAV {i} broadcast other tags'
        assert np.array_equal(g['gamma'], [sent[t][1] for t in sorted(sent)])
        assert data['cmd'][i]['step'].tolist() == list(range(loop.end_step + 1))
        assert len(sent) <= 13.0 / 0.5 + 2                  # gamma is held: heartbeats only

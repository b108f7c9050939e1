"""Behaviour of the single-process closed loop, cpf_tools.single_process, measured by
cpf_tools.measured_loop (no timing is asserted:
machines are shared).

It must be the same closed loop as launch.sh's: for the paper's scenario (N = 3) the agents'
gammas, which start spread over 1 m, reach consensus and the UAVs follow their paths.
Pure: needs numpy, scipy, yaml (no rclpy)."""
import pytest

from cpf_tools.measured_loop import MeasuredLoop


@pytest.fixture(scope='module')
def paper_run():
    loop = MeasuredLoop(3)
    res = loop.run(10.0)
    return loop, res


def test_starts_spread_and_coordinates(paper_run):
    loop, res = paper_run
    c = res['closed_loop']
    assert list(loop.scn.gamma0) == pytest.approx([0.0, 0.5, 1.0])
    assert res['steps'] == 1000
    assert c['coord_error_worst_after_5s'] < 1e-3
    assert c['path_error_worst_after_5s'] < 0.01


def test_the_formation_moves_along_the_path_with_taut_wires(paper_run):
    loop, res = paper_run
    c = res['closed_loop']
    assert 3.0 < c['gamma_mean'] < 12.0            # 0.5 m/s rising to 3 m/s over the first third
    assert c['slack_transitions'] == 0
    assert c['rejected_commands'] == 0
    assert bool(loop.state.taut.all())
    assert c['mean_tension'] == pytest.approx(3.78, rel=0.1)   # (m_L g / 3) / sin(60 deg) = 3.78 N


@pytest.mark.parametrize('n', [1, 2, 4])
def test_other_team_sizes_run_and_stay_finite(n):
    loop = MeasuredLoop(n)
    res = loop.run(0.5)
    assert res['n'] == n and res['steps'] == 50
    assert all(abs(a.gamma) < 1e3 for a in loop.agents)
    assert bool((abs(loop.state.x) < 1e6).all())


@pytest.mark.parametrize('n', [6, 12])
def test_larger_rescaled_teams_keep_every_wire_taut(n):
    """launch.sh --uavs N: the rescaled formation with its small initial gamma spread keeps every
    wire taut (a spread of 0.25 m made them go slack hundreds of times for N >= 6)."""
    loop = MeasuredLoop(n)
    res = loop.run(1.5)
    c = res['closed_loop']
    assert c['slack_transitions'] == 0 and bool(loop.state.taut.all())
    assert c['saturated_commands'] == 0
    # still in the start transient at 1.5 s (the neighbour filter of cpf_agent.estimate slows it a
    # little: 0.027 m for N = 6, 0.035 m for N = 12): within the issue-6 bound of 0.05 m
    assert c['path_error_now'] < 0.05
    assert c['mean_tension'] == pytest.approx(3 * 3.78 / n, rel=0.1)   # the load shared by N wires

"""From the ground and back (issue 22): N = 3 and a ring of six, a load too heavy to lift, and a
rigid box on four (issue 32's fifth row);
their targets over whole missions, on the in-process loop's runs (tests/target_runs.py). The bounds
are cpf_tools.targets'; a test restates none."""
from types import SimpleNamespace

import pytest

from cpf_core.phases import PHASE_NAMES
from cpf_tools import bagmetrics, targets
from target_runs import digest_test, run

pytestmark = pytest.mark.slow


test_the_in_process_loop_reproduces_the_bags_digest = digest_test('pickup')


# ------------------------------------------------------------------ from the ground and back (was test_pickup.py)
ORDER = ['TAKEOFF', 'PRETENSION', 'LIFT', 'TRANSPORT', 'LOWER', 'RELEASE', 'LAND', 'DONE']


@pytest.mark.parametrize('n', [3, 6])
def test_the_team_lifts_the_load_flies_the_circle_sets_it_down_and_lands(n):
    _, m = run(f'pickup{n}')
    g = m['ground']
    assert [PHASE_NAMES[p] for _, p, _ in g['phases']] == ORDER
    # the ground's targets (agents agree, DONE, snatch, drag, swing, touchdown, set-down, landing,
    # residual), the issue-6 bounds of TRANSPORT and, for a ring of 6, the larger teams' (issue 14)
    assert targets.check(m, targets.PICKUP if n == 3 else targets.PICKUP_LARGE) == []


def test_a_box_is_lifted_flat_carried_round_the_circle_and_set_down_flat_and_the_team_lands():
    """Issue 32's fifth row (config/pickup_box.yaml): four UAVs lift a 2 kg box lying flat on the
    ground by its top corners, fly the circle, set it down flat at its end and land. GROUND_BOX's
    bounds hold (the snatch, the touchdown, the set-down and the box flat there, every landing);
    the box's touchdown is on an edge first, and the whole mission's peak tension, which
    GROUND_BOX does not bound, comes there."""
    data, m = run('pickup_box')
    g = m['ground']
    assert [PHASE_NAMES[p] for _, p, _ in g['phases']] == ORDER
    assert targets.check(m, targets.PICKUP_BOX) == []
    # the summary a user sees at the end of the run judges the box by GROUND_BOX, TRANSPORT by the paper's
    rows = bagmetrics.ground_acceptance_table(m)
    assert {r[0] for r in rows} >= {'set_down_tilt_deg', 'snatch_ratio'} and 'peak_ratio' not in {r[0] for r in rows}
    assert all(r[4] for r in rows), [r for r in rows if not r[4]]
    k = int(data['tension'].max(axis=1).argmax())
    assert abs(data['t'][k] - g['touchdown_time']) < 0.5            # the peak: the box landing on an edge
    assert m['rigid']['tilt_max_deg'] < 2.0 and m['rigid']['cruise_samples'] > 0


def test_a_load_too_heavy_to_lift_holds_the_team_with_the_reason():
    # 30 kg: three 4 kg UAVs with 120 N of thrust each cannot lift it (3 x 120 N < (12 + 30) g)
    data, m = run('heavy')
    g = m['ground']
    assert g['final_phase'] == 'HOLD'
    assert g['hold_reason'].startswith('LIFT stopped: the load is still on the ground')
    assert bool(data['load_on_ground'][-1]) and not data['uav_on_ground'][-1].any()
    # the safe state: backed off to the pick-up pose, wires slack, hovering
    assert not data['taut'][-1].any() and data['tension'][-1].max() == 0.0
    assert abs(data['uav_vel'][-1]).max() < 0.01 and m['model_breaks'] == 0


def _watched(data):
    """cpf_tools.monitor.RunWatch fed a run's statuses in step order, as they arrive in lockstep:
    (the RunWatch, the lines it printed)."""
    from cpf_tools import monitor
    lines = []
    w = monitor.RunWatch(len(data['ids']), True, emit=lines.append)
    rows = sorted((int(k), i, j) for i, s in data['status'].items() for j, k in enumerate(s['step']))
    for _, i, j in rows:
        s = data['status'][i]
        sec, nsec = divmod(int(round(s['t'][j] * 1e9)), 10 ** 9)
        w.on_status(SimpleNamespace(
            uav_id=i, step=int(s['step'][j]), state=int(s['state'][j]), path_error=s['path_error'][j],
            gamma=s['gamma'][j], phase=int(s['phase'][j]), phase_time=s['phase_time'][j],
            phase_reason=s['phase_reason'][j], header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nsec))))
    return w, lines


def test_the_monitor_reports_the_whole_pickup_ending_in_done():
    """What launch.sh printed at the end of a whole pickup ('DONE' in its output): the monitor's
    phases name every phase and end landed."""
    data, m = run('pickup3')
    w, _ = _watched(data)
    t_done = m['ground']['phases'][-1][0]
    assert [p for _, p, _ in w.phases] == [p for _, p, _ in m['ground']['phases']]
    assert w.phases_text().startswith('TAKEOFF ') and w.phases_text().endswith(f', DONE from {t_done:.2f} s')


def test_the_monitor_warns_of_the_hold_at_once_with_its_reason_and_lists_it():
    """A load too heavy to lift: the monitor warns of the HOLD at the step it began, with its
    reason, and its list of the phases ends with it."""
    data, m = run('heavy')
    w, lines = _watched(data)
    t_hold, _, reason = m['ground']['phases'][-1]
    assert [PHASE_NAMES[p] for _, p, _ in m['ground']['phases']] == ['TAKEOFF', 'PRETENSION', 'LIFT', 'HOLD']
    assert reason.startswith('LIFT stopped: the load is still on the ground')
    assert lines.count(f'[monitor] WARNING at t = {t_hold:.2f} s: HOLD: {reason}') == 1, lines
    assert w.phases_text().endswith(f'HOLD from {t_hold:.2f} s: {reason}')

"""cpf_tools.bagmetrics.fault_metrics and the fault figure of cpf_tools.plot on a real run that loses
a vehicle: config/fault_ring6.yaml (six UAVs in a ring) for 24 s with UAV 3's hook released at
t = 8 s (`--fault 3:release:8`, in place of the scenario's fault at 20 s), run once on the
in-process loop (cpf_tools.loop_data: the data a lockstep bag of `scripts/launch.sh --config
config/fault_ring6.yaml --duration 24 --fault 3:release:8 --record BAG` gives, field by field, as
tests/test_loop_data_equals_bag.py shows) and read by every test of this module. The synthetic
cases (exact values) are in tests/test_bagmetrics.py, and plot's command line on a recorded bag
with a loss as well."""
import json
import os

import numpy as np
import pytest

from cpf_core.faults import faults_from_text
from cpf_testutil import ROOT
from cpf_tools import bagmetrics, loop_data, plot

pytestmark = pytest.mark.slow
DURATION = '24'          # [s sim]: the loss at 8 s, the move over transition_time (6 s), 10 s after
T_LOSS = 8.0
LOST = 3                 # UAV id; column 2
K_LOSS = 800             # its step (dt = 0.01 s)


@pytest.fixture(scope='module')
def run():
    data = loop_data.run(scenario=os.path.join(ROOT, 'config', 'fault_ring6.yaml'), duration=float(DURATION),
                         faults=faults_from_text(f'{LOST}:release:{T_LOSS:g}', 6))
    return data, bagmetrics.compute_metrics(data)


def test_the_loss_and_the_survivors(run):
    data, m = run
    f = m['fault']
    print(json.dumps(bagmetrics.to_jsonable(f), indent=1))
    assert [(x['uav'], x['t'], x['kind']) for x in f['losses']] == [(LOST, T_LOSS, 'release')]
    assert f['losses'] == [{'uav': LOST, 't': T_LOSS, 'kind': 'release'}]
    assert f['loss_steps'] == [K_LOSS] and f['faults'] == f['losses'] and f['lost'] == [LOST]
    assert f['survivors'] == 5 and f['survivor_ids'] == [1, 2, 4, 5, 6]
    assert f['agents_lost'] == {i: [LOST] for i in (1, 2, 4, 5, 6)}
    assert bagmetrics.team_exits(data) == {LOST: (K_LOSS, T_LOSS)}
    assert data['status'][LOST]['state'][-1] == bagmetrics.STATE_LEFT_TEAM
    t = data['t']
    assert (data['fault'][t >= T_LOSS, 2] == bagmetrics.FAULT_RELEASE).all() and not data['fault'][t < T_LOSS].any()
    assert not data['fault'][:, [0, 1, 3, 4, 5]].any()
    assert f['rejected_faults'] == 0 and data['mission']['transition_time'] == 6.0
    assert f['transition_windows'] == [[T_LOSS, T_LOSS + 6.0]]
    assert f['transition_observed'][0][0] == T_LOSS
    assert f['completed'] is True


def test_the_released_wire_holds_nothing_and_the_spread_is_over_the_five_others(run):
    data, m = run
    f = m['fault']
    t = data['t']
    gone = t >= T_LOSS
    assert (data['tension'][gone, 2] == 0.0).all() and not data['taut'][gone, 2].any()
    assert (data['released'][:, 2] == gone).all() and (data['attached'][:, 2] == ~gone).all()
    assert f['released_tension_max'] == 0.0 and f['attached_wires_final'] == 5
    assert (f['series']['attached'] == np.where(gone, 5, 6)).all()
    T = data['tension']
    five = T[gone][:, [0, 1, 3, 4, 5]]
    spread = m['series']['tension_spread']
    assert np.array_equal(spread[gone], (five.max(axis=1) - five.min(axis=1)) / five.mean(axis=1))
    six = T[~gone]
    assert np.array_equal(spread[~gone], (six.max(axis=1) - six.min(axis=1)) / six.mean(axis=1))
    assert np.isfinite(f['tension_spread_cruise_after']) and np.isfinite(f['tension_share_after'])
    assert f['tension_peak_ratio'] == f['tension_peak_transition'] / f['tension_share_after']
    # its command stopped: it ages for good, outside the team
    assert data['command_age'][-1, 2] > 100
    assert m['command_age_max'] == int(data['command_age'][1:, [0, 1, 3, 4, 5]].max())


def test_the_lost_agent_counts_no_more_in_the_coordination_and_the_load_gamma(run):
    data, m = run
    steps, tg, G = bagmetrics.gamma_matrix(data)
    ids = sorted(data['status'])
    col = ids.index(LOST)
    assert np.isnan(G[steps >= K_LOSS, col]).all() and np.isfinite(G[steps < K_LOSS]).all()
    assert np.isfinite(np.delete(G, col, axis=1)).all()
    tc, ec = m['series']['t_coord'], m['series']['coordination_error']
    assert tc[-1] == pytest.approx(float(DURATION), abs=0.2)         # not cut at the loss
    assert np.array_equal(ec, np.nanmax(G, axis=1) - np.nanmin(G, axis=1))
    st = data['status'][LOST]
    team = st['step'] < K_LOSS
    assert m['path_error_max_per_uav'][LOST] == max(st['path_error'][team & (st['t'] >= m['t_settle'])])
    lpe = m['fault']['series']['load_path_error']
    assert np.isfinite(lpe).all()
    assert m['fault']['load_path_error_peak'] == lpe[data['t'] >= T_LOSS].max()


def test_the_fault_figure_and_summary(run, tmp_path, monkeypatch):
    """plot's main on this run's data (what load_bag gives for its bag), as `plot BAG` runs it."""
    data, _ = run
    monkeypatch.setattr(bagmetrics, 'load_bag', lambda bag: data)
    out = tmp_path / 'figures'
    assert plot.main([str(tmp_path / 'bag'), '--out', str(out), '--dpi', '50', '--snapshots', '3']) == 0
    png = out / 'fault.png'
    assert png.stat().st_size > 0 and png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    m = json.loads((out / 'metrics.json').read_text())
    assert [(x['uav'], x['t'], x['kind']) for x in m['fault']['losses']] == [(LOST, T_LOSS, 'release')]
    assert m['fault']['survivors'] == 5
    summary = (out / 'summary.md').read_text()
    assert '## Losing a vehicle' in summary and f'UAV {LOST} at t = {T_LOSS:g} s (release)' in summary

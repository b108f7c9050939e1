"""Sweeps as Dask tasks (cpf_tools.tasks, cpf_tools.sweep; issue 31): a sweep on a LocalCluster and
on a scheduler and workers started as a user starts them equals the sequential run, case for case
and field by field; bad grids are refused with the key named and the refused cases counted."""
import json
import os
import socket
import subprocess
import sys
import time

import pytest
import yaml

from cpf_testutil import ROOT
from cpf_tools import sweep, tasks

pytestmark = pytest.mark.system          # Dask's worker processes, the sweep's command line

# four short cases: 7 s of the paper's mission (2 s after the settling time), the radio's loss against two seeds of its link model
GRID = {'name': 'tiny', 'duration': 7.0, 'grid': {'comm.loss': [0.0, 0.5]},
        'seeds': {'keys': ['comm.seed'], 'values': [1, 2]},
        'metrics': ['coordination_error_max', 'path_error_max', 'wire_residual_max', 'tension_max']}


@pytest.fixture(scope='module')
def sequential():
    g = sweep.grid_from_dict(GRID)
    return g, sweep.sweep(g, workers=0)


def _without_wall(rows):
    return [{k: v for k, v in r.items() if k != 'wall_s'} for r in rows]


def test_the_cases_are_the_grid_times_the_seeds(sequential):
    g, rows = sequential
    assert [(r['point'], r['seed']) for r in rows] == [({'comm.loss': 0.0}, 1), ({'comm.loss': 0.0}, 2),
                                                       ({'comm.loss': 0.5}, 1), ({'comm.loss': 0.5}, 2)]
    # no loss: the link model's seed changes nothing; with loss it does
    assert _without_wall(rows)[0] == {**_without_wall(rows)[1], 'seed': 1}
    assert rows[2]['coordination_error_max'] != rows[3]['coordination_error_max']
    assert all(r['wire_residual_max'] < 1e-6 for r in rows)


def test_a_local_cluster_gives_the_sequential_results(sequential):
    g, rows = sequential
    before = _children()
    got = sweep.sweep(g, workers=2)
    assert _without_wall(got) == _without_wall(rows)
    assert _wait_for(lambda: _children() <= before), 'the LocalCluster left processes behind'


def _children() -> set:
    """This process's children but multiprocessing's resource tracker (started once, for good)."""
    import psutil
    out = set()
    for p in psutil.Process().children(recursive=True):
        try:
            if 'resource_tracker' not in ' '.join(p.cmdline()):
                out.add(p.pid)
        except psutil.NoSuchProcess:
            pass
    return out


def _wait_for(cond, timeout=30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.2)
    return cond()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_a_scheduler_and_workers_started_by_hand(sequential, tmp_path):
    """As a user runs a cluster: `dask scheduler`, `dask worker ADDRESS`, then the sweep's command
    line with --scheduler ADDRESS. Both are stopped here, also when the test fails."""
    g, rows = sequential
    addr = f'tcp://127.0.0.1:{_free_port()}'
    grid = tmp_path / 'tiny.yaml'
    grid.write_text(yaml.safe_dump(GRID))
    log = open(tmp_path / 'cluster.log', 'w')
    procs = [subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host', '127.0.0.1',
                               '--port', addr.rsplit(':', 1)[1], '--no-dashboard'], stdout=log, stderr=log)]
    try:
        procs.append(subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker', addr, '--nworkers', '2',
                                       '--nthreads', '1', '--no-dashboard', '--host', '127.0.0.1'],
                                      stdout=log, stderr=log, cwd=str(tmp_path)))
        r = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'sweep.sh'), str(grid), '--scheduler', addr,
                            '--out', str(tmp_path / 'out')], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        assert '4/4' in r.stderr                       # the progress bar reached the end
        got = json.loads((tmp_path / 'out' / 'tiny.json').read_text())
        assert _without_wall(got['cases']) == _without_wall(rows)
        assert (tmp_path / 'out' / 'tiny.png').stat().st_size > 10_000
        assert '| comm.loss |' in (tmp_path / 'out' / 'tiny.md').read_text()
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


def _fails(item):
    if item == 2:
        raise ValueError('two is refused')
    return item


@pytest.mark.parametrize('workers', [0, 2])
def test_a_failing_run_names_its_item(workers):
    with pytest.raises(tasks.TaskError, match=r"the run of 2 failed: ValueError: two is refused"):
        tasks.run_tasks(_fails, [1, 2, 3], workers=workers)


def test_progress_line():
    assert tasks.progress_line('radio', 3, 12, 90.0, 'x') == '[radio] |######------------------| 3/12, 1m30s, ~4m30s left  x'
    assert tasks.progress_line('radio', 12, 12, 5.0) == '[radio] |########################| 12/12, 5s'


@pytest.mark.parametrize('change, key', [
    ({'grid': {}}, 'grid:'),
    ({'grid': {'comm.loss': []}}, 'grid.comm.loss'),
    ({'metrics': ['coordination_error_max', 'speed']}, "unknown 'speed'"),
    ({'seeds': {'keys': ['comm.seed'], 'values': [1.5]}}, 'seeds.values'),
    ({'duration': -1}, 'duration'),
    ({'law': 'fast'}, 'law'),
    ({'scenario': 'config/nothing.yaml'}, 'scenario'),
    ({'colour': 'red'}, "unknown key 'colour'"),
])
def test_bad_grids_are_refused_naming_the_key(change, key):
    with pytest.raises(sweep.GridError, match=key.replace('.', r'\.')):
        sweep.grid_from_dict({**GRID, **change})


def test_bad_cases_are_counted_before_anything_runs(tmp_path):
    bad = {**GRID, 'grid': {'comm.loss': [0.0, 1.5, 2.0]}}
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(bad))
    r = subprocess.run([sys.executable, '-m', 'cpf_tools.sweep', str(path), '--out', str(tmp_path / 'out')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert '4 of 6 cases refused' in r.stderr and 'comm.loss' in r.stderr, r.stderr
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('name, count', [('radio', 36), ('wind', 24)])
def test_the_shipped_grids_are_valid(name, count):
    g = sweep.load_grid(os.path.join(ROOT, 'config', 'sweeps', f'{name}.yaml'))
    assert len(sweep.cases(g)) == count and sweep.check(g) == []


def test_a_case_the_scenario_refuses_is_named_with_its_reason():
    g = sweep.load_grid(os.path.join(ROOT, 'config', 'sweeps', 'wind.yaml'))
    bad = sweep.check(g._replace(values=((0.0, 5.0), ('paper',))))     # turbulence needs a mean wind
    assert [case for case, _ in bad] == [({'wind.mean.speed': 0.0, 'load_control.law': 'paper'}, s) for s in (1, 2, 3)]
    assert all('wind.turbulence' in why for _, why in bad)

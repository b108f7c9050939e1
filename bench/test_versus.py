"""bench/versus.py without its worktree or child processes: the measuring code runs a few steps
against this tree's API, the speed-ups and verdicts come from the two trees' times, and
make_readme.py renders versus.json. Nothing is timed and nothing starts a process."""
import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def _load(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(HERE, f'{name}.py'))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


versus = _load('versus')


def test_the_measuring_code_runs_against_this_tree():
    assert versus.physics(3, steps=5, blocks=1) > 0.0
    r = versus.loop(3, duration=0.05, warmup=0.02)
    assert r['steps'] == 5 and r['ms_per_step'] > 0.0 and r['agent_ms'] > 0.0


def test_speed_up_is_base_time_over_current_time():
    base = {k: 2.0 for k, *_ in versus.ROWS}
    cur = dict(base, physics_n3=0.4, loop_n3=1.0)
    headers, table, data = versus.rows_from({'base': base, 'current': cur}, 'abc1234')
    by = {r['key']: r for r in data}
    assert by['physics_n3']['speedup'] == 5.0 and by['physics_n3']['met']
    assert by['loop_n3']['speedup'] == 2.0 and not by['loop_n3']['met']
    assert headers[1] == 'abc1234' and len(table) == len(versus.ROWS) + 2


def test_the_lockstep_row_is_current_rtf_over_base_rtf():
    base = {k: 2.0 for k, *_ in versus.ROWS}
    _, table, data = versus.rows_from({'base': base, 'current': base}, 'abc1234', {'base': 1.5, 'current': 3.3})
    row = next(r for r in data if r['key'] == 'lockstep_record_n3')
    assert row['speedup'] == 2.2 and row['met'] and len(table) == len(versus.ROWS) + 3
    _, _, data = versus.rows_from({'base': base, 'current': base}, 'abc1234', {'base': 1.5, 'current': None})
    row = next(r for r in data if r['key'] == 'lockstep_record_n3')
    assert row['speedup'] is None and not row['met']


def test_the_best_lockstep_run_counts_only_runs_that_ended_normally():
    runs = [{'rtf': 4.0, 'rc': 1}, {'rtf': 2.5, 'rc': 0}, {'rtf': None, 'rc': 0}, {'rtf': 2.0, 'rc': 0}]
    assert versus.lockstep_best(runs) is runs[1]
    assert versus.lockstep_best([{'rtf': 3.0, 'rc': 'timeout'}]) is None


def test_make_readme_renders_versus_json():
    _load('_common')                     # make_readme imports it by name (bench/ is not on sys.path)
    make_readme = _load('make_readme')
    base = {k: 2.0 for k, *_ in versus.ROWS}
    _, _, rows = versus.rows_from({'base': base, 'current': dict(base, loop_n12=0.5)}, 'abc1234',
                                  {'base': 2.0, 'current': 3.0})
    next(r for r in rows if r['key'] == 'lockstep_record_n3')['bag_states'] = {'base': [684, 1001], 'current': [1002, 1002]}
    vs = {'run': {'commit': 'f' * 40, 'script': 'versus.py', 'argv': []}, 'base': {'commit': 'abc1234' + '0' * 33},
          'settings': {'repeats': 5, 'lockstep_repeats': 3, 'lockstep_duration': 30.0}, 'rows': rows, 'rtf': {'base': {'loop_n3': 5.0, 'loop_n12': 5.0},
                                                           'current': {'loop_n3': 5.0, 'loop_n12': 20.0}}}
    text, _ = make_readme.build({'versus.json': vs}, {})
    assert '## The current commit against abc1234 (versus.py)' in text
    row = next(line for line in text.splitlines() if 'single-process loop, N = 12 ring' in line)
    assert '4.00x' in row and '>= 3x' in row and 'yes' in row
    row = next(line for line in text.splitlines() if 'lockstep RTF, N = 3 with recording' in line)
    assert '2x real time' in row and '3x real time' in row and '1.50x' in row and '>= 2x' in row and 'no' in row
    assert 'best RTF of 3' in text and "States in the best run's bag, of the steps it ran: abc1234 684 of 1001, current 1002 of 1002" in text

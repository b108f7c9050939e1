"""make_readme.py's "current commit" check and the provenance every results file carries
(bench/_common.run_info, write_json). Fake results files in a temporary directory; no benchmark
runs and nothing is timed. Needs git and the repository's history (a commit is compared by tree)."""
import importlib.util
import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))


def _load(name):
    """bench/<name>.py as module ``name`` (the bench scripts import one another by that name, as
    they do when run as scripts from bench/), by file path."""
    spec = importlib.util.spec_from_file_location(name, os.path.join(HERE, f'{name}.py'))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


_common = _load('_common')
make_readme = _load('make_readme')

HEAD = _common.head_commit()
pytestmark = [pytest.mark.system, pytest.mark.skipif(HEAD is None, reason='not a git checkout')]


def fake_physics(commit, dirty=False):
    return {'run': {'script': 'bench_physics.py', 'argv': ['--repeats', '1'], 'settings': {'repeats': 1},
                    'commit': commit, 'dirty': dirty, 'dirty_files': ['x.py'] if dirty else [],
                    'date': '2026-12-20T10:00:00Z', 'machine': {'cpu_model': 'fake', 'cores': 2, 'memory_gb': 4.0},
                    'load_start': [0.5, 0.4, 0.3], 'load_end': [0.6, 0.5, 0.4]},
            'results': [{'n': 3, 'ms_per_step_best': 0.25, 'ms_per_step_median': 0.3, 'realtime_factor': 40.0}],
            'rigid': [{'scenario': 'box.yaml', 'n': 4, 'ms_per_step_compiled': 0.17, 'ms_per_step_numpy': 1.19,
                       'ratio': 7.0, 'taut': True}],
            'target': {'n3_ms_per_step': 0.25}}


def write(tmp_path, name, data):
    with open(tmp_path / name, 'w') as f:
        json.dump(data, f)


def other_tree_commit():
    """An ancestor of HEAD whose tree differs from HEAD's outside bench/results and bench/README.md."""
    revs = _common.git('rev-list', '--max-count=60', 'HEAD').stdout.split()[1:]
    for c in revs:
        if _common.git('diff', '--quiet', c, HEAD, *_common.PATHSPEC).returncode == 1:
            return c
    return None


def test_head_on_a_clean_tree_is_current():
    assert make_readme.currency(fake_physics(HEAD), HEAD) == (True, '')


def test_a_dirty_tree_is_not_current_even_at_head():
    ok, why = make_readme.currency(fake_physics(HEAD, dirty=True), HEAD)
    assert not ok and 'dirty' in why and 'x.py' in why


def test_an_unknown_commit_and_no_provenance_are_not_current():
    ok, why = make_readme.currency(fake_physics('0' * 40), HEAD)
    assert not ok and 'unknown' in why
    ok, why = make_readme.currency({'results': []}, HEAD)
    assert not ok and 'provenance' in why


def test_a_commit_with_another_tree_is_not_current():
    c = other_tree_commit()
    if c is None:
        pytest.skip('no ancestor with another tree in this (shallow?) clone')
    ok, why = make_readme.currency(fake_physics(c), HEAD)
    assert not ok and 'differs' in why and c[:10] in why


def test_refuses_a_results_file_from_another_commit(tmp_path, capsys):
    write(tmp_path, 'physics.json', fake_physics('0' * 40))
    out = tmp_path / 'README.md'
    rc = make_readme.main(['--results', str(tmp_path), '--out', str(out), '--head', HEAD])
    assert rc == 2 and not out.exists()
    err = capsys.readouterr().err
    assert 'REFUSED' in err and 'physics.json' in err


def test_mark_stale_writes_a_draft_with_the_stale_table_in_red(tmp_path):
    write(tmp_path, 'physics.json', fake_physics(HEAD, dirty=True))
    out = tmp_path / 'README.md'
    assert make_readme.main(['--results', str(tmp_path), '--out', str(out), '--head', HEAD, '--mark-stale']) == 0
    text = out.read_text()
    assert 'DRAFT, NOT CURRENT' in text
    assert f'{make_readme.RED} **NOT CURRENT**: measured on a dirty tree' in text
    assert f'commit `{HEAD[:10]}` (dirty)' in text


def test_a_current_report_carries_the_commit_under_every_table(tmp_path):
    write(tmp_path, 'physics.json', fake_physics(HEAD))
    out = tmp_path / 'README.md'
    assert make_readme.main(['--results', str(tmp_path), '--out', str(out), '--head', HEAD]) == 0
    text = out.read_text()
    assert 'NOT CURRENT' not in text and make_readme.RED not in text
    assert f'`physics.json`: commit `{HEAD[:10]}`, 2026-12-20T10:00:00Z' in text
    assert 'load average 0.5 0.4 0.3 at the start' in text and '`bench_physics.py --repeats 1`' in text
    row = next(line for line in text.splitlines() if line.startswith('|') and 'physics step, N = 3' in line)
    assert HEAD[:7] in row and 'pass' in row
    rigid = next(line for line in text.splitlines() if line.startswith('|') and 'box.yaml' in line)
    assert [c.strip() for c in rigid.strip('|').split('|')] == ['box.yaml', '4', '0.17', '1.19', '7']


def test_the_headline_block_of_a_page_is_replaced_between_its_markers(tmp_path):
    p = tmp_path / 'R.md'
    mark = make_readme.HEADLINE
    p.write_text(f'before\n<!-- BEGIN {mark} -->\nold\n<!-- END {mark} -->\nafter\n')
    assert make_readme._blocks.write({mark: 'new'}, [str(p)]) == {mark: [str(p)]}
    assert p.read_text() == f'before\n<!-- BEGIN {mark} -->\nnew\n<!-- END {mark} -->\nafter\n'
    assert make_readme._blocks.write({mark: 'new'}, [str(tmp_path / 'R.md')]) == {mark: [str(p)]}
    q = tmp_path / 'Q.md'
    q.write_text('no block\n')
    assert make_readme._blocks.write({mark: 'x'}, [str(q)]) == {mark: []} and q.read_text() == 'no block\n'


def test_the_headline_names_the_commit_it_was_measured_on(tmp_path):
    d = fake_physics(HEAD)
    d['run']['script'] = 'lockstep.py'
    d['results'] = []
    write(tmp_path, 'lockstep.json', d)
    body = make_readme.blocks(str(tmp_path))[make_readme.HEADLINE]
    assert f'Measured on commit `{HEAD[:7]}` (2026-12-20)' in body and '<!--' not in body


def test_results_files_carry_commit_date_machine_load_and_settings(tmp_path):
    run = _common.run_info({'repeats': 3})
    assert run['commit'] == HEAD and isinstance(run['dirty'], bool)
    assert run['machine']['cores'] and run['machine']['cpu_model'] and 'memory_gb' in run['machine']
    assert len(run['load_start']) == 3 and run['settings'] == {'repeats': 3} and run['date'].endswith('Z')
    path = _common.write_json(str(tmp_path / 'x.json'), {'rows': [1]}, run)
    with open(path) as f:
        data = json.load(f)
    assert list(data)[0] == 'run' and data['rows'] == [1] and len(data['run']['load_end']) == 3


def test_run_all_help_and_bad_stage_need_no_environment():
    sh = os.path.join(HERE, 'run_all.sh')
    r = subprocess.run(['bash', sh, '--help'], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and 'make_readme.py' in r.stdout and 'minute' not in r.stdout
    r = subprocess.run(['bash', sh, '--only', 'variants'], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and 'unknown stage' in r.stderr


def fake_sizing(commit):
    def row(n, composed, latency, rtf, keeps, agent_ms, base_ms):
        return {'n': n, 'composed': composed, 'latency': latency, 'duration': 6.0, 'rtf': rtf, 'steps': 600,
                'paced_steps': 2 if keeps else 300, 'slack_transitions': 0, 'agent_cpu_ms_per_agent_step': agent_ms,
                'baseline_ms': base_ms, 'baseline_slack_transitions': 7, 'ratio': round(agent_ms / base_ms, 3),
                'cpu_ms_per_step': {'sim': 3.0, 'total': 3.0 + n * agent_ms}, 'machine_cpu': {'busy_percent': 90.0},
                'keeps_realtime': keeps}
    rows = [row(3, False, 0, 0.99, True, 1.5, 1.0), row(6, False, 0, 0.6, False, 1.6, 1.0),
            row(3, True, 3, 0.98, True, 1.2, 1.0), row(12, True, 3, 0.5, False, 1.25, 1.0)]
    d = fake_physics(commit)
    d['run'].update(script='sizing.py', argv=['--quick'])
    return {'run': d['run'], 'rows': rows, 'criterion': {'rtf_min': 0.95, 'paced_fraction_max': 0.05, 'rc': 0},
            'largest_realtime_n': {'separate, latency 0': {'n': 3, 'tested': [3, 6], 'first_miss': 6, 'ratio_median': 1.55},
                                   'composed, latency 3': {'n': None, 'tested': [12], 'first_miss': 12,
                                                           'ratio_median': 1.25}}}


def test_the_sizing_section_and_its_target_row_come_from_sizing_json(tmp_path):
    write(tmp_path, 'sizing.json', fake_sizing(HEAD))
    out = tmp_path / 'README.md'
    assert make_readme.main(['--results', str(tmp_path), '--out', str(out), '--head', HEAD]) == 0
    text = out.read_text()
    assert '## Sizing: CPU per agent per step and the largest realtime N (sizing.py)' in text
    lines = text.splitlines()
    run = next(line for line in lines if line.startswith('| 12 |') and 'composed, latency 3' in line)
    cells = [c.strip() for c in run.strip('|').split('|')]
    assert cells[3:10] == ['0.50', '300/600', '0', '7', '1.25', '1.00', '1.25'] and cells[-1] == 'no'
    big = [line for line in lines if line.startswith('| separate, latency 0 |')]
    assert any([c.strip() for c in b.strip('|').split('|')][1:4] == ['3', '3, 6', '6'] for b in big)
    comp = next(line for line in lines if line.startswith('| composed, latency 3 |') and '< 12' in line)
    assert '1.25' in comp
    target = next(line for line in lines if line.startswith('| realtime sizing, N = 12'))
    assert '1.25' in target and 'separate 3 / -, composed - / < 12' in target and HEAD[:7] in target
    assert '`sizing.json`: commit' in text and '`sizing.py --quick`' in text
    assert '`sizing.json`' not in text.split('## Not measured')[-1]

"""Every generated block in README.md and docs/*.md is what its script writes from the committed
results (cpf_tools.doc_blocks): no table is copied by hand, and none has drifted from its results.

Pure and fast: each script's ``blocks()`` reads its results file (analysis/results/*.json,
bench/results/*.json); nothing is simulated. A block that differs is fixed by the command its
provenance line names, e.g. ``python analysis/fault_runs.py --tables-only``.
"""
import os
import sys

import pytest

from cpf_tools import doc_blocks

pytestmark = pytest.mark.system       # runs each script's --help as a process

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the scripts that write blocks, and the blocks each writes
SCRIPTS = {
    'analysis/fault_runs.py': ('fault_runs',),
    'analysis/pickup_runs.py': ('pickup_runs',),
    'analysis/comm_sweep.py': ('comm_sweep',),
    'analysis/comm_theory.py': ('comm_theory',),
    'analysis/latency_sweep.py': ('latency_margins',),
    'analysis/latency_theory.py': ('latency_theory',),
    'analysis/paper_run.py': ('paper_run',),
    'analysis/large_teams.py': ('large_teams',),
    'analysis/multi_host.py': ('multi_host',),
    'analysis/wind_runs.py': ('wind_runs',),
    'analysis/load_law_runs.py': ('load_law_runs',),
    'analysis/load_law_sweeps.py': ('load_law_sweeps',),
    'analysis/gust_oracle.py': ('gust_oracle',),
    'analysis/rigid_damper.py': ('rigid_damper',),
    'analysis/box_wind.py': ('box_wind',),
    'analysis/strong_authority.py': ('strong_authority',),
    'analysis/tension_yield.py': ('tension_yield',),
    'analysis/load_shift.py': ('load_shift', 'load_shift_split'),
    'bench/make_readme.py': ('bench_headline',),
}


def _load(rel: str):
    """A script as a module, by path, as when it runs as a script (cpf_tools.doc_blocks.load_script);
    the bench ones import _common by name, loaded first (bench/ on sys.path would shadow the
    standard library's ``profile`` with bench/profile.py)."""
    if rel.startswith('bench/') and rel != 'bench/_common.py':
        doc_blocks.load_script('bench/_common.py', ROOT)
    return doc_blocks.load_script(rel, ROOT)


blocks_mod = doc_blocks


def page_blocks() -> dict:
    """{name: [(page, body)]} of every block in README.md and docs/*.md."""
    out = {}
    for path in blocks_mod.pages(ROOT):
        with open(path, encoding='utf-8') as f:
            for name, body in blocks_mod.found(f.read()).items():
                out.setdefault(name, []).append((os.path.relpath(path, ROOT), body))
    return out


@pytest.mark.parametrize('script', sorted(SCRIPTS))
def test_each_block_in_the_pages_is_what_its_script_writes(script):
    written = _load(script).blocks()
    assert sorted(written) == sorted(SCRIPTS[script])
    found = page_blocks()
    for name, body in written.items():
        assert name in found, f'no page has the block {name} of {script}'
        assert len(found[name]) == 1, f'the block {name} is in more than one page: {found[name]}'
        page, text = found[name][0]
        assert text == body.strip('\n'), (f'{page}: the block {name} differs from what {script} writes from its '
                                          f'committed results; run `python {script} --tables-only`'
                                          if script.startswith('analysis') else
                                          f'{page}: the block {name} differs; run `python {script} --headline-only`')


def test_every_block_in_the_pages_has_a_script():
    owned = {name for names in SCRIPTS.values() for name in names}
    assert set(page_blocks()) <= owned, f'blocks no script writes: {sorted(set(page_blocks()) - owned)}'


def test_a_stray_marker_is_no_block():
    """A BEGIN without its END (or with another name's) is a mistake the pages must not hold."""
    for path in blocks_mod.pages(ROOT):
        with open(path, encoding='utf-8') as f:
            text = f.read()
        names = set(blocks_mod.found(text))
        for line in text.splitlines():
            for tag in ('<!-- BEGIN ', '<!-- END '):
                if line.startswith(tag):
                    assert line[len(tag):].removesuffix(' -->') in names, f'{path}: unmatched marker {line!r}'


def test_replace_and_write_change_only_the_named_block(tmp_path):
    p = tmp_path / 'page.md'
    p.write_text('a\n<!-- BEGIN x -->\nold\n<!-- END x -->\nb\n<!-- BEGIN y -->\nkeep\n<!-- END y -->\n')
    assert blocks_mod.write({'x': 'new\nlines\n', 'z': 'nowhere'}, [str(p)]) == {'x': [str(p)], 'z': []}
    assert p.read_text() == ('a\n<!-- BEGIN x -->\nnew\nlines\n<!-- END x -->\n'
                             'b\n<!-- BEGIN y -->\nkeep\n<!-- END y -->\n')
    assert blocks_mod.found(p.read_text()) == {'x': 'new\nlines', 'y': 'keep'}
    assert blocks_mod.replace('no blocks here\n', 'x', 'body') is None
    empty = '<!-- BEGIN x -->\n<!-- END x -->\n'
    assert blocks_mod.replace(empty, 'x', r'a \1 b') == '<!-- BEGIN x -->\na \\1 b\n<!-- END x -->\n'


@pytest.mark.parametrize('script', sorted(SCRIPTS))
def test_each_script_has_help_and_a_tables_only_mode(script):
    import subprocess
    r = subprocess.run([sys.executable, os.path.join(ROOT, script), '--help'], capture_output=True, text=True,
                       timeout=60, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert ('--headline-only' if script.startswith('bench') else '--tables-only') in r.stdout


STUDIES = {'analysis/box_wind.py': 'docs/rigid_load.md', 'analysis/rigid_damper.py': 'docs/rigid_load.md',
           'analysis/gust_oracle.py': 'docs/load_control.md', 'analysis/load_law_sweeps.py': 'docs/load_control.md',
           'analysis/strong_authority.py': 'docs/load_control.md', 'analysis/tension_yield.py': 'docs/load_control.md',
           'analysis/load_shift.py': 'docs/load_control.md'}


@pytest.mark.parametrize('script', sorted(STUDIES))
def test_each_study_names_its_page_and_refuses_a_negative_worker_count(script, tmp_path):
    """The studies' one main (load_law_runs.study): --tables-only's help names the page the script
    writes, and --workers -1 is refused (exit 2, the flag named) before anything runs: its --out
    is not even made."""
    import subprocess
    run = lambda *a: subprocess.run([sys.executable, os.path.join(ROOT, script), *a], capture_output=True,
                                    text=True, timeout=60, cwd=ROOT)
    assert STUDIES[script] in ' '.join(run('--help').stdout.split())
    out = tmp_path / 'out'
    r = run('--workers', '-1', '--out', str(out))
    assert r.returncode == 2 and '--workers must be >= 0' in r.stderr, r.stderr
    assert not out.exists() and '[' + os.path.basename(script)[:-3] + ']' not in r.stderr   # no progress bar

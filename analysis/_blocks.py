"""Generated blocks in README.md and docs/*.md: the one place that knows the markers.

A table that a script computes is written by that script into the page that shows it, between

    <!-- BEGIN <name> -->
    ...
    <!-- END <name> -->

never copied by hand. Each script that owns blocks has ``blocks() -> {name: body}``, built from
its committed results alone (nothing is re-run), and a command that writes them
(``python analysis/fault_runs.py --tables-only``, ``python bench/make_readme.py --headline-only``
...); a full run into the default results directory writes them too (after_run).
tests/test_doc_blocks.py checks that every block in the pages is what its script writes.
The analysis scripts import this module by name (they run from analysis/); bench/make_readme.py
puts analysis/ on its path for it.
"""
from __future__ import annotations

import glob
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BLOCK = re.compile(r'^<!-- BEGIN ([\w.-]+) -->\n(.*?)^<!-- END \1 -->$', re.S | re.M)


def pages(root: str = ROOT) -> list:
    """The pages that may hold blocks: README.md and docs/*.md."""
    return [os.path.join(root, 'README.md')] + sorted(glob.glob(os.path.join(root, 'docs', '*.md')))


def render(name: str, body: str) -> str:
    """The block ``name`` with ``body`` between its markers."""
    return f'<!-- BEGIN {name} -->\n{body.strip(chr(10))}\n<!-- END {name} -->'


def found(text: str) -> dict:
    """{name: body} of the blocks in a page's text (the body without its final newline)."""
    return {m.group(1): m.group(2).rstrip('\n') for m in BLOCK.finditer(text)}


def replace(text: str, name: str, body: str) -> str | None:
    """text with block ``name``'s body replaced by ``body``; None if the text has no such block."""
    hit = False

    def sub(m):
        nonlocal hit
        if m.group(1) != name:
            return m.group(0)
        hit = True
        return render(name, body)
    new = BLOCK.sub(sub, text)
    return new if hit else None


def write(blocks: dict, files: list | None = None) -> dict:
    """Write each block into every page that has its markers. Returns {name: [pages written]}
    (an empty list: no page has that block's markers, and nothing was written for it)."""
    where = {name: [] for name in blocks}
    for path in files if files is not None else pages():
        with open(path, encoding='utf-8') as f:
            text = f.read()
        new = text
        for name, body in blocks.items():
            r = replace(new, name, body)
            if r is not None:
                new = r
                where[name].append(path)
        if new != text:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(new)
    return where


def write_and_report(blocks: dict, files: list | None = None) -> int:
    """write(), a line per block on stdout; 1 if some block has no markers in any page."""
    where = write(blocks, files)
    for name, paths in where.items():
        rel = ', '.join(os.path.relpath(p, ROOT) for p in paths) or 'NO PAGE HAS ITS MARKERS'
        print(f'{name}: {rel}')
    return 0 if all(where.values()) else 1


def after_run(out_dir: str, blocks) -> None:
    """After a script has written its results to ``out_dir``: if that is analysis/results (whose
    files the pages quote), rewrite the script's blocks from them (``blocks(None)``)."""
    if os.path.abspath(out_dir) == os.path.join(ROOT, 'analysis', 'results'):
        write_and_report(blocks(None))

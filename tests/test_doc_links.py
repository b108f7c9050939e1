"""Every relative link in README.md and docs/*.md points to a file that exists, and an anchor
(``page.md#section``) to a heading of that page, by GitHub's rule for heading ids. Pure and fast."""
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGES = ['README.md'] + sorted(f'docs/{f}' for f in os.listdir(os.path.join(ROOT, 'docs')) if f.endswith('.md'))
LINK = re.compile(r'!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+"[^"]*")?\)')
FENCE = re.compile(r'^(```|~~~).*?^\1', re.S | re.M)
CODE = re.compile(r'`[^`\n]*`')


def text_of(path: str) -> str:
    with open(path, encoding='utf-8') as f:
        return f.read()


def links(text: str) -> list:
    """The link targets of a page, outside code blocks and code spans."""
    return LINK.findall(CODE.sub('', FENCE.sub('', text)))


def slug(heading: str) -> str:
    """GitHub's id of a heading: lower case, markup and punctuation dropped (letters of any
    alphabet, digits, '_' and '-' kept), spaces to '-'."""
    h = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', heading.strip())
    h = h.replace('`', '').lower()
    return re.sub(r'[^\w\- ]', '', h).replace(' ', '-')


def anchors(path: str) -> set:
    """The ids of a page's headings (a repeated one gets -1, -2, ...), and explicit ids."""
    out, seen = set(), {}
    for line in FENCE.sub('', text_of(path)).splitlines():
        m = re.match(r'#{1,6}\s+(.*?)\s*#*\s*$', line)
        if m:
            s = slug(m.group(1))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f'{s}-{n}')
    out |= set(re.findall(r'<a\s+(?:id|name)="([^"]+)"', text_of(path)))
    return out


@pytest.mark.parametrize('page', PAGES)
def test_every_relative_link_resolves(page):
    bad = []
    for target in links(text_of(os.path.join(ROOT, page))):
        if re.match(r'[a-z][a-z0-9+.-]*:', target):          # http:, https:, mailto:
            continue
        path, _, anchor = target.partition('#')
        full = os.path.normpath(os.path.join(ROOT, os.path.dirname(page), path)) if path else os.path.join(ROOT, page)
        if not os.path.exists(full):
            bad.append(f'{target}: no such file')
        elif anchor and full.endswith('.md') and anchor not in anchors(full):
            bad.append(f'{target}: no heading with id {anchor!r} in {os.path.relpath(full, ROOT)}')
    # docs/physics.md is written in another branch (issue 28, item 6); until it is merged, the
    # index's link to it is the one allowed to dangle
    bad = [b for b in bad if not (b.startswith('docs/physics.md') or b.startswith('physics.md'))
           or os.path.exists(os.path.join(ROOT, 'docs', 'physics.md'))]
    assert not bad, f'{page}: ' + '; '.join(bad)


def test_the_slugs_follow_github():
    assert slug('Communication: event-triggered γ over a delayed, lossy radio') == \
        'communication-event-triggered-γ-over-a-delayed-lossy-radio'
    assert slug('What an agent decides (`AgentProtocol`)') == 'what-an-agent-decides-agentprotocol'
    assert slug('Latency, and realtime mode') == 'latency-and-realtime-mode'
    assert links('[a](x.md) `[b](y.md)` ![c](z.png)\n```\n[d](w.md)\n```\n') == ['x.md', 'z.png']

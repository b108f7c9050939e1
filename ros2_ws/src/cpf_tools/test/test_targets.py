"""cpf_tools.targets: every target of every table, with its metric just inside and just outside
its bound (the neighbouring float, or the other bool / string / count); NaN, None and a missing
metric fail, with the metric's name; a dict metric is judged entry by entry. Pure (no ROS)."""
import math

import numpy as np
import pytest

from cpf_tools import targets

TABLES = {name: getattr(targets, name) for name in (
    'PAPER', 'COORDINATED', 'LARGE_TEAM', 'LARGE_TEAM_WINDOW', 'LATENCY', 'PACED', 'COMM', 'COMM_EVENT', 'FAULT',
    'GROUND', 'PICKUP', 'PICKUP_LARGE', 'MONITOR')}
ALL = sorted({t for table in TABLES.values() for t in table}, key=lambda t: (t.key, t.op, str(t.bound)))


def inside(t):
    """A value that meets the target, as close to its bound as a float gets."""
    b = t.bound
    return {'<': lambda: np.nextafter(b, -math.inf), '<=': lambda: b, '>': lambda: np.nextafter(b, math.inf),
            '>=': lambda: b, '==': lambda: b}[t.op]()


def outside(t):
    """A value that misses the target by the least there is."""
    b = t.bound
    if t.op == '==':
        return (not b) if isinstance(b, bool) else b + 'x' if isinstance(b, str) else b + 1
    return {'<': lambda: b, '<=': lambda: np.nextafter(b, math.inf), '>': lambda: b,
            '>=': lambda: np.nextafter(b, -math.inf)}[t.op]()


def nested(key, value, into=None):
    """Metrics holding value at the dotted key."""
    m = {} if into is None else into
    d = m
    *sections, last = key.split('.')
    for s in sections:
        d = d.setdefault(s, {})
    d[last] = value
    return m


def test_every_table_is_made_of_targets_with_a_known_op_and_a_description():
    for name, table in TABLES.items():
        assert table and all(isinstance(t, targets.Target) for t in table), name
        assert all(t.op in ('<', '<=', '>', '>=', '==') and t.description for t in table), name
        assert len(set(t.key for t in table)) == len(table), f'{name} judges a metric twice'


@pytest.mark.parametrize('t', ALL, ids=lambda t: f'{t.key}{t.op}{t.bound}')
def test_just_inside_passes_and_just_outside_fails_with_name_value_and_bound(t):
    assert targets.check(nested(t.key, inside(t)), [t]) == []
    v = outside(t)
    failed = targets.check(nested(t.key, v), [t])
    shown = f'{v:.6g}' if isinstance(v, float) else repr(v)
    bound = f'{t.bound:.6g}' if isinstance(t.bound, float) else repr(t.bound)
    assert failed == [f'{t.key} = {shown} (target: {t.op} {bound}): {t.description}']


@pytest.mark.parametrize('t', [t for t in ALL if t.op != '=='], ids=lambda t: t.key)
def test_nan_and_none_fail(t):
    for v in (float('nan'), None):
        [line] = targets.check(nested(t.key, v), [t])
        assert line.startswith(f'{t.key} = nan (target: {t.op} ')


@pytest.mark.parametrize('name', sorted(TABLES))
def test_a_table_met_just_inside_everywhere_passes_and_each_miss_is_one_line(name):
    table = TABLES[name]
    m = {}
    for t in table:
        nested(t.key, inside(t), m)
    assert targets.check(m, table) == []
    for t in table:
        bad = _copy(m)
        nested(t.key, outside(t), bad)
        failed = targets.check(bad, table)
        assert len(failed) == 1 and failed[0].startswith(f'{t.key} = '), (t, failed)


def _copy(m):
    return {k: _copy(v) if isinstance(v, dict) else v for k, v in m.items()}


@pytest.mark.parametrize('name', sorted(TABLES))
def test_a_missing_metric_fails_with_its_name(name):
    table = TABLES[name]
    failed = targets.check({}, table)
    assert failed == [f'{t.key}: missing (target: {t.op} {t.bound:.6g}): {t.description}'
                      if isinstance(t.bound, float) else
                      f'{t.key}: missing (target: {t.op} {t.bound!r}): {t.description}' for t in table]


def test_a_missing_section_is_a_missing_metric():
    t = targets.Target('ground.transport.path_error_max', '<', 0.05, 'path error in TRANSPORT')
    for m in ({}, {'ground': None}, {'ground': {'transport': None}}, {'ground': {'transport': {}}}):
        [o] = targets.evaluate(m, [t])
        assert o.missing and not o.ok and math.isnan(o.value)
    [o] = targets.evaluate({'ground': {'transport': {'path_error_max': 0.01}}}, [t])
    assert o.ok and not o.missing and o.value == 0.01


def test_a_dict_metric_is_judged_entry_by_entry():
    t = targets.Target('gamma_messages_per_s', '<=', 10.0, 'gamma messages per second')
    assert targets.check({'gamma_messages_per_s': {1: 9.5, 2: 10.0}}, [t]) == []
    assert targets.check({'gamma_messages_per_s': {1: 9.5, 2: 10.5, 3: float('nan')}}, [t]) == [
        'gamma_messages_per_s[2] = 10.5 (target: <= 10): gamma messages per second',
        'gamma_messages_per_s[3] = nan (target: <= 10): gamma messages per second']
    assert targets.check({'gamma_messages_per_s': {}}, [t]) == [
        'gamma_messages_per_s: missing (target: <= 10): gamma messages per second']


def test_an_equality_target_compares_the_value_as_given():
    done = targets.Target('final_phase', '==', 'DONE', 'landed')
    assert targets.rows({'final_phase': 'DONE'}, [done]) == [('final_phase', 'DONE', '==', 'DONE', True, 'landed')]
    assert targets.rows({'final_phase': None}, [done]) == [('final_phase', None, '==', 'DONE', False, 'landed')]
    assert targets.rows({}, [done]) == [('final_phase', None, '==', 'DONE', False, 'landed')]
    # a comparison reads a number (a numpy scalar too); a value that is not one fails as NaN
    lt = targets.Target('x', '<', 1.0, 'x')
    assert targets.rows({'x': np.float32(0.5)}, [lt])[0][1:5] == (0.5, '<', 1.0, True)
    assert math.isnan(targets.rows({'x': 'small'}, [lt])[0][1]) and not targets.rows({'x': 'small'}, [lt])[0][4]


def test_within_and_merge_compose_tables_without_repeating_a_target():
    a = targets.Target('tension_spread_cruise_max', '<', 0.02, 'spread')
    b = targets.Target('late_commands', '==', 0, 'late')
    assert targets.within('ground.transport', (a,)) == (a._replace(key='ground.transport.tension_spread_cruise_max'),)
    assert targets.merge((a, b), (b,), (a,)) == (a, b)
    # the larger pickup judges TRANSPORT by the paper's bounds and the large-team ones, each once
    keys = [t.key for t in targets.PICKUP_LARGE]
    assert len(keys) == len(set(keys))
    assert {f'ground.transport.{t.key}' for t in targets.PAPER + targets.LARGE_TEAM} <= set(keys)
    assert {f'ground.{t.key}' for t in targets.GROUND} <= set(keys)


def test_the_windows_are_positive_times():
    for v in (targets.T_SETTLE, targets.SLACK_AFTER, targets.CRUISE_TRIM, targets.SETTLE_AFTER_LOSS):
        assert isinstance(v, float) and v > 0


def test_the_mean_cruise_tension_against_its_analytic_share():
    # three wires at mu = 60 deg under 1 kg on a 10 m circle at 3 m/s: 1 |g e3 - a| / (3 sin 60 deg)
    share = math.hypot(9.81, 3.0 ** 2 / 10.0) / (3 * math.sin(math.radians(60.0)))
    table = targets.tension_share(share)
    rel = targets.TENSION_SHARE_REL
    for v in (share, share * (1 - rel), share * (1 + rel)):
        assert targets.check({'tension_mean_cruise': v}, table) == [], v
    for v in (np.nextafter(share * (1 - rel), 0.0), np.nextafter(share * (1 + rel), math.inf), float('nan')):
        assert len(targets.check({'tension_mean_cruise': v}, table)) >= 1, v
    [low] = targets.check({'tension_mean_cruise': 0.5 * share}, table)
    assert low.startswith('tension_mean_cruise = ') and f'{share:.6g} N' in low

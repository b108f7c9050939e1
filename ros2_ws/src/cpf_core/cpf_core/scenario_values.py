"""The values of a scenario, read and checked (pure module; the ground under cpf_core.scenario,
which re-exports ScenarioError and MAX_UAVS): ScenarioError, the numbers, vectors and angles
checked with the key named in the message, and the team: its size N (``_parse_team``) and its
per-UAV values, a scalar or a list of N, rescaled to N UAVs where a list does not fit (``_Team``).
The rules are cpf_core.scenario's module doc ("Team size"); its section parsers are the only users
of the names with an underscore here.
"""

from __future__ import annotations

import math

import numpy as np

from .builtin import paper_document

MAX_UAVS = 64


class ScenarioError(ValueError):
    """Invalid scenario: the message names the offending key and the reason."""


# ---------------------------------------------------------------------------- value helpers
def _err(key: str, msg: str) -> ScenarioError:
    return ScenarioError(f'{key}: {msg}' if key else msg)


def _number(v, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise _err(key, f'must be a number, got {type(v).__name__} {v!r}')
    x = float(v)
    if not math.isfinite(x):
        raise _err(key, f'must be finite, got {v!r}')
    return x


def _check(x: float, key: str, positive=False, nonneg=False):
    if positive and not x > 0:
        raise _err(key, f'must be > 0, got {x:g}')
    if nonneg and not x >= 0:
        raise _err(key, f'must be >= 0, got {x:g}')
    return x


def _num(d: dict, key: str, prefix: str, **chk) -> float:
    v = d.get(key)
    if v is None:
        raise _err(prefix + key, 'is required')
    return _check(_number(v, prefix + key), prefix + key, **chk)


def _vec(v, key: str, size: int = 3) -> np.ndarray:
    if isinstance(v, (str, bytes, dict)) or not isinstance(v, (list, tuple, np.ndarray)):
        raise _err(key, f'must be a list of {size} numbers, got {v!r}')
    if len(v) != size:
        raise _err(key, f'must have {size} elements, got {len(v)}')
    return np.array([_number(x, f'{key}[{k}]') for k, x in enumerate(v)])


def _no_unknown(d: dict, allowed: set, prefix: str):
    for k in d:
        if not isinstance(k, str):
            raise _err(prefix.rstrip('.'), f'keys must be strings, got {k!r}')
        if k not in allowed:
            raise _err(prefix + k, f'unknown key (allowed here: {", ".join(sorted(allowed))})')


def _mapping(d: dict, key: str, prefix: str, allowed: set) -> dict:
    v = d.get(key)
    if not isinstance(v, dict):
        raise _err(prefix + key, f'must be a mapping, got {type(v).__name__} {v!r}')
    _no_unknown(v, allowed, prefix + key + '.')
    return v


def _angle(d: dict, base: str, prefix: str):
    """base_deg (degrees) or base (radians): (value in rad, key used)."""
    kd, kr = base + '_deg', base
    if kd in d and kr in d:
        raise _err(prefix + base, f'give either {kd} (degrees) or {kr} (radians), not both')
    if kd in d:
        return math.radians(_number(d[kd], prefix + kd)), prefix + kd
    if kr in d:
        return _number(d[kr], prefix + kr), prefix + kr
    raise _err(prefix + kd, 'is required')


class _Team:
    """The team size N and which per-UAV lists of another length are rescaled."""

    def __init__(self, n: int, rescale: bool, given: set):
        self.n, self.rescale, self.given = n, rescale, given

    def may_rescale(self, key: str) -> bool:
        """A list of another length at ``key`` is rescaled: uav_count asks for it, or the list is
        the paper's (the user's file does not give the key)."""
        return self.rescale or key.removesuffix('_deg') not in self.given

    def misfit(self, v, key: str) -> bool:
        """True if v is a list of another length than N that is to be rescaled (ScenarioError if
        it may not be)."""
        if not isinstance(v, (list, tuple)) or len(v) == self.n:
            return False
        if not v:
            raise _err(key, 'must not be an empty list')
        if self.may_rescale(key):
            return True
        raise _err(key, f'must be a scalar or a list of {self.n} (one per UAV), got a list of {len(v)}')

    def scalars(self, v, key: str, **chk) -> list:
        """A number for all, or a list of N (a misfit: its first value for all)."""
        if isinstance(v, (list, tuple)):
            items = [v[0]] * self.n if self.misfit(v, key) else v
            return [_check(_number(x, f'{key}[{k}]'), f'{key}[{k}]', **chk) for k, x in enumerate(items)]
        return [_check(_number(v, key), key, **chk)] * self.n

    def vectors(self, v, key: str, **chk) -> list:
        """A 3-vector for all, or a list of N 3-vectors (a misfit: its first for all)."""
        if isinstance(v, (list, tuple)) and v and all(isinstance(x, (list, tuple)) for x in v):
            if len(v) != self.n and not self.may_rescale(key):
                raise _err(key, f'must be a 3-vector or a list of {self.n} 3-vectors (one per UAV), got {len(v)}')
            items = [v[0]] * self.n if len(v) != self.n else v
            keys = [f'{key}[{k}]' for k in range(self.n)]
        else:
            items, keys = [v] * self.n, [key] * self.n
        out = []
        for x, k in zip(items, keys):
            vec = _vec(x, k)
            for j in range(3):
                _check(vec[j], f'{k}[{j}]', **chk)
            out.append(vec)
        return out

    def angles(self, d: dict, base: str, prefix: str) -> tuple:
        """Per-UAV angle from base_deg or base: (list of N radians, key, misfit); a misfit keeps
        only the first value."""
        kd, kr = base + '_deg', base
        if kd in d and kr in d:
            raise _err(prefix + base, f'give either {kd} (degrees) or {kr} (radians), not both')
        key, scale = (prefix + kr, 1.0) if kr in d else (prefix + kd, math.pi / 180.0)
        v = d.get(kr if kr in d else kd)
        if v is None:
            raise _err(prefix + kd, 'is required')
        if isinstance(v, (list, tuple)):
            if self.misfit(v, key):
                return [_number(v[0], f'{key}[0]') * scale], key, True
            return [_number(x, f'{key}[{k}]') * scale for k, x in enumerate(v)], key, False
        return [_number(v, key) * scale] * self.n, key, False


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------- the team
# the per-UAV keys whose list gives the team size when uavs.count is absent
_COUNT_PROBES = (('uavs', 'mass'), ('wires', 'length'), ('formation', 'mu_deg'), ('formation', 'mu'),
                 ('formation', 'l_deg'), ('formation', 'l'), ('initial', 'gamma'))


def _given(d: dict) -> set:
    """'section.key' of every per-section key the user's file gives (the _deg twins as one)."""
    out = set()
    for sec, v in d.items():
        if isinstance(v, dict):
            out.update(f'{sec}.{k[:-4] if isinstance(k, str) and k.endswith("_deg") else k}'
                       for k, v2 in v.items() if v2 is not None)
    return out

def _parse_uav_count(uav_count) -> int | None:
    """The caller's uav_count (None or 0: as in the file)."""
    if uav_count is None:
        return None
    if isinstance(uav_count, bool) or not isinstance(uav_count, (int, np.integer)):
        raise _err('uav_count', f'must be an integer, got {uav_count!r}')
    if int(uav_count) == 0:
        return None
    if not 1 <= int(uav_count) <= MAX_UAVS:
        raise _err('uav_count', f'must be in 1..{MAX_UAVS}, got {uav_count}')
    return int(uav_count)


def _parse_team(user: dict, uav_count: int | None) -> _Team:
    """N from uav_count, the user's uavs.count, the user's first per-UAV list, the paper's count."""
    uavs = user.get('uavs')
    count = uavs.get('count') if isinstance(uavs, dict) else None
    if count is not None:
        if isinstance(count, bool) or not isinstance(count, int):
            raise _err('uavs.count', f'must be an integer, got {count!r}')
        if not 1 <= count <= MAX_UAVS:
            raise _err('uavs.count', f'must be in 1..{MAX_UAVS}, got {count}')
        file_n = count
    else:
        lists = [user[sec][key] for sec, key in _COUNT_PROBES if isinstance(user.get(sec), dict)
                 and isinstance(user[sec].get(key), (list, tuple)) and user[sec][key]]
        file_n = len(lists[0]) if lists else paper_document()['uavs']['count']
    n = uav_count if uav_count is not None else file_n
    return _Team(n, n != file_n, _given(user))

"""How gamma crosses the network: event-triggered broadcasting and a link model (pure module).

The settings come from the scenario's ``comm:`` section, travel in cpf_msgs/Mission, and can be
overridden per agent with its ``comm_*`` parameters. Their only defaults are the built-in paper
scenario's (``cpf_core/scenarios/paper.yaml``, over which every scenario file is merged;
``CommSettings.paper()``): this module holds validation limits, no default values.

    comm:
      threshold: 1.0e-3   # [m]   broadcast when |gamma - gamma_hat| exceeds this; 0: every step
      heartbeat: 0.5      # [s]   ... or when this much sim time has passed since the last one
      delay: 0.0          # [s]   sim time from a broadcast to its use by a receiver
      loss: 0.0           # [0..1] probability that a broadcast is lost on a link
      seed: 1             # of the loss draws
      links:              # optional, per directed edge: sender -> receiver
        - {from: 1, to: 2, delay: 0.1, loss: 0.3}

gamma_hat is the estimate every receiver holds of the sender's gamma from its last broadcast
(t_b, gamma_b, gamma_dot_b): gamma_hat(t) = gamma_b + gamma_dot_b (t - t_b). The sender keeps
the same estimate (``BroadcastTrigger``) and broadcasts when it has drifted.

The loss of a broadcast is a deterministic function of (seed, sender, receiver, gamma tag)
(``lost``), applied on reception: a lockstep run with loss is reproducible, and a receiver knows
which of a sender's broadcasts it will never use, so it does not wait for them.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

__all__ = ['CommError', 'Link', 'CommSettings', 'comm_from_dict', 'lost', 'BroadcastTrigger']

MAX_HEARTBEAT = 60.0        # [s]
MAX_DELAY = 10.0            # [s]


class CommError(ValueError):
    """Invalid communication settings; the message names the key."""


@dataclass(frozen=True)
class Link:
    delay: float            # [s sim]
    loss: float             # [0..1]


@dataclass(frozen=True)
class CommSettings:
    """The ``comm:`` section, validated (build it with make_settings or comm_from_dict)."""
    threshold: float                # [m]; 0: broadcast on every step (the paper's exchange)
    heartbeat: float                # [s sim]
    delay: float                    # [s sim] on every link without its own
    loss: float                     # [0..1] on every link without its own
    seed: int
    links: tuple = field(default=())   # ((sender, receiver, Link), ...); (): every link as above

    @classmethod
    def paper(cls) -> 'CommSettings':
        """The built-in paper scenario's settings (its ``comm:`` section)."""
        from .scenario import paper_scenario     # scenario imports this module
        return paper_scenario().comm

    def link(self, sender: int, receiver: int) -> Link:
        for a, b, lk in self.links:
            if a == sender and b == receiver:
                return lk
        return Link(self.delay, self.loss)

    @property
    def max_delay(self) -> float:
        return max([self.delay] + [lk.delay for _, _, lk in self.links])

    def replace(self, **kw) -> 'CommSettings':
        """A copy with some of threshold, heartbeat, delay, loss, seed changed (validated); a
        new default delay or loss applies to every link (the per-link ones are dropped)."""
        d = dict(threshold=self.threshold, heartbeat=self.heartbeat, delay=self.delay, loss=self.loss,
                 seed=self.seed, links=self.links)
        d.update(kw)
        if 'delay' in kw or 'loss' in kw:
            d['links'] = ()
        return make_settings(**d)


def _number(v, key, lo, hi):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CommError(f'comm.{key} must be a number, got {v!r}')
    x = float(v)
    if not (math.isfinite(x) and lo <= x <= hi):
        raise CommError(f'comm.{key} must be in [{lo:g}, {hi:g}], got {v!r}')
    return x


def make_settings(threshold, heartbeat, delay, loss, seed, links=()) -> CommSettings:
    """Validated CommSettings (CommError with the key otherwise); links: ((sender, receiver,
    Link), ...), none by default (every link has the default delay and loss)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 32:
        raise CommError(f'comm.seed must be an integer in [0, 2^32), got {seed!r}')
    checked = []
    for a, b, lk in links:
        if a == b:
            raise CommError(f'comm.links: a link from UAV {a} to itself')
        checked.append((int(a), int(b), Link(_number(lk.delay, 'links.delay', 0.0, MAX_DELAY),
                                             _number(lk.loss, 'links.loss', 0.0, 1.0))))
    return CommSettings(threshold=_number(threshold, 'threshold', 0.0, 1e6),
                        heartbeat=_number(heartbeat, 'heartbeat', 1e-3, MAX_HEARTBEAT),
                        delay=_number(delay, 'delay', 0.0, MAX_DELAY), loss=_number(loss, 'loss', 0.0, 1.0),
                        seed=int(seed), links=tuple(checked))


_KEYS = ('threshold', 'heartbeat', 'delay', 'loss', 'seed')


def comm_from_dict(d, ids=None) -> CommSettings:
    """The scenario's ``comm:`` mapping, complete (the scenario parser merges the user's section over
    the paper's, so every key of _KEYS is there; ``links`` is optional); ids: the team's UAV ids,
    which the per-link entries must name. A link without its own delay or loss has the section's."""
    if not isinstance(d, dict):
        raise CommError(f'comm must be a mapping, got {d!r}')
    unknown = set(d) - set(_KEYS) - {'links'}
    if unknown:
        raise CommError(f'comm: unknown key(s) {sorted(unknown)} ({", ".join(_KEYS)}, links)')
    for key in _KEYS:
        if d.get(key) is None:
            raise CommError(f'comm.{key} is required')
    links = []
    for k, e in enumerate(d.get('links') or []):
        if not isinstance(e, dict) or not {'from', 'to'} <= set(e) or set(e) - {'from', 'to', 'delay', 'loss'}:
            raise CommError(f'comm.links[{k}] must be {{from: i, to: j, delay: s, loss: p}}, got {e!r}')
        a, b = e['from'], e['to']
        for v in (a, b):
            if isinstance(v, bool) or not isinstance(v, int) or (ids is not None and v not in ids):
                raise CommError(f'comm.links[{k}] names {v!r}, not a UAV id of the team')
        links.append((a, b, Link(e.get('delay', d['delay']), e.get('loss', d['loss']))))
    return make_settings(*(d[key] for key in _KEYS), links=links)


def lost(seed: int, sender: int, receiver: int, tag: int, loss: float) -> bool:
    """Whether the broadcast of ``sender`` tagged ``tag`` is lost on its way to ``receiver``: a
    uniform draw in [0, 1) from a hash of (seed, sender, receiver, tag), compared with loss."""
    if loss <= 0.0:
        return False
    if loss >= 1.0:
        return True
    h = hashlib.blake2b(f'{seed}:{sender}:{receiver}:{tag}'.encode(), digest_size=8).digest()
    return int.from_bytes(h, 'little') / 2.0 ** 64 < loss


@dataclass
class BroadcastTrigger:
    """The sender's side of the event trigger: it keeps the estimate its neighbours hold of its
    gamma from its last broadcast and says when to broadcast again."""

    threshold: float = 0.0          # [m]
    heartbeat: float = 0.5          # [s sim]
    t_b: float | None = None        # [s sim] of the last broadcast (None: none yet)
    gamma_b: float = 0.0
    gamma_dot_b: float = 0.0
    tag: int = -1                   # its step tag
    force: bool = True              # broadcast at the next chance (start, restart, graph change)

    def estimate(self, t: float) -> float:
        """gamma_hat(t) [m], the receivers' first-order estimate."""
        return self.gamma_b + self.gamma_dot_b * (t - self.t_b)

    def reason(self, t: float, gamma: float) -> str:
        """Why to broadcast gamma at sim time t ('' : not now)."""
        if self.force or self.t_b is None:
            return 'forced'
        if self.threshold <= 0.0:
            return 'every step'
        if t - self.t_b >= self.heartbeat - 1e-9:
            return 'heartbeat'
        if abs(gamma - self.estimate(t)) > self.threshold:
            return 'threshold'
        return ''

    def sent(self, t: float, gamma: float, gamma_dot: float, tag: int) -> None:
        self.t_b, self.gamma_b, self.gamma_dot_b, self.tag = float(t), float(gamma), float(gamma_dot), int(tag)
        self.force = False


OVERRIDES = ('threshold', 'heartbeat', 'delay', 'loss', 'seed')
# the nodes' comm_<key> parameters: (key, unit, maximum, meaning); -1 keeps the setting
PARAMETERS = (('threshold', 'm', 1e6, "broadcast gamma when it drifts from its neighbours' estimate by more"),
              ('heartbeat', 's sim', MAX_HEARTBEAT, 'broadcast gamma at least this often'),
              ('delay', 's sim', MAX_DELAY, 'delay of the links into an agent'),
              ('loss', '0..1', 1.0, 'loss probability of the links into an agent'),
              ('seed', 'integer', 2.0 ** 32 - 1, 'seed of the loss draws'))


def apply_overrides(settings: CommSettings, values: dict) -> CommSettings:
    """settings with the given ones of OVERRIDES replaced; a negative value keeps the setting
    (the parameters' default -1: "as in the mission"). CommError if a value is invalid."""
    kw = {}
    for key, v in values.items():
        if key not in OVERRIDES:
            raise CommError(f'unknown communication setting {key!r}')
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise CommError(f'comm_{key} must be a finite number, got {v!r}')
        if v < 0:
            continue
        if key == 'seed':
            if float(v) != int(v):
                raise CommError(f'comm_seed must be an integer, got {v!r}')
            v = int(v)
        kw[key] = v
    return settings.replace(**kw) if kw else settings

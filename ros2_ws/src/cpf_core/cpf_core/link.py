"""The deterministic link model: when a broadcast reaches a receiver, if it does (pure module).

Real radios delay messages by varying amounts, lose them in bursts and go down for a while. Here
each of those is a deterministic function of (seed, sender, receiver, tag), where the tag is the
step the broadcast belongs to, so a lockstep run with any of them is reproducible field by field,
and a receiver knows which of a sender's broadcasts it will never get and when the others
arrive, so that it waits for exactly the one that exists for a step:

* **delay and jitter**: a broadcast tagged k arrives at k dt + delay + u jitter, u uniform in
  [0, 1) drawn per message. Messages can then overtake one another; a receiver uses the newest
  that has arrived, never an older one that arrives later.
* **loss**: with ``burst`` = 0, each broadcast is lost independently with probability ``loss``.
  With ``burst`` > 0 the link is a Gilbert-Elliott channel on the step grid: a good state that
  loses nothing and a bad state that loses everything, with a mean bad-state (burst) length of
  ``burst`` s and a long-run loss of ``loss``: per step, bad -> good with r = dt / burst and
  good -> bad with p = r loss / (1 - loss). The chain starts in its stationary distribution.
* **outages**: the broadcasts tagged in [start, end) s are lost (a link, or all the links of
  one UAV, down).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

__all__ = ['LinkModel', 'Outage', 'uniform', 'arrival', 'lost']


@dataclass(frozen=True)
class Outage:
    start: float            # [s sim]
    end: float              # [s sim]
    uav: int | None = None  # all the links from and to this UAV (None: see sender/receiver)
    sender: int | None = None
    receiver: int | None = None

    def covers(self, sender: int, receiver: int, t: float) -> bool:
        if not (self.start - 1e-9 <= t < self.end - 1e-9):
            return False
        if self.uav is not None:
            return self.uav in (sender, receiver)
        return self.sender == sender and self.receiver == receiver


@dataclass(frozen=True)
class LinkModel:
    """One directed link sender -> receiver (cpf_core.comm.CommSettings.link builds it from the
    scenario's comm: section)."""
    delay: float            # [s sim] the least delay
    jitter: float           # [s sim] the delay is drawn in [delay, delay + jitter)
    loss: float             # [0..1] long-run probability that a broadcast is lost
    burst: float            # [s sim] mean length of a loss burst; 0: independent losses
    outages: tuple = field(default=())   # (Outage, ...) that apply to this link (none: no outage)

    @property
    def max_delay(self) -> float:
        return self.delay + self.jitter


def uniform(seed: int, sender: int, receiver: int, tag: int, what: str = '') -> float:
    """A uniform draw in [0, 1) from a hash of (seed, sender, receiver, tag[, what])."""
    key = f'{seed}:{sender}:{receiver}:{tag}' + (f':{what}' if what else '')
    h = hashlib.blake2b(key.encode(), digest_size=8).digest()
    return int.from_bytes(h, 'little') / 2.0 ** 64


_CHAINS: dict = {}          # (seed, sender, receiver, loss, burst, dt) -> bytearray of bad states by step
_CHAIN_LIMIT = 4096         # chains kept (links x settings); an old one is recomputed if needed again


def _bad(seed: int, sender: int, receiver: int, tag: int, loss: float, burst: float, dt: float) -> bool:
    """Whether the Gilbert-Elliott chain of the link is in its bad state at step ``tag``."""
    key = (seed, sender, receiver, loss, burst, dt)
    chain = _CHAINS.get(key)
    if chain is None:
        if len(_CHAINS) >= _CHAIN_LIMIT:
            _CHAINS.clear()
        chain = _CHAINS[key] = bytearray([uniform(seed, sender, receiver, 0, 'ge') < loss])
    r = min(1.0, dt / burst)
    p = min(1.0, r * loss / (1.0 - loss))
    while len(chain) <= tag:
        k = len(chain)
        u = uniform(seed, sender, receiver, k, 'ge')
        chain.append(u >= r if chain[-1] else u < p)
    return bool(chain[tag])


def lost(seed: int, sender: int, receiver: int, tag: int, link: LinkModel, dt: float) -> bool:
    """Whether the broadcast of ``sender`` tagged ``tag`` never reaches ``receiver``."""
    t = tag * dt
    if any(o.covers(sender, receiver, t) for o in link.outages):
        return True
    loss = link.loss
    if loss <= 0.0:
        return False
    if loss >= 1.0:
        return True
    if link.burst > 0.0:
        return tag >= 0 and _bad(seed, sender, receiver, int(tag), loss, link.burst, dt)
    return uniform(seed, sender, receiver, tag) < loss


def arrival(seed: int, sender: int, receiver: int, tag: int, link: LinkModel, dt: float) -> float | None:
    """[s sim] when the broadcast tagged ``tag`` reaches ``receiver`` (None: it is lost)."""
    if lost(seed, sender, receiver, tag, link, dt):
        return None
    d = link.delay
    if link.jitter > 0.0:
        d += link.jitter * uniform(seed, sender, receiver, tag, 'delay')
    return tag * dt + d

"""Events inside a step (docs/physics.md, "Events inside a step"), pure numpy: the typed
``Event`` (a wire going taut or slack, a body touching down or lifting off) and the location
of the first crossing of an event measure inside a (sub-)step."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .state import TINY
from .wires import STRETCH_TOL

__all__ = ['Event', 'WIRE', 'GROUND', 'record', 'transitions', 'first_crossing', 'locate',
           'LOCATE_TOL', 'LOCATE_ITERS']

LOCATE_TOL = 1e-7           # [m] a located event: the measure's overshoot at the located time
LOCATE_ITERS = 40           # iterations at most to locate one event

WIRE = 'wire'               # Event.kind: a wire went taut (after True) or slack (after False)
GROUND = 'ground'           # Event.kind: a body touched down (after True) or lifted off (False)


@dataclass(frozen=True, slots=True)
class Event:
    """One transition inside a step: at time ``t`` [s], ``row`` (a wire 0..N-1 for WIRE, a body
    0..N for GROUND, N the load) changed to ``after`` (taut / in contact)."""
    t: float
    row: int
    after: bool
    kind: str

    @property
    def transition(self):
        """(t, row, after): the form of ``StepInfo.transitions`` and ``contact_transitions``."""
        return (self.t, self.row, self.after)


def record(t, before, after, kind, events):
    """Append to ``events`` an Event of ``kind`` at t for every row where the masks differ."""
    for i in np.nonzero(before != after)[0]:
        events.append(Event(t, int(i), bool(after[i]), kind))


def transitions(events, kind):
    """The (t, row, after) of the events of ``kind``, in order."""
    return [e.transition for e in events if e.kind == kind]


def first_crossing(g0, dg0, g1):
    """Smallest s in (0, 1) where the quadratic through g(0) = g0 <= 0, g'(0) = dg0 and
    g(1) = g1 > 0 crosses zero (the first guess of an event's time)."""
    c = g1 - g0 - dg0
    if abs(c) <= 1e-12 * (abs(g1) + abs(g0) + abs(dg0)):
        return -g0 / max(dg0, TINY) if dg0 > 0 else 0.5
    disc = dg0 * dg0 - 4.0 * c * g0
    if disc < 0.0:
        return 0.5
    q = math.sqrt(disc)
    roots = [r for r in ((-dg0 - q) / (2.0 * c), (-dg0 + q) / (2.0 * c)) if 0.0 < r < 1.0]
    return min(roots) if roots else 0.5


def locate(g_hi, j, x0, x1, h, integrate, over, measure):
    """The first event in (0, h] of a piece that starts at flat x0 and, integrated over h, ends
    at x1 with the largest event measure g_hi > STRETCH_TOL, of item j. The measure is bracketed
    by g(s_lo) <= 0 < g(s_hi) (s the fraction of h), so that a measure that first falls and then
    rises is followed to where it crosses upwards. Each guess is the crossing of the quadratic
    through g_j(s_lo), g_j'(s_lo) (a secant where the rate is not known) and g_j(s_hi) of the item
    over; bisection whenever the bracket did not halve in two; done at an overshoot below
    LOCATE_TOL. ``integrate(s)`` -> (x at s h, extra), ``over(x)`` -> (largest measure, its item),
    ``measure(x, j)`` -> (g_j, rate [1/s] or None). Returns (s, x at s h, the item, the extra of
    the last ``integrate`` call or None)."""
    s_lo, x_lo = 0.0, x0
    s_hi, x_hi = 1.0, x1
    widths = [2.0, 2.0]
    extra = None
    for _ in range(LOCATE_ITERS):
        w = s_hi - s_lo
        if g_hi <= LOCATE_TOL or w * h <= 1e-12:
            break
        if w > 0.5 * widths[-2]:
            s = s_lo + 0.5 * w
        else:
            g_lo, rate = measure(x_lo, j)
            g_lo = min(g_lo, 0.0)
            u = first_crossing(g_lo, g_hi - g_lo if rate is None else rate * h * w, g_hi)
            s = s_lo + w * min(max(u, 1e-3), 1.0 - 1e-3)
        widths.append(w)
        xs, extra = integrate(s)
        gs, js = over(xs)
        if gs > STRETCH_TOL:
            s_hi, x_hi, g_hi, j = s, xs, gs, js
        else:
            s_lo, x_lo = s, xs
    return s_hi, x_hi, j, extra

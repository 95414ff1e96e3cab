"""The arithmetic of an edge.

The moving average the edges are judged on, the interpolated crossing of a level, the limit a
fall through 2 edge sets on ringing, and the flat top of a clipped amplifier. Stamps in ns
(floats), forces in N.
"""
from __future__ import annotations

import math

import numpy as np


def moving_mean(f, j, half) -> float:
    """Centred moving average of f at j over 2*half+1 samples (fewer at the ends)."""
    if half == 0:
        return f[j]
    lo, hi = max(0, j - half), min(len(f), j + half + 1)
    return math.fsum(f[lo:hi]) / (hi - lo)


def edge_limit(t0, t1, y0, y1, edge, direction) -> float:
    """Give the earliest touchdown (direction -1) or latest liftoff (+1) a fall allows (ns).

    The crossing of 2 edge between (t0, y0) and (t1, y1), moved by twice the time the local
    slope takes from 2 edge to the edge, and at least one sample. Ringing of the flight beyond
    it is not part of the contact.
    """
    top = 2 * edge
    at = crossing(t0, t1, y0, y1, top)
    span = max(t1 - t0, 2 * (top - edge) / abs(y1 - y0) * (t1 - t0))
    return at + direction * span


def crossing(t0, t1, y0, y1, level) -> float:
    """Stamp (ns, float) where the segment (t0, y0)-(t1, y1) crosses level."""
    if y1 == y0:
        return float(t1)
    frac = min(1.0, max(0.0, (level - y0) / (y1 - y0)))
    return t0 + frac * (t1 - t0)


FLAT_TOP_SAMPLES = 5


def flat_topped(f) -> bool:
    """Tell a clipped amplifier: FLAT_TOP_SAMPLES or more samples in a row at the maximum.

    Real, unfiltered force never repeats its peak value to the last bit that often.
    """
    at_max = f == f.max()
    if np.count_nonzero(at_max) < FLAT_TOP_SAMPLES:
        return False
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, at_max.astype(np.int8), 0])))[::2]
    return bool(runs.size and runs.max() >= FLAT_TOP_SAMPLES)

"""Reference events of a recording whose clean force and baseline are known, and how far
detected edges lie from them: the yardstick of the segmenter on stress cases.

A reference contact is a run of the clean force at or above ``hi_N`` above the baseline lasting
at least ``min_contact_s``. Its touchdown band runs from the last sample at or below ``lo_N``
before the run to the run's first sample, its liftoff band from the run's last sample to the
first sample at or below ``lo_N`` after it. An edge is inside its band when it lies within
max(2 samples, 2 ms) of it (the band of 10-40 N is where a 20 N event belongs whatever the
noise; the tolerance is the sampling's own uncertainty).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class ReferenceContact:
    touchdown_band_s: tuple[float, float]
    liftoff_band_s: tuple[float, float]


def reference_contacts(t: NDArray[np.float64], above_N: NDArray[np.float64], *,
                       lo_N: float = 10.0, hi_N: float = 40.0,
                       min_contact_s: float = 0.08) -> list[ReferenceContact]:
    """Contacts of a clean force above its baseline (N) sampled at t (s), whole ones only."""
    high = above_N >= hi_N
    edges = np.flatnonzero(np.diff(high.astype(np.int8)))
    starts, ends = edges[high[edges + 1]] + 1, edges[~high[edges + 1]]
    out = []
    low = np.flatnonzero(above_N <= lo_N)
    for s in starts:
        later = ends[ends >= s]
        if not later.size:
            break
        e = int(later[0])
        before, after = low[low < s], low[low > e]
        if t[e] - t[s] < min_contact_s or not before.size or not after.size:
            continue
        out.append(ReferenceContact((float(t[before[-1]]), float(t[s])),
                                    (float(t[e]), float(t[after[0]]))))
    return out


@dataclass(frozen=True)
class EdgeScore:
    recall: float
    precision: float
    in_band: float              # share of the matched edges inside their bands
    touchdown_error_s: NDArray[np.float64]   # signed distance to the band (0 inside)
    liftoff_error_s: NDArray[np.float64]


def _outside(x, band):
    return min(0.0, x - band[0]) + max(0.0, x - band[1])


def score_edges(stances, reference: list[ReferenceContact], rate_hz: float) -> EdgeScore:
    """Match complete stances to reference contacts (touchdown within the contact) and score
    recall, precision and the share of edges inside their bands."""
    tol = max(2.0 / rate_hz, 0.002)
    full = [s for s in stances if s.complete]
    span = (reference[0].touchdown_band_s[0] - 0.05, reference[-1].liftoff_band_s[1] + 0.05)
    full = [s for s in full if span[0] <= s.touchdown_s <= span[1]]
    matched, td_err, lo_err = set(), [], []
    for s in full:
        for k, r in enumerate(reference):
            if (r.touchdown_band_s[0] - 0.05 <= s.touchdown_s <= r.liftoff_band_s[0]
                    and k not in matched):
                matched.add(k)
                td_err.append(_outside(s.touchdown_s, r.touchdown_band_s))
                lo_err.append(_outside(s.liftoff_s, r.liftoff_band_s))
                break
    td, lo = np.array(td_err), np.array(lo_err)
    both = np.r_[td, lo]
    return EdgeScore(recall=len(matched) / max(1, len(reference)),
                     precision=len(matched) / max(1, len(full)),
                     in_band=float(np.mean(np.abs(both) <= tol + 1e-12)) if both.size else 0.0,
                     touchdown_error_s=td, liftoff_error_s=lo)

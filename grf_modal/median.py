"""The median and the median absolute deviation of a small 1-d array, fast.

numpy.median's value of a small 1-d array without its call overhead (~10 us, once half the
segmenter's time), and the median absolute deviation, for the segmenter and the fit.
"""
from __future__ import annotations

import numpy as np


def median(x) -> float:
    """Return numpy.median of a 1-d array, from its sorted copy.

    numpy.median of a 1-d array, from its sorted copy (at a few hundred values a sort is faster
    than a partition around the two middle ones).
    """
    s = np.sort(x)
    n = s.size
    return float(s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2)


def mad(x) -> float:
    """Median absolute deviation from the median."""
    return median(np.abs(x - median(x)))

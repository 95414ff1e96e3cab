"""The flight noise and what it sets.

The ring of recent flight deviations its robust estimate is taken from, and what the estimate
sets: the adapted touchdown and liftoff levels and the width of the moving average edges are
judged on. Forces in N.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from grf_modal.median import mad

MAD_TO_SD = 1.4826
NOISE_EVERY = 16         # flight samples between re-estimates of the flight noise


def robust_sd(deviations: NDArray[np.float64]) -> tuple[float, float]:
    """Give (SD, its white part) of flight deviations (N).

    The SD is 1.4826 MAD; the white, sample-to-sample part 1.4826 MAD of the differences over
    sqrt 2 (never above the SD).
    """
    noise = MAD_TO_SD * mad(deviations)
    return noise, min(noise, MAD_TO_SD / math.sqrt(2) * mad(np.diff(deviations)))


def edge_half_width(noise: float, white: float, max_half: int, edge: float) -> tuple[int, bool]:
    """Give (half width of the edge moving average in samples, ringing).

    The fewest samples that bring white noise below a quarter of the edge level, at most
    max_half, and only where the noise is mostly white; ringing if what is left exceeds three
    quarters of the edge.
    """
    if math.isnan(noise):
        return 0, False
    half = 0
    while (half < max_half and 2 * white ** 2 > noise ** 2
           and white / math.sqrt(2 * half + 1) > edge / 4):
        half += 1
    left = math.sqrt(max(0.0, noise ** 2 - white ** 2) + white ** 2 / (2 * half + 1))
    return half, left > 0.75 * edge


class Recent:
    """The last `size` floats appended, in order of arrival, and the `slack` before them.

    A ring buffer: a deque of Python floats cost ~14 us to turn into an array at every noise
    update.
    """

    def __init__(self, size: int, slack: int = 0):
        self._buf = np.empty(size + slack)
        self._size, self.n = size, 0

    def append(self, value: float) -> None:
        self._buf[self.n % self._buf.size] = value
        self.n += 1

    def values(self, upto: int | None = None) -> NDArray[np.float64]:
        """Give the last `size` of the first `upto` (default: all) values, in order.

        upto may lag the number appended by at most `slack`.
        """
        end = self.n if upto is None else upto
        return self._buf[np.arange(max(0, end - self._size), end) % self._buf.size]

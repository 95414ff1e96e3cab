"""The bulk feed's view of an array of samples.

Lists for the segmenter's runs, with where a run must stop (a dropped or out-of-order sample,
a gap) and where samples saturate.
"""
from __future__ import annotations

from bisect import bisect_left
from bisect import bisect_right

import numpy as np

from grf_modal.segment.config import SegmenterConfig
from grf_modal.segment.edges import moving_mean
from grf_modal.segment.stance import SATURATED

BLOCK_SAMPLES = 1 << 14  # feed() takes arrays this long at a time (as Python lists: ~2 MB)


class Block:
    """The samples of one feed() call (stamps ns, validity, forces N) as lists.

    With what its runs look up: where a sample is dropped or out of order, where one
    saturates.
    """

    def __init__(self, ns, finite, f, config: SegmenterConfig):
        self.stamps, self.values, self.finite = ns.tolist(), f.tolist(), finite.tolist()
        valid = finite & (np.abs(f) <= config.max_abs_N)            # NaN is not <=
        self.valid = valid.tolist()
        diff = np.diff(ns)
        self._diff, self.dt = diff, diff.tolist()       # dt[k]: stamps[k + 1] - stamps[k]
        bad = ~valid
        bad[1:] |= diff <= 0
        self._bad = np.flatnonzero(bad).tolist()
        self._saturated = np.flatnonzero(f >= config.saturation_N).tolist()

    def admissible_end(self, i, stop, period) -> int:
        """Give the first sample after i, before stop, that a run cannot take (else stop).

        That is a sample dropped, out of order, or after a gap (more than 1.5 periods, ns);
        sample i itself is the caller's to check.
        """
        end = self._bad[bisect_right(self._bad, i)] if self._bad and self._bad[-1] > i else stop
        end = min(end, stop)
        if end - i > 1:
            gaps = np.flatnonzero(2 * self._diff[i:end - 1] > 3 * period)
            if gaps.size:
                end = i + 1 + int(gaps[0])
        return end

    def saturated(self, i, j) -> int:
        """How many of the samples i..j-1 are at or above the saturation level."""
        s = self._saturated
        return bisect_left(s, j) - bisect_left(s, i) if s else 0


def extend_loaded(c, block: Block, i: int, end: int) -> int:
    """Append samples i..end-1 of a block to the segmenter's loaded contact c; say how many.

    Up to the first whose moving average is not above the liftoff level, as the segmenter's
    sample path would append them one by one.
    """
    new = block.values[i:end]
    if c.half == 0:
        judged = [v - c.offset for v in new]
    else:
        h, first, raw = c.half, len(c.f), c.f + new
        judged = [moving_mean(raw, j, h) - c.offset
                  for j in range(first - h, first - h + len(new))]
    m = next((k for k, above in enumerate(judged) if not above > c.lo_level), len(new))
    if m:
        if block.saturated(i, i + m):
            c.flags |= SATURATED
        c.t.extend(block.stamps[i:i + m])
        c.f.extend(new[:m])
        c.smooth.extend(judged[:m])
    return m

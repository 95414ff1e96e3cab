"""A stance as the segmenter emits it, and its quality flags."""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

# Quality flags (bit mask) of a stance.
PARTIAL_START = 1        # the stream started inside this contact
PARTIAL_END = 2          # the stream ended (or the segmenter was flushed) inside this contact
GAP_REPAIRED = 4         # missing samples were filled by linear interpolation
SATURATED = 8            # samples at or above saturation_N, or a flat-topped (clipped) peak
DRIFT = 16               # the baseline moved by more than drift_warn_N since the last stance
NAN_DROPPED = 32         # non-finite samples were dropped inside this contact
OUT_OF_RANGE = 64        # samples beyond +-max_abs_N were dropped inside this contact
RINGING = 128            # the flight noise is above 3/4 of the edge level even after smoothing
FLAG_NAMES = {PARTIAL_START: 'partial_start', PARTIAL_END: 'partial_end',
              GAP_REPAIRED: 'gap_repaired', SATURATED: 'saturated', DRIFT: 'drift',
              NAN_DROPPED: 'nan_dropped', OUT_OF_RANGE: 'out_of_range_dropped',
              RINGING: 'ringing'}
PARTIAL = PARTIAL_START | PARTIAL_END


def flag_names(flags: int) -> list[str]:
    """Names of the bits set in a stance's flags."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


@dataclass(frozen=True)
class Stance:
    """One contact: its window's stamps (s, from the data) and force, baseline removed (N).

    touchdown_s and liftoff_s are the interpolated edge crossings.
    """

    index: int
    t: NDArray[np.float64]
    fz: NDArray[np.float64]
    offset_N: float
    rate_hz: float
    flags: int = 0
    touchdown_s: float = math.nan
    liftoff_s: float = math.nan
    flight_noise_N: float = math.nan
    foot: int = 0
    stream: int = 0                   # the segmenter run it came from (a node's random id)

    def __post_init__(self):
        if math.isnan(self.touchdown_s):
            object.__setattr__(self, 'touchdown_s', float(self.t[0]))
        if math.isnan(self.liftoff_s):
            object.__setattr__(self, 'liftoff_s', float(self.t[-1]))

    @property
    def contact_s(self) -> float:
        return self.liftoff_s - self.touchdown_s

    @property
    def complete(self) -> bool:
        """False for a stance cut by the start or end of the stream."""
        return not self.flags & PARTIAL

"""The state of the contact the segmenter has open.

Its samples so far, the levels it was opened with, and how far its liftoff has been judged.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math


@dataclass
class Contact:
    """The open contact's samples and state (stamps ns, forces N, indices into t)."""

    t: list                            # stamps (ns)
    f: list                            # raw forces (N)
    offset: float
    flags: int
    half: int                          # half width of the edge moving average (samples)
    td_level: float
    lo_level: float
    noise: float
    touchdown_ns: float = math.nan
    loaded: bool = False               # the force has been above the touchdown level
    below: bool = False                # ... and has fallen below the liftoff level since
    end: int = -1                      # index of the first sample at/below the edge, -1 = none
    low: int = -1                      # first index of the current run below liftoff
    edge_shift: float = 0.0            # baseline step inside the contact (N)
    end_at_minimum: bool = False       # liftoff not at an edge crossing (ringing)
    limit_ns: float = math.inf         # latest liftoff the fall through 2 edge allows
    liftoff_ns: float = math.nan
    smooth: list = field(default_factory=list)   # moving average, lagging by `half` samples

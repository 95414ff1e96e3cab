"""The state of the contact the segmenter has open.

Its samples so far, the levels it was opened with, and how far its liftoff has been judged.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from grf_modal.segment.edges import crossing
from grf_modal.segment.edges import flat_topped
from grf_modal.segment.stance import DRIFT
from grf_modal.segment.stance import PARTIAL_END
from grf_modal.segment.stance import SATURATED
from grf_modal.segment.stance import Stance
from grf_modal.stamps import NS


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

    def step_baseline(self, edge: float) -> float:
        """Move the contact's baseline where the plate offset stepped during it; the new one.

        The force stayed below liftoff from `low` on without reaching the old baseline (a
        reconnected plate): the new baseline is the median of the later half of that run,
        and the liftoff its first sample within edge of it.
        """
        run = np.asarray(self.f[self.low:])
        new = float(np.median(run[run.size // 2:]))
        at_edge = np.flatnonzero(run - new <= edge)
        self.end = max(1, self.low + int(at_edge[0]) if at_edge.size else self.low)
        self.edge_shift = new - self.offset
        self.flags |= DRIFT
        return new

    def end_at_raw_edge(self, edge: float) -> bool:
        """End the loaded contact where its raw force last fell to edge (N above its offset).

        For samples that end before the moving average could judge them (a gap follows): the
        contact has ended if, after its last sample above the liftoff level, one is at or
        below the edge; the liftoff is the interpolated crossing of the raw force there. False
        (and nothing changed) otherwise.
        """
        above = np.asarray(self.f) - self.offset
        loaded = np.flatnonzero(above > self.lo_level)
        if not self.loaded or not loaded.size:
            return False
        low = loaded[-1] + 1 + np.flatnonzero(above[loaded[-1] + 1:] <= edge)
        if not low.size:
            return False
        j = int(low[0])
        self.end, self.end_at_minimum = j, True
        self.liftoff_ns = crossing(self.t[j - 1], self.t[j], above[j - 1], above[j], edge)
        return True

    def stance(self, index: int, flags: int, end: int, period: int, foot: int,
               edge: float) -> Stance:
        """Make the Stance of the contact ending at sample end (period ns, edge N)."""
        t_ns = np.array(self.t[:end + 1], dtype=np.int64)
        f = np.array(self.f[:end + 1])
        if flat_topped(f):
            flags |= SATURATED
        if self.end_at_minimum:
            liftoff_ns = self.liftoff_ns
        elif flags & PARTIAL_END or end == 0:
            liftoff_ns = float(t_ns[-1])
        else:
            liftoff_ns = crossing(self.t[end - 1], self.t[end], self.smooth[end - 1],
                                  self.smooth[end], edge + self.edge_shift)
        return Stance(index=index, t=t_ns / NS, fz=f - self.offset, offset_N=self.offset,
                      rate_hz=NS / period if period > 0 else float('nan'), flags=flags,
                      touchdown_s=self.touchdown_ns / NS, liftoff_s=liftoff_ns / NS,
                      flight_noise_N=self.noise, foot=foot)

"""Which foot a stance is.

Consecutive stances alternate feet (1, 2, 1, ...), and the chain is kept across a flight that
spans a whole number of step periods (a missed stance).
"""
from __future__ import annotations

from collections import deque

import numpy as np

from grf_modal.median import median


class FootChain:
    """Feet by alternation from the touchdown stamps (ns); reset() starts the chain again."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """After a gap, an aborted contact or a restart: the next stance is foot 1."""
        self._foot = 0
        self._last_td: int | None = None
        self._steps: deque = deque(maxlen=8)

    def next(self, touchdown_ns: int, partial: bool) -> int:
        """Give the foot of the stance whose first sample is at touchdown_ns.

        0 (unknown) for a partial stance, which breaks the chain.
        """
        last, self._last_td = self._last_td, touchdown_ns
        if partial:
            self._foot = 0
            return 0
        step = touchdown_ns - last if last is not None else None
        foot = 0
        if step is not None and self._foot:
            period = median(np.array(self._steps)) if self._steps \
                else float(step)
            n = step / period
            steps = round(n)                   # whole step periods since the last touchdown
            if abs(n - steps) < 0.2 and steps >= 1:
                foot = self._foot if steps % 2 == 0 else 3 - self._foot
                if steps == 1:
                    self._steps.append(step)
        self._foot = foot or 1
        return self._foot

    def peek(self, touchdown_ns: int, partial: bool) -> int:
        """Give the foot next() would give, the chain left as it is."""
        saved = self._foot, self._last_td, deque(self._steps, maxlen=8)
        foot = self.next(touchdown_ns, partial)
        self._foot, self._last_td, self._steps = saved
        return foot

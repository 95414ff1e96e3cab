"""Release the items of a stream at their own times on the monotonic clock (no ROS).

The pacing of the players and of the simulator's runner mode.
"""
from __future__ import annotations

import math
import time


class StreamPacer:
    """Release (time_s, item) pairs at their times scaled by 1/rate, one pair ahead.

    Release the items of (time_s, item) pairs at their times (s from the first) scaled by
    1/rate on the monotonic clock, reading one pair ahead: memory does not grow with the
    stream. make() gives a fresh iterable (again on restart). rate 0 releases as fast as the
    caller takes them, at most burst per call.
    """

    def __init__(self, make, rate: float, burst: int = 5000, start_delay_s: float = 0.0):
        self.make, self.rate, self.burst = make, rate, burst
        self.restart(start_delay_s)

    def restart(self, start_delay_s: float = 0.0) -> None:
        self._items = iter(self.make())
        self._head = next(self._items, None)
        self._first = self._head[0] if self._head is not None else 0.0
        self._t0 = time.monotonic() + start_delay_s
        self.released = 0

    def hold(self, seconds: float) -> None:
        """Delay the rest of the stream by seconds: the caller was held that long.

        What was due before the hold stays due; what follows keeps its spacing instead of
        coming at once to catch up.
        """
        self._t0 += seconds

    def due(self):
        """Return the items due now, in order (advances as they are taken)."""
        now = time.monotonic() - self._t0
        if now < 0:
            return
        limit = now * self.rate + self._first if self.rate > 0 else math.inf
        n = 0
        while self._head is not None and self._head[0] <= limit and (
                self.rate > 0 or n < self.burst):
            item = self._head[1]
            self._head = next(self._items, None)
            self.released += 1
            n += 1
            yield item

    def wait_s(self) -> float:
        """Give the seconds until the next item is due (0: due now, or rate 0; inf: none)."""
        if self._head is None:
            return math.inf
        if self.rate <= 0:
            return 0.0
        due = self._t0 + (self._head[0] - self._first) / self.rate
        return max(0.0, due - time.monotonic())

    @property
    def done(self) -> bool:
        return self._head is None

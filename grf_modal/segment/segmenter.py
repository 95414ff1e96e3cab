"""Online stance segmentation of a vertical GRF stream.

One class, used sample by sample by the segmenter node and over whole arrays by the offline
tools, with identical results; the method in full is docs/methods.md, "Stance events".

Events are defined by a force level. Touchdown and liftoff are the instants where the force
crosses ``edge`` (default 20 N) above the local flight baseline, linearly interpolated between
the two samples around the crossing. A window holds the samples from the last one at or below
the edge before touchdown to the first one at or below it after liftoff, both included.

Detection is separate from the event: a contact opens when the force rises above the
touchdown level and is closed once it has fallen below the liftoff level, reached the edge and
stayed below the liftoff level for ``liftoff_confirm_s``. Both levels adapt to the flight
noise (noise.py: max(level, k * robust SD)); where the noise is mostly white, edges are judged
on a short centred moving average; where the flight rings, touchdown is the foot of the final
rise, within the limit the rise through 2 edge sets (edges.py; liftoff mirrored).

Flight: the baseline of a contact is the mean of the flight before it, at least ``guard_s``
from either edge; within a flight, an exponential moving average (``baseline_tau_s``). The
first ``warmup_s`` of a stream measure noise and baseline; a stream that starts above the
touchdown level starts in a contact (PARTIAL_START). Feet alternate (feet.py).

Durations are compared in integer ns (stamps rounded once), so CSV seconds, bag nanoseconds and
live header stamps give the same stances. Bad samples are never silently used: non-finite ones,
those beyond +-``max_abs_N`` and stamps that do not increase are dropped and counted; a gap of
up to ``max_gap_samples`` inside a contact is interpolated and flagged, a longer one aborts the
contact unless the force had fallen to the liftoff edge before it (the contact then ends at
that edge); a contact shorter than ``min_contact_s`` or longer than ``max_contact_s`` is rejected
and counted. ``on_tentative`` sees each stance when its force reaches the edge, before the
liftoff is confirmed (what is emitted, if nothing changes meanwhile: a fit may start early).
"""
from __future__ import annotations

from bisect import bisect_right
from collections import Counter
from collections import deque
from dataclasses import dataclass
from dataclasses import field
import math
from typing import Callable

import numpy as np

from grf_modal.median import median
from grf_modal.segment.bulk import BLOCK_SAMPLES
from grf_modal.segment.bulk import Block
from grf_modal.segment.bulk import extend_loaded
from grf_modal.segment.config import SegmenterConfig
from grf_modal.segment.contact import Contact
from grf_modal.segment.edges import crossing
from grf_modal.segment.edges import edge_limit
from grf_modal.segment.edges import moving_mean
from grf_modal.segment.feet import FootChain
from grf_modal.segment.noise import NOISE_EVERY
from grf_modal.segment.noise import Recent
from grf_modal.segment.noise import edge_half_width
from grf_modal.segment.noise import robust_sd
from grf_modal.segment.stance import DRIFT
from grf_modal.segment.stance import GAP_REPAIRED
from grf_modal.segment.stance import NAN_DROPPED
from grf_modal.segment.stance import OUT_OF_RANGE
from grf_modal.segment.stance import PARTIAL
from grf_modal.segment.stance import PARTIAL_END
from grf_modal.segment.stance import PARTIAL_START
from grf_modal.segment.stance import RINGING
from grf_modal.segment.stance import SATURATED
from grf_modal.segment.stance import Stance
from grf_modal.stamps import NS
from grf_modal.stamps import to_ns


@dataclass
class StanceSegmenter:
    """Feed samples (stamp, force N) in order; completed stances come back from feed()."""

    config: SegmenterConfig = field(default_factory=SegmenterConfig)
    rate_hz: float = 0.0              # nominal rate; 0 = estimated from the stream
    on_tentative: Callable[[Stance], None] | None = field(default=None, compare=False)

    def __post_init__(self):
        self.counters: Counter = Counter()
        self.reconfigure(self.config)
        self.reset()

    def reconfigure(self, config: SegmenterConfig) -> None:
        """Apply new settings to the next samples; the stream state is kept."""
        self.config = config.validate()
        self._td, self._lo, self._edge = config.levels_N()
        self._set_levels()
        self._alpha_at = (None, 0.0)
        c = config
        self._ns = {name: to_ns(getattr(c, name)) for name in (
            'max_smooth_s', 'warmup_s', 'min_contact_s', 'max_contact_s', 'min_flight_s',
            'liftoff_confirm_s', 'guard_s', 'pretrigger_s', 'restart_jump_s')}

    def reset(self) -> None:
        """Forget the stream (keeps counters): the next samples start a new stream."""
        self._history: deque = deque()
        self._contact: Contact | None = None
        self._baseline = self.config.initial_baseline_N
        self._pending: deque = deque()
        self._warm: list | None = []
        self._deviations = Recent(self.config.noise_window, slack=NOISE_EVERY)
        self._noise_due = -1           # deviations in the re-estimate due, -1: none due
        self._noise = math.nan
        self._white = math.nan         # its white (sample-to-sample) part
        self._set_levels()
        self._n_flight = 0             # flight samples seen
        self._flight: list = []        # baseline samples of the current flight
        self._last_stamp = -(1 << 62)
        self._last_liftoff = -(1 << 62)
        self._last_offset: float | None = None
        self._need_flight = False      # after an aborted contact: re-arm only in a flight
        self._dts: deque = deque(maxlen=50)
        self._period_cache = 0
        self._n = 0
        self._index = getattr(self, '_index', 0)
        self._feet = FootChain()

    @property
    def baseline_N(self) -> float:
        """Current baseline (plate offset) estimate (N)."""
        return self._baseline

    @property
    def flight_noise_N(self) -> float:
        """Robust SD of the recent flight samples around the baseline (N); NaN until known."""
        self._settle_noise()
        return self._noise

    @property
    def in_contact(self) -> bool:
        return self._contact is not None

    def _period(self) -> int:
        """Return the sample period (ns): rate_hz's, else the median of the last 50 intervals."""
        if self.rate_hz > 0:
            return to_ns(1.0 / self.rate_hz)
        if self._n % 64 == 1 or not self._period_cache:
            self._period_cache = int(median(np.array(self._dts))) \
                if self._dts else 0
        return self._period_cache

    def feed(self, stamps_s, fz_N) -> list[Stance]:
        """Process samples (stamps in s) in order; return the stances completed by them."""
        stamps = np.asarray(stamps_s, dtype=float).ravel()
        finite = np.isfinite(stamps)
        ns = np.zeros(stamps.size, dtype=np.int64)
        ns[finite] = np.rint(stamps[finite] * NS).astype(np.int64)
        return self._feed(ns, finite, np.asarray(fz_N, dtype=float).ravel())

    def feed_ns(self, stamps_ns, fz_N) -> list[Stance]:
        """Process samples (integer stamps in ns) in order; return the completed stances."""
        ns = np.asarray(stamps_ns, dtype=np.int64).ravel()
        return self._feed(ns, np.ones(ns.size, bool), np.asarray(fz_N, dtype=float).ravel())

    def _feed(self, ns, finite, f) -> list[Stance]:
        out = []
        for start in range(0, ns.size, BLOCK_SAMPLES):      # its lists stay small
            part = slice(start, start + BLOCK_SAMPLES)
            block = Block(ns[part], finite[part], f[part], self.config)
            stamps, values = block.stamps, block.values
            i, n = 0, len(stamps)
            while i < n:
                j = self._run(block, i)
                if j > i:
                    i = j
                    continue
                stance = self._step(stamps[i] if block.finite[i] else None, values[i])
                if stance is not None:
                    out.append(stance)
                i += 1
        return out

    def _run(self, block, i) -> int:
        """Take samples i.. that need no check and no decision in one run; the next index.

        None of _step's checks (valid, in order, no gap, the period not due for re-estimation)
        and no decision (a flight below the touchdown level; a loaded contact above the liftoff
        level and not too long): bit for bit as _step would take them one by one.
        """
        c = self._contact
        if self._warm is not None or c is not None and not (
                c.loaded and not c.below and c.end < 0 and c.low < 0
                and len(c.smooth) + c.half == len(c.t)):
            return i
        if self.rate_hz > 0:
            period, stop = self._period(), len(block.stamps)
        else:
            period, stop = self._period_cache, min(len(block.stamps), i + (-self._n) % 64)
        if stop <= i or period <= 0:
            return i
        stamps = block.stamps
        dt = stamps[i] - self._last_stamp
        if not (block.valid[i] and 0 < dt and 2 * dt <= 3 * period):
            return i
        end = block.admissible_end(i, stop, period)
        if c is None:
            m = self._in_flight(stamps[i:end], block.values[i:end], period)
        else:
            end = bisect_right(stamps, c.t[0] + self._ns['max_contact_s'], i, end)
            m = extend_loaded(c, block, i, end)
        if m:
            j = i + m
            saturated = block.saturated(i, j)
            if saturated:
                self.counters['saturated_samples'] += saturated
            self.counters['samples'] += m
            self._n += m
            if m <= 50:                    # the last 50 intervals: dt, then those in the run
                self._dts.append(dt)
                self._dts.extend(block.dt[i:j - 1])
            else:
                self._dts.extend(block.dt[j - 51:j - 1])
            self._last_stamp = stamps[j - 1]
        return i + m

    def push_ns(self, stamp_ns: int, fz_N: float) -> Stance | None:
        """Process one sample; the stance it completes, if any (the streaming hot path)."""
        return self._step(stamp_ns, fz_N)

    def flush(self) -> list[Stance]:
        """End of stream: return an open contact flagged PARTIAL_END (never fitted as whole)."""
        c = self._contact
        self._contact = None
        if self._warm:
            warm, self._warm = self._warm, None
            self._start_stream(warm)
            c, self._contact = self._contact, None
        if c is None or len(c.t) < 2:
            return []
        return [self._emit(c, c.flags | PARTIAL_END, len(c.t) - 1)]

    def _step(self, stamp: int | None, f: float) -> Stance | None:
        cfg = self.config
        if stamp is None or not math.isfinite(f):
            self.counters['rejected_non_finite'] += 1
            if self._contact is not None:
                self._contact.flags |= NAN_DROPPED
            return None
        if abs(f) > cfg.max_abs_N:
            self.counters['rejected_out_of_range'] += 1
            if self._contact is not None:
                self._contact.flags |= OUT_OF_RANGE
            return None
        if stamp <= self._last_stamp:
            if self._last_stamp - stamp > self._ns['restart_jump_s']:
                return self._restart(stamp, f)
            self.counters['rejected_duplicate_stamp' if stamp == self._last_stamp
                          else 'rejected_out_of_order'] += 1
            return None
        dt = stamp - self._last_stamp
        first = self._n == 0
        self._last_stamp = stamp
        self._n += 1
        self.counters['samples'] += 1
        if not first:
            self._dts.append(dt)
        period = self._period()
        gap = not first and period > 0 and 2 * dt > 3 * period
        if gap:
            self.counters['gaps'] += 1
            self._history.clear()
            self._feet.reset()
        if f >= cfg.saturation_N:
            self.counters['saturated_samples'] += 1
        if self._warm is not None:
            return self._warm_up(stamp, f)
        c = self._contact
        if c is not None:
            return self._in_contact(c, stamp, f, dt, period, gap)
        if not self._in_flight((stamp,), (f,), period):
            self._touchdown(stamp, f)
        return None

    def _warm_up(self, stamp, f):
        """Collect the first warmup_s, then judge: loaded (a partial contact) or a flight."""
        w = self._warm
        w.append((stamp, f))
        if stamp - w[0][0] < self._ns['warmup_s'] or len(w) < 8:
            return None
        self._warm = None
        self._start_stream(w)
        return None

    def _start_stream(self, samples):
        values = np.array([v for _, v in samples])
        med = float(np.median(values))
        if med - self._baseline > self._td:
            self._open_contact(samples, len(samples) - 1, partial=True)
            return
        self._baseline = med
        for v in (values - med).tolist():
            self._deviations.append(v)
        self._update_noise()
        period = self._period()
        for stamp, v in samples:
            if self._contact is None:
                if not self._in_flight((stamp,), (v,), period):
                    self._touchdown(stamp, v)
            else:
                self._contact.t.append(stamp)
                self._contact.f.append(v)

    def _restart(self, stamp, f) -> Stance | None:
        """Start again after the stamps jumped back; the open contact is closed as partial."""
        self.counters['stream_restarts'] += 1
        open_contact = self.flush()
        self.reset()
        done = self._step(stamp, f)
        return open_contact[0] if open_contact else done

    def _alpha(self, period: int) -> float:
        """Return the flight baseline's moving-average weight of one sample at period (ns)."""
        if period != self._alpha_at[0]:
            self._alpha_at = (period, 1.0 - math.exp(
                -period / (self.config.baseline_tau_s * NS)))
        return self._alpha_at[1]

    def _settle_noise(self) -> None:
        """Make the noise re-estimate that is due, if any.

        Due every NOISE_EVERY flight samples, it is made only where its value is used (a level
        reached, a contact opening, a reader): the same values, ~6x fewer medians.
        """
        if self._noise_due >= 0:
            self._update_noise(self._noise_due)

    def _update_noise(self, upto: int | None = None):
        """Estimate the noise and its white part from the first upto deviations' last ones."""
        self._noise_due = -1
        d = self._deviations.values(upto)
        if d.size >= 8:
            self._noise, self._white = robust_sd(d)
            self._set_levels()

    def _set_levels(self) -> None:
        """Set self._levels, the (touchdown, liftoff) levels (N) at the current flight noise."""
        noise, cfg = getattr(self, '_noise', math.nan), self.config
        if not cfg.adapt_to_noise or math.isnan(noise):
            self._levels = (self._td, self._lo)
        else:
            self._levels = (max(self._td, cfg.noise_k_touchdown * noise),
                            max(self._lo, cfg.noise_k_liftoff * noise))

    def _half_width(self) -> tuple[int, bool]:
        """(half width of the edge moving average in samples, ringing) at the current noise."""
        if math.isnan(self._noise):
            return 0, False                # before the period is looked up (it may update)
        period = self._period()
        max_half = int(self._ns['max_smooth_s'] // (2 * period)) if period > 0 else 0
        return edge_half_width(self._noise, self._white, max_half, self._edge)

    def _in_flight(self, stamps, values, period) -> int:
        """Take flight samples (stamps ns, forces N) up to one above the touchdown level.

        Each enters the pretrigger history and, once guard_s old, the baseline and noise.
        Returns how many were taken: all, or those before the one that opens a contact.
        """
        h, p, ns = self._history, self._pending, self._ns
        guard, min_flight = ns['guard_s'], ns['min_flight_s']
        settled = self._last_liftoff + guard
        earliest = self._last_liftoff + min_flight        # of a touchdown
        alpha = self._alpha(period)
        td_level, lo_level = self._levels
        b, n_flight, need = self._baseline, self._n_flight, self._need_flight
        deviations, flight = self._deviations, self._flight
        taken = len(stamps)
        for k, (stamp, f) in enumerate(zip(stamps, values)):
            above = f - b
            if self._noise_due >= 0 and (above > self._td or need and above >= self._lo):
                self._settle_noise()       # the levels can be above the configured ones
                td_level, lo_level = self._levels
            if need:                       # after an aborted contact: wait for a flight
                h.append((stamp, f))
                need = above >= lo_level
                continue
            if above > td_level and stamp >= earliest:
                taken = k
                break
            h.append((stamp, f))
            # Samples enter the baseline once guard_s old, so the start of a rise never does.
            p.append((stamp, f))
            due = stamp - guard
            while p and p[0][0] <= due:
                s, v = p.popleft()
                if s >= settled:
                    deviations.append(v - b)
                    flight.append(v)
                    n_flight += 1
                    if n_flight % NOISE_EVERY == 0:
                        self._noise_due = deviations.n
                    b += alpha * (v - b)
        self._baseline, self._n_flight, self._need_flight = b, n_flight, need
        if h:                              # trimmed once: the same samples as at each one
            self._trim_history()
        return taken

    def _trim_history(self):
        """Drop the history older than pretrigger_s before its last sample."""
        h = self._history
        oldest = h[-1][0] - self._ns['pretrigger_s']
        while h[0][0] < oldest:
            h.popleft()

    def _touchdown(self, stamp, f):
        """Open the contact that the flight sample (stamp ns, force N) starts."""
        self._history.append((stamp, f))
        self._trim_history()
        h = self._history
        self._open_contact(list(h), len(h) - 1, partial=False)

    def _open_contact(self, h, trigger, partial):
        """Open a contact at sample `trigger` of history h; touchdown: the edge crossing before."""
        cfg = self.config
        self._settle_noise()
        if len(self._flight) >= 16:        # the whole flight's mean
            self._baseline = float(np.mean(self._flight))
        b = self._baseline
        half, ringing = self._half_width()
        td_level, lo_level = self._levels
        f = [v for _, v in h]
        k, top = trigger, 2 * self._edge
        now = moving_mean(f, k, half) - b
        limit = -math.inf
        while k > 0:
            before = moving_mean(f, k - 1, half) - b
            if before <= top < now and math.isinf(limit):
                limit = edge_limit(h[k - 1][0], h[k][0], before, now, self._edge, -1)
            if before <= self._edge or (now <= top and before >= now):
                break                      # the crossing, or the foot of the final rise
            k, now = k - 1, before
        if k > 0 and before <= self._edge:
            touchdown_ns = crossing(h[k - 1][0], h[k][0], before, now, self._edge)
        else:
            touchdown_ns = float(h[k][0])
        if touchdown_ns < limit:           # ringing before the rise: not part of the contact
            touchdown_ns = limit
            while h[k][0] < limit:
                k += 1
        start = k - 1 if k > 0 and h[k][0] > touchdown_ns else k
        flags = PARTIAL_START if partial or k == 0 else 0
        if ringing:
            flags |= RINGING
        if (self._last_offset is not None
                and abs(b - self._last_offset) > cfg.drift_warn_N):
            flags |= DRIFT
        c = Contact(t=[s for s, _ in h[start:]], f=f[start:], offset=b, flags=flags,
                    half=half, td_level=td_level, lo_level=lo_level, noise=self._noise,
                    touchdown_ns=touchdown_ns)
        self._contact = c
        self._history.clear()
        self._pending.clear()

    def _in_contact(self, c, stamp, f, dt, period, gap):
        cfg = self.config
        if gap:
            missing = int(round(dt / period)) - 1
            if missing > cfg.max_gap_samples:
                return self._gap_after(c, stamp, f, period)
            t0, f0 = c.t[-1], c.f[-1]
            for k in range(1, missing + 1):
                c.t.append(t0 + (k * dt) // (missing + 1))
                c.f.append(f0 + (f - f0) * k / (missing + 1))
            c.flags |= GAP_REPAIRED
        c.t.append(stamp)
        c.f.append(f)
        if f >= cfg.saturation_N:
            c.flags |= SATURATED
        if stamp - c.t[0] > self._ns['max_contact_s']:
            self.counters['rejected_long_contact'] += 1
            self._abort(stamp)
            return None
        stance = None
        while stance is None and len(c.smooth) + c.half < len(c.t):
            stance = self._judge(c, len(c.smooth))
        return stance

    def _judge(self, c, j):
        """Advance the contact's state with the moving average at sample j."""
        ended = c.end >= 0
        above = moving_mean(c.f, j, c.half) - c.offset
        c.smooth.append(above)
        if above > c.td_level:
            c.below, c.loaded = False, True
        elif above < c.lo_level and c.loaded:
            c.below = True
        if above > c.lo_level:
            c.end = c.low = -1             # the force came back: a dip, not a liftoff
            c.limit_ns = math.inf
        elif c.low < 0:
            c.low = j
        if c.end < 0 and c.low < 0 and not c.below:
            return None                    # loaded (the common case): nothing below to judge
        if c.end < 0 and c.below and j > 1:
            before = c.smooth[j - 1]
            if before > 2 * self._edge >= above:
                c.limit_ns = edge_limit(c.t[j - 1], c.t[j], before, above, self._edge, +1)
            if above <= self._edge:
                c.end = j
            elif c.t[j] >= c.limit_ns:
                c.end, c.end_at_minimum = j, True        # ringing after the fall
                c.liftoff_ns = c.limit_ns
            elif before <= 2 * self._edge and above >= before and c.smooth[j - 2] > before:
                c.end, c.end_at_minimum = j - 1, True    # the foot of the final fall
                c.liftoff_ns = float(c.t[j - 1])
        if c.end < 0 and c.low >= 0 and c.t[j] - c.t[c.low] >= self._ns['min_flight_s']:
            self._baseline = c.step_baseline(self._edge)     # a flight short of the old
            self.counters['baseline_step_in_contact'] += 1    # baseline
        if c.end >= 0 and c.t[j] - c.t[c.end] >= self._ns['liftoff_confirm_s']:
            return self._close(c)
        if c.end >= 0 and not ended and self.on_tentative is not None:
            self._tentative(c)
        return None

    def _close(self, c):
        """End the contact at its liftoff: its stance (None for one too short)."""
        self._contact = None
        self._end_flight(c.t[c.end])
        if c.t[c.end] - c.t[0] < self._ns['min_contact_s']:
            self.counters['rejected_short_contact'] += 1
            return None
        return self._emit(c, c.flags, c.end)

    def _gap_after(self, c, stamp, f, period):
        """Handle a gap too long to fill that interrupts the open contact.

        If the force had fallen to the liftoff edge before it (the samples not yet judged are
        judged on what there is, else on the raw force), the contact ends at that edge,
        counted ``liftoff_before_gap``, and the sample after the gap starts a flight or the
        next contact as after any gap; else the contact is dropped (rejected_gap_in_contact).
        """
        stance = None
        for j in range(len(c.smooth), len(c.t)):
            if self._contact is not c or c.end >= 0:
                break
            stance = self._judge(c, j)
        edge = self._edge + c.edge_shift
        if self._contact is c and c.end < 0 and not c.end_at_raw_edge(edge):
            self.counters['rejected_gap_in_contact'] += 1
            self._abort(stamp)
            return None
        self.counters['liftoff_before_gap'] += 1
        if self._contact is c:
            stance = self._close(c)
        if not self._in_flight((stamp,), (f,), period):
            self._touchdown(stamp, f)
        return stance

    def _tentative(self, c):
        """Call on_tentative with the stance c becomes if its liftoff is confirmed."""
        if c.t[c.end] - c.t[0] >= self._ns['min_contact_s']:     # (the period: this sample's)
            self.on_tentative(c.stance(self._index, c.flags, c.end, self._period(),
                                       self._next_foot(c, c.flags, peek=True), self._edge))

    def _abort(self, stamp):
        """Drop the open contact; the next touchdown waits for a flight phase."""
        self._contact = None
        self._need_flight = True
        self._end_flight(stamp)
        self._feet.reset()

    def _end_flight(self, stamp):
        self._last_liftoff = stamp
        self._history.clear()
        self._pending.clear()
        self._flight.clear()

    def _emit(self, c, flags, end) -> Stance:
        stance = c.stance(self._index, flags, end, self._period(), self._next_foot(c, flags),
                          self._edge)
        self._index += 1
        self._last_offset = c.offset
        self.counters['stances'] += 1
        for bits, name in ((PARTIAL, 'partial'), (SATURATED, 'saturated'), (RINGING, 'ringing')):
            if stance.flags & bits:
                self.counters[f'{name}_stances'] += 1
        return stance

    def _next_foot(self, c, flags, peek: bool = False) -> int:
        """Return the next stance's foot: alternating (peek: the chain kept), or configured."""
        if self.config.foot:
            return self.config.foot
        chain = self._feet.peek if peek else self._feet.next
        return chain(int(c.t[0]), bool(flags & PARTIAL))


def segment(t_s, fz_N, *, config: SegmenterConfig | None = None,
            rate_hz: float = 0.0) -> list[Stance]:
    """All stances of a whole recording, partial ones at the ends included (flagged)."""
    seg = StanceSegmenter(config or SegmenterConfig(), rate_hz=rate_hz)
    return seg.feed(t_s, fz_N) + seg.flush()

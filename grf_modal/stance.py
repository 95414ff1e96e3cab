"""Online stance segmentation of a vertical GRF stream (one class, used sample by sample by the
segmenter node and over whole arrays by the offline tools, with identical results).

State machine per sample, on the force above the tracked baseline (f - b):

* flight: b is an exponential moving average (time constant ``baseline_tau_s``) of the flight
  samples (those at least ``guard_s`` from either edge), so a drifting or stepping plate offset
  is followed from step to step. ``f - b`` rising above
  ``touchdown`` opens a contact; touchdown is refined back to the baseline crossing: the last
  sample at or below ``edge_N`` above the baseline (edge_N, default 10 N, is about one standard
  deviation of a plate's flight noise, the level at which a crossing can be told from noise),
  taken from a short pre-trigger buffer.
* contact: ``f - b`` falling below ``liftoff`` (< touchdown: hysteresis) looks for the baseline
  crossing; the first sample at or below the baseline is liftoff and the stance is emitted at
  once (low latency). A touchdown needs ``min_flight_s`` of flight since the last liftoff.
* a contact shorter than ``min_contact_s`` (a tap, a noise burst) or longer than
  ``max_contact_s`` (standing, walking double support) is rejected and counted, not emitted.

Bad samples are never silently used: NaN/inf samples, samples beyond +-``max_abs_N`` (no
plate measures them: a glitch or a wrong unit) and stamps that do not increase are dropped and
counted; a gap of up to ``max_gap_samples`` inside a contact is filled by linear
interpolation and flagged, a longer one aborts the contact (counted). Stances cut by the start or
the end of the stream carry PARTIAL_START / PARTIAL_END flags.
"""
from __future__ import annotations

from collections import Counter
from collections import deque
from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np
from numpy.typing import NDArray

from grf_modal.errors import ConfigError

# Quality flags (bit mask) of a stance.
PARTIAL_START = 1        # the stream started inside this contact
PARTIAL_END = 2          # the stream ended (or the segmenter was flushed) inside this contact
GAP_REPAIRED = 4         # missing samples were filled by linear interpolation
SATURATED = 8            # samples at or above saturation_N, or a flat-topped (clipped) peak
DRIFT = 16               # the baseline moved by more than drift_warn_N since the last stance
NAN_DROPPED = 32         # non-finite samples were dropped inside this contact
OUT_OF_RANGE = 64        # samples beyond +-max_abs_N were dropped inside this contact
FLAG_NAMES = {PARTIAL_START: 'partial_start', PARTIAL_END: 'partial_end',
              GAP_REPAIRED: 'gap_repaired', SATURATED: 'saturated', DRIFT: 'drift',
              NAN_DROPPED: 'nan_dropped', OUT_OF_RANGE: 'out_of_range_dropped'}
PARTIAL = PARTIAL_START | PARTIAL_END


def flag_names(flags: int) -> list[str]:
    """Names of the bits set in a stance's flags."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


@dataclass(frozen=True)
class SegmenterConfig:
    """Segmenter settings; forces in N (or body weights, see threshold_unit), times in s."""

    touchdown: float = 60.0           # rise above baseline that opens a contact
    liftoff: float = 30.0             # fall below this (above baseline) ends the contact
    edge_N: float = 10.0              # edges are refined to this level above the baseline
    threshold_unit: str = 'N'         # 'N' or 'BW' (multiples of body_weight_N)
    body_weight_N: float = 0.0        # needed when threshold_unit == 'BW'
    min_contact_s: float = 0.08
    max_contact_s: float = 1.0
    min_flight_s: float = 0.03
    liftoff_confirm_s: float = 0.01   # the force must stay below liftoff this long after edge
    guard_s: float = 0.015            # flight samples this close to an edge do not update b
    baseline_tau_s: float = 0.04      # time constant of the baseline's moving average
    pretrigger_s: float = 0.1         # history kept to refine touchdown back to the baseline
    max_gap_samples: int = 5
    restart_jump_s: float = 1.0       # a stamp this far back starts a new stream (a loop)
    saturation_N: float = math.inf
    max_abs_N: float = 50_000.0       # beyond any plate's range (a glitch, a wrong unit)
    drift_warn_N: float = 50.0
    initial_baseline_N: float = 0.0

    def validate(self) -> SegmenterConfig:
        """Raise ConfigError naming the first parameter that breaks its rule."""
        rules = [
            ('touchdown', self.touchdown > 0, 'must be > 0'),
            ('liftoff', 0 < self.liftoff < self.touchdown, 'must be > 0 and < touchdown'),
            ('threshold_unit', self.threshold_unit in ('N', 'BW'), "must be 'N' or 'BW'"),
            ('body_weight_N', self.threshold_unit != 'BW' or self.body_weight_N > 0,
             "must be > 0 when threshold_unit is 'BW'"),
            ('min_contact_s', self.min_contact_s > 0, 'must be > 0'),
            ('max_contact_s', self.max_contact_s > self.min_contact_s, 'must be > min_contact_s'),
            ('min_flight_s', self.min_flight_s >= 0, 'must be >= 0'),
            ('liftoff_confirm_s', 0 <= self.liftoff_confirm_s < self.min_flight_s,
             'must be >= 0 and < min_flight_s'),
            ('guard_s', self.guard_s >= self.liftoff_confirm_s, 'must be >= liftoff_confirm_s'),
            ('baseline_tau_s', self.baseline_tau_s > 0, 'must be > 0'),
            ('pretrigger_s', self.pretrigger_s > 0, 'must be > 0'),
            ('max_gap_samples', self.max_gap_samples >= 0, 'must be >= 0'),
            ('restart_jump_s', self.restart_jump_s > 0, 'must be > 0'),
            ('saturation_N', self.saturation_N > 0, 'must be > 0'),
            ('max_abs_N', self.max_abs_N > 0, 'must be > 0'),
            ('drift_warn_N', self.drift_warn_N > 0, 'must be > 0'),
        ]
        for name, ok, rule in rules:
            if not ok:
                raise ConfigError(f'{name} {rule}, got {getattr(self, name)!r}')
        if not 0 <= self.edge_N < self.thresholds_N()[1]:
            raise ConfigError(f'edge_N must be >= 0 and < liftoff (in N), got {self.edge_N!r}')
        if not math.isfinite(self.initial_baseline_N):
            raise ConfigError(f'initial_baseline_N must be finite, got {self.initial_baseline_N}')
        return self

    def thresholds_N(self) -> tuple[float, float]:
        """(touchdown, liftoff) in N."""
        scale = self.body_weight_N if self.threshold_unit == 'BW' else 1.0
        return self.touchdown * scale, self.liftoff * scale


@dataclass(frozen=True)
class Stance:
    """One contact: stamps (s, from the data), vertical force with the baseline removed (N)."""

    index: int
    t: NDArray[np.float64]
    fz: NDArray[np.float64]
    offset_N: float
    rate_hz: float
    flags: int = 0

    @property
    def touchdown_s(self) -> float:
        return float(self.t[0])

    @property
    def liftoff_s(self) -> float:
        return float(self.t[-1])

    @property
    def complete(self) -> bool:
        """False for a stance cut by the start or end of the stream."""
        return not self.flags & PARTIAL


@dataclass
class _Contact:
    t: list
    f: list
    offset: float
    flags: int
    below: bool = False
    end: int = -1                      # candidate liftoff index, -1 = none
    low: int = -1                      # first index of the current run below liftoff


@dataclass
class StanceSegmenter:
    """Feed samples (stamp s, force N) in order; completed stances come back from feed()."""

    config: SegmenterConfig = field(default_factory=SegmenterConfig)
    rate_hz: float = 0.0              # nominal rate; 0 = estimated from the stream

    def __post_init__(self):
        self.config.validate()
        self._td, self._lo = self.config.thresholds_N()
        self.counters: Counter = Counter()
        self.reset()

    def reconfigure(self, config: SegmenterConfig) -> None:
        """New settings for the next samples; the stream state is kept."""
        self.config = config.validate()
        self._td, self._lo = config.thresholds_N()

    def reset(self) -> None:
        """Forget the stream (keeps counters): the next samples start a new stream."""
        self._history: deque = deque()
        self._contact: _Contact | None = None
        self._baseline = self.config.initial_baseline_N
        self._pending: deque = deque()
        self._last_stamp = -math.inf
        self._last_liftoff = -math.inf
        self._last_offset: float | None = None
        self._first = True
        self._need_flight = False      # after an aborted contact: re-arm only in a flight
        self._dts: deque = deque(maxlen=50)
        self._period_cache: float | None = None
        self._index = 0

    @property
    def baseline_N(self) -> float:
        """Current baseline (plate offset) estimate (N)."""
        return self._baseline

    @property
    def in_contact(self) -> bool:
        return self._contact is not None

    def _period(self) -> float:
        """Nominal sample period (s): from rate_hz, else the median of recent intervals
        (re-estimated every 64 samples)."""
        if self.rate_hz > 0:
            return 1.0 / self.rate_hz
        if self._period_cache is None or self.counters['samples'] % 64 == 0:
            self._period_cache = float(np.median(self._dts)) if self._dts else 0.0
        return self._period_cache

    def feed(self, stamps_s, fz_N) -> list[Stance]:
        """Process samples in stamp order; return the stances completed by them."""
        out: list[Stance] = []
        for stamp, f in zip(np.asarray(stamps_s, dtype=float).ravel(),
                            np.asarray(fz_N, dtype=float).ravel()):
            stance = self._step(float(stamp), float(f))
            if stance is not None:
                out.append(stance)
        return out

    def push(self, stamp_s: float, fz_N: float) -> Stance | None:
        """Process one sample; the stance it completes, if any (the streaming hot path)."""
        return self._step(stamp_s, fz_N)

    def flush(self) -> list[Stance]:
        """End of stream: return an open contact flagged PARTIAL_END (never fitted as whole)."""
        c = self._contact
        self._contact = None
        if c is None or len(c.t) < 2:
            return []
        return [self._emit(c, c.flags | PARTIAL_END)]

    def _step(self, stamp: float, f: float) -> Stance | None:
        cfg = self.config
        if not (math.isfinite(stamp) and math.isfinite(f)):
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
            if self._last_stamp - stamp > cfg.restart_jump_s:
                return self._restart(stamp, f)
            self.counters['rejected_duplicate_stamp' if stamp == self._last_stamp
                          else 'rejected_out_of_order'] += 1
            return None
        dt = stamp - self._last_stamp
        self._last_stamp = stamp
        self.counters['samples'] += 1
        period = self._period()
        gap = period > 0 and dt > 1.5 * period
        if gap:
            self.counters['gaps'] += 1
            self._history.clear()
        if math.isfinite(dt):
            self._dts.append(dt)           # a median over 50: gaps do not move it, a new rate does
        first, self._first = self._first, False
        if f >= cfg.saturation_N:
            self.counters['saturated_samples'] += 1
        c = self._contact
        if c is not None:
            return self._in_contact(c, stamp, f, dt, period, gap)
        self._in_flight(stamp, f, first)
        return None

    def _restart(self, stamp, f) -> Stance | None:
        """The stamps jumped back (a looped replay, a restarted player): close the open
        contact as partial, forget the stream, start again with this sample."""
        self.counters['stream_restarts'] += 1
        open_contact = self.flush()
        index = self._index
        self.reset()
        self._index = index
        done = self._step(stamp, f)
        return open_contact[0] if open_contact else done

    def _in_flight(self, stamp, f, first):
        cfg = self.config
        h = self._history
        h.append((stamp, f))
        while h[0][0] < stamp - cfg.pretrigger_s:
            h.popleft()
        above = f - self._baseline
        if self._need_flight:
            self._need_flight = above >= self._lo
            return
        if above > self._td and (first or stamp - self._last_liftoff >= cfg.min_flight_s):
            self._open_contact(first)
            return
        # Samples enter the baseline once guard_s old, so the start of a rise never does.
        p = self._pending
        p.append((stamp, f))
        while p and p[0][0] <= stamp - cfg.guard_s:
            s, v = p.popleft()
            if s >= self._last_liftoff + cfg.guard_s:
                alpha = 1.0 - math.exp(-self._period() / cfg.baseline_tau_s)
                self._baseline += alpha * (v - self._baseline)

    def _open_contact(self, partial):
        cfg = self.config
        h = list(self._history)
        start = len(h) - 1
        while start > 0 and h[start - 1][1] - self._baseline > cfg.edge_N:
            start -= 1
        if start > 0:
            start -= 1              # the baseline crossing itself is the touchdown sample
        else:
            partial = partial or len(h) == 1
        flags = PARTIAL_START if partial else 0
        if (self._last_offset is not None
                and abs(self._baseline - self._last_offset) > cfg.drift_warn_N):
            flags |= DRIFT
        pts = h[start:]
        self._contact = _Contact(t=[p[0] for p in pts], f=[p[1] for p in pts],
                                 offset=self._baseline, flags=flags)
        self._history.clear()
        self._pending.clear()

    def _in_contact(self, c, stamp, f, dt, period, gap):
        cfg = self.config
        if gap:
            missing = int(round(dt / period)) - 1
            if missing > cfg.max_gap_samples:
                self.counters['rejected_gap_in_contact'] += 1
                self._abort(stamp)
                return None
            t0, f0 = c.t[-1], c.f[-1]
            for k in range(1, missing + 1):
                c.t.append(t0 + k * dt / (missing + 1))
                c.f.append(f0 + (f - f0) * k / (missing + 1))
            c.flags |= GAP_REPAIRED
        c.t.append(stamp)
        c.f.append(f)
        if f >= cfg.saturation_N:
            c.flags |= SATURATED
        above = f - c.offset
        if stamp - c.t[0] > cfg.max_contact_s:
            self.counters['rejected_long_contact'] += 1
            self._abort(stamp)
            return None
        if above < self._lo:
            c.below = True
        elif above > self._td:
            c.below = False
        if above > self._lo:
            c.end = c.low = -1             # the force came back: a dip, not a liftoff
        elif c.low < 0:
            c.low = len(c.t) - 1
        if c.end < 0 and c.below and above <= cfg.edge_N:
            c.end = len(c.t) - 1
        if c.end < 0 and c.low >= 0 and stamp - c.t[c.low] >= cfg.min_flight_s:
            self._baseline_stepped(c)      # a flight that never reaches the old baseline
        if c.end >= 0 and stamp - c.t[c.end] >= cfg.liftoff_confirm_s:
            self._contact = None
            self._end_flight(c.t[c.end])
            del c.t[c.end + 1:], c.f[c.end + 1:]
            if c.t[-1] - c.t[0] < cfg.min_contact_s:
                self.counters['rejected_short_contact'] += 1
                return None
            return self._emit(c, c.flags)
        return None

    def _baseline_stepped(self, c):
        """The force has stayed below liftoff for min_flight_s without reaching the old
        baseline: the plate offset stepped during the contact (a reconnected plate). The new
        baseline is the median of the later half of that run; liftoff is refined to it."""
        run = np.asarray(c.f[c.low:])
        new = float(np.median(run[run.size // 2:]))
        at_edge = np.flatnonzero(run - new <= self.config.edge_N)
        c.end = c.low + int(at_edge[0]) if at_edge.size else c.low
        c.flags |= DRIFT
        self.counters['baseline_step_in_contact'] += 1
        self._baseline = new

    def _abort(self, stamp):
        """Drop the open contact; the next touchdown waits for a flight phase."""
        self._contact = None
        self._need_flight = True
        self._end_flight(stamp)

    def _end_flight(self, stamp):
        self._last_liftoff = stamp
        self._history.clear()
        self._pending.clear()

    def _emit(self, c, flags) -> Stance:
        period = self._period()
        t = np.array(c.t)
        f = np.array(c.f)
        if _flat_topped(f):
            flags |= SATURATED
        stance = Stance(index=self._index, t=t, fz=f - c.offset, offset_N=c.offset,
                        rate_hz=1.0 / period if period > 0 else float('nan'), flags=flags)
        self._index += 1
        self._last_offset = c.offset
        self.counters['stances'] += 1
        if flags & PARTIAL:
            self.counters['partial_stances'] += 1
        if flags & SATURATED:
            self.counters['saturated_stances'] += 1
        return stance


FLAT_TOP_SAMPLES = 5


def _flat_topped(f) -> bool:
    """A clipped amplifier: FLAT_TOP_SAMPLES or more consecutive samples exactly at the maximum
    (real, unfiltered force never repeats its peak value to the last bit that often)."""
    at_max = f == f.max()
    if np.count_nonzero(at_max) < FLAT_TOP_SAMPLES:
        return False
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, at_max.astype(np.int8), 0])))[::2]
    return bool(runs.size and runs.max() >= FLAT_TOP_SAMPLES)


def segment(t_s, fz_N, *, config: SegmenterConfig | None = None,
            rate_hz: float = 0.0) -> list[Stance]:
    """All stances of a whole recording, partial ones at the ends included (flagged)."""
    seg = StanceSegmenter(config or SegmenterConfig(), rate_hz=rate_hz)
    return seg.feed(t_s, fz_N) + seg.flush()

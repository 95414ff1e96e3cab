"""Online stance segmentation of a vertical GRF stream (one class, used sample by sample by the
segmenter node and over whole arrays by the offline tools, with identical results).

Events are defined by a force level. Touchdown and liftoff are the instants where the force
crosses ``edge`` (default 20 N, the common running convention) above the local flight
baseline, linearly interpolated between the two samples around the crossing. A window holds
the samples from the last one at or below the edge before touchdown to the first one at or
below it after liftoff, both included, so every sample strictly inside the contact is in it.

Detection is separate from the event: a contact opens when the force rises above the
touchdown level and is closed once it has fallen below the liftoff level, reached the edge and
stayed below the liftoff level for ``liftoff_confirm_s``. Both levels adapt to the plate: the
segmenter keeps a robust SD of the flight samples around the baseline (1.4826 MAD of the last
``noise_window`` of them), ``flight_noise_N``, and uses max(configured level, k * noise) with
k = ``noise_k_touchdown`` (6) and ``noise_k_liftoff`` (4): white noise crosses 6 SD about once
in 10^9 samples. Where the noise is above a quarter of the edge level, edges are found on a
centred moving average of w samples, the fewest that bring it below a quarter of the edge, and
never spanning more than ``max_smooth_s`` (5 ms), and only where the noise is mostly white
(a moving average does not shrink a belt's 20-60 Hz ringing). A flight whose noise stays above
three quarters of the edge level even so (for 20 N: half the 10-40 N band) is flagged RINGING.
Where the flight rings, the crossing of the edge before the final rise (after the final fall)
may lie in the ringing: touchdown is then the foot of the final rise (the last local minimum
below 2 edge), and never earlier than the crossing of 2 edge minus twice the time the rise's
slope there takes to fall to the edge (liftoff: alike, mirrored).

Flight: the baseline b of a contact is the mean of the samples of the flight before it that
lie at least ``guard_s`` from either edge (over a whole flight, the mean of a belt's 20-60 Hz
ringing is near zero; a shorter moving average is not), so a drifting or stepping offset is
followed from step to step. Within a flight, and where a flight has fewer than 16 such samples,
b is their exponential moving average (time constant ``baseline_tau_s``). The first
``warmup_s`` of a stream measure the noise and baseline before any contact can open; a stream
that starts above the touchdown level starts in a contact (flagged PARTIAL_START).

Every duration is compared in integer nanoseconds (stamps are rounded once, to the nearest ns),
so CSV seconds, bag nanoseconds and live header stamps give the same stances.

Feet: consecutive stances alternate feet (``foot`` 1, 2, 1, ...). The chain is kept across a
flight that spans a whole number of step periods (a missed stance) and starts again at 1 after
a gap, an aborted contact or a restart; partial stances carry foot 0 (unknown).

Bad samples are never silently used: NaN/inf samples, samples beyond +-``max_abs_N`` and stamps
that do not increase are dropped and counted; a gap of up to ``max_gap_samples`` inside a
contact is filled by linear interpolation and flagged, a longer one aborts the contact
(counted). A contact shorter than ``min_contact_s`` (a tap) or longer than ``max_contact_s``
(standing, walking double support) is rejected and counted, not emitted.
"""
from __future__ import annotations

from bisect import bisect_left
from bisect import bisect_right
from collections import Counter
from collections import deque
from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np
from numpy.typing import NDArray

from grf_modal.errors import ConfigError
from grf_modal.median import mad
from grf_modal.median import median
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.stamps import NS
from grf_modal.stamps import to_ns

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
MAD_TO_SD = 1.4826
NOISE_EVERY = 16         # flight samples between re-estimates of the flight noise
BLOCK_SAMPLES = 1 << 14  # feed() takes arrays this long at a time (as Python lists: ~2 MB)


def flag_names(flags: int) -> list[str]:
    """Names of the bits set in a stance's flags."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


@dataclass(frozen=True)
class SegmenterConfig:
    """Segmenter settings; forces in N (or body weights, see threshold_unit), times in s."""

    touchdown: float = param(60.0, 'rise above the baseline that opens a contact', 'N, or BW',
                             gt=0)
    liftoff: float = param(30.0, 'fall below this above the baseline ends a contact; '
                           '< touchdown', 'N, or BW', gt=0)
    edge: float = param(20.0, 'touchdown and liftoff are the crossings of this level above '
                        'the baseline; < liftoff', 'N, or BW', gt=0)
    threshold_unit: str = param('N', 'thresholds in N, or in multiples of body_weight_N',
                                choices=('N', 'BW'))
    body_weight_N: float = param(0.0, "body weight for BW thresholds (> 0 with 'BW')", 'N',
                                 min=0)
    adapt_to_noise: bool = param(True, 'levels become max(level, k * flight noise SD)')
    noise_k_touchdown: float = param(6.0, 'k of the touchdown level; > noise_k_liftoff',
                                     'flight noise SDs', gt=0)
    noise_k_liftoff: float = param(4.0, 'k of the liftoff level', 'flight noise SDs', gt=0)
    noise_window: int = param(256, 'flight samples in the robust noise estimate', 'samples',
                              min=16)
    max_smooth_s: float = param(0.005, 'longest span of the moving average edges use on '
                                'white noise', 's', min=0)
    warmup_s: float = param(0.02, 'stream start measured (baseline, noise) before a contact '
                            'can open', 's', min=0)
    min_contact_s: float = param(0.08, 'shorter contacts are rejected as taps', 's', gt=0)
    max_contact_s: float = param(1.0, 'longer contacts are rejected (standing, walking); '
                                 '> min_contact_s', 's', gt=0)
    min_flight_s: float = param(0.03, 'a touchdown needs this much flight since the last '
                                'liftoff', 's', min=0)
    liftoff_confirm_s: float = param(0.005, 'the force must stay below liftoff this long '
                                     'after the edge; < min_flight_s', 's', min=0)
    guard_s: float = param(0.015, 'flight samples this close to an edge do not update the '
                           'baseline; >= liftoff_confirm_s', 's', min=0)
    baseline_tau_s: float = param(0.04, 'time constant of the flight baseline average', 's',
                                  gt=0)
    pretrigger_s: float = param(0.1, 'history kept to refine a touchdown back to the '
                                'baseline', 's', gt=0)
    max_gap_samples: int = param(5, 'longest gap inside a contact that is interpolated',
                                 'samples', min=0)
    restart_jump_s: float = param(1.0, 'a stamp this far back restarts the stream, e.g. a '
                                  'looped bag', 's', gt=0)
    saturation_N: float = param(math.inf, 'samples at or above this are flagged saturated',
                                'N', gt=0)
    max_abs_N: float = param(50_000.0, 'samples beyond +-this are dropped as impossible (a '
                             "glitch, a wrong unit: beyond any plate's range)", 'N', gt=0)
    drift_warn_N: float = param(50.0, 'baseline change between stances that flags drift',
                                'N', gt=0)
    initial_baseline_N: float = param(0.0, 'offset assumed to judge whether the stream '
                                      'starts loaded', 'N')
    foot: int = param(0, '0: feet by alternation; 1 or 2: every stance is this foot (a '
                      'plate or belt under one foot)', choices=(0, 1, 2))

    def validate(self) -> SegmenterConfig:
        """Raise ConfigError naming the first parameter that breaks its rule."""
        check(self)
        rules = [
            ('liftoff', self.liftoff < self.touchdown, 'must be > 0 and < touchdown'),
            ('edge', self.edge < self.liftoff, 'must be > 0 and < liftoff'),
            ('body_weight_N', self.threshold_unit != 'BW' or self.body_weight_N > 0,
             "must be > 0 when threshold_unit is 'BW'"),
            ('noise_k_touchdown', self.noise_k_touchdown > self.noise_k_liftoff,
             'must be > noise_k_liftoff'),
            ('max_contact_s', self.max_contact_s > self.min_contact_s, 'must be > min_contact_s'),
            ('liftoff_confirm_s', self.liftoff_confirm_s < self.min_flight_s,
             'must be >= 0 and < min_flight_s'),
            ('guard_s', self.guard_s >= self.liftoff_confirm_s, 'must be >= liftoff_confirm_s'),
            ('initial_baseline_N', math.isfinite(self.initial_baseline_N), 'must be finite'),
        ]
        for name, ok, rule in rules:
            if not ok:
                raise ConfigError(f'{name} {rule}, got {getattr(self, name)!r}')
        return self

    def levels_N(self) -> tuple[float, float, float]:
        """(touchdown, liftoff, edge) in N."""
        scale = self.body_weight_N if self.threshold_unit == 'BW' else 1.0
        return self.touchdown * scale, self.liftoff * scale, self.edge * scale


@dataclass(frozen=True)
class Stance:
    """One contact: stamps (s, from the data) and vertical force with the baseline removed (N)
    of the window's samples; touchdown_s/liftoff_s are the interpolated edge crossings."""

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


@dataclass
class _Contact:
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


@dataclass
class StanceSegmenter:
    """Feed samples (stamp, force N) in order; completed stances come back from feed()."""

    config: SegmenterConfig = field(default_factory=SegmenterConfig)
    rate_hz: float = 0.0              # nominal rate; 0 = estimated from the stream

    def __post_init__(self):
        self.counters: Counter = Counter()
        self.reconfigure(self.config)
        self.reset()

    def reconfigure(self, config: SegmenterConfig) -> None:
        """New settings for the next samples; the stream state is kept."""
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
        self._contact: _Contact | None = None
        self._baseline = self.config.initial_baseline_N
        self._pending: deque = deque()
        self._warm: list | None = []
        self._deviations = _Recent(self.config.noise_window, slack=NOISE_EVERY)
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
        self._feet_reset()

    def _feet_reset(self):
        self._foot = 0
        self._last_td: int | None = None
        self._steps: deque = deque(maxlen=8)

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
        """Nominal sample period (ns): from rate_hz, else the median of the last 50 intervals
        (re-estimated every 64 samples; a gap does not move it, a new rate does)."""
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
            block = _Block(ns[part], finite[part], f[part], self.config)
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
        """Take the samples i.. of a feed that need none of _step's checks (valid, in order, no
        gap, the period not due for re-estimation) and no decision (a flight that stays below
        the touchdown level; a loaded contact judged above the liftoff level and not too
        long) as one run, bit for bit as _step would take them one by one; return the index
        of the first sample left to _step."""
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
            m = self._extend_loaded(c, block, i, end)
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

    def _extend_loaded(self, c, block, i, end) -> int:
        """Append the samples i..end-1 of a feed to a loaded contact up to the first whose
        moving average is not above the liftoff level; return how many were appended."""
        new = block.values[i:end]
        if c.half == 0:
            judged = [v - c.offset for v in new]
        else:
            h, first, raw = c.half, len(c.f), c.f + new
            judged = [_mean(raw, j, h) - c.offset for j in range(first - h, first - h + len(new))]
        m = next((k for k, above in enumerate(judged) if not above > c.lo_level), len(new))
        if m:
            if block.saturated(i, i + m):
                c.flags |= SATURATED
            c.t.extend(block.stamps[i:i + m])
            c.f.extend(new[:m])
            c.smooth.extend(judged[:m])
        return m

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
            self._feet_reset()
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
        """Collect the first warmup_s; then judge: loaded (a partial contact) or a flight
        (baseline = median, noise = robust SD of the samples)."""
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
        """The stamps jumped back (a looped replay, a restarted player): close the open
        contact as partial, forget the stream, start again with this sample."""
        self.counters['stream_restarts'] += 1
        open_contact = self.flush()
        self.reset()
        done = self._step(stamp, f)
        return open_contact[0] if open_contact else done

    def _alpha(self, period: int) -> float:
        """The flight baseline's moving-average weight of one sample at the period (ns;
        computed again only when the period changes)."""
        if period != self._alpha_at[0]:
            self._alpha_at = (period, 1.0 - math.exp(
                -period / (self.config.baseline_tau_s * NS)))
        return self._alpha_at[1]

    def _settle_noise(self) -> None:
        """Make the noise re-estimate that is due, if any. The flight records it every
        NOISE_EVERY samples and makes it only where its value is used (a sample reaching a
        configured level, a contact opening, a reader): the same values, ~6x fewer medians."""
        if self._noise_due >= 0:
            self._update_noise(self._noise_due)

    def _update_noise(self, upto: int | None = None):
        """Noise and its white part from the last noise_window deviations of the first upto
        (default: all); no re-estimate is due after it."""
        self._noise_due = -1
        d = self._deviations.values(upto)
        if d.size >= 8:
            self._noise = MAD_TO_SD * mad(d)
            self._white = min(self._noise,
                              MAD_TO_SD / math.sqrt(2) * mad(np.diff(d)))
            self._set_levels()

    def _set_levels(self) -> None:
        """The (touchdown, liftoff) levels (N) at the current flight noise, kept in
        self._levels until the noise or the settings change."""
        noise, cfg = getattr(self, '_noise', math.nan), self.config
        if not cfg.adapt_to_noise or math.isnan(noise):
            self._levels = (self._td, self._lo)
        else:
            self._levels = (max(self._td, cfg.noise_k_touchdown * noise),
                            max(self._lo, cfg.noise_k_liftoff * noise))

    def _half_width(self) -> tuple[int, bool]:
        """(half width of the edge moving average in samples, ringing) at the current noise."""
        noise, white = self._noise, self._white
        if math.isnan(noise):
            return 0, False
        period = self._period()
        max_half = int(self._ns['max_smooth_s'] // (2 * period)) if period > 0 else 0
        half = 0
        while (half < max_half and 2 * white ** 2 > noise ** 2
               and white / math.sqrt(2 * half + 1) > self._edge / 4):
            half += 1
        left = math.sqrt(max(0.0, noise ** 2 - white ** 2) + white ** 2 / (2 * half + 1))
        return half, left > 0.75 * self._edge

    def _in_flight(self, stamps, values, period) -> int:
        """Flight samples in order (stamps ns, forces N): each enters the pretrigger history
        and, once guard_s old, the baseline and noise. Returns how many were taken: all, or
        those before the first that rises above the touchdown level (it opens a contact)."""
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
        """A contact from history h (stamp, force) whose sample `trigger` crossed the
        touchdown level: touchdown is the last upward edge crossing before it."""
        cfg = self.config
        self._settle_noise()
        if len(self._flight) >= 16:        # the whole flight's mean
            self._baseline = float(np.mean(self._flight))
        b = self._baseline
        half, ringing = self._half_width()
        td_level, lo_level = self._levels
        f = [v for _, v in h]
        k, top = trigger, 2 * self._edge
        now = _mean(f, k, half) - b
        limit = -math.inf
        while k > 0:
            before = _mean(f, k - 1, half) - b
            if before <= top < now and math.isinf(limit):
                limit = _edge_limit(h[k - 1][0], h[k][0], before, now, self._edge, -1)
            if before <= self._edge or (now <= top and before >= now):
                break                      # the crossing, or the foot of the final rise
            k, now = k - 1, before
        if k > 0 and before <= self._edge:
            touchdown_ns = _crossing(h[k - 1][0], h[k][0], before, now, self._edge)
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
        c = _Contact(t=[s for s, _ in h[start:]], f=f[start:], offset=b, flags=flags,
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
                self.counters['rejected_gap_in_contact'] += 1
                self._abort(stamp)
                return None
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
        above = _mean(c.f, j, c.half) - c.offset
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
                c.limit_ns = _edge_limit(c.t[j - 1], c.t[j], before, above, self._edge, +1)
            if above <= self._edge:
                c.end = j
            elif c.t[j] >= c.limit_ns:
                c.end, c.end_at_minimum = j, True        # ringing after the fall
                c.liftoff_ns = c.limit_ns
            elif before <= 2 * self._edge and above >= before and c.smooth[j - 2] > before:
                c.end, c.end_at_minimum = j - 1, True    # the foot of the final fall
                c.liftoff_ns = float(c.t[j - 1])
        if c.end < 0 and c.low >= 0 and c.t[j] - c.t[c.low] >= self._ns['min_flight_s']:
            self._baseline_stepped(c)      # a flight that never reaches the old baseline
        if c.end >= 0 and c.t[j] - c.t[c.end] >= self._ns['liftoff_confirm_s']:
            self._contact = None
            self._end_flight(c.t[c.end])
            end = c.end
            if c.t[end] - c.t[0] < self._ns['min_contact_s']:
                self.counters['rejected_short_contact'] += 1
                return None
            return self._emit(c, c.flags, end)
        return None

    def _baseline_stepped(self, c):
        """The force has stayed below liftoff for min_flight_s without reaching the old
        baseline: the plate offset stepped during the contact (a reconnected plate). The new
        baseline is the median of the later half of that run; liftoff is refined to it."""
        run = np.asarray(c.f[c.low:])
        new = float(np.median(run[run.size // 2:]))
        at_edge = np.flatnonzero(run - new <= self._edge)
        c.end = max(1, c.low + int(at_edge[0]) if at_edge.size else c.low)
        c.edge_shift = new - c.offset
        c.flags |= DRIFT
        self.counters['baseline_step_in_contact'] += 1
        self._baseline = new

    def _abort(self, stamp):
        """Drop the open contact; the next touchdown waits for a flight phase."""
        self._contact = None
        self._need_flight = True
        self._end_flight(stamp)
        self._feet_reset()

    def _end_flight(self, stamp):
        self._last_liftoff = stamp
        self._history.clear()
        self._pending.clear()
        self._flight.clear()

    def _emit(self, c, flags, end) -> Stance:
        period = self._period()
        t_ns = np.array(c.t[:end + 1], dtype=np.int64)
        f = np.array(c.f[:end + 1])
        if _flat_topped(f):
            flags |= SATURATED
        if c.end_at_minimum:
            liftoff_ns = c.liftoff_ns
        elif flags & PARTIAL_END or end == 0:
            liftoff_ns = float(t_ns[-1])
        else:
            liftoff_ns = _crossing(c.t[end - 1], c.t[end], c.smooth[end - 1], c.smooth[end],
                                   self._edge + c.edge_shift)
        stance = Stance(index=self._index, t=t_ns / NS, fz=f - c.offset, offset_N=c.offset,
                        rate_hz=NS / period if period > 0 else float('nan'), flags=flags,
                        touchdown_s=c.touchdown_ns / NS, liftoff_s=liftoff_ns / NS,
                        flight_noise_N=c.noise, foot=self._next_foot(c, flags))
        self._index += 1
        self._last_offset = c.offset
        self.counters['stances'] += 1
        if flags & PARTIAL:
            self.counters['partial_stances'] += 1
        if flags & SATURATED:
            self.counters['saturated_stances'] += 1
        if flags & RINGING:
            self.counters['ringing_stances'] += 1
        return stance

    def _next_foot(self, c, flags) -> int:
        """Alternate feet; a flight spanning a whole number of step periods keeps the chain.
        A plate configured for one foot labels every stance with it."""
        if self.config.foot:
            return self.config.foot
        td = int(c.t[0])
        last, self._last_td = self._last_td, td
        if flags & PARTIAL:
            self._foot = 0
            return 0
        step = td - last if last is not None else None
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


class _Block:
    """The samples of one feed() call (stamps ns, validity, forces N) as lists, with what its
    runs look up: where a sample is dropped or out of order, where one saturates."""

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
        """The first sample after i and before stop that is dropped, out of order, or after a
        gap (more than 1.5 periods, ns), else stop; sample i itself is the caller's to check."""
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


class _Recent:
    """The last `size` floats appended, in order of arrival, in a ring buffer (a deque of
    Python floats cost ~14 us to turn into an array at every noise update) that also keeps
    the `slack` before them."""

    def __init__(self, size: int, slack: int = 0):
        self._buf = np.empty(size + slack)
        self._size, self.n = size, 0

    def append(self, value: float) -> None:
        self._buf[self.n % self._buf.size] = value
        self.n += 1

    def values(self, upto: int | None = None) -> NDArray[np.float64]:
        """The last `size` of the first `upto` (default: all) values appended, in order; upto
        may lag the number appended by at most `slack`."""
        end = self.n if upto is None else upto
        return self._buf[np.arange(max(0, end - self._size), end) % self._buf.size]


def _mean(f, j, half) -> float:
    """Centred moving average of f at j over 2*half+1 samples (fewer at the ends)."""
    if half == 0:
        return f[j]
    lo, hi = max(0, j - half), min(len(f), j + half + 1)
    return math.fsum(f[lo:hi]) / (hi - lo)


def _edge_limit(t0, t1, y0, y1, edge, direction) -> float:
    """The earliest touchdown (direction -1) or latest liftoff (+1), in ns, that the crossing
    of 2 edge between (t0, y0) and (t1, y1) allows: twice the time the local slope takes from
    2 edge to the edge, and at least one sample. Ringing of the flight beyond it is not part
    of the contact."""
    top = 2 * edge
    at = _crossing(t0, t1, y0, y1, top)
    span = max(t1 - t0, 2 * (top - edge) / abs(y1 - y0) * (t1 - t0))
    return at + direction * span


def _crossing(t0, t1, y0, y1, level) -> float:
    """Stamp (ns, float) where the segment (t0, y0)-(t1, y1) crosses level."""
    if y1 == y0:
        return float(t1)
    frac = min(1.0, max(0.0, (level - y0) / (y1 - y0)))
    return t0 + frac * (t1 - t0)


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

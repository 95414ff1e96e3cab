"""Stance segmentation: exact events on hand-made signals, bad samples, and the real file."""
import numpy as np
import pytest

from grf_modal.errors import ConfigError
from grf_modal.fit.fitting import fit_stance
from grf_modal.segment.stance import DRIFT
from grf_modal.segment.stance import GAP_REPAIRED
from grf_modal.segment.stance import OUT_OF_RANGE
from grf_modal.segment.stance import PARTIAL_END
from grf_modal.segment.stance import PARTIAL_START
from grf_modal.segment.stance import RINGING
from grf_modal.segment.stance import SATURATED
from grf_modal.segment import segment
from grf_modal.segment import SegmenterConfig
from grf_modal.segment import StanceSegmenter

RATE = 1000.0


def steps(n=4, contact=0.2, flight=0.12, peak=1500.0, offset=0.0, drift_per_s=0.0):
    """Half-sine stances separated by flights, starting and ending in flight; returns
    (t, f, touchdown indices, liftoff indices) where the edges are the last/first zero samples."""
    period = contact + flight
    t = np.arange(0.0, n * period + flight, 1.0 / RATE)
    f = np.zeros_like(t)
    tds, los = [], []
    for k in range(n):
        t0 = flight + k * period
        inside = (t > t0) & (t < t0 + contact)
        f[inside] = peak * np.sin(np.pi * (t[inside] - t0) / contact)
        idx = np.flatnonzero(inside)
        tds.append(idx[0] - 1)
        los.append(idx[-1] + 1)
    return t, f + offset + drift_per_s * t, tds, los


def crossings(k, contact=0.2, flight=0.12, peak=1500.0, level=20.0):
    """Exact times (s) at which half-sine stance k of steps() crosses level."""
    t0 = flight + k * (contact + flight)
    lag = contact / np.pi * np.arcsin(level / peak)
    return t0 + lag, t0 + contact - lag


def test_edges_are_the_interpolated_crossings_of_the_edge_level():
    """Touchdown and liftoff are where the force crosses 20 N above the baseline, interpolated
    between samples: on a half sine, linear interpolation is exact to 2e-5 s; the window runs
    from the last sample at or below 20 N to the first one after."""
    t, f, tds, los = steps()
    stances = segment(t, f)
    assert [s.complete for s in stances] == [True] * 4
    for k, (s, td, lo) in enumerate(zip(stances, tds, los)):
        assert s.touchdown_s == pytest.approx(crossings(k)[0], abs=2e-5)
        assert s.liftoff_s == pytest.approx(crossings(k)[1], abs=2e-5)
        assert s.contact_s == pytest.approx(crossings(k)[1] - crossings(k)[0], abs=4e-5)
        assert (s.t[0], s.t[-1]) == (t[td], t[lo])
        assert s.t[0] <= s.touchdown_s < s.t[1] and s.t[-2] < s.liftoff_s <= s.t[-1]


def test_feet_alternate_and_a_missed_stance_keeps_the_chain():
    """Feet alternate 1, 2, 1, ...; a stance lost in a flight (a whole step period) keeps the
    alternation by parity; a gap restarts it at 1."""
    t, f, _, _ = steps(n=8)
    assert [s.foot for s in segment(t, f)] == [1, 2, 1, 2, 1, 2, 1, 2]
    f[(t > 0.12 + 3 * 0.32 - 0.01) & (t < 0.12 + 3 * 0.32 + 0.21)] = 0.0     # stance 4 lost
    assert [s.foot for s in segment(t, f)] == [1, 2, 1, 1, 2, 1, 2]
    t2 = np.r_[t[:370], t[390:]]               # a 20 ms gap in the flight after stance 1
    f2 = np.r_[f[:370], f[390:]]
    assert [s.foot for s in segment(t2, f2)][:3] == [1, 1, 2]


def test_online_in_any_chunking_equals_offline():
    t, f, _, _ = steps(n=6)
    f = f + np.random.default_rng(3).normal(0, 10, f.size)
    offline = segment(t, f)
    seg = StanceSegmenter()
    online = []
    rng = np.random.default_rng(4)
    i = 0
    while i < t.size:
        n = int(rng.integers(1, 200))
        online += seg.feed(t[i:i + n], f[i:i + n])
        i += n
    online += seg.flush()
    assert len(online) == len(offline)
    for a, b in zip(online, offline):
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.fz, b.fz)
        assert a.flags == b.flags


def test_offset_is_tracked_during_flight_and_removed():
    """A constant 40 N offset is learnt in the first flight and subtracted."""
    t, f, _, _ = steps(offset=40.0)
    stances = segment(t, f, config=SegmenterConfig(initial_baseline_N=0.0))
    full = [s for s in stances if s.complete]
    assert len(full) == 4
    assert full[-1].offset_N == pytest.approx(40.0, abs=1.0)
    assert full[-1].fz.max() == pytest.approx(1500.0, abs=2.0)


def test_slow_drift_is_followed():
    """20 N/s of drift (about 30 N over the recording) changes no stance count or edge."""
    t, f, tds, _ = steps(n=5, drift_per_s=20.0)
    full = [s for s in segment(t, f) if s.complete]
    assert len(full) == 5
    for s, td in zip(full, tds):
        assert abs(s.touchdown_s - t[td]) <= 2.0 / RATE
        assert s.offset_N == pytest.approx(20.0 * s.touchdown_s, abs=3.0)


def test_step_offset_between_trials_is_learnt_and_flagged_as_drift():
    """A 45 N step (below the touchdown threshold) at the start of a flight is learnt within
    that flight (about 2 baseline time constants) and flagged."""
    t, f, _, _ = steps(n=4)
    f[t > 0.67] += 45.0
    stances = [s for s in segment(t, f, config=SegmenterConfig(drift_warn_N=30.0))
               if s.complete]
    assert len(stances) == 4
    assert [bool(s.flags & DRIFT) for s in stances] == [False, False, True, False]
    assert stances[3].offset_N == pytest.approx(45.0, abs=1.0)


def test_partial_stances_at_both_ends_are_flagged():
    t, f, _, _ = steps(n=3)
    cut = slice(int(0.2 * RATE), int(0.9 * RATE))  # starts mid-stance, ends mid-stance
    stances = segment(t[cut], f[cut])
    assert stances[0].flags & PARTIAL_START
    assert stances[-1].flags & PARTIAL_END
    assert [s.complete for s in stances[1:-1]] == [True] * (len(stances) - 2)


def test_short_taps_and_long_contacts_are_rejected_and_counted():
    t = np.arange(0, 3.0, 1 / RATE)
    f = np.zeros_like(t)
    f[(t > 0.2) & (t < 0.23)] = 500.0            # 30 ms tap
    f[(t > 0.6) & (t < 2.0)] = 700.0             # 1.4 s standing
    seg = StanceSegmenter()
    assert seg.feed(t, f) == []
    assert seg.counters['rejected_short_contact'] == 1
    assert seg.counters['rejected_long_contact'] == 1


def test_nan_duplicate_and_out_of_order_samples_are_dropped_and_counted():
    t, f, _, _ = steps(n=2)
    t2, f2 = list(t), list(f)
    f2[150] = np.nan                             # inside the first stance
    t2.insert(400, t2[399])                      # duplicate stamp
    f2.insert(400, 100.0)
    t2.insert(600, 0.01)                         # stamp jump backwards
    f2.insert(600, 900.0)
    seg = StanceSegmenter()
    out = seg.feed(t2, f2) + seg.flush()
    assert len([s for s in out if s.complete]) == 2
    assert seg.counters['rejected_non_finite'] == 1
    assert seg.counters['rejected_duplicate_stamp'] == 1
    assert seg.counters['rejected_out_of_order'] == 1


def test_short_gap_in_a_stance_is_repaired_and_flagged_long_gap_aborts():
    t, f, _, _ = steps(n=2)
    keep = np.ones(t.size, bool)
    keep[200:203] = False                        # 3 samples lost in stance 1
    keep[540:560] = False                        # 20 samples lost in stance 2
    seg = StanceSegmenter(rate_hz=RATE)
    out = seg.feed(t[keep], f[keep]) + seg.flush()
    full = [s for s in out if s.complete]
    assert len(full) == 1 and full[0].flags & GAP_REPAIRED
    assert full[0].t.size == 201
    assert seg.counters['rejected_gap_in_contact'] == 1


def test_body_weight_thresholds():
    cfg = SegmenterConfig(touchdown=0.1, liftoff=0.05, edge=0.02, threshold_unit='BW',
                          body_weight_N=600)
    assert cfg.levels_N() == pytest.approx((60.0, 30.0, 12.0))
    t, f, _, _ = steps()
    assert len([s for s in segment(t, f, config=cfg) if s.complete]) == 4


@pytest.mark.parametrize('change, message', [
    ({'touchdown': -1.0}, 'touchdown must be > 0'),
    ({'liftoff': 80.0}, 'liftoff must be > 0 and < touchdown'),
    ({'threshold_unit': 'kg'}, "threshold_unit must be one of N, BW"),
    ({'threshold_unit': 'BW'}, 'body_weight_N must be > 0'),
    ({'min_contact_s': 0.0}, 'min_contact_s must be > 0'),
])
def test_invalid_config_names_the_parameter(change, message):
    with pytest.raises(ConfigError, match=message):
        SegmenterConfig(**change).validate()


def test_real_treadmill_stances_are_all_found_with_partial_ends_flagged(treadmill):
    """The bundled trial: 94 whole stances, the clipped first and last flagged partial."""
    stances = segment(treadmill.t, treadmill.fz)
    assert len(stances) == 96
    assert [s.complete for s in stances] == [False] + [True] * 94 + [False]


@pytest.mark.parametrize('rate', [500.0, 1000.0, 2000.0, 2500.0])
def test_same_samples_give_the_same_stances_in_seconds_nanoseconds_and_any_chunking(
        treadmill, rate):
    """Stamps as float seconds (a CSV), as integer ns (a bag, a live header) and fed in
    random chunks give identical stances at every rate: durations are compared in ns."""
    from grf_modal.synthetic import resample
    t, f = resample(treadmill.t[:8000], treadmill.fz[:8000], rate)
    ns = np.rint(t * 1e9).astype(np.int64)
    a = segment(t, f)
    seg = StanceSegmenter()
    b, i, rng = [], 0, np.random.default_rng(int(rate))
    while i < t.size:
        n = int(rng.integers(1, 300))
        b += seg.feed_ns(ns[i:i + n], f[i:i + n])
        i += n
    b += seg.flush()
    assert len(a) == len(b) >= 20
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.t, y.t)
        np.testing.assert_array_equal(x.fz, y.fz)
        assert (x.touchdown_s, x.liftoff_s, x.flags, x.foot) == (
            y.touchdown_s, y.liftoff_s, y.flags, y.foot)


def test_a_sample_exactly_at_the_confirmation_time_counts_at_every_representation():
    """At 2 kHz the 5 ms confirmation is exactly 10 samples: stamps built as k / 2000 (float
    seconds with rounding error) and as k * 500000 ns give the same liftoff sample."""
    rate = 2000.0
    t = np.arange(0, 1.0, 1 / rate)
    f = np.where((t > 0.2) & (t < 0.45), 1500 * np.sin(np.pi * (t - 0.2) / 0.25), 0.0)
    f[np.flatnonzero(t >= 0.45)[:10]] = 25.0         # stays below liftoff, above the edge
    ns = np.arange(t.size, dtype=np.int64) * 500_000
    x = [s for s in segment(t + 1000.3, f) if s.complete]
    seg = StanceSegmenter()
    y = [s for s in seg.feed_ns(ns + 1_000_300_000_000, f) + seg.flush() if s.complete]
    assert len(x) == len(y) == 1
    assert x[0].t.size == y[0].t.size and x[0].liftoff_s == y[0].liftoff_s


def test_thresholds_adapt_to_the_flight_noise_and_report_it():
    """With 60 N SD white noise the default 60/30 N levels sit inside the noise: the levels
    become 6 and 4 noise SDs, the stances are found whole, their noise is reported (a MAD
    estimate of ~100-256 samples: each within 25 %, 2.5 standard errors, their median within 10 %)
    and its edges lie within 3 SDs of timing noise of the noise-free 20 N crossings: edges
    on a 5-sample moving average (60 / sqrt(5) N) over the edge slope (1500 pi / 0.2 N/s)."""
    tol = 3 * 60 / np.sqrt(5) / (1500 * np.pi / 0.2)
    t, f, _, _ = steps(n=4)
    noisy = f + np.random.default_rng(5).normal(0, 60, f.size)
    full = [s for s in segment(t, noisy) if s.complete]
    assert len(full) == 4
    for k, s in enumerate(full):
        assert s.flight_noise_N == pytest.approx(60, rel=0.25)
        assert s.flags & RINGING
        assert abs(s.touchdown_s - crossings(k)[0]) < tol
        assert abs(s.liftoff_s - crossings(k)[1]) < tol
    assert np.median([s.flight_noise_N for s in full]) == pytest.approx(60, rel=0.1)
    fixed = SegmenterConfig(adapt_to_noise=False)
    contact = crossings(0)[1] - crossings(0)[0]
    wrong = [s for s in segment(t, noisy, config=fixed)
             if s.complete and abs(s.contact_s - contact) > 2 * tol]
    assert wrong                               # at fixed levels, noise opens or ends contacts


def test_a_flights_rising_noise_raises_the_touchdown_level_before_the_next_rise():
    """Flight noise of 15 N SD from 0.5 s to 1.79 s lifts the touchdown level to ~6 x 15 N
    (the last 256 flight samples are nearly all noisy at 1.8 s); a 30 ms, 70 N bump there,
    above the configured 60 N but below that level, opens no contact (a rejected tap)."""
    t = np.arange(0.0, 2.0, 1.0 / RATE)
    rng = np.random.default_rng(11)
    f = rng.normal(0, 1.0, t.size)
    noisy = (t >= 0.5) & (t < 1.79)
    f[noisy] += rng.normal(0, 15.0, noisy.sum())
    f[(t >= 1.8) & (t < 1.83)] += 70.0
    seg = StanceSegmenter()
    assert seg.feed(t, f) + seg.flush() == []
    assert seg.counters['rejected_short_contact'] == 0


def test_stamp_jump_back_restarts_the_stream_like_a_looped_replay():
    """A replay that loops (stamps back to 0) is a new stream: stances of both laps are found,
    the contact open at the jump is closed as partial."""
    t, f, _, _ = steps(n=4)
    cut = int(1.2 * RATE)                          # inside stance 4 (1.08-1.28 s)
    seg = StanceSegmenter()
    first = seg.feed(t[:cut], f[:cut])
    second = seg.feed(t, f) + seg.flush()
    assert seg.counters['stream_restarts'] == 1
    assert [s.complete for s in first] == [True, True, True]
    assert second[0].flags & PARTIAL_END
    assert [s.complete for s in second[1:]] == [True] * 4
    assert [s.index for s in first + second] == list(range(8))


def test_flat_topped_stance_is_flagged_saturated():
    t, f, _, _ = steps(n=2)
    f[(t > 0.4) & (f > 1200.0)] = 1200.0           # clipped amplifier on the second stance
    stances = [s for s in segment(t, f) if s.complete]
    assert [bool(s.flags & SATURATED) for s in stances] == [False, True]


def test_sample_rate_change_mid_stream_keeps_every_stance():
    """2 kHz for the first half, then 1 kHz (a reconfigured amplifier): the period estimate
    follows within one flight; no stance is lost or cut."""
    t, f, _, _ = steps(n=6)
    fine_t = np.arange(0.0, 1.0, 1 / 2000.0)
    fine_f = np.interp(fine_t, t, f)
    coarse = t >= 1.0
    seg = StanceSegmenter()
    out = seg.feed(np.r_[fine_t, t[coarse]], np.r_[fine_f, f[coarse]]) + seg.flush()
    assert len([s for s in out if s.complete]) == 6
    assert seg.counters['rejected_gap_in_contact'] == 0


def test_noise_burst_in_flight_is_a_rejected_tap_not_a_stance():
    t, f, _, _ = steps(n=3)
    burst = (t > 0.36) & (t < 0.38)                         # 20 ms in the first flight
    f[burst] += np.random.default_rng(5).normal(0, 300, burst.sum())
    seg = StanceSegmenter()
    out = seg.feed(t, f) + seg.flush()
    assert len([s for s in out if s.complete]) == 3
    assert seg.counters['rejected_short_contact'] >= 1


def test_disconnected_plate_run_of_zeros_loses_no_stance_around_it():
    """The plate reads 15 N offset, then exact zeros for 0.6 s (disconnected), then 15 N again."""
    t, f, _, _ = steps(n=6)
    f = f + 15.0
    f[(t > 0.66) & (t < 1.26)] = 0.0                        # stances 3 and 4 are lost
    stances = [s for s in segment(t, f) if s.complete]
    kept = [round(s.touchdown_s, 2) for s in stances]
    assert kept[:2] == [0.12, 0.44] and kept[-2:] == [1.4, 1.72]


def test_walking_double_support_is_rejected_not_fitted():
    """Two feet on one plate: overlapping contacts, the force never returns to the baseline."""
    t = np.arange(0.0, 4.0, 1 / RATE)
    f = np.zeros_like(t)
    for k in range(6):
        t0 = 0.2 + 0.55 * k
        inside = (t > t0) & (t < t0 + 0.7)
        f[inside] += 700 * np.sin(np.pi * (t[inside] - t0) / 0.7)
    seg = StanceSegmenter()
    out = seg.feed(t, f) + seg.flush()
    assert [s for s in out if s.complete] == []
    assert seg.counters['rejected_long_contact'] >= 1


def test_samples_beyond_any_plates_range_are_dropped_and_the_stance_kept():
    """A 3e6 N glitch inside stance 1 and a -1e9 N one in flight (no saturation_N set): both
    dropped and counted; stance 1 keeps its edges, the missing sample is interpolated and the
    stance flagged; the flight glitch opens no contact."""
    t, f, tds, los = steps(n=3)
    f[tds[0] + 60] = 3e6
    f[los[0] + 40] = -1e9
    seg = StanceSegmenter()
    out = [s for s in seg.feed(t, f) + seg.flush() if s.complete]
    assert seg.counters['rejected_out_of_range'] == 2
    assert len(out) == 3
    first = out[0]
    assert first.flags & OUT_OF_RANGE and first.flags & GAP_REPAIRED
    assert first.t.size == los[0] - tds[0] + 1
    assert abs(first.fz.max() - 1500.0) < 1.0          # the glitch is not in the stance
    assert not out[1].flags & OUT_OF_RANGE


def test_noise_burst_inside_a_stance_neither_splits_nor_loses_it():
    """A 20 ms burst of 300 N SD noise mid-stance (dips below the liftoff level are shorter
    than the liftoff confirmation): one stance with its true edges, and it is still fitted."""
    t, f, tds, los = steps(n=3)
    mid = slice(tds[1] + 90, tds[1] + 110)
    f[mid] += np.random.default_rng(9).normal(0, 300, 20)
    out = [s for s in segment(t, f) if s.complete]
    assert len(out) == 3
    assert (out[1].touchdown_s, out[1].liftoff_s) == pytest.approx(crossings(1), abs=2e-5)
    fit = fit_stance(out[1].t, out[1].fz)
    assert fit.status == 'ok'
    # the model cannot follow white noise: what is left is about the burst's own energy
    burst_rmse = 300.0 * np.sqrt(20 / out[1].t.size)
    assert fit.rmse_N < 1.2 * burst_rmse


def test_paused_publisher_in_flight_loses_no_stance():
    """The stream pauses for 2 s in a flight (stamps jump forward): the stances before and
    after the pause are found whole, with their edges."""
    t, f, tds, los = steps(n=4)
    cut = los[1] + 60                                      # in the flight after stance 2
    t = np.r_[t[:cut], t[cut:] + 2.0]
    out = [s for s in segment(t, f) if s.complete]
    assert len(out) == 4
    assert np.subtract((out[2].touchdown_s, out[2].liftoff_s), 2.0) == pytest.approx(
        crossings(2), abs=2e-5)


def test_a_plate_under_one_foot_labels_every_stance_with_it(treadmill):
    stances = segment(treadmill.t, treadmill.fz, config=SegmenterConfig(foot=2))
    assert len(stances) == 96 and {s.foot for s in stances} == {2}
    with pytest.raises(ConfigError, match='foot must be one of 0, 1, 2'):
        SegmenterConfig(foot=3).validate()


@pytest.mark.parametrize('rate_hz, white_N, block', [(0.0, 0.0, None), (1000.0, 0.0, None),
                                                     (0.0, 10.0, None), (1000.0, 10.0, None),
                                                     (0.0, 10.0, 777)])
def test_whole_arrays_give_what_the_online_node_gets_sample_by_sample(
        treadmill, monkeypatch, rate_hz, white_N, block):
    """feed() takes runs of plain samples in bulk, BLOCK_SAMPLES at a time; push_ns() (the
    node's path) never does. On the real trial with NaNs, impossible values, saturation,
    duplicate and out-of-order stamps, gaps, and white noise that smooths the edges, both give
    the same stances and counters, bit for bit, on a jittery clock."""
    if block:
        monkeypatch.setattr('grf_modal.segment.segmenter.BLOCK_SAMPLES', block)
    rng = np.random.default_rng(7)
    t = treadmill.t + rng.uniform(-2e-4, 2e-4, treadmill.t.size)    # a jittery clock
    f = treadmill.fz + rng.normal(0, white_N, treadmill.fz.size)
    f[rng.integers(0, f.size, 200)] = np.nan
    f[rng.integers(0, f.size, 40)] = 1e6
    t[7000:7003] = t[6990]
    keep = np.ones(t.size, bool)
    keep[rng.integers(0, t.size, 300)] = False
    keep[12000:12012] = False
    t, f = t[keep], f[keep]
    config = SegmenterConfig(saturation_N=1450.0)
    whole = StanceSegmenter(config, rate_hz=rate_hz)
    a = whole.feed(t, f) + whole.flush()
    online = StanceSegmenter(config, rate_hz=rate_hz)
    b = [s for s in map(online.push_ns, np.rint(t * 1e9).astype(np.int64).tolist(), f.tolist())
         if s is not None] + online.flush()
    assert len(a) == len(b) >= 90
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.t, y.t)
        np.testing.assert_array_equal(x.fz, y.fz)
        assert (x.touchdown_s, x.liftoff_s, x.flags, x.foot, x.offset_N, x.flight_noise_N,
                x.rate_hz) == (y.touchdown_s, y.liftoff_s, y.flags, y.foot, y.offset_N,
                               y.flight_noise_N, y.rate_hz)
    assert whole.counters == online.counters
    assert whole.counters['saturated_samples'] > 0 and whole.counters['gaps'] > 0


def test_the_noise_window_is_the_last_noise_window_deviations_up_to_the_re_estimate():
    """The ring of flight deviations gives the window ending where a re-estimate fell due,
    up to 16 values after it, across its wrap-around."""
    from grf_modal.segment.noise import Recent
    ring, values = Recent(256, slack=16), np.random.default_rng(2).normal(size=1000)
    for n, v in enumerate(values, start=1):
        ring.append(float(v))
        for upto in range(max(0, n - 16), n + 1):
            np.testing.assert_array_equal(ring.values(upto), values[max(0, upto - 256):upto])


def test_a_tentative_stance_is_what_is_emitted_when_its_liftoff_is_confirmed(treadmill):
    """on_tentative sees each stance the moment its force reaches the edge: the last one
    before an emission has its samples, edges, flags and foot; the stances emitted are those
    of a segmenter without the hook."""
    from grf_modal.synthetic import sprint_from_lpm
    for t, f in ((treadmill.t, treadmill.fz), sprint_from_lpm()[:2]):
        seen = {}
        seg = StanceSegmenter(on_tentative=lambda s: seen.__setitem__(s.index, s))
        out = seg.feed(t, f) + seg.flush()
        assert [(s.index, s.touchdown_s, s.liftoff_s) for s in out] == \
            [(s.index, s.touchdown_s, s.liftoff_s) for s in segment(t, f)]
        for s in (s for s in out if s.complete):
            early = seen[s.index]
            assert np.array_equal(early.t, s.t) and np.array_equal(early.fz, s.fz)
            assert (early.liftoff_s, early.flags, early.foot, early.rate_hz) == \
                (s.liftoff_s, s.flags, s.foot, s.rate_hz)

"""A synthetic running force-plate stream from an LPM stance (no ROS)."""
from __future__ import annotations

import numpy as np

from grf_modal.segment import segment


def runner_stream(model, step_frequency_hz: float, rate_hz: float, n_steps: int, *,
                  noise_N: float = 0.0, seed: int = 0, lead_s: float = 0.2):
    """Return a synthetic runner's stream: n_steps copies of a model's stance.

    (t s, fz N, number of stances): n_steps copies of model.stance(rate_hz), one every
    1/step_frequency_hz, flights of zero force between them and lead_s of flight at both ends.
    ValueError when the stance is longer than the step period (no flight phase).
    """
    ts, fs = model.stance(rate_hz)
    period = 1.0 / step_frequency_hz
    if ts[-1] + 2.0 / rate_hz >= period:
        raise ValueError(f'a {ts[-1]:.3f} s stance leaves no flight at {step_frequency_hz} Hz')
    n = int(round((2 * lead_s + n_steps * period) / (1.0 / rate_hz)))
    t = np.arange(n) / rate_hz
    f = np.zeros(n)
    for k in range(n_steps):
        i0 = int(round((lead_s + k * period) * rate_hz))
        f[i0:i0 + fs.size] = fs[: max(0, min(fs.size, n - i0))]
    if noise_N > 0:
        f = f + np.random.default_rng(seed).normal(0.0, noise_N, n)
    return t, f, n_steps


def flight_baseline(t, fz, *, level_N: float = 60.0, guard_s: float = 0.015):
    """Return the baseline (N) at every sample of a running recording.

    Baseline (N) at every sample of a running recording: the median of each flight (samples
    below level_N more than guard_s from a contact), linearly interpolated between flights.
    """
    rate = 1.0 / float(np.median(np.diff(t)))
    loaded = np.convolve(fz > level_N + np.median(fz[fz < level_N]),
                         np.ones(2 * int(guard_s * rate) + 1), 'same') > 0
    runs = np.flatnonzero(np.diff(np.r_[1, loaded.astype(np.int8), 1]))
    mids, meds = [], []
    for a, b in zip(runs[::2], runs[1::2]):
        if b - a >= 5:
            mids.append(t[(a + b - 1) // 2])
            meds.append(np.median(fz[a:b]))
    return np.interp(t, mids, meds)


def belt_vibration(t, flight_mask, sd_N: float, *, band_hz=(20.0, 60.0), seed: int = 0,
                   taper_s: float = 0.005):
    """Make band-limited belt vibration in the flights.

    Band-limited noise (4th-order Butterworth band) of sd_N in the flights, faded in and out
    over taper_s at the edges (a loaded belt stops ringing).
    """
    from scipy.signal import butter, sosfiltfilt
    rate = 1.0 / float(np.median(np.diff(t)))
    sos = butter(4, band_hz, btype='bandpass', fs=rate, output='sos')
    noise = sosfiltfilt(sos, np.random.default_rng(seed).normal(size=t.size))
    noise *= sd_N / noise.std()
    n = max(1, int(round(taper_s * rate)))
    window = np.hanning(2 * n + 1)
    mask = np.convolve(flight_mask.astype(float), window / window.sum(), 'same')
    return noise * np.minimum(mask, flight_mask)


def lowpass_decimate(t, fz, cutoff_hz: float, factor: int):
    """Low-pass and decimate as a lab does: zero-lag 4th-order Butterworth, then decimation."""
    from scipy.signal import butter, sosfiltfilt
    rate = 1.0 / float(np.median(np.diff(t)))
    sos = butter(2, cutoff_hz, fs=rate, output='sos')     # 2nd order, run twice: 4th, no lag
    return t[::factor], sosfiltfilt(sos, fz)[::factor]


def resample(t, fz, rate_hz: float):
    """Band-limited resampling (polyphase) to rate_hz, stamps on the new grid."""
    from fractions import Fraction
    from scipy.signal import resample_poly
    rate = 1.0 / float(np.median(np.diff(t)))
    ratio = Fraction(rate_hz / rate).limit_denominator(100)
    out = resample_poly(fz, ratio.numerator, ratio.denominator, padtype='line')
    return t[0] + np.arange(out.size) / rate_hz, out


def _drift(t):
    """Make a plate offset drifting between -60 and +20 N over 20 s."""
    return -20.0 - 40.0 * np.sin(2 * np.pi * (t - t[0]) / 20.0)


def stress_cases(t, fz, *, seed: int = 0):
    """Return stress versions of a running recording.

    Stress versions of a running recording, name -> (t s, measured N, clean force above the
    true baseline N): belt vibration of 20, 40 and 60 N SD in the flights, a 30 Hz low-pass
    decimated to 500 Hz, baselines drifting between -60 and +20 N, resampling to 2 and 2.5 kHz,
    and combinations. The clean reference is the recording itself, transformed alike, minus its
    flight baseline.
    """
    base = flight_baseline(t, fz)
    above = fz - base
    flight = above < 10.0
    cases = {'as_recorded': (t, fz, above)}
    for sd in (20.0, 40.0, 60.0):
        cases[f'vibration_{sd:.0f}N'] = (t, fz + belt_vibration(t, flight, sd, seed=seed), above)
    cases['drift'] = (t, fz + _drift(t), above)
    t5, f5 = lowpass_decimate(t, fz, 30.0, 2)
    _, b5 = lowpass_decimate(t, base, 30.0, 2)
    cases['lowpass30_500Hz'] = (t5, f5, f5 - b5)
    cases['lowpass30_500Hz_drift'] = (t5, f5 + _drift(t5) - 20.0, f5 - b5)
    for rate in (2000.0, 2500.0):
        tr, fr = resample(t, fz, rate)
        _, br = resample(t, base, rate)
        cases[f'resampled_{rate:.0f}Hz'] = (tr, fr, fr - br)
    tr, fr, clean = cases['resampled_2000Hz']
    vib = belt_vibration(tr, clean < 10.0, 40.0, seed=seed + 1)
    cases['resampled_2000Hz_vibration_40N_drift'] = (tr, fr + vib + _drift(tr), clean)
    return cases


def long_run(t, fz, duration_s: float, *, rate_hz: float = 0.0, seed: int = 0,
             gain_sd: float = 0.02, noise_N: float = 3.0):
    """Yield blocks of a long recording tiled from a running one.

    Blocks (t s, fz N) of a long recording: the running part of (t, fz), from the middle of its
    first flight to the middle of its last, tiled until duration_s, each tile scaled by a
    random gain (SD gain_sd), with white noise of noise_N and (rate_hz > 0) resampled; stamps
    continue on one grid. One tile per block, so memory does not grow with duration_s.
    """
    base = flight_baseline(t, fz)
    flight = np.flatnonzero(fz - base < 10.0)
    runs = np.split(flight, np.flatnonzero(np.diff(flight) > 1) + 1)
    i0, i1 = int(np.median(runs[1])), int(np.median(runs[-2]))
    tile_t, tile_f = t[i0:i1], fz[i0:i1]
    if rate_hz > 0:
        tile_t, tile_f = resample(tile_t, tile_f, rate_hz)
    rate = rate_hz or 1.0 / float(np.median(np.diff(t)))
    rng = np.random.default_rng(seed)
    n_total, n = int(round(duration_s * rate)), 0
    while n < n_total:
        m = min(tile_f.size, n_total - n)
        f = tile_f[:m] * (1.0 + gain_sd * rng.standard_normal()) + rng.normal(0, noise_N, m)
        yield (n + np.arange(m)) / rate, f
        n += m


def _contacts(t, fz, *, level_N: float = 10.0, min_s: float = 0.05):
    """Return the sample ranges of the contacts of fz.

    (start, stop) sample ranges where fz rises level_N above its flight baseline for at least
    min_s, those cut by the recording's ends left out.
    """
    loaded = np.concatenate([[0], (fz - flight_baseline(t, fz)) > level_N, [0]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(loaded))
    rate = 1.0 / float(np.median(np.diff(t)))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2])
            if b - a >= min_s * rate and a > 0 and b < fz.size]


def _sprint_stream(shapes, rate_hz, flight_s, vibration_N, noise_N, seed):
    """Join contact shapes into a stream with flights between them.

    (t s, fz N): the contact shapes (arrays on the rate_hz grid, zero-based at both ends) one
    after another with flight_s of flight between them (0.2 s at both ends), white noise of
    noise_N, belt vibration of vibration_N SD in the flights and a drifting baseline.
    """
    lead = int(round(0.2 * rate_hz))
    gap = int(round(flight_s * rate_hz))
    parts = [np.zeros(lead)]
    for f in shapes:
        parts += [f, np.zeros(gap)]
    parts.append(np.zeros(lead - gap))
    clean = np.concatenate(parts)
    t = np.arange(clean.size) / rate_hz
    rng = np.random.default_rng(seed)
    vib = belt_vibration(t, clean < 10.0, vibration_N, seed=seed + 1) if vibration_N else 0.0
    return t, clean + vib + rng.normal(0.0, noise_N, t.size) + _drift(t)


def sprint_from_recording(t, fz, *, rate_hz: float = 2000.0, contact_s=(0.150, 0.110),
                          peak_bw=(2.5, 4.0), flight_s: float = 0.11,
                          vibration_N: float = 50.0, noise_N: float = 3.0, seed: int = 0):
    """Make a sprint-like trial from a running recording.

    A sprint-like trial made from a running recording: each stance, in order, time-scaled to a
    contact time going linearly from contact_s[0] to contact_s[1] over the trial (a runner who
    speeds up) and scaled to an active peak going from peak_bw[0] to peak_bw[1] body weights
    (the body weight: the recording's mean force over whole strides), cubic- interpolated onto
    a rate_hz grid; flights of flight_s with belt vibration and noise, a drifting baseline.
    Returns (t s, fz N, clean contact shapes N).
    """
    from scipy.interpolate import CubicSpline
    base = flight_baseline(t, fz)
    above = fz - base
    contacts = _contacts(t, fz)
    body_weight = float(np.mean(above[contacts[0][0]:contacts[-1][0]]))
    n = len(contacts)
    shapes = []
    for k, (a, b) in enumerate(contacts):
        share = k / max(1, n - 1)
        duration = contact_s[0] + share * (contact_s[1] - contact_s[0])
        peak = (peak_bw[0] + share * (peak_bw[1] - peak_bw[0])) * body_weight
        seg = np.maximum(above[a - 1:b + 1], 0.0)
        tau = (t[a - 1:b + 1] - t[a - 1]) / (t[b] - t[a - 1])
        new = CubicSpline(tau, seg)(np.arange(1, int(duration * rate_hz)) /
                                    int(duration * rate_hz))
        new = np.maximum(new, 0.0)
        shapes.append(new * peak / new.max())
    t_out, f_out = _sprint_stream(shapes, rate_hz, flight_s, vibration_N, noise_N, seed)
    return t_out, f_out, shapes


def sprint_from_lpm(n_steps: int = 40, *, body_mass_kg: float = 75.0,
                    rate_hz: float = 2000.0, stiffening=(1.63, 1.95), peak_bw=(2.5, 4.0),
                    flight_s: float = 0.11, vibration_N: float = 50.0, noise_N: float = 3.0,
                    seed: int = 0):
    """Make a sprint-like trial from Verheul et al.'s optimized two-mass model.

    A sprint-like trial from Verheul et al.'s optimized two-mass model (Table 5): step k's
    natural frequencies scaled by a factor going linearly from stiffening[0] to stiffening[1]
    (contacts ~150 to ~110 ms: a stiffening leg), its touchdown velocities scaled so that the
    peak goes from peak_bw[0] to peak_bw[1] body weights; flights as sprint_from_recording.
    Returns (t s, fz N, clean contact shapes N).
    """
    from grf_modal.lpm.catalogue import verheul_table5
    _, p = verheul_table5('optimized')
    from grf_modal.lpm.catalogue import verheul
    weight = body_mass_kg * 9.81
    shapes = []
    for k in range(n_steps):
        share = k / max(1, n_steps - 1)
        s = stiffening[0] + share * (stiffening[1] - stiffening[0])
        target = (peak_bw[0] + share * (peak_bw[1] - peak_bw[0])) * weight
        v = 1.0
        for _ in range(3):                    # the peak is nearly proportional to v
            model = verheul(p['p1_m'], p['p2_m'], v * p['v1_mps'], v * p['v2_mps'],
                            s * p['w1'], s * p['w2'], p['lambda'], p['zeta'],
                            body_mass=body_mass_kg)
            _, f = model.stance(rate_hz)
            v *= target / f.max()
        shapes.append(f[1:])
    t_out, f_out = _sprint_stream(shapes, rate_hz, flight_s, vibration_N, noise_N, seed)
    return t_out, f_out, shapes


def split_belt(t, fz, *, noise_N: float = 2.0, seed: int = 0):
    """Make a split-belt treadmill from a one-plate running recording.

    A split-belt treadmill made from a one-plate running recording: (t, belt 1, belt 2), belt k
    carrying foot k's stances (from 10 ms before to 10 ms after each window) and elsewhere the
    flight baseline with noise_N of white noise; partial stances are left off both.
    """
    stances = [s for s in segment(t, fz) if s.complete]
    base = flight_baseline(t, fz) + np.random.default_rng(seed).normal(0.0, noise_N, t.size)
    belts = {1: base.copy(), 2: base.copy()}
    for s in stances:
        on = (t >= s.t[0] - 0.01) & (t <= s.t[-1] + 0.01)
        belts[s.foot][on] = fz[on]
    return t, belts[1], belts[2]


RUNNER_KINDS = {    # contact s, flight s, peak N, shared poles (f_n Hz, zeta)
    'jog': (0.23, 0.10, 1700.0, ((21.0, 0.15), (36.0, 0.03))),
    'sprint': (0.12, 0.13, 3000.0, ((28.0, 0.12), (55.0, 0.06))),
}


def runner_trial(kind: str = 'jog', *, n_steps: int = 40, rate_hz: float = 1000.0,
                 n_shared: int = 2, amplitude_N=(220.0, 70.0), noise_pct: float = 0.5,
                 seed: int = 0, contact_s: float = 0.0, flight_s: float = 0.0,
                 peak_N: float = 0.0):
    """Make a trial of known runner poles (RUNNER_KINDS: jog-like or sprint-like stances).

    Stance k: Eq. 126's mode 1, G1 e^{a1 t} sin(pi t / tc), its contact time tc (+-4 %) and
    decay a1 (-4..0 1/s) drawn per stance, plus the kind's first n_shared shared poles with
    per-stance amplitudes and phases: foot k's dominant pole (the first for foot 1, the last for
    foot 2) near amplitude_N[0], the other near amplitude_N[1]; flights of zero force; white
    noise of noise_pct % of the peak throughout. contact_s, flight_s and peak_N (if > 0)
    replace the kind's. Returns (t s, fz N, the true shared poles as (f_n, zeta) rows).
    """
    t, f, poles, _ = _runner_stream(kind, n_steps, rate_hz, n_shared, amplitude_N, noise_pct,
                                    seed, contact_s, flight_s, peak_N)
    return t, f, poles


def _runner_stream(kind, n_steps, rate_hz, n_shared, amplitude_N, noise_pct, seed, contact_s,
                   flight_s, peak_N):
    """runner_trial's (t, fz, poles) and each stance's mode 1 (tc s, a1 1/s) as rows."""
    contact, flight, peak, poles = RUNNER_KINDS[kind]
    contact, flight, peak = contact_s or contact, flight_s or flight, peak_N or peak
    poles = poles[:n_shared]
    rng = np.random.default_rng(seed)
    shapes, mode1 = [], []
    for k in range(n_steps):
        tc = contact * rng.uniform(0.96, 1.04)
        t = np.arange(1, int(tc * rate_hz)) / rate_hz
        a1 = rng.uniform(-4.0, 0.0)
        mode1.append((tc, a1))
        f = np.exp(a1 * t) * np.sin(np.pi * t / tc)
        f *= peak / f.max()
        dominant = 0 if k % 2 == 0 else len(poles) - 1
        for j, (fn, z) in enumerate(poles):
            amp = amplitude_N[0 if j == dominant else 1] * rng.uniform(0.7, 1.3)
            wn = 2 * np.pi * fn
            phase = rng.uniform(-0.3, 0.3)
            f += amp * np.exp(-z * wn * t) * np.sin(wn * np.sqrt(1 - z * z) * t + phase)
        shapes.append(np.maximum(f, 0.0))
    t_out, f_out = _sprint_stream(shapes, rate_hz, flight, 0.0, noise_pct * peak / 100.0, seed)
    return t_out, f_out, np.array(poles, dtype=float).reshape(-1, 2), np.array(mode1)


STUDY_SPEEDS = (3.0, 4.0, 5.0)          # m/s


def study_contact_s(subject: int, speed: float) -> float:
    """Give a synthetic study's contact time (s).

    0.30 s at 3 m/s, 25 ms less per m/s faster, 10 ms more per subject.
    """
    return 0.30 - 0.025 * (speed - 3.0) + 0.010 * subject


def study_trial(subject: int, speed: float, repeat: int, *, rate_hz: float = 1000.0,
                n_steps: int = 24):
    """Make one split-belt recording of a synthetic study and its truth.

    runner_trial's jog-like stances of contact time study_contact_s(subject, speed) (+-4 %),
    flights of 80 ms plus 20 ms per m/s above 3, an active peak of 1700 N plus 150 N per
    subject and 100 N per m/s above 3; belt k carries foot k (split_belt). Returns (t s, belt 1
    N, belt 2 N, truth): truth[foot] the medians over its stances of mode 1's natural
    frequency fn1_hz (of e^{a1 t} sin(pi t / tc)) and of the contact time tc (contact_s, the
    shape's support).
    """
    seed = 1000 * subject + 10 * int(round(10 * speed)) + repeat
    t, f, _, mode1 = _runner_stream(
        'jog', n_steps, rate_hz, 1, (220.0, 70.0), 0.5, seed, study_contact_s(subject, speed),
        0.08 + 0.02 * (speed - 3.0), 1700.0 + 150.0 * subject + 100.0 * (speed - 3.0))
    tc, a1 = mode1.T
    fn1 = np.hypot(a1, np.pi / tc) / (2 * np.pi)
    truth = {foot: {'fn1_hz': float(np.median(fn1[foot - 1::2])),
                    'contact_s': float(np.median(tc[foot - 1::2]))} for foot in (1, 2)}
    return (*split_belt(t, f, seed=seed), truth)


def write_study(directory, *, subjects: int = 3, repeats: int = 2) -> list:
    """Write a synthetic study's split-belt CSVs (time_s, fz_belt1_N, fz_belt2_N) into directory.

    Named s<subject>_v<speed>_r<repeat>.csv (--meta-from-name 's{subject}_v{speed}_r{repeat}');
    the paths written.
    """
    from pathlib import Path
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for subject in range(subjects):
        for speed in STUDY_SPEEDS:
            for repeat in range(1, repeats + 1):
                t, b1, b2, _ = study_trial(subject, speed, repeat)
                path = out / f's{subject}_v{speed:g}_r{repeat}.csv'
                np.savetxt(path, np.column_stack([t, b1, b2]), delimiter=',', fmt='%.6f',
                           header='time_s,fz_belt1_N,fz_belt2_N', comments='')
                paths.append(path)
    return paths

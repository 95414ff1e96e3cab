"""A synthetic running force-plate stream from an LPM stance (no ROS)."""
from __future__ import annotations

import numpy as np


def runner_stream(model, step_frequency_hz: float, rate_hz: float, n_steps: int, *,
                  noise_N: float = 0.0, seed: int = 0, lead_s: float = 0.2):
    """(t s, fz N, number of stances): n_steps copies of model.stance(rate_hz), one every
    1/step_frequency_hz, flights of zero force between them and lead_s of flight at both ends.
    ValueError when the stance is longer than the step period (no flight phase)."""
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

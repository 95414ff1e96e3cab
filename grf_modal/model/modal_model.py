"""The modal model of one stance, thesis Eq. (126).

    F(t) = G1 e^{a1 t} sin(w1 t + p1) + E1      (mode 1, underdamped)
         + G2 e^{a2 t} sin(w2 t + p2) + E2      (mode 2, underdamped)
         + G3 e^{a3 t}                          (mode 3, overdamped)

t (s) is measured from touchdown, G and E in N, a in 1/s, w in rad/s (f = w / 2 pi), p in rad.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields

import numpy as np
from numpy.typing import NDArray

PARAM_NAMES = ('G1', 'a1', 'w1', 'p1', 'E1', 'G2', 'a2', 'w2', 'p2', 'E2', 'G3', 'a3')


@dataclass(frozen=True)
class ModalParams:
    """The 12 parameters of Eq. (126); units N, 1/s, rad/s, rad, N."""

    G1: float
    a1: float
    w1: float
    p1: float
    E1: float
    G2: float
    a2: float
    w2: float
    p2: float
    E2: float
    G3: float
    a3: float

    @classmethod
    def from_array(cls, values) -> ModalParams:
        """Build from 12 values in PARAM_NAMES order."""
        values = np.asarray(values, dtype=float).ravel()
        if values.size != len(PARAM_NAMES):
            raise ValueError(f'ModalParams needs {len(PARAM_NAMES)} values, got {values.size}')
        return cls(*(float(v) for v in values))

    @classmethod
    def from_table(cls, mode1, mode2, mode3) -> ModalParams:
        """Build from the thesis' table rows [G, a, f_hz, phi, E], [G, a, f_hz, phi, E], [G, a]."""
        g1, a1, f1, p1, e1 = mode1
        g2, a2, f2, p2, e2 = mode2
        g3, a3 = mode3
        return cls(g1, a1, 2 * np.pi * f1, p1, e1, g2, a2, 2 * np.pi * f2, p2, e2, g3, a3)

    def as_array(self) -> NDArray[np.float64]:
        """Return the 12 values in PARAM_NAMES order."""
        return np.array([getattr(self, name) for name in PARAM_NAMES], dtype=float)

    def as_dict(self) -> dict[str, float]:
        """Parameter name -> value."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def modes(params: ModalParams, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each mode's force (N) at times t (s from touchdown); shape (3, len(t)), offsets included."""
    return np.vstack(_mode_rows(params, np.asarray(t, dtype=float)))


def _mode_rows(p: ModalParams, t: NDArray[np.float64]):
    """Evaluate the three modes' forces (N) at t, one array each."""
    return (p.G1 * np.exp(p.a1 * t) * np.sin(p.w1 * t + p.p1) + p.E1,
            p.G2 * np.exp(p.a2 * t) * np.sin(p.w2 * t + p.p2) + p.E2,
            p.G3 * np.exp(p.a3 * t))


def evaluate(params: ModalParams, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Total modelled vertical GRF (N) at times t (s from touchdown)."""
    m1, m2, m3 = _mode_rows(params, np.asarray(t, dtype=float))
    return m1 + m2 + m3


def nrmse_pct(measured: NDArray[np.float64], model: NDArray[np.float64]) -> float:
    """100 * RMSE / peak(measured): the project's fit measure (%)."""
    measured = np.asarray(measured, dtype=float)
    peak = float(np.max(measured))
    if not peak > 0:
        return float('nan')
    return 100.0 * float(np.sqrt(np.mean((measured - model) ** 2))) / peak


FEATURE_NAMES = (
    'fn1_hz', 'zeta1', 'fn2_hz', 'zeta2', 'impact_peak_N', 'impact_peak_s', 'active_peak_N',
    'active_peak_s', 'loading_rate_N_per_s', 'contact_s', 'impulse_Ns',
)


def damped_mode_properties(a: float, w: float) -> tuple[float, float]:
    """Natural frequency (Hz) and damping ratio of the pole a +/- j w (1/s, rad/s)."""
    wn = float(np.hypot(a, w))
    if wn == 0.0:
        return 0.0, float('nan')
    return wn / (2 * np.pi), -a / wn


def features(params: ModalParams, contact_s: float, rate_hz: float = 10000.0) -> dict[str, float]:
    """Derive the features of a modelled stance of duration contact_s (s).

    Impact peak: the first local maximum of the model before the active peak (NaN when the
    curve has none). Active peak: the global maximum. Loading rate: mean slope (N/s) from 20 %
    to 80 % of the impact peak (of the active peak when there is no impact peak). Impulse: the
    integral of the model over the stance (N s). Computed on a grid at rate_hz.
    """
    t = np.arange(0.0, contact_s + 0.5 / rate_hz, 1.0 / rate_hz)
    f = evaluate(params, t)
    fn1, z1 = damped_mode_properties(params.a1, params.w1)
    fn2, z2 = damped_mode_properties(params.a2, params.w2)
    i_act = int(np.argmax(f))
    before = f[: i_act + 1]
    maxima = np.flatnonzero((before[1:-1] > before[:-2]) & (before[1:-1] >= before[2:])) + 1
    maxima = maxima[f[maxima] > 0.3 * f[i_act]] if maxima.size else maxima
    if maxima.size:
        i_imp = int(maxima[0])
        impact_n, impact_s = float(f[i_imp]), float(t[i_imp])
    else:
        i_imp = i_act
        impact_n = impact_s = float('nan')
    ref = f[i_imp]
    rising = f[: i_imp + 1]
    lo = np.flatnonzero(rising >= 0.2 * ref)
    hi = np.flatnonzero(rising >= 0.8 * ref)
    if lo.size and hi.size and t[hi[0]] > t[lo[0]]:
        loading = float((rising[hi[0]] - rising[lo[0]]) / (t[hi[0]] - t[lo[0]]))
    else:
        loading = float('nan')
    return {
        'fn1_hz': fn1, 'zeta1': z1, 'fn2_hz': fn2, 'zeta2': z2,
        'impact_peak_N': impact_n, 'impact_peak_s': impact_s,
        'active_peak_N': float(f[i_act]), 'active_peak_s': float(t[i_act]),
        'loading_rate_N_per_s': loading, 'contact_s': float(contact_s),
        'impulse_Ns': float(np.trapezoid(f, t)),
    }

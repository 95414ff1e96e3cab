"""Clark et al. (2014) two-mass impulse model (thesis Eq. 11-16, Table 3).

m1 = 0.08 m_T (lower limb), m2 = 0.92 m_T. Total impulse J_T = m_T g (t_c + t_a) (Eq. 11-12);
J1 = m1 (dv1 / dt1 + g) (2 dt1) (Eq. 13) is a raised cosine over [0, 2 dt1] peaking at dt1;
J2 = J_T - J1 (Eq. 14) a raised cosine over the whole contact peaking at t_c / 2. A raised cosine
(O / 2)(1 + cos((t - N) pi / Q)) has area O Q (errata: Eq. 15's P is Q). Here g = 9.81 m/s^2.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grf_modal.model.gravity import GRAVITY
from grf_modal.reference import tables


def raised_cosine(t, peak_N, centre_s, half_width_s):
    t = np.asarray(t, dtype=float)
    inside = np.abs(t - centre_s) <= half_width_s
    return np.where(inside, peak_N / 2 * (1 + np.cos((t - centre_s) / half_width_s * np.pi)), 0.0)


@dataclass(frozen=True)
class ClarkTwoMass:
    mass_kg: float = 70.0
    tc_s: float = 0.251
    ta_s: float = 0.087
    dt1_s: float = 0.070
    v_limb_mps: float = -0.8
    g: float = GRAVITY
    name: str = 'clark'

    @classmethod
    def table3(cls, case: int = 0) -> ClarkTwoMass:
        """One of Table 3's four cases (0: Lieberman 2010 ... 3: Weyand 2009)."""
        c = tables()['clark_2014_two_mass']['cases'][case]
        return cls(c['mass_kg'], c['tc_s'], c['ta_s'], c['dt1_s'], c['v_limb_mps'])

    def impulses(self) -> tuple[float, float]:
        """(J1, J2) in N s."""
        j_total = self.mass_kg * self.g * (self.tc_s + self.ta_s)
        j1 = 0.08 * self.mass_kg * (abs(self.v_limb_mps) / self.dt1_s + self.g) * 2 * self.dt1_s
        return j1, j_total - j1

    def components(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """(2, n): lower-limb and body impulse forces (N)."""
        j1, j2 = self.impulses()
        half2 = self.tc_s / 2
        return np.vstack([raised_cosine(t, j1 / self.dt1_s, self.dt1_s, self.dt1_s),
                          raised_cosine(t, j2 / half2, half2, half2)])

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.components(t).sum(axis=0)

    def stance(self, rate_hz: float = 10000.0):
        t = np.arange(0.0, self.tc_s + 0.5 / rate_hz, 1.0 / rate_hz)
        return t, self.grf(t)

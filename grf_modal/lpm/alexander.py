"""Alexander (1990) 2-DOF padded foot (thesis Eq. 6-8).

The thesis gives no equations of motion, so they are derived here.

Body M rides on the leg spring K above the foot m; the foot stands on a pad: a spring k with a
rate-independent damper that returns the fraction beta of the work done on it, modelled as a
hysteretic pad force k y while compressing and beta k y while recoiling (the work returned on
unloading is beta times the work stored). Displacements y (pad) and Y (body) are downwards from
touchdown; the pad pushes only (the foot may leave the ground: chattering), the leg is linear:

    m y'' = m g + K (Y - y) - P(y, y'),   M Y'' = M g - K (Y - y)
    P = k y (y' >= 0) or beta k y (y' < 0), for y > 0; 0 otherwise.       GRF = P.

Defaults (documented choices, not from the thesis): M = 70 kg, m = 4 kg, K = 20 kN/m,
k = 50 kN/m (no chattering by Eq. 7), beta = 0.5, body velocity V = 1.0 m/s and foot velocity
v = 1.5 m/s at touchdown.
Eq. (6) estimates f_max / F_max = (v / V) sqrt(m k / (M K)); Eq. (7) says the foot does not
chatter (leave and strike the ground again) when k / K < 5 V / (sqrt(beta) v) (5 = pi^2 / 2
rounded).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from grf_modal.model.gravity import GRAVITY


@dataclass(frozen=True)
class PaddedFoot:
    M: float = 70.0
    m: float = 4.0
    K: float = 20000.0
    k: float = 50000.0
    beta: float = 0.5
    V: float = 1.0
    v: float = 1.5
    g: float = GRAVITY
    name: str = 'alexander'

    def __post_init__(self):
        if not 0 < self.beta <= 1:
            raise ValueError(f'beta must be in (0, 1], got {self.beta}')

    def _pad(self, y, vy):
        if y <= 0.0:
            return 0.0
        return self.k * y if vy >= 0.0 else self.beta * self.k * y

    def solve(self, t_max: float = 0.5, dt: float = 1e-5):
        """Integrate the model on a fixed grid by semi-implicit Euler.

        (t, y, Y, y', Y') on a fixed grid by semi-implicit Euler: the hysteretic pad force
        switches with the sign of y', a discontinuity that stalls adaptive integrators.
        """
        n = int(round(t_max / dt)) + 1
        out = np.empty((5, n))
        y = yb = 0.0
        vy, vb = self.v, self.V
        for i in range(n):
            out[:, i] = (i * dt, y, yb, vy, vb)
            leg = self.K * (yb - y)
            vy += dt * (self.g + (leg - self._pad(y, vy)) / self.m)
            vb += dt * (self.g - leg / self.M)
            y += dt * vy
            yb += dt * vb
        return out

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """GRF (N) at t (s), interpolated from the fixed-step solution."""
        t = np.asarray(t, dtype=float)
        s = self.solve(float(t[-1]) + 1e-4)
        f = np.array([self._pad(y, vy) for y, vy in zip(s[1], s[3])])
        return np.interp(t, s[0], f)

    def eq6_ratio(self) -> float:
        """Alexander's estimate of f_max / F_max (Eq. 6)."""
        return self.v / self.V * math.sqrt(self.m * self.k / (self.M * self.K))

    def eq7_no_chatter(self) -> bool:
        """Eq. (7): True when the pad is soft enough for the foot not to chatter."""
        return self.k / self.K < 5.0 * self.V / (math.sqrt(self.beta) * self.v)

    def _end(self, s):
        """Index where the stance ends: the pad's last unloading after the largest GRF."""
        f = np.array([self._pad(y, vy) for y, vy in zip(s[1], s[3])])
        i_max = int(np.argmax(f))
        off = np.flatnonzero(f[i_max:] <= 0.0)
        return (i_max + int(off[0]) if off.size else f.size), f

    def contact_phases(self, t_max: float = 0.5) -> int:
        """Count the separate foot-ground contacts in the stance (1 = no chattering)."""
        s = self.solve(t_max)
        end, f = self._end(s)
        on = f[:end] > 0
        return int(np.sum(on[1:] & ~on[:-1]) + on[0])

    def stance(self, rate_hz: float = 10000.0, t_max: float = 0.5):
        """(t, GRF) from touchdown to the foot's final liftoff."""
        s = self.solve(t_max)
        end, f = self._end(s)
        t = np.arange(0.0, s[0][min(end, s.shape[1] - 1)], 1.0 / rate_hz)
        return t, np.interp(t, s[0], f)

    def peaks(self, rate_hz: float = 20000.0) -> tuple[float, float]:
        """Return the GRF's impact peak and its largest value (N).

        (f_max, F_max): the GRF's first local maximum (the foot's impact) and its largest
        value (the body's peak), N.
        """
        t, f = self.stance(rate_hz)
        maxima = np.flatnonzero((f[1:-1] > f[:-2]) & (f[1:-1] >= f[2:])) + 1
        first = int(maxima[0]) if maxima.size else int(np.argmax(f))
        return float(f[first]), float(np.max(f))

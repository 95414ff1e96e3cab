"""Blickhan (1989) spring-mass models (thesis Eq. 1-5)."""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from grf_modal.model.gravity import GRAVITY
from grf_modal.lpm.network import GROUND
from grf_modal.lpm.network import LinearLPM


@dataclass(frozen=True)
class SpringMass1D:
    """Vertical spring-mass: m y'' = m g - k y, y(0) = 0, y'(0) = v0 (y down); GRF = k y.

    Closed form (Eq. 3 with gravity): y = (g / w^2)(1 - cos wt) + (v0 / w) sin wt, w = sqrt(k/m);
    contact time (pi + 2 phi) / w with phi = atan(g / (v0 w)) (errata: pi sqrt(m/k) only if g = 0).
    """

    m: float = 70.0
    k: float = 6000.0
    v0: float = 2.0
    g: float = GRAVITY
    name: str = 'spring_mass'

    @property
    def omega(self) -> float:
        return math.sqrt(self.k / self.m)

    def contact_time(self) -> float:
        """Closed-form contact time (s)."""
        w = self.omega
        return (math.pi + 2.0 * math.atan(self.g / (self.v0 * w))) / w

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Closed-form GRF (N) at t (s), zero after liftoff."""
        w = self.omega
        t = np.asarray(t, dtype=float)
        y = self.g / w ** 2 * (1 - np.cos(w * t)) + self.v0 / w * np.sin(w * t)
        return np.where(t <= self.contact_time(), self.k * np.maximum(y, 0.0), 0.0)

    def as_network(self) -> LinearLPM:
        """Return the same model on the shared linear machinery (for modal analysis)."""
        return LinearLPM(name=self.name, masses=(self.m,), springs=((0, GROUND, self.k),),
                         dampers=(), v0=(self.v0,), g=self.g)

    def stance(self, rate_hz: float = 10000.0):
        t = np.arange(0.0, self.contact_time(), 1.0 / rate_hz)
        return t, self.grf(t)


@dataclass(frozen=True)
class SpringMass2D:
    """Planar spring-mass running (Eq. 4-5): massless leg spring from the foot (origin) to m.

    Reading stated (errata): gamma is the leg angle from the vertical at touchdown (hip height
    1.035 cos 15 deg = 1.000 m) and vy is downward. The vertical GRF is
    k (l/r - 1) y = m (y'' + g).
    With the thesis' k = 6 kN/m the stance is not symmetric (liftoff at 62.7 deg, still moving
    down); k = 32843.7 N/m makes it symmetric.
    """

    m: float = 70.0
    k: float = 6000.0
    leg_m: float = 1.035
    angle_deg: float = 15.0
    vx: float = 4.0
    vy_down: float = 3.0
    g: float = GRAVITY
    name: str = 'spring_mass_2d'

    def solve(self, rtol: float = 1e-12):
        """Dense solution from touchdown to liftoff (leg back to rest length)."""
        gam = math.radians(self.angle_deg)
        y0 = [-self.leg_m * math.sin(gam), self.leg_m * math.cos(gam), self.vx, -self.vy_down]
        m, k, l0, g = self.m, self.k, self.leg_m, self.g

        def rhs(_, s):
            x, y, vx, vy = s
            r = math.hypot(x, y)
            f = k * (l0 / r - 1.0)
            return [vx, vy, f * x / m, f * y / m - g]

        def liftoff(_, s):
            return math.hypot(s[0], s[1]) - l0
        liftoff.terminal, liftoff.direction = True, 1

        return solve_ivp(rhs, (0.0, 2.0), y0, method='DOP853', events=liftoff, rtol=rtol,
                         atol=1e-14, dense_output=True)

    def forces(self, state):
        """(horizontal, vertical) GRF (N) of states (4, n)."""
        x, y = state[0], state[1]
        f = self.k * (self.leg_m / np.hypot(x, y) - 1.0)
        return f * x, f * y

    def energy(self, state):
        """Return the kinetic, gravitational and elastic energy, J, of states (4, n)."""
        x, y, vx, vy = state
        r = np.hypot(x, y)
        return (0.5 * self.m * (vx ** 2 + vy ** 2) + self.m * self.g * y
                + 0.5 * self.k * (self.leg_m - r) ** 2)

    def stance(self, rate_hz: float = 10000.0):
        sol = self.solve()
        t = np.arange(0.0, sol.t[-1], 1.0 / rate_hz)
        return t, self.forces(sol.sol(t))[1]

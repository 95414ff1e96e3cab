"""One machinery for every linear lumped parameter model.

Point masses joined by springs and dampers to each other or to the ground, the GRF being the force
in the ground elements.

Coordinates are displacements from touchdown, positive downwards (thesis convention), so
gravity is the constant force m g on each mass. The solution is exact: the state-space modes
(grf_modal.model.modal_analysis) superposed on the static solution, which handles stiff systems
(the AZM's m0 = 0.01 kg gives a pole near -1.6e5 1/s) that fixed-step RK4 cannot. ``integrate``
is an independent check with an implicit (Radau) integrator.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from grf_modal.model.gravity import GRAVITY
from grf_modal.model.modal_analysis import analyse
from grf_modal.model.modal_analysis import ModalAnalysis
from grf_modal.model.modal_analysis import Mode

GROUND = -1


@dataclass(frozen=True)
class LinearLPM:
    """A linear mass-spring-damper network in contact with the ground.

    masses : kg; springs / dampers : (i, j, value) joining mass i to mass j, or to the ground
    when j == GROUND (N/m, N s/m); v0 : touchdown velocities (m/s, downwards); x0 = 0.
    """

    name: str
    masses: tuple[float, ...]
    springs: tuple[tuple[int, int, float], ...]
    dampers: tuple[tuple[int, int, float], ...]
    v0: tuple[float, ...]
    x0: tuple[float, ...] = ()
    g: float = GRAVITY

    def __post_init__(self):
        n = len(self.masses)
        if len(self.v0) != n:
            raise ValueError(f'{self.name}: v0 needs {n} values, got {len(self.v0)}')
        if self.x0 and len(self.x0) != n:
            raise ValueError(f'{self.name}: x0 needs {n} values, got {len(self.x0)}')
        if any(m <= 0 for m in self.masses):
            raise ValueError(f'{self.name}: masses must be > 0, got {self.masses}')
        for kind, elems in (('spring', self.springs), ('damper', self.dampers)):
            for i, j, value in elems:
                if not (0 <= i < n and (j == GROUND or 0 <= j < n) and i != j):
                    raise ValueError(f'{self.name}: {kind} ({i}, {j}) joins no valid masses')
                if value < 0:
                    raise ValueError(f'{self.name}: {kind} ({i}, {j}) must be >= 0, got {value}')

    def with_values(self, **changes) -> LinearLPM:
        """Return a copy with dataclass fields replaced."""
        return replace(self, **changes)

    @staticmethod
    def _assemble(n, elems):
        mat = np.zeros((n, n))
        for i, j, value in elems:
            mat[i, i] += value
            if j != GROUND:
                mat[j, j] += value
                mat[i, j] -= value
                mat[j, i] -= value
        return mat

    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """M, C, K (kg, N s/m, N/m)."""
        n = len(self.masses)
        return (np.diag(self.masses), self._assemble(n, self.dampers),
                self._assemble(n, self.springs))

    def output(self) -> NDArray[np.float64]:
        """Row h with GRF = h . {x', x}: the ground dampers' and ground springs' forces."""
        n = len(self.masses)
        h = np.zeros(2 * n)
        for i, j, c in self.dampers:
            if j == GROUND:
                h[i] += c
        for i, j, k in self.springs:
            if j == GROUND:
                h[n + i] += k
        return h

    def initial_state(self) -> NDArray[np.float64]:
        x0 = np.asarray(self.x0, dtype=float) if self.x0 else np.zeros(len(self.masses))
        return np.concatenate([np.asarray(self.v0, dtype=float), x0])

    def forcing(self) -> NDArray[np.float64]:
        """Return the forcing p = {0, m g} of A y' + B y = p (N)."""
        return np.concatenate([np.zeros(len(self.masses)), np.asarray(self.masses) * self.g])

    def analysis(self) -> ModalAnalysis:
        return analyse(*self.matrices())

    def modes(self) -> list[Mode]:
        """Each mode's GRF contribution from touchdown (thesis ch. 4)."""
        return self.analysis().modes(self.initial_state(), self.forcing(), self.output())

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """GRF (N) by modal superposition at t (s from touchdown), contact assumed throughout."""
        return np.sum([m.evaluate(t) for m in self.modes()], axis=0)

    def integrate(self, t: NDArray[np.float64], rtol: float = 1e-10) -> NDArray[np.float64]:
        """GRF (N) by direct implicit integration (Radau) of A y' + B y = p."""
        M, C, K = self.matrices()
        minv = np.linalg.inv(M)
        n = len(self.masses)
        f = np.asarray(self.masses) * self.g

        def rhs(_, y):
            v, x = y[:n], y[n:]
            return np.concatenate([minv @ (f - C @ v - K @ x), v])

        def jac(_, y):
            return np.block([[-minv @ C, -minv @ K], [np.eye(n), np.zeros((n, n))]])

        t = np.asarray(t, dtype=float)
        sol = solve_ivp(rhs, (0.0, float(t[-1])), self.initial_state(), method='Radau',
                        t_eval=t, rtol=rtol, atol=1e-12, jac=jac)
        return self.output() @ sol.y

    def stance(self, rate_hz: float = 10000.0, t_max: float = 1.0):
        """(t s, GRF N) from touchdown to liftoff, see ``contact_window``."""
        t = np.arange(0.0, t_max, 1.0 / rate_hz)
        return contact_window(t, self.grf(t))


def contact_window(t, f):
    """Cut (t, f) at liftoff, where the ground force falls to zero.

    Liftoff is the first sample, once f has exceeded 10 % of its maximum, where f <= 0 (the
    ground can only push). A model that never lifts off (Nigg & Liu's body keeps oscillating
    about body weight) is cut at its first local minimum below 30 % of its maximum (the end of
    the active peak, not the dip after an impact peak), the thesis' comparison window.
    """
    loaded = np.flatnonzero(f > 0.1 * np.max(f))
    if not loaded.size:
        return t[:1], np.zeros(1)
    after = np.flatnonzero(f[loaded[0]:] <= 0.0)
    if after.size:
        end = loaded[0] + int(after[0])
    else:
        minima = np.flatnonzero((f[1:-1] <= f[:-2]) & (f[1:-1] < f[2:])
                                & (f[1:-1] < 0.3 * np.max(f))) + 1
        end = int(minima[0]) + 1 if minima.size else f.size
    return t[:end], np.maximum(f[:end], 0.0)

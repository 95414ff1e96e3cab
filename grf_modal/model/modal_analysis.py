"""State-space modal analysis of a linear lumped parameter model (thesis ch. 4).

With y = {x', x} (velocities, then displacements; positive downwards) the equations
M x'' + C x' + K x = f become A y' + B y = p (Eq. 86/108) with

    A = [[0, M], [M, C]],   B = [[-M, 0], [0, K]],   p = {0, f}.

Eigenpairs (alpha A + B) phi = 0 give the modes: a complex pair alpha = sigma +/- j omega is an
underdamped mode, a real alpha an overdamped one. The thesis orders underdamped pairs first (by
natural frequency), then the overdamped modes (fastest first). The free response from touchdown
initial conditions is superposed on the static (gravity) particular solution y_p = {0, K^-1 f},
both expanded in the modes, so each mode's contribution to an output h . y (the GRF) is

    F_i(t) = G_i e^{sigma_i t} sin(omega_i t + phi_i) + E_i   (underdamped, pair summed)
    F_i(t) = G_i e^{alpha_i t} + E_i                           (overdamped)

Errata applied (thesis_tables.json): Eq. (80)/(95a) G = 2 sqrt(C^2 + D^2) double-counts the factor
2 already inside C and D, so G = sqrt(C^2 + D^2) with C, D as in Eq. (95d-e); the phase is
atan2(C, -D) (Eq. 95b's form), not Eq. (80)'s atan(C / D).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import scipy.linalg


@dataclass(frozen=True)
class Mode:
    """One mode's pole and its contribution to the output (N when the output is the GRF)."""

    kind: str                 # 'underdamped' or 'overdamped'
    eigenvalue: complex       # the pole (1/s); Im > 0 for an underdamped pair's representative
    G: float
    phi: float
    E: float

    @property
    def a(self) -> float:
        """Decay rate Re(alpha) (1/s)."""
        return float(self.eigenvalue.real)

    @property
    def omega(self) -> float:
        """Damped angular frequency Im(alpha) (rad/s); 0 for an overdamped mode."""
        return float(self.eigenvalue.imag)

    @property
    def fn_hz(self) -> float:
        """Natural frequency |alpha| / 2 pi (Hz)."""
        return float(abs(self.eigenvalue)) / (2 * np.pi)

    @property
    def fd_hz(self) -> float:
        """Damped frequency (Hz)."""
        return self.omega / (2 * np.pi)

    @property
    def zeta(self) -> float:
        """Damping ratio -Re(alpha) / |alpha|."""
        return float(-self.eigenvalue.real / abs(self.eigenvalue))

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Evaluate this mode's output at times t (s from touchdown)."""
        t = np.asarray(t, dtype=float)
        if self.kind == 'underdamped':
            return self.G * np.exp(self.a * t) * np.sin(self.omega * t + self.phi) + self.E
        return self.G * np.exp(self.a * t) + self.E


def state_space(M, C, K) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the thesis' A and B matrices (Eq. 108b-c)."""
    M, C, K = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (M, C, K))
    z = np.zeros_like(M)
    return np.block([[z, M], [M, C]]), np.block([[-M, z], [z, K]])


def _order(eigenvalues):
    """Sort poles in the thesis' order.

    Thesis order: underdamped (Im > 0 first of each pair) by |alpha|, then real ones by
    decreasing |alpha|.
    """
    tol = 1e-9 * np.max(np.abs(eigenvalues))
    pairs = [i for i, e in enumerate(eigenvalues) if e.imag > tol]
    pairs.sort(key=lambda i: abs(eigenvalues[i]))
    real = [i for i, e in enumerate(eigenvalues) if abs(e.imag) <= tol]
    real.sort(key=lambda i: -abs(eigenvalues[i]))
    order = []
    for i in pairs:
        conj = int(np.argmin(np.abs(eigenvalues - np.conj(eigenvalues[i]))))
        order += [i, conj]
    return order + real, len(pairs)


@dataclass(frozen=True)
class ModalAnalysis:
    """Eigen decomposition of A y' + B y = p, in the thesis' mode order."""

    eigenvalues: NDArray[np.complex128]     # (2n,)
    eigenvectors: NDArray[np.complex128]    # (2n, 2n), columns
    n_underdamped: int
    A: NDArray[np.float64]
    B: NDArray[np.float64]

    def modes(self, y0, p, h) -> list[Mode]:
        """Per-mode contributions to the output h . y of the response from y(0) = y0.

        y0 : initial state {x'(0), x(0)} (m/s, m); p : forcing {0, f} (N); h : output row.
        """
        phi = self.eigenvectors
        y_p = np.linalg.solve(self.B, p)                 # static particular solution
        q_p = np.linalg.solve(phi, y_p.astype(complex))
        c = np.linalg.solve(phi, np.asarray(y0, dtype=complex)) - q_p
        out = np.asarray(h, dtype=float) @ phi
        z, e = out * c, out * q_p
        modes = []
        for k in range(self.n_underdamped):
            i = 2 * k
            g = 2.0 * z[i]                           # C + jD of Eq. (95) with C = 2 Re, D = 2 Im
            modes.append(Mode('underdamped', complex(self.eigenvalues[i]),
                              float(abs(g)), float(np.arctan2(g.real, -g.imag)),
                              float(2.0 * e[i].real)))
        for i in range(2 * self.n_underdamped, len(self.eigenvalues)):
            modes.append(Mode('overdamped', complex(self.eigenvalues[i].real, 0.0),
                              float(z[i].real), 0.0, float(e[i].real)))
        return modes

    def table(self) -> list[dict[str, float]]:
        """zeta, f_n, f_d of each underdamped mode, in order."""
        out = []
        for k in range(self.n_underdamped):
            m = Mode('underdamped', complex(self.eigenvalues[2 * k]), 0.0, 0.0, 0.0)
            out.append({'zeta': m.zeta, 'fn_hz': m.fn_hz, 'fd_hz': m.fd_hz})
        return out


def analyse(M, C, K) -> ModalAnalysis:
    """Eigenvalues and eigenvectors of (alpha A + B) phi = 0, ordered as in the thesis."""
    A, B = state_space(M, C, K)
    w, v = scipy.linalg.eig(-B, A)
    order, n_pairs = _order(w)
    return ModalAnalysis(eigenvalues=w[order], eigenvectors=v[:, order], n_underdamped=n_pairs,
                         A=A, B=B)

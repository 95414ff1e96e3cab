"""Nigg & Liu (1999) 4-DOF nonlinear model (thesis Tables 1-2, Eq. 30-31).

Body: M, C, K of Eq. (31) (errata: Eq. 10b as printed disagrees with the matrices; the matrices
are self-consistent and used). Ground contact on the lower rigid mass m1, the reading of
Eq. (30)/Table 7 that reproduces the thesis' fits:

    F = a x1^b + c x1^d x1'   for x1 > 0, else 0      (a = 2e6, c = 2e4; b, d per sole)

Table 2/Eq. (9) with A_cc = 2 doubles c but not a; Eq. (30) folds A_cc into c only. The model
never lifts off (the GRF oscillates about body weight): compare from touchdown to the first GRF
minimum after the active peak (``contact_window``). Integrated with LSODA (stiff-capable).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from grf_modal.model.gravity import GRAVITY
from grf_modal.lpm.catalogue import NLM_BODY
from grf_modal.lpm.network import contact_window
from grf_modal.lpm.network import LinearLPM
from grf_modal.reference import tables


def nlm_body(v_foot: float = 0.96, v_body: float = 2.0) -> LinearLPM:
    """Return the NLM's four masses [m1, m2, m3, m4] without ground elements."""
    b = NLM_BODY
    return LinearLPM(
        name='nlm_body', masses=(b['m1'], b['m2'], b['m3'], b['m4']),
        springs=((0, 2, b['k1']), (0, 1, b['k2']), (1, 2, b['k3']), (2, 3, b['k4']),
                 (2, 3, b['k5'])),
        dampers=((0, 2, b['c1']), (0, 1, b['c2']), (2, 3, b['c4'])),
        v0=(v_foot, v_foot, v_body, v_body))


@dataclass(frozen=True)
class NiggLiu:
    """The nonlinear model; ``sole`` 'soft' or 'hard'.

    Default touchdown velocities are Table 9's (0.96 m/s foot, 2.0 m/s body), the ones the
    thesis' AZM/3-DOF fits target; Table 1's original is v = 0.6 m/s for all masses.
    """

    sole: str = 'soft'
    v_foot: float = 0.96
    v_body: float = 2.0

    @property
    def name(self) -> str:
        return f'nigg_liu_{self.sole}'

    def contact_law(self) -> dict[str, float]:
        law = tables()['nlm_nigg_liu_4dof']['contact_eq30_table7']
        if self.sole not in law:
            raise ValueError(f"sole must be 'soft' or 'hard', got {self.sole!r}")
        return law[self.sole]

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """GRF (N) at t (s from touchdown)."""
        law = self.contact_law()
        body = nlm_body(self.v_foot, self.v_body)
        M, C, K = body.matrices()
        minv = 1.0 / np.diag(M)
        f_g = np.asarray(body.masses) * GRAVITY
        n = 4

        def contact(x1, v1):
            if x1 <= 0.0:
                return 0.0
            return law['a'] * x1 ** law['b'] + law['c'] * x1 ** law['d'] * v1

        def rhs(_, y):
            v, x = y[:n], y[n:]
            force = f_g - C @ v - K @ x
            force[0] -= contact(x[0], v[0])
            return np.concatenate([minv * force, v])

        t = np.asarray(t, dtype=float)
        sol = solve_ivp(rhs, (0.0, float(t[-1])), body.initial_state(), method='LSODA',
                        t_eval=t, rtol=1e-9, atol=1e-12, max_step=2e-4)
        return np.array([contact(x, v) for x, v in zip(sol.y[n], sol.y[0])])

    def stance(self, rate_hz: float = 10000.0, t_max: float = 0.6):
        """Return (t s, GRF N) over the comparison window.

        (t s, GRF N) over the comparison window (touchdown to the first minimum after the
        active peak).
        """
        t = np.arange(0.0, t_max, 1.0 / rate_hz)
        return contact_window(t, self.grf(t))

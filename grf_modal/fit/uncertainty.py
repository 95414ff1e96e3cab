"""Standard errors of a fitted stance from the Jacobian at the optimum.

sigma^2 (J^T J)^-1 at the optimum, J the Jacobian of Eq. (126) with respect to its identifiable
parameters, sigma^2 = RSS / (n - p).

E1 and E2 enter the model only as their sum E, so 11 parameters are identifiable: the 10 of the
modes and E. The standard error of E is reported as se_E1 (the joint fit estimates the sum and
keeps E2 at the stagewise split), and se_E2 is NaN: E2 is not estimated, it is a convention.

The residuals of a real stance are serially correlated (the model does not follow the plate's
ringing), so these errors describe the local curvature of the fit, not the spread across
stances; they are a lower bound on the latter.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import PARAM_NAMES

SE_NAMES = tuple(f'se_{name}' for name in PARAM_NAMES)
_IDENTIFIABLE = ('G1', 'a1', 'w1', 'p1', 'G2', 'a2', 'w2', 'p2', 'G3', 'a3', 'E1')


def jacobian(params: ModalParams, t: NDArray[np.float64], modes: int = 3
             ) -> NDArray[np.float64]:
    """Jacobian of the modal model with respect to its identifiable parameters.

    d F / d (G1 a1 w1 p1 G2 a2 w2 p2 [G3 a3] E) at t (s from touchdown), shape (n, 11), or (n,
    9) for a two-mode fit.
    """
    jac = np.empty((t.size, 11 if modes == 3 else 9))
    for k, (g, a, w, p) in enumerate(((params.G1, params.a1, params.w1, params.p1),
                                      (params.G2, params.a2, params.w2, params.p2))):
        e, phase = np.exp(a * t), w * t + p
        s, c, tg = e * np.sin(phase), e * np.cos(phase), t * g
        jac[:, 4 * k], jac[:, 4 * k + 1], jac[:, 4 * k + 2], jac[:, 4 * k + 3] = \
            s, tg * s, tg * c, g * c
    if modes == 3:
        e3 = np.exp(params.a3 * t)
        jac[:, 8], jac[:, 9] = e3, t * params.G3 * e3
    jac[:, -1] = 1.0
    return jac


def identifiable(modes: int = 3) -> tuple[str, ...]:
    """Return the names of the identifiable parameters, in covariance order (E1 for E)."""
    return _IDENTIFIABLE if modes == 3 else tuple(n for n in _IDENTIFIABLE
                                                  if n not in ('G3', 'a3'))


def covariance(params: ModalParams, t: NDArray[np.float64], f: NDArray[np.float64],
               modes: int = 3, model: NDArray[np.float64] | None = None
               ) -> NDArray[np.float64] | None:
    """Covariance sigma^2 (J^T J)^-1 of the identifiable parameters, or None.

    sigma^2 (J^T J)^-1 of the identifiable parameters (identifiable(modes) order), None when
    there are too few samples or the Jacobian is rank deficient (two terms that cannot be told
    apart). model: evaluate(params, t - t[0]), when the caller has it.
    """
    t = np.asarray(t, float) - float(t[0])
    jac = jacobian(params, t, modes)
    n, p = jac.shape
    if n <= p:
        return None
    resid = np.asarray(f, float) - (evaluate(params, t) if model is None else model)
    sigma2 = float(resid @ resid) / (n - p)
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    js = jac / scale
    u, sv, vt = np.linalg.svd(js, full_matrices=False)
    if sv[-1] <= sv[0] * 1e-12:
        return None
    return (vt.T / sv ** 2) @ vt * sigma2 / np.outer(scale, scale)


def standard_errors(cov: NDArray[np.float64] | None, modes: int = 3) -> dict[str, float]:
    """Return the standard error se_<name> of every parameter, from covariance().

    se_<name> (same units as the parameter) of every parameter from covariance(); NaN for
    se_E2, for se_G3 and se_a3 of a two-mode fit, and for all without a covariance.
    """
    out = dict.fromkeys(SE_NAMES, float('nan'))
    if cov is None:
        return out
    for name, var in zip(identifiable(modes), np.diag(cov)):
        out[f'se_{name}'] = float(np.sqrt(var))
    return out
